"""Rebuild a run's generations from what they were bred from, as the engine bred them.

A GA generation is a pure function of the run seed and its ParentPool (breed.py),
and generation 0 of the run seed alone. So genomes need not travel: a Rebuilder
takes, per generation, a ParentPool that names the parents by their indices in
the generation before, with their fitness and growth, and breeds every genome of
the generation again with the engine's own operators. It keeps the generation it rebuilt, which the next one
refers to; only where it has no such generation (it joined late, or missed one)
does it need the parents' genes themselves.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from npc_ga.errors import ConfigError
from npc_ga.ga import rng as keys
from npc_ga.ga.breed import BRED_KIND, RANDOM, RANDOM_KIND, Breeder, ParentPool, grown, subset
from npc_ga.ga.config import GAConfig
from npc_ga.ga.genome_hash import population_hashes
from npc_ga.ga.population import Population, code_dtype
from npc_ga.genes import GeneSpec


def parents_from_message(msg, spec: GeneSpec, max_genes: int) -> ParentPool | None:
    """Return the parents a ParentPool message carries (None for generation 0, random).

    Args:
        msg: the message, or anything with its fields as attributes (a bag's decoded dict
            in a SimpleNamespace: arrays as numpy arrays).
        spec: the run's genes.
        max_genes: the run's sim.max_genes.

    Raises:
        ConfigError: naming the field that does not fit (kind, sizes, lengths, genes).
    """
    if msg.kind == RANDOM_KIND:
        if msg.generation != 0:
            raise ConfigError("ParentPool.generation", msg.generation, "0 for kind 'random'")
        return None
    if msg.kind != BRED_KIND:
        raise ConfigError("ParentPool.kind", msg.kind[:40], f"one of {(RANDOM_KIND, BRED_KIND)}")

    def ints(name):
        return np.frombuffer(bytes(getattr(msg, name)), dtype=np.uint32).astype(np.int64)

    population = None
    if len(msg.genes):
        lengths = ints("lengths")
        if np.any(lengths < 1) or np.any(lengths > max_genes):
            raise ConfigError("ParentPool.lengths", "a length", f"in [1, {max_genes}]")
        dtype = np.dtype(code_dtype(spec)).newbyteorder("<")
        genes = np.frombuffer(bytes(msg.genes), dtype=np.uint8)
        expected = int(lengths.sum()) * spec.size * dtype.itemsize
        if genes.size != expected:
            raise ConfigError("ParentPool.genes", f"{genes.size} bytes", f"sum(lengths) x {spec.size} genes' bytes")
        values = genes.view(dtype).astype(code_dtype(spec)).reshape(-1, spec.size)
        if spec.encoding == "int":
            bad = (values < spec.low) | (values > spec.high)
        else:
            bad = ~np.isfinite(values) | (values < spec.low) | (values > spec.high)
        if bad.any():
            raise ConfigError("ParentPool.genes", "a value", f"within [{spec.low}, {spec.high}]")
        population = Population(values, lengths)
    return ParentPool(
        generation=int(msg.generation) - 1,
        count=int(msg.count),
        indices=ints("indices"),
        population=population,
        fitness=np.frombuffer(bytes(msg.fitness), dtype="<f8").astype(np.float64),
        pool=ints("pool"),
        elite=ints("elite"),
        uniform_length=int(msg.uniform_length),
        appended=ints("genes_appended"),
    )


def parents_of(engine) -> ParentPool:
    """Return what the engine's current generation was bred from (after a `tell`), with the genes."""
    pp = engine.last_parents
    if pp is None or pp.generation + 1 != engine.generation:
        raise ConfigError("engine", f"generation {engine.generation}", "a generation the engine bred itself")
    return pp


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

    def can_breed(self, parents: ParentPool) -> bool:
        """Return whether `parents` suffices: it carries the genes, or names the generation held."""
        return parents.population is not None or self.generation == parents.generation

    def breed(self, parents: ParentPool) -> None:
        """Rebuild generation parents.generation + 1 from its parents.

        Raises:
            ConfigError: the parents do not fit this run, or they are neither carried nor held.
        """
        self._check(parents)
        if parents.population is None:
            if self.generation != parents.generation:
                raise ConfigError(
                    "ParentPool.generation",
                    parents.generation + 1,
                    f"{self.generation + 1} (the generation after the one held), or a pool with the parents' genes",
                )
            if int(parents.indices.max()) >= self.population.count:
                raise ConfigError("ParentPool.indices", int(parents.indices.max()), f"< {self.population.count}")
            seeds = keys.growth_seeds(self.seed, parents.generation, self.population.count)[parents.indices]
            kept = subset(self.population, parents.indices)
            pop = grown(kept, seeds, parents.appended, self.spec, self.breeder.dtype)
            parents = dataclasses.replace(parents, population=pop)
        children, *lineage = self.breeder.children(parents)
        self.hold(parents.generation + 1, children)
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

    def _check(self, parents: ParentPool) -> None:
        """Refuse parents that do not fit this run, naming the ParentPool message's field."""
        cfg = self.config
        if parents.count != cfg.population_size:
            raise ConfigError("ParentPool.count", parents.count, f"the run's population_size {cfg.population_size}")
        if parents.generation < 0:
            raise ConfigError("ParentPool.generation", parents.generation + 1, ">= 1 for a bred generation")
        p = parents.indices.size
        if p == 0 or np.any(np.diff(parents.indices) <= 0):
            raise ConfigError("ParentPool.indices", f"{p} indices", "at least one, strictly ascending")
        for field, name in (("genes_appended", "appended"), ("fitness", "fitness")):
            size = getattr(parents, name).size
            if size != p:
                raise ConfigError(f"ParentPool.{field}", f"{size} values", f"{p}, one per parent")
        need_pool = cfg.population_size - cfg.elitism > 0
        if (need_pool and parents.pool.size == 0) or np.any(parents.pool >= p):
            raise ConfigError("ParentPool.pool", f"{parents.pool.size} positions", f"at least one, each < {p}")
        if parents.elite.size < cfg.elitism or np.any(parents.elite >= p):
            raise ConfigError("ParentPool.elite", f"{parents.elite.size} positions", f"{cfg.elitism}, each < {p}")
        if parents.population is not None and parents.population.count != p:
            raise ConfigError("ParentPool.lengths", f"{parents.population.count} genomes", f"{p}, one per parent")
