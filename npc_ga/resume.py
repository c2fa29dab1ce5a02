"""Continue a recorded run: rebuild the GA engine from the bag alone.

The bag holds every generation's genomes and fitness, and the engine is a pure
function of (config, seed, fitness history). So a fresh engine with the run's
config and seed, told the recorded fitness of each complete generation, reaches
the exact state the killed run had, with no checkpoint file. Each regenerated
generation is checked against the recorded genomes, which also proves that the
bag and this version of the engine agree.
"""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np

from npc_ga.config import RunConfig
from npc_ga.local import evolve_local
from npc_ga.record.errors import BagError


def rebuild_engine(bag_path, config: RunConfig):
    """Return (engine, summaries, parent_run_id) at the first generation the bag lacks.

    Raises:
        BagError: the bag is unreadable, belongs to another config, or disagrees
            with the regenerated genomes.
    """
    from npc_ga.record import BagReader

    reader = BagReader(bag_path)
    # The run resumed is the last one recorded: a resumed run's bag holds its parents' too.
    description = reader.last_run_description()
    recorded = RunConfig.from_json(description["config_json"])
    if recorded.to_dict() | {"coordinator": {}} != config.to_dict() | {"coordinator": {}}:
        raise BagError(bag_path, "the run recorded there has another config or seed than the one given")
    summaries = reader.summaries()
    complete = reader.complete_generations()
    if not complete:
        raise BagError(bag_path, "holds no complete generation to resume from")
    if complete != list(range(len(complete))):
        gap = next(g for g, have in enumerate(complete) if g != have)
        older = " (a resumed run's bag of an older npc_ga holds only its own generations)" if gap == 0 else ""
        raise BagError(bag_path, f"generation {gap} is missing (found {complete[gap]}){older}")
    # The wall-time budget counts the recorded generations' own wall times.
    elapsed = np.cumsum([float(s.get("wall_time", 0.0)) for s in summaries]).tolist()

    def recorded_evaluations(generation: int, candidates) -> list:
        """Return the bag's evaluations of `generation`, once its genomes are shown to be the engine's."""
        record = reader.generation(generation)
        if len(record.genomes) != len(candidates) or len(record.evaluations) != len(candidates):
            raise BagError(
                bag_path,
                f"generation {generation} has {len(record.genomes)} genomes and "
                f"{len(record.evaluations)} evaluations, expected {len(candidates)}",
            )
        for cand, genome in zip(candidates, record.genomes):
            if not np.array_equal(cand.genome, genome["forces"]):
                raise BagError(
                    bag_path,
                    f"generation {generation} individual {cand.index} differs from "
                    "what this engine regenerates (another npc_ga version?)",
                )
        return [SimpleNamespace(**e) for e in record.evaluations]

    engine = evolve_local(config, evaluate=recorded_evaluations, generations=len(complete), elapsed=elapsed.__getitem__)
    return engine, summaries, description["run_id"]
