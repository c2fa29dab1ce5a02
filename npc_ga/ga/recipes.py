"""Rebuild a run's generations from what they were bred from, as the engine bred them.

A GA generation is a pure function of the run seed and its ParentPool (breed.py),
and generation 0 of the run seed alone. So genomes need not travel: a Rebuilder
takes, per generation, the parents' indices in the generation before, their
fitness and growth, and breeds every genome of the generation again with the
engine's own operators. It keeps the generation it rebuilt, which the next one
refers to; only where it has no such generation (it joined late, or missed one)
does it need the parents' genes themselves.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from npc_ga.errors import ConfigError
from npc_ga.ga import rng as keys
from npc_ga.ga.breed import RANDOM, Breeder, ParentPool, grown, subset
from npc_ga.ga.config import GAConfig
from npc_ga.ga.genome_hash import population_hashes
from npc_ga.ga.population import Population
from npc_ga.genes import GeneSpec


@dataclass(frozen=True)
class Parents:
    """What generation `generation` is bred from, as a ParentPool message carries it (indices into
    generation - 1; positions into `indices`)."""

    generation: int
    count: int
    uniform_length: int
    indices: np.ndarray
    genes_appended: np.ndarray
    fitness: np.ndarray
    pool: np.ndarray
    elite: np.ndarray
    population: Population | None = None  # the parents' genes after growth, if carried


def parents_of(engine) -> Parents:
    """Return what the engine's current generation was bred from (after a `tell`), with the genes."""
    pp = engine.last_parents
    if pp is None or pp.generation + 1 != engine.generation:
        raise ConfigError("engine", f"generation {engine.generation}", "a generation the engine bred itself")
    return Parents(
        generation=engine.generation,
        count=engine.config.population_size,
        uniform_length=pp.uniform_length,
        indices=pp.indices,
        genes_appended=pp.appended,
        fitness=pp.fitness,
        pool=pp.pool,
        elite=pp.elite,
        population=pp.population,
    )


class Rebuilder:
    """The generations of one GA run, rebuilt one after another.

    Args:
        config: the run's GA settings.
        spec: its genes.
        seed: the run seed.

    Attributes:
        generation: the generation held (-1 for none).
        population: its genomes, in the engine's codes.
        hashes: (count,) uint64, the hash of each (genome_hash.py).
        lineage: (parent_a, parent_b, ops) of the generation held, as Breeder.children
            returns them; None for one held from its genomes.
    """

    def __init__(self, config: GAConfig, spec: GeneSpec, seed: int):
        self.breeder = Breeder(config, spec, seed)
        self.config, self.spec, self.seed = config, spec, int(seed)
        self.generation = -1
        self.population: Population | None = None
        self.hashes: np.ndarray | None = None
        self.lineage: tuple | None = None

    def random(self) -> None:
        """Rebuild generation 0 of a run that starts from random individuals."""
        none = np.full(self.config.population_size, -1, np.int64)
        self.hold(0, self.breeder.initial())
        self.lineage = (none, none.copy(), np.full(none.size, RANDOM, np.int8))

    def can_breed(self, parents: Parents) -> bool:
        """Return whether `parents` suffices: it carries the genes, or names the generation held."""
        return parents.population is not None or self.generation == parents.generation - 1

    def breed(self, parents: Parents) -> None:
        """Rebuild generation parents.generation from its parents.

        Raises:
            ConfigError: the parents do not fit this run, or they are neither carried nor held.
        """
        self._check(parents)
        if parents.population is not None:
            pop = parents.population
        else:
            if self.generation != parents.generation - 1:
                raise ConfigError(
                    "ParentPool.generation",
                    parents.generation,
                    f"{self.generation + 1} (the generation after the one held), or a pool with the parents' genes",
                )
            if int(parents.indices.max()) >= self.population.count:
                raise ConfigError("ParentPool.indices", int(parents.indices.max()), f"< {self.population.count}")
            seeds = keys.growth_seeds(self.seed, parents.generation - 1, self.population.count)[parents.indices]
            pop = grown(
                subset(self.population, parents.indices), seeds, parents.genes_appended, self.spec, self.breeder.dtype
            )
        pp = ParentPool(
            generation=parents.generation - 1,
            indices=parents.indices,
            population=pop,
            fitness=parents.fitness,
            pool=parents.pool,
            elite=parents.elite,
            uniform_length=parents.uniform_length,
            appended=parents.genes_appended,
        )
        children, *lineage = self.breeder.children(pp)
        self.hold(parents.generation, children)
        self.lineage = tuple(lineage)

    def genome(self, index: int) -> np.ndarray:
        """Return genome `index` of the generation held (a read-only view, in the engine's codes)."""
        return self.population.genome(index)

    def hold(self, generation: int, pop: Population, hashes: np.ndarray | None = None) -> None:
        """Hold generation `generation` as given (its genomes in the engine's codes, and their
        hashes if known): the next one is rebuilt from it."""
        self.generation = generation
        self.population = pop.frozen()
        self.hashes = population_hashes(pop) if hashes is None else hashes
        self.lineage = None

    def _check(self, parents: Parents) -> None:
        cfg = self.config
        if parents.count != cfg.population_size:
            raise ConfigError("ParentPool.count", parents.count, f"the run's population_size {cfg.population_size}")
        if parents.generation < 1:
            raise ConfigError("ParentPool.generation", parents.generation, ">= 1 for a bred generation")
        p = parents.indices.size
        if p == 0 or np.any(np.diff(parents.indices) <= 0):
            raise ConfigError("ParentPool.indices", f"{p} indices", "at least one, strictly ascending")
        for name in ("genes_appended", "fitness"):
            if getattr(parents, name).size != p:
                raise ConfigError(f"ParentPool.{name}", f"{getattr(parents, name).size} values", f"{p}, one per parent")
        need_pool = cfg.population_size - cfg.elitism > 0
        if (need_pool and parents.pool.size == 0) or np.any(parents.pool >= p):
            raise ConfigError("ParentPool.pool", f"{parents.pool.size} positions", f"at least one, each < {p}")
        if parents.elite.size < cfg.elitism or np.any(parents.elite >= p):
            raise ConfigError("ParentPool.elite", f"{parents.elite.size} positions", f"{cfg.elitism}, each < {p}")
        if parents.population is not None and parents.population.count != p:
            raise ConfigError("ParentPool.lengths", f"{parents.population.count} genomes", f"{p}, one per parent")
