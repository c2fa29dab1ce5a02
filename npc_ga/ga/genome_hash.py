"""A 64-bit hash of each genome's genes, for a whole population in a few numpy calls.

A recipe carries the hash of the genome it names, so that a worker (or a bag
reader) that rebuilds the genome can tell a faithful rebuild from a wrong one:
another build of the operators, another run seed, a missed generation.

The hash is over the genome in the run's codes (population.code_dtype: int8 or
int16 for the int encoding, else float32), as 32-bit words: the sum of every word
times an odd 64-bit key of its position in the genome, modulo 2^64, mixed with the
genome's length by splitmix64's finaliser. A change of any single word always
changes it (an odd key is invertible modulo 2^64). It guards against mistakes, not
against an adversary: authenticated runs sign their messages (npc_ga/nodes/auth.py).
"""

from __future__ import annotations

import numpy as np

from npc_ga.ga._hash import weighted_sums
from npc_ga.ga.population import Population

_KEY_SEED = 0x6E70635F6761  # fixed: part of the recipe contract; never change
_keys = np.zeros(0, np.uint64)


def _position_keys(count: int) -> np.ndarray:
    """Return the odd keys of word positions 0..count-1 (the same for every process, any count)."""
    global _keys
    if _keys.size < count:
        size = max(count, 2 * _keys.size, 1 << 16)
        # Drawn in fixed blocks, so that a longer table starts with the shorter one.
        blocks = [
            np.random.Generator(np.random.PCG64(np.random.SeedSequence(_KEY_SEED, spawn_key=(b,)))).integers(
                0, 2**64, size=1 << 16, dtype=np.uint64
            )
            for b in range(-(-size // (1 << 16)))
        ]
        _keys = np.concatenate(blocks) | np.uint64(1)
    return _keys[:count]


def _mix(h: np.ndarray) -> np.ndarray:
    """splitmix64's finaliser, elementwise on uint64."""
    h = (h ^ (h >> np.uint64(30))) * np.uint64(0xBF58476D1CE4E5B9)
    h = (h ^ (h >> np.uint64(27))) * np.uint64(0x94D049BB133111EB)
    return h ^ (h >> np.uint64(31))


def _words(genes: np.ndarray) -> np.ndarray:
    """Return the (rows, W) uint32 words of a (rows, size) gene array, each row zero-padded to whole words."""
    genes = np.ascontiguousarray(genes)
    row_bytes = genes.shape[1] * genes.itemsize
    raw = genes.view(np.uint8).reshape(genes.shape[0], row_bytes)
    if row_bytes % 4:
        raw = np.concatenate((raw, np.zeros((raw.shape[0], -row_bytes % 4), np.uint8)), axis=1)
    return raw.view("<u4")


def population_hashes(pop: Population) -> np.ndarray:
    """Return the (count,) uint64 hash of every genome of `pop` (its genes in the run's codes)."""
    if pop.count == 0:
        return np.zeros(0, np.uint64)
    words = _words(pop.genes)
    per_gene = words.shape[1]
    # each genome's words are one run of the flat words, its first word at key 0
    lengths = pop.lengths * per_gene
    sums = np.empty(pop.count, np.uint64)
    weighted_sums(words.reshape(-1), pop.starts * per_gene, lengths, _position_keys(int(lengths.max())), sums)
    with np.errstate(over="ignore"):  # the mix wraps modulo 2^64
        return _mix(sums ^ (pop.lengths.astype(np.uint64) * np.uint64(0x9E3779B97F4A7C15)))


def genome_hash(genome: np.ndarray) -> int:
    """Return the hash of one (genes, size) genome in the run's codes."""
    genome = np.asarray(genome)
    return int(population_hashes(Population(genome, np.array([genome.shape[0]], np.int64)))[0])
