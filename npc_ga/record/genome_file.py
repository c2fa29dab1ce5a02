"""One exported genome as a JSON file (format 'npc_ga.genome', version 1).

Fields (all required unless marked optional):
    format        "npc_ga.genome"
    version       1
    run_id        run the genome comes from
    generation    its generation
    individual    its index in that generation
    fitness       R = L * T of its evaluation (null if it has none)
    distance      L in m (null if no evaluation)
    steps         T in control steps (null if no evaluation)
    end_reason    why its episode ended ('' if no evaluation)
    gene_spec     {"bodies": int, "low": float, "high": float, "encoding": "int" | "float"}
    gene_count    number of genes (rows of `genes`)
    genes         gene_count lists of bodies*3 numbers: forces per body and axis (x, y, z);
                  the whole walk, including the genes appended while it was evaluated
    genes_appended  how many of the last rows of `genes` were appended during its
                  evaluation (regenerated from growth_seed), optional, 0 if absent
    growth_seed   seed of the genes appended when the NPC outlives its genome
    origin        how the GA made it (optional)
    parents       indices of its parents in the previous generation (optional)
    seed          the run seed
    config_json   the run's full config as JSON text, so that it can be re-simulated
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from npc_ga.errors import ConfigError
from npc_ga.genes import GeneSpec
from npc_ga.record.errors import GenomeFileError

FORMAT = "npc_ga.genome"
VERSION = 1


def gene_spec_of(run: dict) -> dict:
    """Return the gene spec of a run description (its config's 'genome' section, else defaults)."""
    default = GeneSpec()
    spec = {
        "bodies": int(run["body_count"]) or default.bodies,
        "low": default.low,
        "high": default.high,
        "encoding": default.encoding,
        "kind": default.kind,
    }
    try:
        genome = json.loads(run["config_json"]).get("genome", {})
    except (ValueError, AttributeError):
        genome = {}
    for key in spec:
        if key in genome:
            spec[key] = genome[key]
    return spec


def export_genome(
    reader, path, generation: int | None = None, individual: int | None = None, best: bool = False
) -> dict:
    """Write one genome of `reader`'s bag to a new JSON file at `path`; return what was written.

    With best=True, or without an individual: the best individual of
    `generation`, or of the whole run if no generation is given.

    Raises:
        BagError: the generation or individual is not in the bag.
        FileExistsError: `path` exists (never overwritten).
    """
    if Path(path).exists():
        raise FileExistsError(f"{path} exists (never overwritten)")
    found = reader.individual(generation, individual, best)
    g, i, genome, ev = found.generation, found.individual, found.genome, found.evaluation
    genes = np.asarray(genome["forces"], dtype=np.float32)
    appended = 0 if ev is None else int(ev["genes_appended"])
    run = found.run or {"body_count": genome["body_count"], "config_json": "{}", "seed": 0}
    doc = {
        "format": FORMAT,
        "version": VERSION,
        "run_id": genome["run_id"],
        "generation": g,
        "individual": i,
        "fitness": None if ev is None else ev["fitness"],
        "distance": None if ev is None else ev["distance"],
        "steps": None if ev is None else ev["steps"],
        "end_reason": "" if ev is None else ev["end_reason"],
        "gene_spec": gene_spec_of(run),
        "gene_count": int(genome["gene_count"]) + appended,
        "genes_appended": appended,
        "genes": [
            [float(v) for v in row]
            for row in _with_growth(genes, gene_spec_of(run), int(genome["growth_seed"]), appended)
        ],
        "growth_seed": int(genome["growth_seed"]),
        "origin": genome["origin"],
        "parents": list(genome["parents"]),
        "seed": int(run["seed"]),
        "config_json": run["config_json"],
    }
    try:
        f = open(Path(path), "x", encoding="utf8")
    except FileExistsError:  # created since the check above
        raise FileExistsError(f"{path} exists (never overwritten)") from None
    with f:
        json.dump(doc, f, indent=1)
        f.write("\n")
    return doc


def _with_growth(genes: np.ndarray, spec: dict, growth_seed: int, appended: int) -> np.ndarray:
    """Return `genes` followed by the genes the simulator appended (the whole walk)."""
    if appended == 0:
        return genes
    extra = GeneSpec(**spec).growth_genes(growth_seed, appended)
    return np.concatenate([genes, extra])


_REQUIRED = {
    "format": str,
    "version": int,
    "run_id": str,
    "generation": int,
    "individual": int,
    "gene_spec": dict,
    "gene_count": int,
    "genes": list,
    "growth_seed": int,
    "seed": int,
    "config_json": str,
}


def load_genome(path) -> tuple[np.ndarray, dict]:
    """Read a genome file; return (genes as (gene_count, bodies*3) float32, the other fields).

    Raises:
        GenomeFileError: unreadable file, or a missing or invalid field (named).
    """
    path = Path(path)
    try:
        doc = json.loads(path.read_text(encoding="utf8"))
    except FileNotFoundError:
        raise GenomeFileError(path, "(file)", "does not exist") from None
    except (OSError, ValueError) as exc:
        raise GenomeFileError(path, "(file)", f"is not JSON: {exc}") from None
    if not isinstance(doc, dict):
        raise GenomeFileError(path, "(file)", "is not a JSON object")
    for name, kind in _REQUIRED.items():
        if name not in doc:
            raise GenomeFileError(path, name, "is missing")
        value = doc[name]
        if not isinstance(value, kind) or (kind is int and isinstance(value, bool)):
            raise GenomeFileError(path, name, f"must be of type {kind.__name__}, got {type(value).__name__}")
    if doc["format"] != FORMAT:
        raise GenomeFileError(path, "format", f"is {doc['format']!r}, expected {FORMAT!r}")
    if doc["version"] > VERSION or doc["version"] < 1:
        raise GenomeFileError(path, "version", f"is {doc['version']}, this npc_ga reads 1..{VERSION}")
    gs = doc["gene_spec"]
    try:
        # files written before controller genomes existed hold forces, and no kind
        spec = GeneSpec(
            bodies=gs["bodies"],
            low=float(gs["low"]),
            high=float(gs["high"]),
            encoding=gs["encoding"],
            kind=gs.get("kind", "forces"),
        )
    except KeyError as exc:
        raise GenomeFileError(path, f"gene_spec.{exc.args[0]}", "is missing") from None
    except (TypeError, ValueError) as exc:
        raise GenomeFileError(path, "gene_spec", f"is invalid: {exc}") from None
    genes = doc["genes"]
    if len(genes) != doc["gene_count"]:
        raise GenomeFileError(path, "genes", f"has {len(genes)} rows, gene_count says {doc['gene_count']}")
    for r, row in enumerate(genes):
        if not isinstance(row, list) or len(row) != spec.size:
            raise GenomeFileError(path, f"genes[{r}]", f"must be a list of {spec.size} numbers")
        for c, v in enumerate(row):
            if not isinstance(v, (int, float)) or isinstance(v, bool):
                raise GenomeFileError(path, f"genes[{r}][{c}]", f"must be a number, got {v!r}")
    try:
        arr = spec.validate(np.asarray(genes, dtype=np.float64), field="genes")
    except ConfigError as exc:
        raise GenomeFileError(path, exc.field, f"is invalid: {exc}") from None
    meta = {k: v for k, v in doc.items() if k != "genes"}
    return arr, meta
