"""Recipes: a Rebuilder breeds the same generations as the engine, from the parents alone."""

import dataclasses

import numpy as np
import pytest

from npc_ga.errors import ConfigError
from npc_ga.ga import Engine, GAConfig
from npc_ga.ga.breed import ParentPool
from npc_ga.ga.genome_hash import genome_hash, population_hashes
from npc_ga.ga.population import Population
from npc_ga.ga.recipes import Rebuilder, parents_of
from npc_ga.genes import GeneSpec

SPECS = {
    "int8": GeneSpec(),
    "int16": GeneSpec(low=-1000, high=1000),
    "float": GeneSpec(encoding="float"),
}
OPERATORS = {
    "paper": {},  # base chromosome, one-point cut; reset mutation; roulette
    "base_two_point_gaussian": {"crossover": {"name": "base", "cut": "two_point"}, "mutation": "gaussian"},
    "base_uniform_median": {"crossover": {"name": "base", "cut": "uniform", "length": "median"}},
    "one_point_elite": {"crossover": "one_point", "elitism": 2},
    "two_point_tournament": {"crossover": "two_point", "selection": {"name": "tournament", "size": 3}},
    "uniform_random": {"crossover": {"name": "uniform", "indpb": 0.3}, "selection": "random"},
}


def config(**kw):
    base = dict(population_size=30, initial_genes=6, target_fitness=None)
    base.update(kw)
    return GAConfig(**base)


def fitness_and_growth(engine, rng):
    """Fitness with ties and NaNs, and growth on some genomes (their NPC outlived them)."""
    cands = engine.ask()
    fit = [float(rng.integers(0, 5)) if rng.random() > 0.05 else float("nan") for _ in cands]
    grow = [int(rng.integers(0, 3)) if rng.random() < 0.3 and len(c.genome) < 30 else 0 for c in cands]
    return fit, grow


def strip(parents: ParentPool) -> ParentPool:
    """The same parents by reference only: what a ParentPool message without genes carries."""
    return dataclasses.replace(parents, population=None)


@pytest.mark.parametrize("ops", OPERATORS, ids=list(OPERATORS))
@pytest.mark.parametrize("spec_name", SPECS, ids=list(SPECS))
def test_rebuilt_generations_equal_the_engines_over_100(ops, spec_name):
    spec = SPECS[spec_name]
    cfg = config(**OPERATORS[ops])
    engine = Engine(cfg, spec, seed=41)
    chain = Rebuilder(cfg, spec, seed=41)  # by reference: from the generation before
    assert engine.rebuildable == "random"
    chain.random()
    rng = np.random.default_rng(5)
    for g in range(100):
        cands = engine.ask()
        assert chain.generation == g
        for c in cands:
            np.testing.assert_array_equal(chain.genome(c.index), c.genome)
            assert chain.genome(c.index).dtype == c.genome.dtype
        np.testing.assert_array_equal(chain.hashes, engine.hashes())
        fit, grow = fitness_and_growth(engine, rng)
        engine.tell(fit, genes_appended=grow)
        assert engine.rebuildable == "bred"
        parents = parents_of(engine)
        assert chain.can_breed(strip(parents))
        chain.breed(strip(parents))
        if g % 25 == 0:
            # a late joiner: from the parents' genes, with no generation held
            late = Rebuilder(cfg, spec, seed=41)
            assert not late.can_breed(strip(parents)) and late.can_breed(parents)
            late.breed(parents)
            np.testing.assert_array_equal(late.population.genes, chain.population.genes)
            np.testing.assert_array_equal(late.population.lengths, chain.population.lengths)


def test_the_parents_are_the_pool_and_the_elite_only():
    cfg = config(elitism=3)
    engine = Engine(cfg, GeneSpec(), seed=2)
    engine.tell(list(range(cfg.population_size)))
    parents = parents_of(engine)
    assert parents.indices.size == cfg.n_best + cfg.n_random < cfg.population_size
    # the elite (best 3: the highest fitness) are among them, best first
    assert parents.indices[parents.elite].tolist() == [29, 28, 27]


def test_a_generation_not_held_is_refused_by_reference():
    cfg = config()
    engine = Engine(cfg, GeneSpec(), seed=7)
    chain = Rebuilder(cfg, GeneSpec(), seed=7)
    chain.random()
    for _ in range(2):
        engine.tell([1.0] * cfg.population_size)
    parents = strip(parents_of(engine))  # generation 2: generation 1 was never rebuilt here
    assert not chain.can_breed(parents)
    with pytest.raises(ConfigError, match="ParentPool.generation"):
        chain.breed(parents)


def test_another_seed_rebuilds_other_genomes_and_the_hash_tells():
    cfg = config()
    engine = Engine(cfg, GeneSpec(), seed=7)
    other = Rebuilder(cfg, GeneSpec(), seed=8)
    other.random()
    assert np.all(other.hashes != engine.hashes())


