"""The coordinator's live audit (nodes/audit.py) without a ROS graph: which answers it checks, what it finds."""

import math

import numpy as np
import pytest

from npc_ga.config import RunConfig
from npc_ga.errors import ConfigError
from npc_ga.nodes.audit import AUDITOR, BEST, CHECK, FAILED, SAMPLE, UNTRUSTED, LiveAudit, leader_to_check
from npc_ga.nodes.messages import evaluation_msg
from npc_ga.sim.behaviour import make_simulator
from npc_ga_msgs.msg import Evaluation


def config(kind="forces", **coordinator):
    genome = {"encoding": "int"} if kind == "forces" else {"kind": "controller"}
    ga = {"population_size": 8, "initial_genes": 5 if kind == "forces" else 23}
    return RunConfig.from_dict(
        {"seed": 3, "sim": {"backend": "null"}, "genome": genome, "ga": ga, "coordinator": coordinator}
    )


def make(cfg):
    return LiveAudit(cfg, lambda claimed, result: evaluation_msg(claimed, AUDITOR, result))


def genome_of(cfg, seed=0):
    rng = np.random.default_rng(seed)
    genes = 23 if cfg.genome.kind == "controller" else 5
    if cfg.genome.kind == "controller":
        return rng.random((genes, 1)).astype(np.float32)
    return rng.integers(-100, 101, (genes, cfg.genome.size)).astype(np.float32)


def answer(result, individual=0, worker="w1", episode=None, **lie):
    task = Evaluation(run_id="r", generation=2, individual=individual, attempt=1)
    msg = evaluation_msg(task, worker, result)
    for key, value in lie.items():
        setattr(msg, key, value)
    return msg


def test_a_true_answer_passes_and_is_kept():
    cfg = config()
    audit = make(cfg)
    genome = genome_of(cfg)
    true = answer(make_simulator(cfg).evaluate(genome, growth_seed=5, generation=2))
    used, findings = audit.check(genome, 5, 2, [true], episodes=False, reason=SAMPLE)
    assert used == [true] and findings == []
    assert audit.checked == 1 and audit.untrusted == {}


def test_a_false_answer_is_replaced_by_the_simulated_one_and_its_worker_untrusted():
    cfg = config()
    audit = make(cfg)
    genome = genome_of(cfg)
    result = make_simulator(cfg).evaluate(genome, growth_seed=5, generation=2)
    lie = answer(result, individual=4, worker="liar", fitness=1e9, steps=result.steps + 1)
    used, findings = audit.check(genome, 5, 2, [lie], episodes=False, reason=BEST)
    assert len(findings) == 1
    found = findings[0]
    assert (found.generation, found.individual, found.episode, found.worker, found.reason) == (2, 4, 0, "liar", BEST)
    assert found.fields == ("fitness", "steps")
    assert used[0] is found.found
    assert used[0].worker == AUDITOR and used[0].fitness == result.fitness and used[0].attempt == lie.attempt
    assert audit.untrusted == {"liar": 1}
    assert "liar" in found.describe() and "1000000000.0" in found.describe()


def test_a_growth_the_genome_does_not_make_is_false_too():
    cfg = config()
    audit = make(cfg)
    genome = genome_of(cfg)
    result = make_simulator(cfg).evaluate(genome, growth_seed=5, generation=2)
    _, findings = audit.check(genome, 5, 2, [answer(result, genes_appended=3)], episodes=False, reason=SAMPLE)
    assert findings[0].fields == ("genes_appended",)


def test_episode_tasks_are_checked_one_by_one_and_blame_their_own_worker():
    cfg = config("controller", episode_tasks=True)
    audit = make(cfg)
    sim = make_simulator(cfg)
    genome = genome_of(cfg)
    answers = [answer(sim.evaluate_episode(genome, 2, e), worker=f"w{e}") for e in range(cfg.controller.episodes)]
    answers[1].distance += 0.5
    used, findings = audit.check(genome, 0, 2, answers, episodes=True, reason=SAMPLE)
    assert [(f.episode, f.worker, f.fields) for f in findings] == [(1, "w1", ("distance",))]
    assert used[0] is answers[0] and used[1].worker == AUDITOR
    assert audit.untrusted == {"w1": 1}


def test_which_answers_are_checked():
    audit = make(config(audit_rate=0.0))
    audit.start_generation(0, 8)
    assert audit.reason(0, ["w1"], 5.0, math.nan) == BEST  # nothing taken yet: any number is a new best
    assert audit.reason(0, ["w1"], 5.0, 4.0) == BEST
    assert audit.reason(0, ["w1"], 4.0, 4.0) is None
    assert audit.reason(0, ["w1"], math.nan, 4.0) == FAILED  # rare, and the cheapest way to sink an individual
    audit.untrusted["w2"] = 1
    assert audit.reason(0, ["w1", "w2"], 1.0, 4.0) == UNTRUSTED
    off = make(config(audit_best=False, audit_rate=0.0))
    assert off.reason(0, ["w1"], 5.0, 4.0) is None and off.reason(0, ["w1"], math.nan, 4.0) is None
    assert not off.enabled


