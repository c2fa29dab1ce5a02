import numpy as np
import pytest

from npc_ga.ga.operators import (
    base_chromosome,
    bernoulli_positions,
    cx_base,
    cx_one_point,
    cx_two_point,
    cx_uniform,
    mut_gaussian,
    mut_reset,
    rank,
    sel_pool,
    sel_random,
    sel_roulette,
    sel_tournament,
)
from npc_ga.ga.population import Population, positions, splice
from npc_ga.genes import GeneSpec

PLANS = [cx_one_point, cx_two_point, cx_uniform]


# ----- selection ------------------------------------------------------------------------------


def test_rank_puts_nan_last_and_keeps_ties_in_order():
    assert rank(np.array([1.0, np.nan, 3.0, 1.0])).tolist() == [2, 0, 3, 1]


def test_pool_keeps_best_then_random_from_rest(rng):
    fit = np.arange(100, dtype=float)
    fit_copy = fit.copy()
    pool = sel_pool(fit, 40, 10, rng)
    assert pool.size == 50 and np.unique(pool).size == 50
    assert pool[:40].tolist() == list(range(99, 59, -1))
    assert np.all(pool[40:] < 60)
    np.testing.assert_array_equal(fit, fit_copy)
    np.testing.assert_array_equal(pool, sel_pool(fit, 40, 10, np.random.default_rng(20210206)))


def test_roulette_probabilities_follow_eq_19(rng):
    fit = np.array([0.0, 1.0, 2.0, 3.0, 4.0, np.nan, -5.0])
    draws = sel_roulette(fit, 200_000, rng)
    freq = np.bincount(draws, minlength=fit.size) / draws.size
    expected = np.array([0, 1, 2, 3, 4, 0, 0]) / 10.0
    np.testing.assert_allclose(freq, expected, atol=0.004)
    assert freq[0] == 0 and freq[5] == 0 and freq[6] == 0  # zero weight never drawn


def test_roulette_all_zero_draws_uniformly(rng):
    draws = sel_roulette(np.zeros(4), 40_000, rng)
    np.testing.assert_allclose(np.bincount(draws) / draws.size, 0.25, atol=0.01)
    assert sel_roulette(np.full(3, np.nan), 10, rng).max() < 3


@pytest.mark.parametrize("op", [sel_roulette, sel_tournament, sel_random])
def test_selection_same_seed_same_draws(op):
    fit = np.linspace(0, 1, 30)
    a = op(fit, 50, np.random.default_rng(1))
    b = op(fit, 50, np.random.default_rng(1))
    assert a.shape == (50,) and a.dtype == np.int64 and np.array_equal(a, b)
    assert a.min() >= 0 and a.max() < 30


def test_tournament_never_picks_nan_when_a_rival_exists(rng):
    fit = np.array([np.nan, 1.0])
    draws = sel_tournament(fit, 4000, rng, size=2)
    assert abs((draws == 0).mean() - 0.25) < 0.03  # NaN wins only a tournament of itself twice


# ----- crossover plans and splice -------------------------------------------------------------


def _pop(rng, lengths, spec):
    lengths = np.asarray(lengths, np.int64)
    return Population(spec.draw(rng, int(lengths.sum())), lengths)


@pytest.mark.parametrize("plan", PLANS)
def test_plans_shapes_and_alignment(plan, rng, spec):
    a = _pop(rng, [5, 8, 3, 1, 6], spec)
    b = _pop(rng, [7, 8, 2, 4, 6], spec)
    ia = np.arange(5)
    cross = np.array([True, True, True, True, False])
    lengths, from_b = plan(a.lengths, b.lengths, cross, rng)
    assert lengths.shape == (5,) and from_b.shape == (int(lengths.sum()),)
    child = splice(a, ia, b, ia, lengths, from_b)
    t, owner = positions(lengths)
    for k in range(5):
        genes = child.genome(k)
        assert genes.shape == (lengths[k], spec.size)
        for pos in range(lengths[k]):
            src = b.genome(k) if from_b[np.flatnonzero(owner == k)[pos]] else a.genome(k)
            np.testing.assert_array_equal(genes[pos], src[pos])  # genes keep their time step
    assert lengths[3] == 1 and lengths[4] == 6  # length-1 pair and non-crossing pair copy a
    np.testing.assert_array_equal(child.genome(4), a.genome(4))