@pytest.mark.parametrize(
    "field, value, match",
    [
        ("count", 31, "ParentPool.count"),
        ("indices", np.array([3, 2]), "ParentPool.indices"),
        ("fitness", np.zeros(1), "ParentPool.fitness"),
        ("pool", np.array([10_000]), "ParentPool.pool"),
    ],
)
def test_bad_parents_name_the_field(field, value, match):
    cfg = config()
    engine = Engine(cfg, GeneSpec(), seed=7)
    engine.tell([1.0] * cfg.population_size)
    parents = parents_of(engine)
    with pytest.raises(ConfigError, match=match):
        Rebuilder(cfg, GeneSpec(), seed=7).breed(dataclasses.replace(parents, **{field: value}))


@pytest.mark.parametrize("spec_name", SPECS, ids=list(SPECS))
def test_any_changed_value_changes_the_hash(spec_name):
    spec = SPECS[spec_name]
    engine = Engine(config(), spec, seed=3)
    genome = engine.ask()[0].genome.copy()
    h = genome_hash(genome)
    assert h == int(engine.hashes()[0])
    for gene, value in [(0, 0), (3, 17), (5, 35)]:
        changed = genome.copy()
        changed[gene, value] = changed[gene, value] + 1 if changed[gene, value] < 90 else -1
        assert genome_hash(changed) != h
    # a gene more, or a gene less, changes it too, even of zeros
    assert genome_hash(np.concatenate((genome, np.zeros((1, genome.shape[1]), genome.dtype)))) != h
    assert genome_hash(genome[:-1]) != h


def test_hashes_of_a_ragged_population_are_each_genomes_own():
    rng = np.random.default_rng(0)
    genomes = [rng.integers(-100, 101, size=(n, 36)).astype(np.int8) for n in (1, 7, 3, 40)]
    pop = Population.from_genomes(genomes, 36, np.int8)
    assert population_hashes(pop).tolist() == [genome_hash(g) for g in genomes]
    # odd row widths (bytes not a multiple of 4) hash too
    odd = [rng.integers(-100, 101, size=(n, 33)).astype(np.int8) for n in (2, 5)]
    assert len({genome_hash(g) for g in odd}) == 2


def _contract_hash(genome: np.ndarray) -> int:
    """The hash as genome_hash.py states it, in plain Python integers: every 32-bit word of the
    zero-padded rows times its position's odd key, summed modulo 2^64, mixed with the length."""
    from npc_ga.ga.genome_hash import _position_keys

    mask = (1 << 64) - 1
    raw = np.ascontiguousarray(genome).view(np.uint8).reshape(genome.shape[0], -1)
    raw = np.concatenate((raw, np.zeros((raw.shape[0], -raw.shape[1] % 4), np.uint8)), axis=1)
    words = raw.reshape(-1).view("<u4").tolist()
    keys = _position_keys(len(words)).tolist()
    h = sum(w * k for w, k in zip(words, keys)) & mask
    h ^= (genome.shape[0] * 0x9E3779B97F4A7C15) & mask
    for shift, mul in ((30, 0xBF58476D1CE4E5B9), (27, 0x94D049BB133111EB)):
        h = ((h ^ (h >> shift)) * mul) & mask
    return h ^ (h >> 31)


@pytest.mark.parametrize("dtype, size", [(np.int8, 36), (np.int16, 36), (np.float32, 36), (np.int8, 1), (np.int8, 7)])
def test_population_hashes_are_the_contract_for_uniform_and_ragged_populations(dtype, size):
    rng = np.random.default_rng(size)
    for lengths in (np.full(40, 12), rng.integers(1, 30, 40)):
        lengths = lengths.astype(np.int64)
        genes = rng.integers(-100, 101, size=(int(lengths.sum()), size)).astype(dtype)
        pop = Population(genes, lengths)
        expected = [_contract_hash(g) for g in pop.genomes()]
        assert population_hashes(pop).tolist() == expected


def test_the_hash_contract_has_not_moved():
    """Hashes that recipe bags already hold: a new way of computing them must give the same numbers."""
    codes = (np.arange(2 * 36, dtype=np.int64) % 201 - 100).astype(np.int8).reshape(2, 36)
    assert genome_hash(codes) == _contract_hash(codes)
    assert genome_hash(codes) == 8211425857257936889  # fixed by the contract: recipe bags hold such hashes


def test_weighted_sums_refuse_wrong_arrays():
    from npc_ga.ga._hash import weighted_sums

    words, keys = np.zeros(8, np.uint32), np.ones(8, np.uint64)
    starts, lengths, out = np.array([0, 4]), np.array([4, 4]), np.zeros(2, np.uint64)
    weighted_sums(words, starts, lengths, keys, out)
    with pytest.raises(ValueError, match="words: expected"):
        weighted_sums(words.astype(np.int64), starts, lengths, keys, out)
    with pytest.raises(ValueError, match="one size"):
        weighted_sums(words, starts, lengths[:1], keys, out)
    with pytest.raises(IndexError, match="genome 1: words \\[5, 5 \\+ 4\\) are not within the 8 words"):
        weighted_sums(words, starts + 1, lengths, keys, out)
    with pytest.raises(IndexError, match="or longer than the 3 keys"):
        weighted_sums(words, starts, lengths, keys[:3], out)