@pytest.mark.parametrize("settings", [{}, {"audit_rate": 0.3}, {"audit_best": False, "audit_rate": 0.0}])
def test_unchecked_passes_what_reason_passes_as_answers_come(settings):
    rng = np.random.default_rng(4)
    audit = make(config(**settings))
    audit.start_generation(2, 50)
    individuals = np.concatenate([rng.permutation(50), [50, 51, 2**32 - 1]])  # and some out of the sample
    fitness = rng.normal(size=len(individuals))
    fitness[rng.random(len(individuals)) < 0.2] = math.nan
    for untrusted in ({}, {"w2": 1}, {"w1": 1}):
        audit.untrusted = dict(untrusted)
        got = audit.unchecked(individuals.tolist(), "w1", fitness.tolist())
        want = [audit.reason(int(i), ["w1"], float(f), math.inf) is None for i, f in zip(individuals, fitness)]
        assert got == want
        if "w1" in untrusted:
            assert not any(want)
        elif audit.enabled:
            assert 0 < sum(want) < len(want)
        else:
            assert all(want)


def test_the_sample_is_drawn_from_the_seed_and_generation():
    def sampled(generation, seed_cfg):
        audit = make(seed_cfg)
        audit.start_generation(generation, 2000)
        return [i for i in range(2000) if audit.reason(i, ["w1"], 0.0, 1.0) == SAMPLE]

    cfg = config(audit_rate=0.1)
    first = sampled(5, cfg)
    assert sampled(5, cfg) == first  # whoever answers, and in whatever order
    assert sampled(6, cfg) != first
    assert 140 <= len(first) <= 260
    assert sampled(5, config(audit_rate=0.0)) == []
    assert len(sampled(5, config(audit_rate=1.0))) == 2000


@pytest.mark.parametrize("rate", [-0.1, 1.5, "a lot", True, math.nan])
def test_a_bad_audit_rate_is_refused_by_name(rate):
    with pytest.raises(ConfigError, match="coordinator.audit_rate"):
        config(audit_rate=rate)


def test_a_second_workers_answer_checks_and_the_coordinator_decides_where_they_differ():
    cfg = config()
    sim = make_simulator(cfg)
    genome = genome_of(cfg)
    true = sim.evaluate(genome, growth_seed=5, generation=2)
    audit = make(cfg)
    claim, second = answer(true, worker="w1"), answer(true, worker="w2")
    used, findings = audit.judge(genome, 5, 2, [claim], [second], episodes=False, reason=BEST)
    assert used == [claim] and findings == [] and audit.checked == 0  # agreeing workers: nothing simulated here
    lie = answer(true, worker="w1", fitness=1e9)
    used, findings = audit.judge(genome, 5, 2, [lie], [second], episodes=False, reason=BEST)
    assert [(f.worker, f.reason) for f in findings] == [("w1", BEST)] and audit.checked == 1
    assert used[0].fitness == true.fitness and used[0].worker == AUDITOR
    # the checker can be the liar too
    used, findings = audit.judge(genome, 5, 2, [claim], [answer(true, worker="w3", steps=1)], False, SAMPLE)
    assert [(f.worker, f.reason) for f in findings] == [("w3", CHECK)]
    assert used[0].fitness == true.fitness
    assert audit.untrusted == {"w1": 1, "w3": 1}


def test_the_leader_to_check_is_the_top_unchecked_answer_above_the_runs_best():
    def answers(*fitness):
        return [None if f is None else Evaluation(fitness=f) for f in fitness]

    nan = math.nan
    # the run has no best yet: the top answer of the generation, whatever it is
    assert leader_to_check(answers(1.0, 3.0, None, 2.0), set(), nan) == 1
    # none above the run's best: nothing to check
    assert leader_to_check(answers(1.0, 3.0, 2.0), set(), 3.0) is None
    assert leader_to_check(answers(1.0, 3.5, 2.0), set(), 3.0) == 1
    # checked already: the leader is the checked one, or one that beats or ties it
    assert leader_to_check(answers(1.0, 3.5, 2.0), {1}, 0.0) is None
    assert leader_to_check(answers(4.0, 3.5, 2.0), {1}, 0.0) == 0
    assert leader_to_check(answers(3.5, 3.5, 2.0), {1}, 0.0) == 0
    # NaN answers are checked as failed, never as the leader; the first of equals leads
    assert leader_to_check(answers(nan, 2.0, 2.0), set(), 1.0) == 1
    assert leader_to_check(answers(None, nan), set(), nan) is None
    # a controller's reward may be below 0
    assert leader_to_check(answers(-5.0, -2.0), set(), -3.0) == 1
