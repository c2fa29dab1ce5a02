"""CMA-ES behind the engine interface: seeded, bounded, maximizing, and blind to numpy's global state."""

import math

import numpy as np
import pytest

from npc_ga.errors import ConfigError
from npc_ga.ga import GAConfig, make_engine
from npc_ga.ga.cmaes import CMAEngine
from npc_ga.genes import GeneSpec

SPEC = GeneSpec(kind="controller", encoding="float", low=0.0, high=1.0)
TARGET = np.linspace(0.1, 0.9, 8)


def config(**kw):
    return GAConfig(**{"population_size": 10, "initial_genes": 8, "target_fitness": None, "optimizer": "cmaes", **kw})


def fitness(cands):
    return [-float(np.sum((c.genome[:, 0] - TARGET) ** 2)) for c in cands]


def run(seed, generations=15):
    eng = make_engine(config(), SPEC, seed=seed)
    asked = []
    for _ in range(generations):
        cands = eng.ask()
        asked.append(np.concatenate([c.genome for c in cands]))
        eng.tell(fitness(cands))
    return eng, asked


def test_it_maximizes_within_the_bounds():
    eng, asked = run(1, 60)
    assert isinstance(eng, CMAEngine)
    assert all(a.dtype == np.float32 and a.min() >= 0.0 and a.max() <= 1.0 for a in asked)
    assert eng.best_fitness > -5e-3  # from about -1 at a random start
    assert eng.best_genome.shape == (8, 1)


def test_the_same_seed_gives_the_same_run_and_numpy_global_state_is_untouched():
    np.random.seed(5)
    before = np.random.get_state()[1].copy()
    _, a = run(3)
    assert np.array_equal(np.random.get_state()[1], before)
    np.random.seed(99)  # another global state changes nothing
    _, b = run(3)
    _, c = run(4)
    assert all(np.array_equal(x, y) for x, y in zip(a, b, strict=True))
    assert not np.array_equal(a[0], c[0])


def test_failed_evaluations_rank_last_and_stats_are_reported():
    eng = make_engine(config(max_generations=3), SPEC, seed=2)
    cands = eng.ask()
    fit = fitness(cands)
    fit[0] = math.nan
    stats = eng.tell(fit)
    assert stats.failed == 1 and stats.best_index != 0 and stats.genes_min == stats.genes_max == 8
    assert 0.0 < stats.diversity < 1.0
    eng.tell(fitness(eng.ask()))
    eng.tell(fitness(eng.ask()))
    assert eng.stop_reason == "max_generations" and eng.generation == 3


def test_it_refuses_forces_genomes_and_grown_genes():
    with pytest.raises(ConfigError, match="genome.kind 'controller'"):
        make_engine(config(), GeneSpec(), seed=0)
    eng = make_engine(config(), SPEC, seed=0)
    with pytest.raises(ConfigError, match="genes_appended"):
        eng.tell(fitness(eng.ask()), genes_appended=[1] + [0] * 9)
    with pytest.raises(ConfigError, match="ga.optimizer"):
        GAConfig(optimizer="pso")


def test_a_search_starts_at_the_best_of_a_random_batch_and_restarts_when_it_stalls():
    eng = make_engine(config(cma_batch=30, cma_stall=2, max_generations=None), SPEC, seed=6)
    first = eng.ask()
    assert len(first) == 30 and {c.operator for c in first} == {"random"}
    fit = fitness(first)
    best = first[int(np.argmax(fit))].genome[:, 0]
    eng.tell(fit)
    second = eng.ask()
    assert len(second) == 10 and {c.operator for c in second} == {"cmaes"}
    centre = np.mean([c.genome[:, 0] for c in second], axis=0)
    others = [np.linalg.norm(centre - c.genome[:, 0]) for c in first]
    assert np.linalg.norm(centre - best) == pytest.approx(min(others))  # sampled around the batch's best
    eng.tell([-10.0] * 10)  # worse than the batch: no gain
    eng.tell([-10.0] * 10)
    assert eng.restarts == 1
    again = eng.ask()
    assert len(again) == 30 and {c.operator for c in again} == {"random"}
    assert not np.array_equal(again[0].genome, first[0].genome)  # a fresh batch


def test_without_a_batch_the_first_generation_samples_a_random_mean():
    eng = make_engine(config(cma_batch=0), SPEC, seed=6)
    assert len(eng.ask()) == 10 and eng.ask()[0].operator == "cmaes"
    with pytest.raises(ConfigError, match="ga.cma_batch"):
        GAConfig(cma_batch=1)


def test_a_centred_search_starts_and_restarts_at_one_half():
    eng = make_engine(config(cma_mean="center", cma_sigma=0.05, cma_stall=1, max_generations=None), SPEC, seed=6)
    first = eng.ask()
    assert len(first) == 10 and {c.operator for c in first} == {"cmaes"}  # no random batch
    genes = np.array([c.genome[:, 0] for c in first])
    assert np.abs(genes - 0.5).max() < 0.05 * 6  # sampled around 0.5 at sigma 0.05
    eng.tell(fitness(first))
    eng.tell([-10.0] * 10)  # no gain for cma_stall generations: a restart
    assert eng.restarts == 1
    again = np.array([c.genome[:, 0] for c in eng.ask()])
    assert np.abs(again - 0.5).max() < 0.05 * 6 and not np.array_equal(again, genes)  # the centre, new draws
    with pytest.raises(ConfigError, match="ga.cma_mean"):
        GAConfig(cma_mean="best")


def test_without_a_batch_a_restart_samples_a_new_random_mean():
    eng = make_engine(config(cma_batch=0, cma_stall=1, cma_sigma=0.05, max_generations=None), SPEC, seed=6)
    first = eng.ask()
    eng.tell(fitness(first))
    eng.tell([-10.0] * 10)  # no gain for cma_stall generations: a restart
    assert eng.restarts == 1
    again = eng.ask()
    assert len(again) == 10 and {c.operator for c in again} == {"cmaes"}  # a full population, not an empty batch
    means = [np.mean([c.genome[:, 0] for c in gen], axis=0) for gen in (first, again)]
    assert np.abs(means[0] - means[1]).max() > 0.2  # around another random mean


def test_a_default_start_needs_the_run_to_give_it():
    with pytest.raises(ConfigError, match="ga.cma_mean"):
        make_engine(config(cma_mean="default"), SPEC, seed=6)
    start = np.full((8, 1), 0.3)
    eng = make_engine(config(cma_mean="default", cma_sigma=0.03), SPEC, seed=6, initial=start)
    genes = np.array([c.genome[:, 0] for c in eng.ask()])
    assert np.abs(genes - 0.3).max() < 0.03 * 6
