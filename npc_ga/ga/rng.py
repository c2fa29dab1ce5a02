"""Generators keyed by (seed, generation, purpose): the draws of a generation never depend on call order."""

from __future__ import annotations

import numpy as np

# Fixed purpose numbers: part of the on-disk contract; never renumber.
INIT = 0
SELECT = 1
PARENTS = 2
CROSS = 3
BASE = 4
MUTATE = 5
GROWTH = 6
PLAN = 7
AUDIT = 8  # which answers the coordinator checks (never an engine draw)


def keyed(seed: int, generation: int, purpose: int) -> np.random.Generator:
    """Return the generator for one purpose of one generation of the run with this seed.

    Args:
        seed: the run seed (non-negative int).
        generation: generation number.
        purpose: one of the constants of this module.

    Returns:
        A fresh PCG64 generator; the same arguments always give the same stream.
    """
    return np.random.Generator(np.random.PCG64(np.random.SeedSequence(seed, spawn_key=(generation, purpose))))


def growth_seeds(seed: int, generation: int, count: int) -> np.ndarray:
    """Return one uint64 growth seed per individual of a generation."""
    return keyed(seed, generation, GROWTH).integers(0, 2**64, size=count, dtype=np.uint64)
