"""The null backend: a pure score of the genome alone, with the simulators' interface and errors."""

import numpy as np
import pytest

from npc_ga.config import RunConfig
from npc_ga.errors import ConfigError
from npc_ga.sim.behaviour import make_simulator
from npc_ga.sim.null import NullSimulator
from npc_ga.sim.result import EndReason, expectation

PAPER_NULL = {"seed": 3, "sim": {"backend": "null"}}
CONTROLLER_NULL = {
    "seed": 3,
    "sim": {"backend": "null"},
    "genome": {"kind": "controller"},
    "ga": {"initial_genes": 23},
    "controller": {"episodes": 3},
}


def test_make_simulator_gives_the_null_backend_by_config():
    assert isinstance(make_simulator(RunConfig.from_dict(PAPER_NULL)), NullSimulator)
    # a YAML null, as `backend: null` parses, is the null backend too
    assert RunConfig.from_dict({"sim": {"backend": None}}).sim.backend == "null"
    assert isinstance(make_simulator(RunConfig.from_dict(CONTROLLER_NULL)), NullSimulator)


def test_a_force_genome_scores_its_share_of_the_range_times_its_length():
    sim = NullSimulator(RunConfig.from_dict(PAPER_NULL))
    genome = np.full((40, 36), 50.0, dtype=np.float32)  # (50 - -100) / 200 = 0.75 of the range
    genome[0, 0] = -100.0
    r = sim.evaluate(genome, growth_seed=7, generation=5)
    share = (genome.astype(np.float64).mean() + 100.0) / 200.0
    assert r.fitness == share * 40 and r.distance == share and r.steps == 40
    assert (r.end_reason, r.genes_appended) == (EndReason.MAX_LENGTH, 0)
    assert r.sim_time == pytest.approx(40 * 0.02)
    assert sim.evaluate(genome).fitness == r.fitness  # neither the seed nor the generation matter
    assert sim.evaluate(genome[:20]).fitness < r.fitness  # shorter scores less


def test_a_force_genome_scores_its_share_alone_with_distance_fitness():
    genome = np.full((40, 36), 50, np.float32)
    times = NullSimulator(RunConfig.from_dict(PAPER_NULL)).evaluate(genome)
    alone = NullSimulator(RunConfig.from_dict({**PAPER_NULL, "sim": {"backend": "null", "fitness": "distance"}}))
    r = alone.evaluate(genome)
    assert r.fitness == r.distance == times.distance == times.fitness / 40


def test_controller_episodes_combine_as_episode_tasks_do(rng):
    sim = NullSimulator(RunConfig.from_dict(CONTROLLER_NULL))
    genome = rng.uniform(0, 1, (23, 1)).astype(np.float32)
    whole = sim.evaluate(genome, generation=2)
    parts = [sim.evaluate_episode(genome, 2, e) for e in range(3)]
    assert whole.fitness == expectation(parts).fitness
    assert whole.fitness == pytest.approx(float(genome.astype(np.float64).mean()) * 23)
    with pytest.raises(ConfigError, match="episode"):
        sim.evaluate_episode(genome, 2, 3)
    assert sim.max_genes == 23


def test_null_backend_refuses_bad_genomes_and_recording():
    sim = NullSimulator(RunConfig.from_dict(PAPER_NULL))
    with pytest.raises(ConfigError, match="within"):
        sim.evaluate(np.full((3, 36), 101.0))
    with pytest.raises(ConfigError, match="at most 500 genes"):
        sim.evaluate(np.zeros((501, 36)))
    with pytest.raises(ConfigError) as err:
        sim.evaluate(np.zeros((3, 36)), record=True)
    assert err.value.field == "sim.backend"


def test_an_unknown_backend_is_refused_by_name():
    with pytest.raises(ConfigError) as err:
        RunConfig.from_dict({"sim": {"backend": "bullet"}})
    assert err.value.field == "sim.backend" and "null" in err.value.allowed
