"""The paper's base chromosome: the most frequent value at each position of the selected parents."""

from __future__ import annotations

import numpy as np

from npc_ga.ga.operators._levels import mode_int8
from npc_ga.ga.population import Population, positions
from npc_ga.genes import GENE_DTYPE, GeneSpec

# Keys per bincount call: small enough that keys and counters stay in cache, large enough
# that Python overhead per call does not matter.
_KEYS_PER_BLOCK = 1 << 15
_L1_COUNTERS = 3300  # int64 counters per block (about 26 KB: 16 columns of 201 levels)
LENGTHS = ("max", "median", "min", "best")


def levels(spec: GeneSpec, bins: int) -> int:
    """Return how many distinct values the mode counts over: every integer, or `bins` float levels."""
    return int(spec.high - spec.low) + 1 if spec.encoding == "int" else int(bins)


def quantize(values: np.ndarray, spec: GeneSpec, bins: int) -> np.ndarray:
    """Map gene values to level numbers 0..levels-1 (exact for the integer encoding)."""
    k = levels(spec, bins)
    if spec.encoding == "int":
        q = values.astype(np.int64) - int(spec.low)
    else:
        q = np.rint((values.astype(np.float64) - spec.low) * ((k - 1) / (spec.high - spec.low))).astype(np.int64)
    return np.clip(q, 0, k - 1)


def dequantize(q: np.ndarray, spec: GeneSpec, bins: int) -> np.ndarray:
    """Map level numbers back to gene values (float32, in range)."""
    k = levels(spec, bins)
    if spec.encoding == "int":
        v = q.astype(np.float64) + spec.low
    else:
        v = spec.low + q.astype(np.float64) * ((spec.high - spec.low) / (k - 1))
    return np.clip(v, spec.low, spec.high).astype(GENE_DTYPE)


def base_length(lengths: np.ndarray, rule: str) -> int:
    """Return the base chromosome length for parent lengths in rank order (best first)."""
    if rule == "max":
        return int(lengths.max())
    if rule == "min":
        return int(lengths.min())
    if rule == "median":
        return max(1, int(np.median(lengths)))
    return int(lengths[0])