@pytest.mark.parametrize("plan", PLANS)
def test_plans_same_seed_same_plan_and_inputs_untouched(plan):
    la, lb = np.array([10, 20, 30]), np.array([12, 20, 5])
    cross = np.ones(3, bool)
    la0, lb0 = la.copy(), lb.copy()
    p1 = plan(la, lb, cross, np.random.default_rng(3))
    p2 = plan(la, lb, cross, np.random.default_rng(3))
    assert all(np.array_equal(x, y) for x, y in zip(p1, p2))
    assert np.array_equal(la, la0) and np.array_equal(lb, lb0)


def test_one_point_mixes_both_parents(rng):
    lengths, from_b = cx_one_point(np.full(2000, 10), np.full(2000, 10), np.ones(2000, bool), rng)
    per_child = from_b.reshape(2000, 10)
    n_b = per_child.sum(1)
    assert n_b.min() >= 1 and n_b.max() <= 9  # cut strictly inside
    changes = np.abs(np.diff(per_child.astype(int), axis=1)).sum(1)
    assert np.all(changes == 1)


def test_two_point_has_two_switches_at_most(rng):
    _, from_b = cx_two_point(np.full(500, 10), np.full(500, 10), np.ones(500, bool), rng)
    changes = np.abs(np.diff(from_b.reshape(500, 10).astype(int), axis=1)).sum(1)
    assert changes.max() <= 2 and changes.min() >= 1


def test_uniform_swap_rate(rng):
    _, from_b = cx_uniform(np.full(1000, 100), np.full(1000, 100), np.ones(1000, bool), rng, indpb=0.3)
    assert abs(from_b.mean() - 0.5) < 0.05  # primary parent is a or b half the time
    per = from_b.reshape(1000, 100).mean(1)
    assert abs(np.minimum(per, 1 - per).mean() - 0.3) < 0.01


def test_splice_fast_path_equals_general_path(rng, spec):
    a = _pop(rng, [6] * 7, spec)
    b = _pop(rng, [6], spec)
    ia = rng.integers(0, 7, 9)
    lengths, from_b = cx_base(a.lengths[ia], np.full(9, 6), np.ones(9, bool), rng)
    fast = splice(a, ia, b, np.zeros(9, np.int64), lengths, from_b)
    lengths_v = lengths.copy()
    # Force the general path: a population with one odd length at the end.
    odd = Population(np.concatenate([a.genes, spec.draw(rng, 2)]), np.append(a.lengths, 2))
    slow = splice(odd, ia, b, np.zeros(9, np.int64), lengths_v, from_b)
    np.testing.assert_array_equal(fast.genes, slow.genes)


# ----- base chromosome ------------------------------------------------------------------------


def test_base_is_positionwise_mode(rng, spec):
    genomes = [np.zeros((4, 36), np.float32) for _ in range(5)]
    genomes[0][:] = 7
    genomes[1][:] = 7
    genomes[2][:] = 7
    genomes[3][:2] = -3
    genomes[4] = np.full((6, 36), 50, np.float32)  # longest: positions 4, 5 only here
    pop = Population.from_genomes(genomes, 36)
    base = base_chromosome(pop, np.arange(5), spec, rng, length="max")
    assert base.shape == (6, 36) and base.dtype == np.float32
    assert np.all(base[:4] == 7) and np.all(base[4:] == 50)
    assert base_chromosome(pop, np.arange(5), spec, rng, length="min").shape == (4, 36)
    assert base_chromosome(pop, np.array([4, 0]), spec, rng, length="best").shape == (6, 36)


def test_base_fast_and_general_paths_agree(spec):
    pop = _pop(np.random.default_rng(5), [30] * 40, spec)
    grown = Population(np.concatenate([pop.genes, spec.draw(np.random.default_rng(6), 1)]), np.append(pop.lengths, 1))
    pool = np.arange(0, 40, 2)
    a = base_chromosome(pop, pool, spec, np.random.default_rng(7))
    b = base_chromosome(grown, pool, spec, np.random.default_rng(7))
    np.testing.assert_array_equal(a, b)


