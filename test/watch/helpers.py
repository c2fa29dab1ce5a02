"""Helpers of the watch tests: the small config, a genome-file writer, domains, spinning."""

from __future__ import annotations

import json
import time
from pathlib import Path

import numpy as np

from npc_ga.config import RunConfig
from npc_ga.launcher import pick_domain_id

# A short episode: genome of 20 genes, growth up to 60 (1.2 s at most).
SMALL = {
    "seed": 11,
    "genome": {"encoding": "int"},
    "sim": {"max_genes": 60},
    "ga": {"population_size": 8, "initial_genes": 12, "max_generations": 3, "target_fitness": 1.0e9},
    "coordinator": {"heartbeat_period": 0.2, "worker_timeout": 1.0, "in_flight_per_worker": 2},
}
GROWTH_SEED = 424242


def private_domain() -> int:
    """Return a domain id for one test run that no other process of this machine uses (it is shared)."""
    return pick_domain_id()


def write_genome_file(
    path: Path, genome: np.ndarray, result, config: RunConfig, growth_seed: int, generation: int = 3
) -> Path:
    """Write `genome` and its evaluation `result` as `npc-ga export` would (the whole walk)."""
    spec = config.genome
    walk = genome
    if result.genes_appended:
        walk = np.concatenate([genome, spec.growth_genes(growth_seed, result.genes_appended)])
    doc = {
        "format": "npc_ga.genome",
        "version": 1,
        "run_id": "testrun00001",
        "generation": generation,
        "individual": 5,
        "fitness": result.fitness,
        "distance": result.distance,
        "steps": result.steps,
        "end_reason": result.end_reason.value,
        "gene_spec": {
            "bodies": spec.bodies,
            "low": spec.low,
            "high": spec.high,
            "encoding": spec.encoding,
            "kind": spec.kind,
        },
        "gene_count": len(walk),
        "genes_appended": result.genes_appended,
        "genes": [[float(v) for v in row] for row in np.asarray(walk).reshape(len(walk), -1)],
        "growth_seed": growth_seed,
        "origin": "random",
        "parents": [],
        "seed": config.seed,
        "config_json": config.to_json(),
    }
    path.write_text(json.dumps(doc))
    return path


def spin_until(executor, predicate, timeout: float) -> bool:
    """Spin `executor` until predicate() or timeout; return predicate()."""
    end = time.monotonic() + timeout
    while not predicate() and time.monotonic() < end:
        executor.spin_once(timeout_sec=0.02)
    return predicate()
