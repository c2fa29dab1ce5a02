"""Engine state to bytes and back: an .npz archive (no pickle) with a JSON header.

Every generator is keyed by (seed, generation, purpose), so seed and generation
are the whole generator state: a restored engine draws exactly what the
original would have drawn next.
"""

from __future__ import annotations

import io
import json
import math

import numpy as np

from npc_ga.errors import ConfigError
from npc_ga.genes import GENE_DTYPE, GeneSpec
from npc_ga.ga.config import GAConfig
from npc_ga.ga.population import Population

FORMAT = "npc_ga.ga.engine"
VERSION = 1


def _num(x: float):
    return None if x is None or (isinstance(x, float) and math.isnan(x)) else x


def dump(engine) -> bytes:
    """Serialize an engine to bytes.

    Args:
        engine: the Engine to save.

    Returns:
        Bytes that `load` turns back into an equal engine.
    """
    spec = engine.spec
    header = {
        "format": FORMAT, "version": VERSION,
        "config": engine.config.to_dict(),
        "spec": {"bodies": spec.bodies, "low": spec.low, "high": spec.high, "encoding": spec.encoding,
                 "kind": spec.kind},
        "seed": str(engine.seed),  # a string: seeds may exceed what JSON readers keep exact
        "generation": engine.generation, "evaluations": engine.evaluations,
        "best_fitness": _num(engine.best_fitness), "best_generation": engine.best_generation,
        "since_improvement": engine.since_improvement, "stop_reason": engine.stop_reason,
    }
    best = engine.best_genome if engine.best_genome is not None else np.zeros((0, spec.size), GENE_DTYPE)
    buf = io.BytesIO()
    np.savez(buf, header=np.frombuffer(json.dumps(header).encode(), dtype=np.uint8),
             genes=engine._pop.genes, lengths=engine._pop.lengths, parent_a=engine._parent_a,
             parent_b=engine._parent_b, ops=engine._ops, best=best)
    return buf.getvalue()


def load(cls, data: bytes):
    """Rebuild an engine of class cls from `dump` bytes.

    Args:
        cls: the Engine class.
        data: bytes from `dump`.

    Returns:
        The restored engine.

    Raises:
        ConfigError: if data is not an engine state of a known version.
    """
    try:
        arrays = np.load(io.BytesIO(bytes(data)), allow_pickle=False)
        header = json.loads(arrays["header"].tobytes().decode())
    except Exception as exc:  # any unreadable input is the same user error
        raise ConfigError("state", f"{len(data)} bytes", f"bytes from Engine.to_bytes ({exc.__class__.__name__})") from None
    if header.get("format") != FORMAT or header.get("version") != VERSION:
        raise ConfigError("state.version", (header.get("format"), header.get("version")), f"{FORMAT!r} version {VERSION}")
    config = GAConfig.from_dict(header["config"])
    spec = GeneSpec(**header["spec"])
    engine = cls.__new__(cls)
    engine._configure(config, spec, int(header["seed"]))
    engine.generation = int(header["generation"])
    engine.evaluations = int(header["evaluations"])
    bf = header["best_fitness"]
    engine.best_fitness = math.nan if bf is None else float(bf)
    engine.best_generation = int(header["best_generation"])
    engine.since_improvement = int(header["since_improvement"])
    engine.stop_reason = header["stop_reason"]
    engine.last_stats = None
    best = arrays["best"]
    if best.shape[0]:
        best = engine._to_codes(best).copy()  # older states hold float32 genes
        best.flags.writeable = False
        engine.best_genome = best
    else:
        engine.best_genome = None
    pop = Population(arrays["genes"].copy(), arrays["lengths"].copy())
    engine._set_population(pop, arrays["parent_a"].copy(), arrays["parent_b"].copy(), arrays["ops"].copy())
    return engine
