"""The paper's base chromosome: the most frequent value at each position of the selected parents."""

from __future__ import annotations

import numpy as np

from npc_ga.genes import GENE_DTYPE, GeneSpec
from npc_ga.ga.population import Population, positions

_BLOCK = 512  # columns per bincount: keeps the counters in cache (about 3x faster than one big bincount)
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


def base_chromosome(pop: Population, pool: np.ndarray, spec: GeneSpec, rng: np.random.Generator,
                    length: str = "max", bins: int = 201) -> np.ndarray:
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
    pool = np.asarray(pool, dtype=np.int64)
    size = spec.size
    k = levels(spec, bins)
    n_genes = base_length(pop.lengths[pool], length)
    cols = n_genes * size
    # float32 noise < 1 only reorders equal counts.
    noise = rng.random((cols, k), dtype=np.float32)
    counts = np.empty((cols, k), dtype=np.float32)
    uniform = pop.uniform_length
    if uniform is not None and uniform >= n_genes:
        flat = pop.genes.reshape(pop.count, uniform * size)
        offsets = np.arange(_BLOCK, dtype=np.int64) * k
        exact = spec.encoding == "int"
        if exact:
            offsets -= int(spec.low)  # whole numbers already in range: shift instead of quantize
        for start in range(0, cols, _BLOCK):
            stop = min(start + _BLOCK, cols)
            block = flat[pool, start:stop]
            q = block.astype(np.int64) if exact else quantize(block, spec, bins)
            q += offsets[None, :stop - start]
            counts[start:stop] = np.bincount(q.ravel(), minlength=(stop - start) * k).reshape(-1, k)
    else:
        lengths = pop.lengths[pool]
        t, owner = positions(lengths)
        keep = t < n_genes
        rows = (pop.starts[pool][owner] + t)[keep]
        q = quantize(pop.genes[rows], spec, bins)
        q += (t[keep][:, None] * size + np.arange(size)[None, :]) * k
        counts[:] = np.bincount(q.ravel(), minlength=cols * k).reshape(cols, k)
    counts += noise
    mode = np.argmax(counts, axis=1)
    return dequantize(mode, spec, bins).reshape(n_genes, size)