def test_base_ties_are_not_biased(rng, spec):
    pop = Population(np.array([[-100.0] * 36, [100.0] * 36] * 1, np.float32).reshape(2, 36), np.array([1, 1]))
    base = base_chromosome(pop, np.array([0, 1]), spec, rng, length="max")
    assert 0.3 < (base == 100).mean() < 0.7


def test_base_float_encoding_in_range(rng):
    fspec = GeneSpec(encoding="float")
    pop = _pop(rng, [20] * 30, fspec)
    base = base_chromosome(pop, np.arange(30), fspec, rng, bins=21)
    assert base.shape == (20, 36) and base.min() >= -100 and base.max() <= 100
    assert np.unique(base).size <= 21


# ----- mutation -------------------------------------------------------------------------------


def test_bernoulli_positions_rate_and_uniformity(rng):
    pos = bernoulli_positions(1_000_000, 0.04, rng)
    assert np.all(np.diff(pos) > 0) and pos.min() >= 0 and pos.max() < 1_000_000
    assert abs(pos.size / 1e6 - 0.04) < 0.001
    hist = np.bincount(pos // 100_000, minlength=10) / (pos.size / 10)
    np.testing.assert_allclose(hist, 1.0, atol=0.03)
    assert bernoulli_positions(10, 0.0, rng).size == 0 and bernoulli_positions(10, 1.0, rng).size == 10


@pytest.mark.parametrize("op", [mut_reset, mut_gaussian])
@pytest.mark.parametrize("encoding", ["int", "float"])
def test_mutation_rate_bounds_purity(op, encoding):
    spec = GeneSpec(encoding=encoding)
    values = spec.draw(np.random.default_rng(0), 2000)
    before = values.copy()
    out = op(values, 0.1, np.random.default_rng(1), spec)
    again = op(values, 0.1, np.random.default_rng(1), spec)
    np.testing.assert_array_equal(values, before)  # input untouched
    np.testing.assert_array_equal(out, again)  # same seed, same output
    assert out.shape == values.shape and out.dtype == np.float32
    assert out.min() >= spec.low and out.max() <= spec.high
    if encoding == "int":
        assert np.all(out == np.rint(out))
    changed = (out != values).mean()
    # reset may redraw the old value; gaussian may round or clip back to it
    assert 0.085 < changed < 0.101


def test_mutation_out_in_place(rng, spec):
    values = spec.draw(rng, 100)
    same = mut_reset(values, 0.5, rng, spec, out=values)
    assert same is values


@pytest.mark.parametrize("low, high, n_cols", [(-100, 100, 7 * 36), (-5, 5, 36), (0, 255, 40), (-100, 100, 10)])
def test_count_levels_same_for_codes_and_genes(low, high, n_cols):
    from npc_ga.ga.operators.base import count_levels

    spec = GeneSpec(bodies=12, low=low, high=high)
    genes = spec.draw(np.random.default_rng(3), 50 * 7).reshape(50, 7 * 36)
    genes[:, :5] = high  # a column where one level wins outright
    codes = genes.astype(np.int16 if high > 127 else np.int8)
    pool = np.array([4, 9, 0, 33, 17, 2, 41, 8, 8 + 1])
    a = count_levels(genes, pool, n_cols, spec, 201)
    b = count_levels(codes, pool, n_cols, spec, 201)
    np.testing.assert_array_equal(a, b)
    assert a.shape == (n_cols, high - low + 1) and np.all(a.sum(axis=1) == pool.size)
    np.testing.assert_array_equal(codes, genes.astype(codes.dtype))  # the codes are left untouched


@pytest.mark.parametrize(
    "parents, n_cols, width", [(9, 5, 8), (201, 8, 8), (500, 1800, 1800), (300, 250, 260), (256, 33, 40)]
)
def test_count_levels_of_int8_codes_by_column(parents, n_cols, width):
    """The count of int8 codes is numpy's bincount per column."""
    from npc_ga.ga.operators.base import count_levels

    spec = GeneSpec(bodies=12, low=-100, high=100)
    codes = np.random.default_rng(parents).integers(-100, 101, size=(parents + 7, width)).astype(np.int8)
    codes[:, 0] = -100  # both ends of the range
    codes[:, 1] = 100
    pool = np.random.default_rng(1).permutation(parents + 7)[:parents]
    before = codes.copy()
    counts = count_levels(codes, pool, n_cols, spec, 201)
    expected = np.stack([np.bincount(codes[pool, c].astype(np.int64) + 100, minlength=201) for c in range(n_cols)])
    np.testing.assert_array_equal(counts, expected)
    np.testing.assert_array_equal(codes, before)  # the codes are left untouched


@pytest.mark.parametrize("low, high", [(-100, 100), (-128, 127), (-3, 5), (0, 1)])
@pytest.mark.parametrize("converged", [False, True])
def test_compiled_modes_equal_pick_mode_of_the_counts(low, high, converged):
    """mode_of_bytes is pick_mode of count_levels, draws included: the same levels and the same generator state."""
    from npc_ga.ga.operators.base import count_levels, mode_of_bytes, pick_mode

    k = high - low + 1
    rng = np.random.default_rng(k + converged)
    parents, width = k + 40, 77
    codes = rng.integers(low, high + 1, size=(parents + 9, width)).astype(np.int8)
    if converged:  # outright winners, and ties of two or more levels
        codes[:, ::2] = codes[0, ::2]
        codes[::2, 1::4] = low
        codes[1::2, 1::4] = high
    pool = rng.choice(parents + 9, size=parents, replace=True).astype(np.int64)
    spec = GeneSpec(bodies=12, low=low, high=high)
    for n_cols in (1, 33, width):
        counts = count_levels(codes, pool, n_cols, spec, 201)
        a, b = np.random.default_rng(7), np.random.default_rng(7)
        expected = pick_mode(counts, a)
        starts, lengths = pool * width, np.full(pool.size, n_cols, np.int64)
        np.testing.assert_array_equal(mode_of_bytes(codes, starts, lengths, n_cols, k, low, b), expected)
        assert a.random() == b.random()


@pytest.mark.parametrize("parents", [3, 50, 150, 201, 500])
@pytest.mark.parametrize("ragged", [False, True])
@pytest.mark.parametrize("length", ["max", "median", "min", "best"])
def test_base_levels_of_int8_codes_equal_the_other_ways(parents, ragged, length):
    """The compiled base chromosome of int8 codes equals the sorting way (fewer parents than levels)
    and the counting way (int16 codes), levels and draws, for uniform and ragged populations."""
    from npc_ga.ga.operators.base import base_levels, mode_by_sorting, padded_levels

    spec = GeneSpec()
    rng = np.random.default_rng(parents + 1000 * ragged)
    n = parents + 20
    lengths = (rng.integers(5, 40, n) if ragged else np.full(n, 30)).astype(np.int64)
    codes = rng.integers(-100, 101, size=(int(lengths.sum()), spec.size)).astype(np.int8)
    codes[::3] = 7  # a level that wins most positions outright
    pool = rng.choice(n, size=parents, replace=False).astype(np.int64)
    a, b = np.random.default_rng(9), np.random.default_rng(9)
    mode, n_genes = base_levels(Population(codes, lengths), pool, spec, a, length=length)
    wide, n_wide = base_levels(Population(codes.astype(np.int16), lengths), pool, spec, b, length=length)
    assert n_genes == n_wide
    np.testing.assert_array_equal(mode, wide)
    assert a.random() == b.random()
    if parents < 201:
        c = np.random.default_rng(9)
        padded = padded_levels(Population(codes, lengths), pool, codes, spec, 201, n_genes)
        sorted_mode = mode_by_sorting(padded, 201, c)
        np.testing.assert_array_equal(mode, sorted_mode)


def test_mode_and_moments_refuse_wrong_arrays():
    from npc_ga.ga.operators._levels import mode_int8, moments_int8

    codes = np.zeros(32, np.int8)  # four runs of 8
    starts, eights = np.arange(4, dtype=np.int64) * 8, np.full(4, 8, np.int64)
    out = [np.zeros(8, np.int64), np.zeros(8, np.int64), np.zeros(8 * 201, np.int16), np.zeros(8, np.int64)]
    assert mode_int8(codes, starts, eights, -100, *out) == 0  # one level wins every position
    with pytest.raises(ValueError, match="codes: expected"):
        mode_int8(codes.astype(np.int16), starts, eights, -100, *out)
    with pytest.raises(ValueError, match="tied: expected"):
        mode_int8(codes, starts, eights, -100, out[0], out[1], out[2].astype(np.int32), out[3])
    with pytest.raises(ValueError, match="expected one size of at least 1"):
        mode_int8(codes, starts, eights, -100, np.zeros(9, np.int64), out[1], out[2], out[3])
    with pytest.raises(ValueError, match="1 to 256 levels"):
        mode_int8(codes, starts, eights, -100, out[0], out[1], np.zeros(8 * 257, np.int16), out[3])
    with pytest.raises(ValueError, match="1 to 256 levels"):
        mode_int8(codes, starts, eights, -100, out[0], out[1], np.zeros(0, np.int16), out[3])
    with pytest.raises(ValueError, match="starts, lengths: expected one size"):
        mode_int8(codes, starts, eights[:3], -100, *out)
    with pytest.raises(IndexError, match="genome 3: values \\[25, 25 \\+ 8\\) are not within the 32 codes"):
        mode_int8(codes, starts + 1, eights, -100, *out)
    sums = (np.zeros(8, np.int64), np.zeros(8, np.int64))
    with pytest.raises(IndexError, match="genome 0: values \\[-8, -8 \\+ 8\\) are not within the 32 codes"):
        moments_int8(codes, starts - 8, eights, *sums)
    with pytest.raises(IndexError, match="genome 3: .* or longer than 8"):
        moments_int8(codes, starts * 0, np.array([8, 8, 8, 9]), *sums)
    with pytest.raises(ValueError, match="s1, s2: expected one size"):
        moments_int8(codes, starts, eights, np.zeros(7, np.int64), sums[1])
    with pytest.raises(ValueError, match="codes: expected"):
        moments_int8(codes.reshape(4, 8), starts, eights, *sums)
    with pytest.raises(ValueError, match="starts, lengths: expected one size"):
        moments_int8(codes, starts, eights[:3], *sums)


def test_compiled_moments_are_the_exact_sums():
    """moments_int8 sums runs of codes aligned from their first value: whole rows, and ragged genomes."""
    from npc_ga.ga.operators._levels import moments_int8

    rng = np.random.default_rng(11)
    width = 2100  # wider than one block of columns
    codes = rng.integers(-128, 128, size=(300, width)).astype(np.int8)
    codes[:, 0] = -128  # the largest square
    rows = rng.choice(300, size=500, replace=True).astype(np.int64)
    s1, s2 = np.empty(width, np.int64), np.empty(width, np.int64)
    moments_int8(codes.reshape(-1), rows * width, np.full(rows.size, width, np.int64), s1, s2)
    wide = codes[rows].astype(np.int64)
    np.testing.assert_array_equal(s1, wide.sum(axis=0))
    np.testing.assert_array_equal(s2, (wide * wide).sum(axis=0))
    flat = codes.reshape(-1)
    lengths = rng.integers(0, width + 1, size=rows.size).astype(np.int64)
    starts = rng.integers(0, flat.size - width, size=rows.size).astype(np.int64)
    moments_int8(flat, starts, lengths, s1, s2)
    e1, e2 = np.zeros(width, np.int64), np.zeros(width, np.int64)
    for start, length in zip(starts.tolist(), lengths.tolist()):
        g = flat[start : start + length].astype(np.int64)
        e1[:length] += g
        e2[:length] += g * g
    np.testing.assert_array_equal(s1, e1)
    np.testing.assert_array_equal(s2, e2)
