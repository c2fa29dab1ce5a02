"""The reference evolution loop in one process: ask, evaluate, tell, until the engine stops.

This is the run that the distributed system must reproduce: the coordinator
only spreads the evaluations of each generation over worker processes. Tests,
benches, examples and resume share this loop rather than writing their own.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from npc_ga.config import RunConfig
from npc_ga.errors import ConfigError


@dataclass(frozen=True)
class LocalGeneration:
    """One finished generation of a local run: what was asked, what came back, and the engine's statistics."""

    stats: object  # npc_ga.ga.GenerationStats
    candidates: list  # npc_ga.ga.Candidate, by individual index
    results: Sequence  # each with .fitness and .genes_appended (an EpisodeResult by default)

    @property
    def best(self):
        """The result of the generation's best individual."""
        return self.results[self.stats.best_index]


def simulate_with(config: RunConfig) -> Callable:
    """Return the default evaluation of `config`: each candidate simulated in this process, as a worker would."""
    from npc_ga.sim.behaviour import make_simulator

    sim = make_simulator(config)

    def evaluate(generation: int, candidates) -> list:
        return [sim.evaluate(c.genome, growth_seed=c.growth_seed, generation=generation) for c in candidates]

    return evaluate


def evolve_local(
    config: RunConfig,
    *,
    evaluate: Callable | None = None,
    on_generation: Callable[[LocalGeneration], None] | None = None,
    engine=None,
    generations: int | None = None,
    elapsed: Callable[[int], float] | None = None,
):
    """Run `config`'s evolution in this process until the engine stops; return the engine.

    Args:
        config: the run; its seed, genome, sim and ga sections are used.
        evaluate: `evaluate(generation, candidates)` returns one result per
            candidate, each with `.fitness` and `.genes_appended`; default: the
            simulator of `config` (simulate_with).
        on_generation: called with each finished LocalGeneration.
        engine: an engine to continue; default a new one of `config` (seeded
            from coordinator.initial_genome if it names a genome file).
        generations: stop after this many generations even if the engine has
            not stopped (None: run to the engine's own stop).
        elapsed: `elapsed(generation)` returns the run's wall time in seconds
            after that generation, as ga.wall_time counts it; default: the wall
            clock since this call.

    Returns:
        The engine, at the first generation not evolved.
    """
    if engine is None:
        engine = new_engine(config)
    evaluate = evaluate or simulate_with(config)
    start = time.monotonic()
    elapsed = elapsed or (lambda _generation: time.monotonic() - start)
    done = 0
    while engine.stop_reason is None and (generations is None or done < generations):
        generation = engine.generation
        candidates = engine.ask()
        results = evaluate(generation, candidates)
        stats = engine.tell(
            np.array([r.fitness for r in results], dtype=np.float64),
            genes_appended=[int(r.genes_appended) for r in results],
            wall_time=elapsed(generation),
        )
        done += 1
        if on_generation is not None:
            on_generation(LocalGeneration(stats, candidates, results))
    return engine


def default_genes(family: str) -> np.ndarray:
    """Return a controller family's default start as a (P, 1) genome (ga.cma_mean 'default').

    Raises:
        ConfigError: the family has no default start.
    """
    if family != "biped":
        raise ConfigError("ga.cma_mean", "default", f"a family with a default start ('biped'), not {family!r}")
    from npc_ga.sim.controller.biped import default_genes as biped_defaults

    return np.asarray(biped_defaults(), dtype=np.float64).reshape(-1, 1)


def new_engine(config: RunConfig):
    """Return a fresh engine of `config` (its ga.optimizer), seeded from coordinator.initial_genome if it names one."""
    from npc_ga.ga import make_engine

    initial = None
    if config.coordinator.initial_genome:
        from npc_ga.record.genome_file import load_genome

        initial, _meta = load_genome(config.coordinator.initial_genome)
    elif config.ga.cma_mean == "default" and config.genome.kind == "controller":
        initial = default_genes(config.controller.family)
    return make_engine(config.ga, config.genome, seed=config.seed, initial=initial)
