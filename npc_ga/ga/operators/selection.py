"""Selection operators: rank, keep a parent pool, and draw parents from it.

All take fitness as a float array where NaN marks a failed evaluation; NaN ranks
last and weighs nothing, so one failed episode never skews a draw.
"""

from __future__ import annotations

import numpy as np


def rank(fitness: np.ndarray) -> np.ndarray:
    """Return indices from best to worst; NaN last, ties by lower index.

    Args:
        fitness: (n,) fitness values, NaN for failed evaluations.

    Returns:
        (n,) int64 permutation.
    """
    fitness = np.asarray(fitness, dtype=np.float64)
    key = np.where(np.isnan(fitness), -np.inf, fitness)
    return np.argsort(-key, kind="stable").astype(np.int64)


def sel_pool(fitness: np.ndarray, n_best: int, n_random: int, rng: np.random.Generator) -> np.ndarray:
    """Keep the n_best best individuals plus n_random drawn uniformly from the rest (the paper's 40 % + 10 %).

    Args:
        fitness: (n,) fitness values, NaN for failed evaluations.
        n_best: how many of the best to keep (>= 1).
        n_random: how many to pick at random, without replacement, from the others.
        rng: the generator to draw from.

    Returns:
        (n_best + n_random,) int64 indices, best ones first in rank order, then the random picks.
    """
    order = rank(fitness)
    n_best = min(int(n_best), order.size)
    rest = order[n_best:]
    n_random = min(int(n_random), rest.size)
    picks = rng.choice(rest.size, size=n_random, replace=False) if n_random else np.zeros(0, np.int64)
    return np.concatenate((order[:n_best], rest[np.sort(picks)])).astype(np.int64)


def roulette_weights(fitness: np.ndarray) -> np.ndarray:
    """Return the wheel weights R_i: fitness, with NaN and negative values as 0."""
    fitness = np.asarray(fitness, dtype=np.float64)
    return np.where(np.isfinite(fitness) & (fitness > 0), fitness, 0.0)


def sel_roulette(fitness: np.ndarray, k: int, rng: np.random.Generator) -> np.ndarray:
    """Draw k indices with probability Pr_i = R_i / sum_j R_j (the paper's eq. 19).

    A generation where every weight is 0 (all fell at once, or all failed) draws
    uniformly instead of dividing by zero.

    Args:
        fitness: (n,) fitness values of the candidates to draw from.
        k: how many draws (with replacement).
        rng: the generator to draw from.

    Returns:
        (k,) int64 indices into fitness.
    """
    weights = roulette_weights(fitness)
    n = weights.size
    cum = np.cumsum(weights)
    total = cum[-1] if n else 0.0
    if not total > 0:
        return rng.integers(0, n, size=k).astype(np.int64)
    # side='right' skips zero-width slots, so a weight of 0 is never drawn.
    idx = np.searchsorted(cum, rng.random(k) * total, side="right")
    return np.minimum(idx, n - 1).astype(np.int64)


def sel_tournament(fitness: np.ndarray, k: int, rng: np.random.Generator, size: int = 3) -> np.ndarray:
    """Draw k indices, each the best of `size` uniform picks (NaN loses every tournament).

    Args:
        fitness: (n,) fitness values.
        k: how many draws.
        rng: the generator to draw from.
        size: entrants per tournament.

    Returns:
        (k,) int64 indices into fitness.
    """
    fitness = np.asarray(fitness, dtype=np.float64)
    key = np.where(np.isnan(fitness), -np.inf, fitness)
    entrants = rng.integers(0, fitness.size, size=(k, size))
    winner = np.argmax(key[entrants], axis=1)
    return entrants[np.arange(k), winner].astype(np.int64)


def sel_random(fitness: np.ndarray, k: int, rng: np.random.Generator) -> np.ndarray:
    """Draw k indices uniformly, ignoring fitness (a baseline)."""
    return rng.integers(0, np.asarray(fitness).size, size=k).astype(np.int64)
