"""Ragged genome batches: all genes of all genomes in one (total_genes, size) array.

One flat array plus per-genome lengths lets every operator run as a few whole-array
numpy calls, whatever the genome lengths; when all lengths are equal the same
array reshapes to (count, length * size) for whole-genome fast paths.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from npc_ga.genes import GENE_DTYPE, GeneSpec


@dataclass(frozen=True)
class Population:
    """Genomes stored back to back: genome i is genes[starts[i]:starts[i] + lengths[i]]."""

    genes: np.ndarray  # (total_genes, size): float32, or the engine's int8/int16 codes
    lengths: np.ndarray  # (count,) int64

    @property
    def count(self) -> int:
        """Number of genomes."""
        return int(self.lengths.shape[0])

    @property
    def starts(self) -> np.ndarray:
        """Row of the first gene of each genome."""
        return starts_of(self.lengths)

    @property
    def uniform_length(self) -> int | None:
        """The common genome length, or None when lengths differ."""
        if self.count and np.all(self.lengths == self.lengths[0]):
            return int(self.lengths[0])
        return None

    def genome(self, i: int) -> np.ndarray:
        """Return genome i as a view."""
        start = int(self.starts[i]) if self.uniform_length is None else i * int(self.lengths[0])
        return self.genes[start : start + int(self.lengths[i])]

    def genomes(self) -> list[np.ndarray]:
        """Return all genomes as views, in order."""
        length = self.uniform_length
        if length is not None:
            return list(self.genes.reshape(self.count, length, self.genes.shape[1]))  # views, made in C
        bounds = np.concatenate(([0], np.cumsum(self.lengths))).tolist()
        genes = self.genes
        return [genes[bounds[i] : bounds[i + 1]] for i in range(self.count)]

    def frozen(self) -> Population:
        """Return the same population with its arrays made read-only (views handed out stay safe)."""
        self.genes.flags.writeable = False
        self.lengths.flags.writeable = False
        return self

    @staticmethod
    def from_genomes(genomes: list[np.ndarray], size: int, dtype=GENE_DTYPE) -> Population:
        """Stack a list of (n_i, size) genomes into one population of `dtype` values (copies)."""
        lengths = np.array([g.shape[0] for g in genomes], dtype=np.int64)
        genes = np.concatenate(genomes, axis=0).astype(dtype, copy=False) if genomes else np.zeros((0, size), dtype)
        return Population(np.ascontiguousarray(genes), lengths)


def code_dtype(spec: GeneSpec) -> type:
    """Return the compact dtype the engine breeds in: int8 or int16 when the int range fits, else float32."""
    if spec.encoding == "int":
        for dtype in (np.int8, np.int16):
            info = np.iinfo(dtype)
            if info.min <= spec.low and spec.high <= info.max:
                return dtype
    return GENE_DTYPE


def starts_of(lengths: np.ndarray) -> np.ndarray:
    """Return the first row of each genome given the genome lengths."""
    starts = np.zeros(lengths.shape[0], dtype=np.int64)
    np.cumsum(lengths[:-1], out=starts[1:])
    return starts


def positions(lengths: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Return (t, owner) for every gene of a batch: its time step and its genome.

    Args:
        lengths: (n,) genome lengths.

    Returns:
        Two int64 arrays of length sum(lengths): gene index within its genome, and genome index.
    """
    n = lengths.shape[0]
    total = int(lengths.sum())
    if n and np.all(lengths == lengths[0]):
        # Equal lengths (the common case) avoid the repeat/cumsum of the general path.
        length = int(lengths[0])
        t = np.tile(np.arange(length, dtype=np.int64), n)
        owner = np.repeat(np.arange(n, dtype=np.int64), length)
        return t, owner
    owner = np.repeat(np.arange(n, dtype=np.int64), lengths)
    t = np.arange(total, dtype=np.int64) - np.repeat(starts_of(lengths), lengths)
    return t, owner


def splice(
    a: Population, ia: np.ndarray, b: Population, ib: np.ndarray, lengths: np.ndarray, from_b: np.ndarray
) -> Population:
    """Build children gene by gene from aligned positions of two parents.

    Child k takes, at each time step t < lengths[k], gene t of a[ia[k]] or, where
    from_b is set, gene t of b[ib[k]]. Genes never move in time: that is the
    alignment every crossover in npc_ga uses.

    Args:
        a: first-parent population.
        ia: (n,) index into a of each child's first parent.
        b: second-parent population (may be a single base chromosome).
        ib: (n,) index into b of each child's second parent.
        lengths: (n,) child lengths.
        from_b: (sum(lengths),) bool, per child gene, True where it comes from b.

    Returns:
        A new, writable population of n children.
    """
    ia = np.asarray(ia, dtype=np.int64)
    ib = np.asarray(ib, dtype=np.int64)
    lengths = np.asarray(lengths, dtype=np.int64)
    size = a.genes.shape[1]
    la = a.uniform_length
    if la is not None and np.all(lengths == la):
        # Fast path: copy whole first-parent genomes in one take, then patch in b's genes.
        out = np.take(a.genes.reshape(a.count, la * size), ia, axis=0).reshape(-1, size)
        if from_b.any():
            t, owner = positions(lengths)
            rows = np.flatnonzero(from_b)
            src = starts_of(b.lengths)[ib][owner[rows]] + t[rows]
            out[rows] = b.genes[src]
        return Population(out, lengths.copy())
    t, owner = positions(lengths)
    src_a = a.starts[ia][owner] + t
    rows = np.flatnonzero(from_b)
    src_a[rows] = 0  # any valid row; overwritten below
    out = np.take(a.genes, src_a, axis=0)
    if rows.size:
        out[rows] = b.genes[b.starts[ib][owner[rows]] + t[rows]]
    return Population(out, lengths.copy())