def pick_mode(counts: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """Return, per row of counts, the column of the largest count; ties broken uniformly at random.

    Only rows with a tie draw a number (one uniform each), so the choice is exact: each of
    t tied columns is picked with probability 1/t.

    Args:
        counts: (rows, levels) non-negative counts.
        rng: the generator for tie-breaking.

    Returns:
        (rows,) int64 column indices.
    """
    rows = counts.shape[0]
    mode = counts.argmax(axis=1)
    top = counts[np.arange(rows), mode]
    is_top = counts == top[:, None]
    ties = np.count_nonzero(is_top, axis=1)
    tied = np.flatnonzero(ties > 1)
    if tied.size:
        r = (rng.random(tied.size) * ties[tied]).astype(np.int64)  # which of the tied columns, 0..t-1
        rank = np.cumsum(is_top[tied], axis=1, dtype=np.int32)
        mode[tied] = np.argmax(rank > r[:, None], axis=1)
    return mode


def padded_levels(
    pop: Population, pool: np.ndarray, values: np.ndarray, spec: GeneSpec, bins: int, n_genes: int
) -> np.ndarray:
    """Return (pool, n_genes*size) int16 levels of the pool's genomes; level `levels` where one is too short."""
    size = spec.size
    k = levels(spec, bins)
    out = np.full((pool.size, n_genes * size), k, dtype=np.int16)
    lengths = np.minimum(pop.lengths[pool], n_genes)
    if spec.encoding == "int" and np.issubdtype(values.dtype, np.integer) and pool.size <= 1024:
        # The engine's integer codes are whole values in range: level = value - low, one
        # slice per parent (a few dozen), instead of a gather, a cast and a clip of every value.
        low = np.int16(spec.low)
        grid = out.reshape(pool.size, n_genes, size)
        for j, (start, length) in enumerate(zip(pop.starts[pool].tolist(), lengths.tolist())):
            np.subtract(values[start : start + length], low, out=grid[j, :length], dtype=np.int16)
        return out
    t, owner = positions(lengths)
    rows = pop.starts[pool][owner] + t
    out.reshape(pool.size, n_genes, size)[owner, t] = quantize(values[rows], spec, bins)
    return out


def mode_by_sorting(padded: np.ndarray, k: int, rng: np.random.Generator) -> np.ndarray:
    """Return pick_mode of the level counts of each column of `padded`, without the counts.

    Equal to `pick_mode(counts, rng)` bit for bit, draws included: in a sorted
    column the runs of equal levels come in level order, so the first longest run
    is argmax's column and the tied runs are pick_mode's tied columns, in order.
    Level `k` marks a missing value and never counts.

    Args:
        padded: (values per position, positions) levels in 0..k, k = missing.
        k: number of real levels.
        rng: the generator for tie-breaking.

    Returns:
        (positions,) int64 levels.
    """
    s = np.sort(padded.T, axis=1)  # (positions, values)
    rows, n = s.shape
    flat = s.reshape(-1)
    # Work on the runs of equal levels (a few per position), not on every value.
    start = np.empty(flat.size, dtype=bool)
    start[0] = True
    np.not_equal(flat[1:], flat[:-1], out=start[1:])
    start[::n] = True  # every position starts a run
    first = np.flatnonzero(start)  # run starts: positions in order, levels ascending within each
    length = np.diff(first, append=flat.size)
    level = flat[first]
    length[level >= k] = 0  # missing values never count
    row_start = np.searchsorted(first, np.arange(rows) * n)  # each position's first run
    top = np.maximum.reduceat(length, row_start)
    run_row = np.repeat(np.arange(rows), np.diff(row_start, append=first.size))
    is_top = length == top[run_row]
    ties = np.add.reduceat(is_top.astype(np.int64), row_start)
    top_runs = np.flatnonzero(is_top)
    top_first = np.searchsorted(top_runs, row_start)  # each position's first longest run
    mode = level[top_runs[top_first]].astype(np.int64)
    tied = np.flatnonzero(ties > 1)
    if tied.size:
        r = (rng.random(tied.size) * ties[tied]).astype(np.int64)  # which of the tied runs, 0..t-1
        mode[tied] = level[top_runs[top_first[tied] + r]]
    return mode


def count_levels(rows: np.ndarray, pool: np.ndarray, n_cols: int, spec: GeneSpec, bins: int) -> np.ndarray:
    """Count level occurrences per column over the pool rows of an equal-length population.

    Args:
        rows: (count, >= n_cols) values, one genome per row: float32 genes or the engine's
            integer codes (whole numbers in [low, high]).
        pool: (p,) row indices to count.
        n_cols: how many leading columns to count.
        spec: value range and encoding.
        bins: float-encoding levels.

    Returns:
        (n_cols, levels) int64 counts.
    """
    k = levels(spec, bins)
    exact = spec.encoding == "int"
    picked = np.take(rows, pool, axis=0, mode="clip")  # pool indices are valid; 'clip' skips a buffered copy
    p = max(1, pool.size)
    # Columns per bincount: counters of a block stay in L1 for large pools; small pools take
    # wider blocks so that the Python loop stays short.
    block = int(min(max(_L1_COUNTERS // k, _KEYS_PER_BLOCK // p, 1), max(n_cols, 1), 4096))
    counts = np.empty((n_cols, k), dtype=np.int64)
    offsets = np.arange(block, dtype=np.int64) * k
    if exact:
        offsets -= int(spec.low)  # whole numbers already in range: shift instead of quantize
    keys = np.empty((pool.size, block), dtype=np.int64)
    flat_keys = keys.reshape(-1)
    for start in range(0, n_cols, block):
        stop = min(start + block, n_cols)
        width = stop - start
        part = picked[:, start:stop]
        if exact and width == block:
            np.add(part, offsets, out=keys, casting="unsafe")
            q = flat_keys
        else:
            q = part.astype(np.int64) if exact else quantize(part, spec, bins)
            q += offsets[None, :width]
            q = q.reshape(-1)
        counts[start:stop] = np.bincount(q, minlength=width * k).reshape(width, k)
    return counts


def mode_of_bytes(
    codes: np.ndarray, starts: np.ndarray, lengths: np.ndarray, n_cols: int, k: int, low: int, rng: np.random.Generator
) -> np.ndarray:
    """Return the base chromosome's levels of int8 code runs, compiled (_levels.c): pick_mode of the
    level counts per position, where run r is codes.flat[starts[r] : starts[r] + lengths[r]], aligned
    from its first value (a position counts the runs that have it).

    Bit for bit pick_mode of those counts, draws included: the compiled pass leaves per
    position pick_mode's argmax, its number of tied levels and those levels in order, and
    the tied positions draw here, as pick_mode draws.

    Args:
        codes: int8 codes, whole numbers in [low, low + k).
        starts, lengths: (p,) int64 runs, each at most n_cols long.
        n_cols: how many positions.
        k: levels, at most 256.
        low: the code of level 0.
        rng: the generator for tie-breaking.

    Returns:
        (n_cols,) int64 levels.
    """
    mode = np.empty(n_cols, np.int64)
    ties = np.empty(n_cols, np.int64)
    start = np.empty(n_cols, np.int64)
    tied_levels = np.empty(n_cols * k, np.int16)  # only the tied positions' part is written
    flat = np.ascontiguousarray(codes).reshape(-1)
    mode_int8(
        flat,
        np.ascontiguousarray(starts, np.int64),
        np.ascontiguousarray(lengths, np.int64),
        low,
        mode,
        ties,
        tied_levels,
        start,
    )
    tied = np.flatnonzero(ties > 1)
    if tied.size:
        r = (rng.random(tied.size) * ties[tied]).astype(np.int64)  # which of the tied levels, 0..t-1
        mode[tied] = tied_levels[start[tied] + r]
    return mode


def base_chromosome(
    pop: Population, pool: np.ndarray, spec: GeneSpec, rng: np.random.Generator, length: str = "max", bins: int = 201
) -> np.ndarray:
    """Return the per-position mode of the pool's genomes, aligned from their first gene.

    Position (t, j) counts only the parents that have a gene t. Ties between
    equally frequent values are broken uniformly at random (a fixed rule such as
    "lowest value" would bias the base chromosome towards one end of the range).
    With the float encoding values are first rounded to `bins` evenly spaced levels.

    Args:
        pop: the evaluated population.
        pool: (p,) indices of the selected parents, best first.
        spec: gene shape and range.
        rng: the generator for tie-breaking.
        length: 'max', 'median', 'min' or 'best' (the best parent's length).
        bins: float-encoding levels.

    Returns:
        (length, spec.size) float32 genome.
    """
    mode, n_genes = base_levels(pop, pool, spec, rng, length, bins)
    return dequantize(mode, spec, bins).reshape(n_genes, spec.size)


def base_levels(
    pop: Population, pool: np.ndarray, spec: GeneSpec, rng: np.random.Generator, length: str = "max", bins: int = 201
) -> tuple[np.ndarray, int]:
    """Return (mode levels, n_genes): the base chromosome as level numbers (see base_chromosome)."""
    pool = np.asarray(pool, dtype=np.int64)
    size = spec.size
    k = levels(spec, bins)
    values = pop.genes  # float32 genes, or the engine's int8/int16 codes
    n_genes = base_length(pop.lengths[pool], length)
    cols = n_genes * size
    uniform = pop.uniform_length
    if spec.encoding == "int" and values.dtype == np.int8 and k <= 256:
        # The engine's paper-range codes, counted in place and reduced to modes, compiled:
        # 4 to 13 times faster than the ways below, from 50 parents of 60 genes to 500
        # of 50, uniform or ragged (measured). The same levels, the same draws.
        lengths = np.minimum(pop.lengths[pool], n_genes) * size
        return mode_of_bytes(values, pop.starts[pool] * size, lengths, cols, k, int(spec.low), rng), n_genes
    if pool.size < k:
        # Fewer parents than levels (the paper's 50 of 100): sorting each position's
        # few values is cheaper than counting over every level (measured, 50 parents:
        # 1.4 against 2.3 ms at 60 genes, 4.8 against 7.6 ms at 200). Same result,
        # same draws.
        return mode_by_sorting(padded_levels(pop, pool, values, spec, bins, n_genes), k, rng), n_genes
    if uniform is not None and uniform >= n_genes:
        counts = count_levels(values.reshape(pop.count, uniform * size), pool, cols, spec, bins)
    else:
        lengths = pop.lengths[pool]
        t, owner = positions(lengths)
        keep = t < n_genes
        rows = (pop.starts[pool][owner] + t)[keep]
        q = quantize(values[rows], spec, bins)
        q += (t[keep][:, None] * size + np.arange(size)[None, :]) * k
        counts = np.bincount(q.ravel(), minlength=cols * k).reshape(cols, k)
    return pick_mode(counts, rng), n_genes
