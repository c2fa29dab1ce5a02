"""Continue a recorded run: rebuild the GA engine from the bag alone.

The bag holds every generation's genomes and fitness, and the engine is a pure
function of (config, seed, fitness history). So a fresh engine with the run's
config and seed, told the recorded fitness of each complete generation, reaches
the exact state the killed run had, with no checkpoint file. Each regenerated
generation is checked against the recorded genomes, which also proves that the
bag and this version of the engine agree.
"""

from __future__ import annotations

import numpy as np

from npc_ga.config import RunConfig
from npc_ga.record.errors import BagError


def rebuild_engine(bag_path, config: RunConfig):
    """Return (engine, summaries, parent_run_id) at the first generation the bag lacks.

    Raises:
        BagError: the bag is unreadable, belongs to another config, or disagrees
            with the regenerated genomes.
    """
    from npc_ga.ga import Engine
    from npc_ga.record import BagReader

    reader = BagReader(bag_path)
    description = reader.run_description()
    recorded = RunConfig.from_json(description["config_json"])
    if recorded.to_dict() | {"coordinator": {}} != config.to_dict() | {"coordinator": {}}:
        raise BagError(bag_path, "the run recorded there has another config or seed than the one given")
    initial = None
    if config.coordinator.initial_genome:
        from npc_ga.record.genome_file import load_genome

        initial, _meta = load_genome(config.coordinator.initial_genome)
    engine = Engine(config.ga, config.genome, seed=config.seed, initial=initial)
    summaries = reader.summaries()
    complete = reader.complete_generations()
    if not complete:
        raise BagError(bag_path, "holds no complete generation to resume from")
    elapsed = 0.0
    by_generation = {s["generation"]: s for s in summaries}
    for generation in complete:
        if generation != engine.generation:
            raise BagError(bag_path, f"generation {engine.generation} is missing (found {generation})")
        record = reader.generation(generation)
        candidates = engine.ask()
        if len(record.genomes) != len(candidates) or len(record.evaluations) != len(candidates):
            raise BagError(bag_path, f"generation {generation} has {len(record.genomes)} genomes and "
                           f"{len(record.evaluations)} evaluations, expected {len(candidates)}")
        for cand, genome in zip(candidates, record.genomes):
            if not np.array_equal(cand.genome, genome["forces"]):
                raise BagError(bag_path, f"generation {generation} individual {cand.index} differs from "
                               "what this engine regenerates (another npc_ga version?)")
        fitness = np.array([e["fitness"] for e in record.evaluations], dtype=np.float64)
        appended = [int(e["genes_appended"]) for e in record.evaluations]
        elapsed += float(by_generation.get(generation, {}).get("wall_time", 0.0))
        engine.tell(fitness, genes_appended=appended, wall_time=elapsed)
    kept = [s for s in summaries if s["generation"] in set(complete)]
    return engine, kept, description["run_id"]
