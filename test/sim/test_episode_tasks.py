"""Episode tasks: a controller genome's N episodes run one by one, anywhere, combine to its E(b) bit for bit."""

import numpy as np
import pytest

from npc_ga.config import RunConfig
from npc_ga.errors import ConfigError
from npc_ga.nodes.messages import episode_evaluation, evaluation_msg, genome_msg
from npc_ga.sim.behaviour import BehaviourSimulator
from npc_ga.sim.result import EndReason, EpisodeResult, expectation
from npc_ga_msgs.msg import Evaluation

CONFIG = RunConfig.from_dict(
    {
        "seed": 3,
        "genome": {"kind": "controller"},
        "ga": {"initial_genes": 23},
        "controller": {"episodes": 3, "episode_time": 1.0, "push_start_min": 0.2, "push_start_max": 0.8},
    }
)


@pytest.fixture(scope="module")
def sim():
    return BehaviourSimulator(CONFIG)


def test_episodes_run_alone_in_any_order_combine_to_the_whole_evaluation(sim):
    rng = np.random.default_rng(0)
    for generation in (0, 5):
        genome = rng.random((23, 1))
        whole = sim.evaluate(genome, generation=generation)
        # in reverse order, after another genome's episode: each starts from a bit-identical reset
        sim.evaluate_episode(rng.random((23, 1)), generation, 1)
        parts = [sim.evaluate_episode(genome, generation, e) for e in reversed(range(3))][::-1]
        combined = expectation(parts)
        fields = ("fitness", "distance", "steps", "end_reason", "sim_time")
        assert [getattr(combined, f) for f in fields] == [getattr(whole, f) for f in fields]
        # the episodes differ from one another, so the mean is a mean of three
        assert len({p.fitness for p in parts}) == 3


def test_the_coordinator_combines_answers_as_the_simulator_does(sim):
    genome = np.random.default_rng(1).random((23, 1))
    whole = sim.evaluate(genome, generation=2)

    class Candidate:
        index, growth_seed, parents, operator = 4, 0, (), "random"

    Candidate.genome = genome
    sent = genome_msg("r1", 2, Candidate, "w1", 0)
    answers = [evaluation_msg(sent, f"w{e}", sim.evaluate_episode(genome, 2, e)) for e in range(3)]
    msg = episode_evaluation(answers)
    assert isinstance(msg, Evaluation)
    assert (msg.fitness, msg.distance, msg.steps, msg.end_reason, msg.sim_time) == (
        whole.fitness,
        whole.distance,
        whole.steps,
        whole.end_reason.value,
        whole.sim_time,
    )
    assert (msg.individual, msg.generation, msg.worker, msg.attempt) == (4, 2, "w0", 0)


def test_expectation_takes_the_gravest_ending_and_clamps_the_mean_distance():
    def r(fitness, distance, steps, end):
        return EpisodeResult(fitness, distance, steps, end, 0, steps * 0.02, 0.1)

    e = expectation(
        [r(1.0, -0.5, 10, EndReason.MAX_LENGTH), r(2.0, 0.2, 11, EndReason.FALL), r(3.0, 0.1, 12, EndReason.FLIGHT)]
    )
    assert (e.fitness, e.distance, e.steps, e.end_reason) == (2.0, 0.0, 11, EndReason.FALL)
    assert e.sim_time == pytest.approx(0.66) and e.wall_time == pytest.approx(0.3)
    with pytest.raises(ConfigError, match="episode results"):
        expectation([])


@pytest.mark.parametrize("episode", [-1, 3, 1.0, True])
def test_a_bad_episode_index_is_refused_by_name(sim, episode):
    with pytest.raises(ConfigError, match=r"episode.*\[0, 2\]"):
        sim.evaluate_episode(np.full((23, 1), 0.5), 0, episode)


def test_episode_tasks_are_refused_for_a_force_genome():
    with pytest.raises(ConfigError, match="coordinator.episode_tasks"):
        RunConfig.from_dict({"coordinator": {"episode_tasks": True}})
    with pytest.raises(ConfigError, match="coordinator.episode_tasks"):
        RunConfig.from_dict({"coordinator": {"episode_tasks": 1}})
