"""Per-generation statistics: fitness summary, diversity, genome lengths and lineage."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from npc_ga.ga.operators._levels import moments_int8
from npc_ga.ga.population import Population, positions
from npc_ga.genes import GeneSpec


@dataclass(frozen=True)
class GenerationStats:
    """Summary of one evaluated generation, plus the lineage of the children bred from it.

    Fitness figures ignore failed (NaN) evaluations; they are NaN only when every
    evaluation failed. `lineage[k]` is (parents, operator) of child k of the next
    generation; parents index this generation.
    """

    generation: int
    best: float
    mean: float
    median: float
    worst: float
    best_index: int
    diversity: float
    genes_min: int
    genes_mean: float
    genes_max: int
    evaluations: int
    lineage: tuple[tuple[tuple[int, ...], str], ...] = ()
    failed: int = 0
    best_ever: float = math.nan
    selected: tuple[int, ...] = field(default=())

    def to_dict(self) -> dict[str, Any]:
        """Return plain JSON-able data (NaN stays a float NaN; lineage as a list of dicts)."""
        return {
            "generation": self.generation,
            "best": self.best,
            "mean": self.mean,
            "median": self.median,
            "worst": self.worst,
            "best_index": self.best_index,
            "diversity": self.diversity,
            "genes_min": self.genes_min,
            "genes_mean": self.genes_mean,
            "genes_max": self.genes_max,
            "evaluations": self.evaluations,
            "failed": self.failed,
            "best_ever": self.best_ever,
            "selected": list(self.selected),
            "lineage": [{"index": i, "parents": list(p), "operator": op} for i, (p, op) in enumerate(self.lineage)],
        }


def fitness_summary(fitness: np.ndarray) -> tuple[float, float, float, float, int]:
    """Return (best, mean, median, worst, best_index) over the finite values; NaNs and -1 if none."""
    ok = np.isfinite(fitness)
    if not ok.any():
        return math.nan, math.nan, math.nan, math.nan, -1
    vals = fitness[ok]
    best_index = int(np.flatnonzero(ok)[np.argmax(vals)])
    return float(vals.max()), float(vals.mean()), float(np.median(vals)), float(vals.min()), best_index


def diversity(pop: Population, spec: GeneSpec, sample: int) -> float:
    """Return the mean per-value standard deviation across genomes, as a fraction of the value range.

    Values are aligned by time step; a position counts when at least two genomes
    have it. Estimated on `sample` evenly spaced individuals (exact when the
    population is no larger): the full figure would cost as much as breeding.

    Args:
        pop: the population.
        spec: value range.
        sample: most individuals to look at.

    Returns:
        0 for identical genomes; about 0.29 for uniform random ones.
    """
    n = pop.count
    idx = np.unique(np.linspace(0, n - 1, min(n, sample)).astype(np.int64))
    if idx.size < 2:
        return 0.0
    span = spec.high - spec.low
    genes = pop.genes  # float32 genes, or the engine's int8/int16 codes
    uniform = pop.uniform_length
    if uniform is not None:
        if np.issubdtype(genes.dtype, np.integer):
            # Whole numbers: exact integer sums, then the population variance per position.
            if genes.dtype == np.int8:  # the paper's range: summed in place, compiled
                cols = uniform * spec.size
                s1, s2 = _moments(genes, idx * cols, np.full(idx.size, cols, np.int64), cols)
            else:
                wide = genes.reshape(n, -1)[idx].astype(np.int64)
                s1 = wide.sum(axis=0)
                wide *= wide
                s2 = wide.sum(axis=0)
            var = np.maximum(s2 / idx.size - (s1 / idx.size) ** 2, 0.0)
            return float(np.sqrt(var).mean() / span)
        vals = genes.reshape(n, -1)[idx].astype(np.float64)
        return float(vals.std(axis=0).mean() / span)
    lengths = pop.lengths[idx]
    if np.issubdtype(genes.dtype, np.integer) and (genes.dtype == np.int8 or idx.size <= 1024):
        # The engine's integer codes: exact integer sums, compiled for int8, else one slice
        # per genome (a few hundred), instead of a gather and a float64 block padded to the
        # longest genome.
        longest = int(lengths.max())
        if genes.dtype == np.int8:
            size = spec.size
            s1, s2 = _moments(genes, pop.starts[idx] * size, lengths * size, longest * size)
            s1, s2 = s1.reshape(longest, size), s2.reshape(longest, size)
        else:
            s1 = np.zeros((longest, spec.size), np.int64)
            s2 = np.zeros((longest, spec.size), np.int64)
            for start, length in zip(pop.starts[idx].tolist(), lengths.tolist()):
                g = genes[start : start + length].astype(np.int64)
                s1[:length] += g
                g *= g
                s2[:length] += g
        count = np.bincount(lengths, minlength=longest + 1)[::-1].cumsum()[::-1][1:].astype(np.float64)
        ok = count >= 2
        c = count[ok][:, None]
        var = np.maximum(s2[ok] / c - (s1[ok] / c) ** 2, 0.0)
        return float(np.sqrt(var).mean() / span)
    t, owner = positions(lengths)
    rows = pop.starts[idx][owner] + t
    vals = genes[rows].astype(np.float64)
    count = np.bincount(t, minlength=int(lengths.max())).astype(np.float64)
    # A zero-padded (genomes, positions, values) block summed over genomes: one
    # scatter and two sums, far cheaper than np.add.at's unbuffered accumulation.
    padded = np.zeros((idx.size, count.size, spec.size))
    padded[owner, t] = vals
    s1 = padded.sum(axis=0)
    padded *= padded
    s2 = padded.sum(axis=0)
    ok = count >= 2
    c = count[ok][:, None]
    var = np.maximum(s2[ok] / c - (s1[ok] / c) ** 2, 0.0)
    return float(np.sqrt(var).mean() / span)


def _moments(codes: np.ndarray, starts: np.ndarray, lengths: np.ndarray, width: int) -> tuple[np.ndarray, np.ndarray]:
    """Return the exact per-position sums and sums of squares of int8 code runs, compiled (_levels.c):
    run r is codes.flat[starts[r] : starts[r] + lengths[r]], aligned from its first value."""
    s1 = np.empty(width, np.int64)
    s2 = np.empty(width, np.int64)
    flat = np.ascontiguousarray(codes).reshape(-1)
    moments_int8(flat, np.ascontiguousarray(starts, np.int64), np.ascontiguousarray(lengths, np.int64), s1, s2)
    return s1, s2
