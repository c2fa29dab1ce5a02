"""Mutation operators: each value changes independently with probability `rate`, and stays in range.

Mutated positions are found by geometric gaps between successes rather than one
uniform draw per value: the same Bernoulli(rate) process, but it costs
O(rate * size) draws instead of O(size), which is what makes 10,000 genomes of
200 genes cheap at the paper's rates. A geometric gap is drawn by inversion,
floor(log(U) / log(1 - rate)) with U uniform in (0, 1] (what `Generator.geometric`
does, but as three whole-array numpy calls).
"""

from __future__ import annotations

import numpy as np

from npc_ga.genes import GENE_DTYPE, GeneSpec


def bernoulli_positions(size: int, rate: float, rng: np.random.Generator) -> np.ndarray:
    """Return the sorted flat positions hit by independent Bernoulli(rate) trials over `size` values.

    Args:
        size: number of values.
        rate: per-value probability in [0, 1].
        rng: the generator to draw from.

    Returns:
        int64 positions in [0, size), increasing.
    """
    if size <= 0 or rate <= 0.0:
        return np.zeros(0, dtype=np.int64)
    if rate >= 1.0:
        return np.arange(size, dtype=np.int64)
    scale = 1.0 / np.log1p(-rate)  # negative: gap = floor(log(U) / log(1 - rate)), U in (0, 1]
    clip = -scale * 800.0 > 2.0**62  # -log(U) <= 745 for float64 U > 0
    expected = size * rate
    chunk = int(expected + 6.0 * np.sqrt(expected) + 16)
    found = []
    last = -1
    while True:
        gaps = rng.random(chunk)
        np.subtract(1.0, gaps, out=gaps)  # (0, 1]: log never sees 0
        np.log(gaps, out=gaps)
        gaps *= scale
        if clip:
            np.minimum(gaps, float(size), out=gaps)  # far past the end anyway; keeps the cast in range
        pos = gaps.astype(np.int64)
        pos += 1
        pos[0] += last
        np.cumsum(pos, out=pos)
        found.append(pos)
        last = int(pos[-1])
        if last >= size - 1:
            break
    pos = found[0] if len(found) == 1 else np.concatenate(found)
    return pos[: np.searchsorted(pos, size)]


def _prepare(values: np.ndarray, out: np.ndarray | None, spec: GeneSpec) -> np.ndarray:
    if out is not None and out is values and out.dtype != GENE_DTYPE:
        # The engine's compact integer codes (whole values in range), mutated in place.
        if spec.encoding != "int" or not np.issubdtype(out.dtype, np.integer) or not out.flags.c_contiguous:
            raise ValueError("integer out arrays are only for the 'int' encoding and must be C-contiguous")
        return out
    values = np.asarray(values, dtype=GENE_DTYPE)
    if out is None:
        return values.copy()
    if out.shape != values.shape or out.dtype != GENE_DTYPE or not out.flags.c_contiguous:
        raise ValueError("out must be a C-contiguous float32 array of the same shape as values")
    if out is not values:
        out[...] = values
    return out


def mut_reset(
    values: np.ndarray, rate: float, rng: np.random.Generator, spec: GeneSpec, *, out: np.ndarray | None = None
) -> np.ndarray:
    """Replace each value, with probability rate, by a fresh uniform draw in [low, high].

    The fresh value may equal the old one (probability 1/201 with the paper's integer range).

    Args:
        values: float32 array of gene values, any shape.
        rate: per-value mutation probability.
        rng: the generator to draw from.
        spec: value range and encoding.
        out: optional array to write into (may be `values` itself to mutate in place);
            by default a new array is returned and `values` is untouched. With the 'int'
            encoding `values` may be an integer array when `out is values` (the engine's
            compact codes); the draws are the same as for float32 values.

    Returns:
        The mutated array (`out` when given).
    """
    result = _prepare(values, out, spec)
    flat = result.reshape(-1)
    pos = bernoulli_positions(flat.size, rate, rng)
    if spec.encoding == "int":
        fresh = rng.integers(int(spec.low), int(spec.high), size=pos.size, endpoint=True)
        flat[pos] = fresh.astype(flat.dtype, copy=False)  # cast first: a scatter of the target type is faster
    else:
        flat[pos] = rng.uniform(spec.low, spec.high, size=pos.size)
    return result


def mut_gaussian(
    values: np.ndarray,
    rate: float,
    rng: np.random.Generator,
    spec: GeneSpec,
    *,
    sigma: float = 10.0,
    out: np.ndarray | None = None,
) -> np.ndarray:
    """Add N(0, sigma) noise to each value with probability rate, rounded for 'int', clipped to range.

    Args:
        values: float32 array of gene values, any shape.
        rate: per-value mutation probability.
        rng: the generator to draw from.
        spec: value range and encoding.
        sigma: standard deviation of the noise, in value units.
        out: optional array to write into (may be `values` itself); by default a new array.

    Returns:
        The mutated array (`out` when given).
    """
    result = _prepare(values, out, spec)
    flat = result.reshape(-1)
    pos = bernoulli_positions(flat.size, rate, rng)
    moved = flat[pos].astype(np.float64) + rng.normal(0.0, sigma, size=pos.size)
    if spec.encoding == "int":
        moved = np.rint(moved)
    flat[pos] = np.clip(moved, spec.low, spec.high).astype(flat.dtype)
    return result
