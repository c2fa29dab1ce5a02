"""Crossover plans: which parent each child gene comes from.

A plan is (lengths, from_b): child lengths and, per child gene in order, True when
it is taken from the second parent. Genes stay at their time step (gene t of a
parent becomes gene t of the child), so parents of different lengths align from
their first gene; cut points fall inside the common prefix min(len_a, len_b).
Plans only read lengths, which keeps them cheap and lets `population.splice` copy
the actual values in one pass. Every plan draws the same numbers whether or not a
pair crosses, so the `cross` mask never shifts the random stream.
"""

from __future__ import annotations

import numpy as np

from npc_ga.ga.population import positions


def _pairs(len_a, len_b, cross):
    len_a = np.asarray(len_a, dtype=np.int64)
    len_b = np.asarray(len_b, dtype=np.int64)
    cross = np.asarray(cross, dtype=bool)
    common = np.minimum(len_a, len_b)
    # A single shared gene leaves no inner cut point: such pairs copy the first parent.
    can = cross & (common >= 2)
    return len_a, len_b, can, common


def one_point_segments(len_a, len_b, cross, rng: np.random.Generator):
    """Draw one-point crossover as segments (the draws of `cx_one_point`).

    Returns:
        (lengths, can, lo, hi, b_inside): child k is parent a with genes [lo, hi) taken
        from b when b_inside[k], else parent b with genes [lo, hi) taken from a; pairs
        with can[k] False copy a.
    """
    len_a, len_b, can, common = _pairs(len_a, len_b, cross)
    cut = rng.integers(1, np.maximum(common, 2))
    b_first = rng.random(len_a.size) < 0.5
    # The child is as long as the parent that supplies its tail.
    lengths = np.where(can & ~b_first, len_b, len_a)
    lo = np.where(b_first, 0, cut)
    hi = np.where(b_first, cut, lengths)
    return lengths, can, lo, hi, np.ones(len_a.size, dtype=bool)


def two_point_segments(len_a, len_b, cross, rng: np.random.Generator):
    """Draw two-point crossover as segments (the draws of `cx_two_point`); see one_point_segments."""
    len_a, len_b, can, common = _pairs(len_a, len_b, cross)
    high = np.maximum(common, 2)
    c1 = rng.integers(1, high)
    c2 = rng.integers(1, high)
    lo, hi = np.minimum(c1, c2), np.maximum(c1, c2)
    hi = np.where(lo == hi, np.minimum(hi + 1, common), hi)  # a non-empty middle, at most to the common end
    b_outer = rng.random(len_a.size) < 0.5
    lengths = np.where(can & b_outer, len_b, len_a)
    return lengths, can, lo, hi, ~b_outer


def _expand(lengths, can, lo, hi, b_inside):
    t, owner = positions(lengths)
    inside = (t >= lo[owner]) & (t < hi[owner])
    from_b = np.where(b_inside[owner], inside, ~inside) & can[owner]
    return lengths, from_b


def cx_one_point(len_a, len_b, cross, rng: np.random.Generator):
    """Plan one-point crossover: a[:c] + b[c:], or b[:c] + a[c:] (each half the time).

    Args:
        len_a: (n,) first-parent lengths.
        len_b: (n,) second-parent lengths.
        cross: (n,) bool, pairs that cross; the others copy the first parent.
        rng: the generator to draw from.

    Returns:
        (lengths, from_b): (n,) child lengths and a bool per child gene.
    """
    return _expand(*one_point_segments(len_a, len_b, cross, rng))


def cx_two_point(len_a, len_b, cross, rng: np.random.Generator):
    """Plan two-point crossover: the segment [c1, c2) from one parent, the rest from the other.

    Args:
        len_a: (n,) first-parent lengths.
        len_b: (n,) second-parent lengths.
        cross: (n,) bool, pairs that cross; the others copy the first parent.
        rng: the generator to draw from.

    Returns:
        (lengths, from_b): (n,) child lengths and a bool per child gene.
    """
    return _expand(*two_point_segments(len_a, len_b, cross, rng))


def cx_uniform(len_a, len_b, cross, rng: np.random.Generator, indpb: float = 0.5):
    """Plan uniform crossover: each gene of the common prefix from the other parent with probability indpb.

    The primary parent (the one that sets the length and the tail) is a or b, half the time each.

    Args:
        len_a: (n,) first-parent lengths.
        len_b: (n,) second-parent lengths.
        cross: (n,) bool, pairs that cross; the others copy the first parent.
        rng: the generator to draw from.
        indpb: probability that a gene of the common prefix comes from the other parent.

    Returns:
        (lengths, from_b): (n,) child lengths and a bool per child gene.
    """
    len_a, len_b, can, common = _pairs(len_a, len_b, cross)
    b_primary = rng.random(len_a.size) < 0.5
    lengths = np.where(can & b_primary, len_b, len_a)
    t, owner = positions(lengths)
    other = (rng.random(t.size) < indpb) & (t < common[owner])
    from_b = np.where(b_primary[owner], ~other, other) & can[owner]
    return lengths, from_b


CUTS = {"one_point": cx_one_point, "two_point": cx_two_point, "uniform": cx_uniform}
# Plans that are one contiguous segment from the other parent: the engine copies those directly.
SEGMENTS = {"one_point": one_point_segments, "two_point": two_point_segments}


def cx_base(len_a, len_b, cross, rng: np.random.Generator, cut: str = "one_point", indpb: float = 0.5):
    """Plan the paper's crossover of each parent with the base chromosome (b), using the `cut` plan.

    Args:
        len_a: (n,) parent lengths.
        len_b: (n,) base chromosome length, repeated.
        cross: (n,) bool, pairs that cross.
        rng: the generator to draw from.
        cut: 'one_point', 'two_point' or 'uniform'.
        indpb: gene swap probability when cut is 'uniform'.

    Returns:
        (lengths, from_b) as for the plan named by cut.
    """
    if cut == "uniform":
        return cx_uniform(len_a, len_b, cross, rng, indpb=indpb)
    return CUTS[cut](len_a, len_b, cross, rng)
