"""Gene value encoding and the random gene stream shared by the GA and the simulator.

Both sides must draw the same genes bit for bit: the simulator appends genes to an
individual that is still standing after its last gene (the paper's dynamic genome
length), and the GA engine regenerates those appended genes from the same seed. So
the one definition of how a random gene is drawn lives here, in numpy only.
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass

import numpy as np

from npc_ga.errors import ConfigError

ENCODINGS = ("int", "float")
# 'forces': the paper's open-loop tape, one gene of bodies x 3 forces per control step.
# 'controller': the parameters of a closed-loop policy, one value per gene, each in [0, 1]
# (npc_ga.sim.controller maps them onto the policy's documented ranges).
KINDS = ("forces", "controller")
GROWTH_BLOCK = 64  # genes drawn per generator call in the growth stream
GENE_DTYPE = np.float32  # integers in [-100, 100] are exact in float32, and messages carry float32


@dataclass(frozen=True)
class GeneSpec:
    """Shape and value range of one gene: `bodies` x 3 values in [low, high], or one policy parameter.

    With the integer encoding (the paper's "most frequent parameter" needs it)
    values are whole numbers; they are still stored as float32. A 'controller'
    genome is a fixed-length vector of policy parameters, one gene each, so that
    the GA's operators cross and mutate parameters; it never grows.
    """

    bodies: int = 12
    low: float = -100.0
    high: float = 100.0
    encoding: str = "int"
    kind: str = "forces"

    def __post_init__(self):
        if not isinstance(self.bodies, int) or self.bodies < 1:
            raise ConfigError("genome.bodies", self.bodies, "an integer >= 1")
        if not (np.isfinite(self.low) and np.isfinite(self.high)) or self.low >= self.high:
            raise ConfigError("genome.low/high", (self.low, self.high), "finite with low < high")
        if self.encoding not in ENCODINGS:
            raise ConfigError("genome.encoding", self.encoding, f"one of {ENCODINGS}")
        if self.encoding == "int" and (self.low != int(self.low) or self.high != int(self.high)):
            raise ConfigError("genome.low/high", (self.low, self.high), "whole numbers with encoding 'int'")
        if self.kind not in KINDS:
            raise ConfigError("genome.kind", self.kind, f"one of {KINDS}")
        if self.kind == "controller" and self.encoding != "float":
            raise ConfigError("genome.encoding", self.encoding, "'float' for genome.kind 'controller'")
        if self.kind == "controller" and (self.low, self.high) != (0.0, 1.0):
            raise ConfigError(
                "genome.low/high",
                (self.low, self.high),
                "(0.0, 1.0) for genome.kind 'controller': genes are fractions of each parameter's range",
            )

    @property
    def size(self) -> int:
        """Values per gene: bodies x 3 forces, or 1 policy parameter."""
        return 1 if self.kind == "controller" else self.bodies * 3

    @property
    def message_bodies(self) -> int:
        """The body_count of this kind's Genome messages: 0 for a controller, whose genes are single values."""
        return 0 if self.kind == "controller" else self.bodies

    def draw(self, rng: np.random.Generator, count: int) -> np.ndarray:
        """Draw `count` random genes as a (count, size) float32 array."""
        if self.encoding == "int":
            values = rng.integers(int(self.low), int(self.high), size=(count, self.size), endpoint=True)
        else:
            values = rng.uniform(self.low, self.high, size=(count, self.size))
        return values.astype(GENE_DTYPE)

    def growth_stream(self, seed: int) -> Iterator[np.ndarray]:
        """Yield appended genes one at a time, each a (size,) float32 array.

        Drawn in fixed blocks of GROWTH_BLOCK genes (one generator call each, far
        cheaper than one per gene), so that the simulator can stop at any point
        and the engine regenerates exactly the first k with `growth_genes`.
        """
        rng = np.random.default_rng(np.random.SeedSequence(int(seed)))
        while True:
            yield from self.draw(rng, GROWTH_BLOCK)

    def growth_genes(self, seed: int, count: int) -> np.ndarray:
        """Return the first `count` genes of `growth_stream(seed)` as (count, size)."""
        rng = np.random.default_rng(np.random.SeedSequence(int(seed)))
        blocks = -(-int(count) // GROWTH_BLOCK)
        if blocks == 0:
            return np.zeros((0, self.size), GENE_DTYPE)
        return np.concatenate([self.draw(rng, GROWTH_BLOCK) for _ in range(blocks)])[:count]

    def validate(self, genome, field: str = "genome") -> np.ndarray:
        """Return `genome` as a (n, size) float32 array, or raise ConfigError naming the fault."""
        arr = np.asarray(genome)
        if arr.ndim == 3 and self.kind == "forces" and arr.shape[1:] == (self.bodies, 3):
            arr = arr.reshape(arr.shape[0], self.size)
        if arr.ndim != 2 or arr.shape[1] != self.size or arr.shape[0] < 1:
            raise ConfigError(
                f"{field}.shape",
                tuple(arr.shape),
                f"(genes >= 1, {self.size})" + (f" or (genes, {self.bodies}, 3)" if self.kind == "forces" else ""),
            )
        if not np.issubdtype(arr.dtype, np.number):
            raise ConfigError(f"{field}.dtype", str(arr.dtype), "a real number type")
        arr = arr.astype(GENE_DTYPE, copy=False)
        flat = arr.reshape(-1)
        # Two reductions decide it (a NaN carries through both and fails the test):
        # every genome a worker runs is checked here, in microseconds.
        if self.low <= np.minimum.reduce(flat) and np.maximum.reduce(flat) <= self.high:
            return arr
        if not np.all(np.isfinite(arr)):
            bad = np.argwhere(~np.isfinite(arr))[0]
            raise ConfigError(f"{field}[{bad[0]},{bad[1]}]", float(arr[tuple(bad)]), "finite")
        out = (arr < self.low) | (arr > self.high)
        if out.any():
            bad = np.argwhere(out)[0]
            raise ConfigError(
                f"{field}[{bad[0]},{bad[1]}]", float(arr[tuple(bad)]), f"within [{self.low}, {self.high}]"
            )
        return arr
