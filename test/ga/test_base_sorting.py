"""The sorting path of the base chromosome equals the counting path, draws included."""

import numpy as np
import pytest

from npc_ga.ga.operators import base
from npc_ga.ga.population import Population
from npc_ga.genes import GeneSpec


@pytest.mark.parametrize("encoding,low,high", [("int", -100, 100), ("int", -3, 3), ("float", -100, 100)])
@pytest.mark.parametrize("ragged", [False, True])
def test_sorted_mode_equals_pick_mode_of_counts(encoding, low, high, ragged):
    spec = GeneSpec(encoding=encoding, low=low, high=high)
    rng0 = np.random.default_rng(11)
    k = base.levels(spec, 201)
    ties = 0
    for trial in range(40):
        n = int(rng0.integers(2, 40))
        lens = rng0.integers(1, 9, n) if ragged else np.full(n, int(rng0.integers(1, 9)))
        genomes = [spec.draw(rng0, int(length)) for length in lens]
        pop = Population.from_genomes(genomes, spec.size)
        pool = rng0.permutation(n)[: int(rng0.integers(1, min(n, k - 1) + 1))]
        for rule in base.LENGTHS:
            fast_rng, slow_rng = np.random.default_rng(trial), np.random.default_rng(trial)
            mode, n_genes = base.base_levels(pop, pool, spec, fast_rng, rule, 201)
            counts = np.zeros((n_genes * spec.size, k), dtype=np.int64)
            for i in pool:
                q = base.quantize(genomes[i][:n_genes], spec, 201).reshape(-1)
                counts[np.arange(q.size), q] += 1
            assert np.array_equal(mode, base.pick_mode(counts, slow_rng))
            assert fast_rng.random() == slow_rng.random()  # the same draws were made
            ties += int((counts == counts.max(axis=1, keepdims=True)).sum(axis=1).max() > 1)
    assert ties > 0  # tie-breaking was exercised


@pytest.mark.parametrize("n_genes", [30, 60, 90])
def test_padded_levels_of_integer_codes_equal_the_general_path(n_genes):
    spec = GeneSpec()
    rng = np.random.default_rng(11)
    lengths = rng.integers(20, 80, size=40).astype(np.int64)
    codes = rng.integers(-100, 101, size=(int(lengths.sum()), spec.size)).astype(np.int8)
    pop = Population(codes, lengths)
    pool = rng.permutation(40)[:25]
    fast = base.padded_levels(pop, pool, codes, spec, 201, n_genes)
    general = base.padded_levels(pop, pool, codes.astype(np.float32), spec, 201, n_genes)
    np.testing.assert_array_equal(fast, general)
    assert (fast == 201).any() and (fast < 201).any()  # both missing and real values were compared
