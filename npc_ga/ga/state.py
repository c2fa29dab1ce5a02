"""Engine state to bytes and back: an .npz archive (no pickle) with a JSON header.

Every generator is keyed by (seed, generation, purpose), so seed and generation
are the whole generator state: a restored engine draws exactly what the
original would have drawn next. This module knows the format only; the engine
fills and reads an EngineState.
"""

from __future__ import annotations

import io
import json
import math
from dataclasses import dataclass

import numpy as np

from npc_ga.errors import ConfigError
from npc_ga.ga.config import GAConfig
from npc_ga.genes import GENE_DTYPE, GeneSpec

FORMAT = "npc_ga.ga.engine"
VERSION = 1


@dataclass(frozen=True)
class EngineState:
    """Everything an engine is: settings, counters, the population and its lineage, the best genome."""

    config: GAConfig
    spec: GeneSpec
    seed: int
    generation: int
    evaluations: int
    best_fitness: float
    best_generation: int
    since_improvement: int
    stop_reason: str | None
    genes: np.ndarray  # the population's genes, stacked
    lengths: np.ndarray  # genes per genome
    parent_a: np.ndarray
    parent_b: np.ndarray
    ops: np.ndarray
    best: np.ndarray | None


def _num(x: float):
    return None if x is None or (isinstance(x, float) and math.isnan(x)) else x


def dump(state: EngineState) -> bytes:
    """Serialize an engine state to bytes that `load` reads back."""
    spec = state.spec
    header = {
        "format": FORMAT,
        "version": VERSION,
        "config": state.config.to_dict(),
        "spec": {
            "bodies": spec.bodies,
            "low": spec.low,
            "high": spec.high,
            "encoding": spec.encoding,
            "kind": spec.kind,
        },
        "seed": str(state.seed),  # a string: seeds may exceed what JSON readers keep exact
        "generation": state.generation,
        "evaluations": state.evaluations,
        "best_fitness": _num(state.best_fitness),
        "best_generation": state.best_generation,
        "since_improvement": state.since_improvement,
        "stop_reason": state.stop_reason,
    }
    best = state.best if state.best is not None else np.zeros((0, spec.size), GENE_DTYPE)
    buf = io.BytesIO()
    np.savez(
        buf,
        header=np.frombuffer(json.dumps(header).encode(), dtype=np.uint8),
        genes=state.genes,
        lengths=state.lengths,
        parent_a=state.parent_a,
        parent_b=state.parent_b,
        ops=state.ops,
        best=best,
    )
    return buf.getvalue()


def load(data: bytes) -> EngineState:
    """Read an engine state written by `dump`.

    Raises:
        ConfigError: if data is not an engine state of a known version.
    """
    try:
        arrays = np.load(io.BytesIO(bytes(data)), allow_pickle=False)
        header = json.loads(arrays["header"].tobytes().decode())
    except Exception as exc:  # noqa: BLE001 - any unreadable input is the same user error
        raise ConfigError(
            "state", f"{len(data)} bytes", f"bytes from Engine.to_bytes ({exc.__class__.__name__})"
        ) from None
    if header.get("format") != FORMAT or header.get("version") != VERSION:
        raise ConfigError(
            "state.version", (header.get("format"), header.get("version")), f"{FORMAT!r} version {VERSION}"
        )
    bf = header["best_fitness"]
    best = arrays["best"]
    return EngineState(
        config=GAConfig.from_dict(header["config"]),
        spec=GeneSpec(**header["spec"]),
        seed=int(header["seed"]),
        generation=int(header["generation"]),
        evaluations=int(header["evaluations"]),
        best_fitness=math.nan if bf is None else float(bf),
        best_generation=int(header["best_generation"]),
        since_improvement=int(header["since_improvement"]),
        stop_reason=header["stop_reason"],
        genes=arrays["genes"].copy(),
        lengths=arrays["lengths"].copy(),
        parent_a=arrays["parent_a"].copy(),
        parent_b=arrays["parent_b"].copy(),
        ops=arrays["ops"].copy(),
        best=best if best.shape[0] else None,
    )
