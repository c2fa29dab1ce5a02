"""Load one individual from a bag or a genome file and re-simulate it with its run's config.

An episode is a pure function of (config, genome, growth seed), so the
re-simulation is the recorded episode itself; `Replay.check` says whether it
reproduced the recorded evaluation exactly (fitness, distance, steps, end reason).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from npc_ga.errors import ConfigError

# fields of an evaluation that the re-simulation must reproduce bit for bit
CHECKED = ("fitness", "distance", "steps", "end_reason")


@dataclass(frozen=True)
class Individual:
    """One genome with everything needed to re-simulate it.

    Attributes:
        genes: (n, bodies*3) float32 gene rows, as the simulator got them.
        growth_seed: seed of the genes appended once the genome runs out.
        config: the run's RunConfig (its `sim` and `genome` sections).
        run_id, generation, individual: where it comes from.
        recorded: the recorded evaluation ({'fitness', 'distance', 'steps',
            'end_reason', 'genes_appended'}), None if there is none.
        source: a readable description of where it was loaded from.
    """

    genes: np.ndarray
    growth_seed: int
    config: object
    run_id: str
    generation: int
    individual: int
    recorded: dict | None
    source: str


@dataclass(frozen=True)
class Check:
    """How a re-simulation compares with the recorded evaluation."""

    recorded: dict | None
    got: dict
    mismatches: tuple = ()

    @property
    def reproduced(self) -> bool:
        """True if there was a recorded evaluation and every checked field is identical."""
        return self.recorded is not None and not self.mismatches

    def describe(self) -> str:
        """Return a one-line verdict naming any differing field."""
        got = self.got
        summary = (
            f"fitness {got['fitness']:.6f}, distance {got['distance']:.4f} m, "
            f"steps {got['steps']}, end {got['end_reason']}"
        )
        if self.recorded is None:
            return f"re-simulated: {summary} (no recorded evaluation to compare with)"
        if not self.mismatches:
            return f"reproduces the recorded evaluation exactly: {summary}"
        diffs = ", ".join(f"{k} recorded {self.recorded[k]!r} got {got[k]!r}" for k in self.mismatches)
        return f"DOES NOT reproduce the recorded evaluation: {diffs}"


@dataclass(frozen=True)
class Replay:
    """A re-simulated individual: its episode (with the trajectory) and the check."""

    individual: Individual
    result: object  # npc_ga.sim.EpisodeResult
    check: Check = field(repr=False)

    @property
    def trajectory(self):
        """The recorded poses of the re-simulated episode."""
        return self.result.trajectory


def config_from_json(config_json: str, where: str):
    """Return the RunConfig of a run's config JSON; ConfigError naming `where` if it is not one."""
    from npc_ga.config import RunConfig

    try:
        return RunConfig.from_json(config_json)
    except (ValueError, TypeError) as exc:
        raise ConfigError("config_json", where, f"the run's config as JSON ({exc})") from None


def from_bag(path, generation: int | None = None, individual: int | None = None, best: bool = False) -> Individual:
    """Load one individual of a recorded run.

    Args:
        path: the bag (directory, .mcap or .db3).
        generation: its generation; with best=True or without individual, the
            generation whose best is taken (None: the best of the whole run).
        individual: its index in `generation`.
        best: take the best individual (of `generation`, or of the run).

    Returns:
        The individual and its recorded evaluation.

    Raises:
        BagError: the bag, generation or individual is not there.
    """
    from npc_ga.record import BagReader

    with BagReader(path) as reader:
        found = reader.individual(generation, individual, best)
        if found.run is None:
            reader.run_description(found.genome["run_id"])  # raises the BagError that names what is missing
    g, i, genome, ev, run = found.generation, found.individual, found.genome, found.evaluation, found.run
    recorded = None if ev is None else {k: ev[k] for k in CHECKED + ("genes_appended",)}
    return Individual(
        genes=np.asarray(genome["forces"], dtype=np.float32),
        growth_seed=int(genome["growth_seed"]),
        config=config_from_json(run["config_json"], str(path)),
        run_id=genome["run_id"],
        generation=g,
        individual=i,
        recorded=recorded,
        source=f"{path} generation {g} individual {i}",
    )


def from_genome_file(path) -> Individual:
    """Load an exported genome file (`npc-ga export`); its genes are the whole walk.

    Raises:
        GenomeFileError: the file is unreadable or invalid.
    """
    from npc_ga.record.genome_file import load_genome

    genes, meta = load_genome(path)
    recorded = None
    if meta.get("fitness") is not None:
        recorded = {k: meta[k] for k in CHECKED}
        # the growth genes are in the file: the re-simulation appends none
        recorded["genes_appended"] = 0
    return Individual(
        genes=genes.astype(np.float32),
        growth_seed=int(meta["growth_seed"]),
        config=config_from_json(meta["config_json"], str(path)),
        run_id=meta["run_id"],
        generation=meta["generation"],
        individual=meta["individual"],
        recorded=recorded,
        source=f"{path} (run {meta['run_id']} generation {meta['generation']} individual {meta['individual']})",
    )


def load_individual(
    source, generation: int | None = None, individual: int | None = None, best: bool = False
) -> Individual:
    """Load from a genome file (.json) or a bag (anything else); see from_bag for the options."""
    path = Path(source)
    if path.suffix == ".json":
        if generation is not None or individual is not None or best:
            raise ConfigError(
                "--generation/--individual/--best", str(path), "nothing: a genome file holds one individual"
            )
        return from_genome_file(path)
    return from_bag(path, generation, individual, best)


def compare(recorded: dict | None, result) -> Check:
    """Compare an EpisodeResult with a recorded evaluation, field by field, exactly."""
    got = {
        "fitness": float(result.fitness),
        "distance": float(result.distance),
        "steps": int(result.steps),
        "end_reason": str(result.end_reason.value),
        "genes_appended": int(result.genes_appended),
    }
    if recorded is None:
        return Check(None, got)
    keys = CHECKED + (("genes_appended",) if "genes_appended" in recorded else ())
    bad = tuple(k for k in keys if got[k] != (str(recorded[k]) if k == "end_reason" else recorded[k]))
    return Check(dict(recorded), got, bad)


def resimulate(ind: Individual, simulator=None) -> Replay:
    """Simulate `ind` again with its run's config, recording the trajectory.

    Args:
        ind: the individual.
        simulator: the simulator of ind.config (npc_ga.sim.behaviour.make_simulator),
            to reuse; None builds one.

    Returns:
        The replay: result with trajectory, and the check against the record.
    """
    from npc_ga.sim.behaviour import make_simulator

    sim = simulator or make_simulator(ind.config)
    # A controller's evaluation is over its generation's episodes; its trajectory is the nominal episode's.
    result = sim.evaluate(ind.genes, growth_seed=ind.growth_seed, record=True, generation=ind.generation)
    return Replay(ind, result, compare(ind.recorded, result))


def describe_source(ind: Individual) -> str:
    """Return a one-line description of the individual."""
    return f"{ind.source}: {len(ind.genes)} genes, growth seed {ind.growth_seed}"


def load_trajectory(source, generation: int | None = None, individual: int | None = None, best: bool = False):
    """Return (trajectory, replay or None) of a bag, a genome file or a saved trajectory (.npz).

    A bag or genome file is re-simulated (the replay carries the check); an .npz
    trajectory (Trajectory.save) is read as it is.
    """
    path = Path(source)
    if path.suffix == ".npz":
        from npc_ga.sim import Trajectory

        return Trajectory.load(path), None
    replay = resimulate(load_individual(path, generation, individual, best))
    return replay.trajectory, replay
