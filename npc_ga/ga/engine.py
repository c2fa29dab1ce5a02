"""The ask/tell GA engine: propose a generation, take its fitness, breed the next one.

The engine never evaluates anything and never reads a clock: the caller owns the
loop, passes elapsed wall time into `tell`, and gets the same run for the same
seed however its evaluations were scheduled.
"""

from __future__ import annotations

import math
import sys
from collections.abc import Sequence
from itertools import repeat
from typing import NamedTuple

import numpy as np

from npc_ga.errors import ConfigError
from npc_ga.ga import rng as keys
from npc_ga.ga.breed import (
    BRED_KIND,
    RANDOM,
    RANDOM_KIND,
    SEEDED,
    SEEDED_MUTATED,
    Breeder,
    ParentPool,
    grown,
    operator_names,
    parent_pool,
)
from npc_ga.ga.config import GAConfig
from npc_ga.ga.genome_hash import population_hashes
from npc_ga.ga.operators import MUTATION, rank, sel_pool
from npc_ga.ga.population import Population, code_dtype
from npc_ga.ga.stats import GenerationStats, diversity, fitness_summary
from npc_ga.genes import GeneSpec

STOP_REASONS = ("target_fitness", "max_generations", "max_evaluations", "wall_time", "stagnation")


class Candidate(NamedTuple):
    """One individual to evaluate. A NamedTuple: cheap to make 10,000 of per generation."""

    generation: int
    index: int
    genome: np.ndarray  # (n_genes, size), read-only: int8 (int16) values for the int encoding, else float32
    parents: tuple[int, ...]
    operator: str
    growth_seed: int


class Engine:
    """The paper's GA as a seeded ask/tell object.

    Args:
        config: GA settings.
        spec: gene shape, range and encoding.
        seed: run seed (a non-negative int); None draws fresh entropy, readable as `engine.seed`.
        initial: None for random individuals of `config.initial_genes` genes; one saved
            genome (its exact copy plus mutated copies fill the population); or a list of
            genomes (a saved population: the first population_size are used, missing ones
            are mutated copies of those given).

    Raises:
        ConfigError: for a bad seed or initial genome.
    """

    def __init__(self, config: GAConfig, spec: GeneSpec | None = None, seed: int | None = 0, initial=None):
        if not isinstance(config, GAConfig):
            raise ConfigError("ga", type(config).__name__, "a GAConfig")
        if seed is None:
            seed = int(np.random.SeedSequence().entropy)
        if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
            raise ConfigError("ga.seed", seed, "a non-negative integer")
        self._configure(config, spec if spec is not None else GeneSpec(), int(seed))
        self.generation = 0
        self.evaluations = 0
        self.best_fitness = math.nan
        self.best_genome: np.ndarray | None = None
        self.best_generation = -1
        self.since_improvement = 0
        self.stop_reason: str | None = None
        self.last_stats: GenerationStats | None = None
        self._candidates: list[Candidate] | None = None
        self._set_population(*self._initial(initial))

    # ----- the loop -------------------------------------------------------------------------

    def ask(self) -> list[Candidate]:
        """Return the candidates of the current generation (the same list until `tell`).

        Returns:
            population_size candidates, `index` 0..N-1.
        """
        if self._candidates is None:
            genomes = self._pop.genomes()
            parents, operators = self._lineage_lists()
            self._candidates = list(
                map(
                    Candidate._make,
                    zip(
                        repeat(self.generation), range(len(genomes)), genomes, parents, operators, self._seeds.tolist()
                    ),
                )
            )
        return self._candidates

    def tell(
        self, fitness: Sequence[float], genes_appended: Sequence[int] | None = None, wall_time: float | None = None
    ) -> GenerationStats:
        """Take the fitness of the current generation and breed the next.

        Args:
            fitness: one value per candidate, by candidate index; NaN marks a failed evaluation
                (it ranks last and weighs nothing in the roulette).
            genes_appended: per candidate, how many genes the simulator appended (drawn from
                the candidate's growth_seed); the engine appends the same genes and keeps them.
            wall_time: seconds elapsed in the run so far, for the wall-time budget.

        Returns:
            Statistics of the generation just evaluated (lineage: of the children bred).

        Raises:
            ConfigError: for a fitness or genes_appended of the wrong length or with bad values.
        """
        n = self.config.population_size
        fit = check_fitness(fitness, n)
        if wall_time is not None and (
            not isinstance(wall_time, (int, float)) or isinstance(wall_time, bool) or not wall_time >= 0
        ):
            raise ConfigError("tell.wall_time", wall_time, "a number of seconds >= 0 or None")
        pop = self._grow(genes_appended, n)
        best, mean, median, worst, best_index = fitness_summary(fit)
        improved = best_index >= 0 and not (best <= self.best_fitness)  # NaN best_fitness: first finite wins
        if improved:
            self.best_fitness = best
            best_genome = pop.genome(best_index).copy()
            best_genome.flags.writeable = False
            self.best_genome = best_genome
            self.best_generation = self.generation
            self.since_improvement = 0
        else:
            self.since_improvement += 1
        self.evaluations += n
        order = rank(fit)
        pool = sel_pool(
            fit, self.config.n_best, self.config.n_random, keys.keyed(self.seed, self.generation + 1, keys.SELECT)
        )
        parents = parent_pool(pop, fit, pool, order[: self.config.elitism], self.generation, genes_appended)
        self.last_parents = parents
        child = self._breeder.children(parents, self._fresh_codes)
        parents, operators = self._lineage_lists(*child[1:4])
        lineage = tuple(zip(parents, operators))
        lengths = pop.lengths
        stats = GenerationStats(
            generation=self.generation,
            best=best,
            mean=mean,
            median=median,
            worst=worst,
            best_index=best_index,
            diversity=diversity(pop, self.spec, self.config.diversity_sample),
            genes_min=int(lengths.min()),
            genes_mean=float(lengths.mean()),
            genes_max=int(lengths.max()),
            evaluations=self.evaluations,
            lineage=lineage,
            failed=int(np.isnan(fit).sum()),
            best_ever=self.best_fitness,
            selected=tuple(pool.tolist()),
        )
        self.stop_reason = stop_reason(self, wall_time)
        self.generation += 1
        self._set_population(*child, lineage=(parents, operators))
        self.last_stats = stats
        return stats

    # ----- serialization --------------------------------------------------------------------

    def to_bytes(self) -> bytes:
        """Return the whole engine state (config, spec, seed, population, counters, best) as bytes."""
        from npc_ga.ga.state import EngineState, dump

        return dump(
            EngineState(
                config=self.config,
                spec=self.spec,
                seed=self.seed,
                generation=self.generation,
                evaluations=self.evaluations,
                best_fitness=self.best_fitness,
                best_generation=self.best_generation,
                since_improvement=self.since_improvement,
                stop_reason=self.stop_reason,
                genes=self._pop.genes,
                lengths=self._pop.lengths,
                parent_a=self._parent_a,
                parent_b=self._parent_b,
                ops=self._ops,
                best=self.best_genome,
            )
        )

    @classmethod
    def from_bytes(cls, data: bytes) -> Engine:
        """Restore an engine saved by `to_bytes`; it continues the run bit for bit.

        Raises:
            ConfigError: if the bytes are not an npc_ga engine state.
        """
        from npc_ga.ga.state import load

        state = load(data)
        engine = cls.__new__(cls)
        engine._configure(state.config, state.spec, state.seed)
        engine.generation, engine.evaluations = state.generation, state.evaluations
        engine.best_fitness, engine.best_generation = state.best_fitness, state.best_generation
        engine.since_improvement, engine.stop_reason = state.since_improvement, state.stop_reason
        engine.last_stats = None
        engine.best_genome = None
        if state.best is not None:
            best = engine._to_codes(state.best).copy()  # older states hold float32 genes
            best.flags.writeable = False
            engine.best_genome = best
        engine._set_population(Population(state.genes, state.lengths), state.parent_a, state.parent_b, state.ops)
        return engine

    # ----- internals ------------------------------------------------------------------------

    def _configure(self, config: GAConfig, spec: GeneSpec, seed: int):
        self.config = config
        self.spec = spec
        self.seed = seed
        self._mut = MUTATION[config.mutation.name]
        self._breeder = Breeder(config, spec, seed)
        self.last_parents: ParentPool | None = None  # what the last tell bred from
        self._op_names = operator_names(config)
        # The genes are kept, bred and handed out in one compact dtype ("codes": int8/int16
        # for the int encoding, else float32). A float32 copy of a 10,000-genome generation
        # would cost a sixth of a generation's time, and evaluators cast per genome anyway.
        self._code_dtype = code_dtype(spec)
        self._pop = None
        self._spare_codes = None  # last generation's genes: reused once no candidate views it

    def _to_codes(self, genes: np.ndarray) -> np.ndarray:
        return genes.astype(self._code_dtype, copy=False)

    def _set_population(
        self, pop: Population, parent_a: np.ndarray, parent_b: np.ndarray, ops: np.ndarray, lineage=None
    ):
        old_pop = self._pop
        if pop.genes.dtype != self._code_dtype:
            pop = Population(self._to_codes(pop.genes), pop.lengths)
        self._pop = pop.frozen()
        if old_pop is not None and old_pop.genes is not pop.genes:
            self._spare_codes = old_pop.genes
        self._parent_a = parent_a
        self._parent_b = parent_b
        self._ops = ops
        self._lineage_cache = lineage
        self._seeds = keys.growth_seeds(self.seed, self.generation, pop.count)
        self._candidates = None
        self._hashes = None

    def _fresh_codes(self, shape) -> np.ndarray:
        """Return a writable array of the gene dtype: last generation's if nothing else holds it."""
        buf, self._spare_codes = self._spare_codes, None
        # Views (candidate genomes, population, user slices) all reference their owner array, so
        # a reference count of 2 (this local and the call's argument) means nobody can see it.
        if buf is not None and buf.shape == shape and buf.base is None and sys.getrefcount(buf) <= 2:
            buf.flags.writeable = True
            return buf
        return np.empty(shape, self._code_dtype)

    def _lineage_lists(self, parent_a=None, parent_b=None, ops=None) -> tuple[list, list]:
        """Return (parents tuples, operator names) of the current population, or of the arrays given."""
        if parent_a is None:
            if self._lineage_cache is None:
                self._lineage_cache = self._lineage_lists(self._parent_a, self._parent_b, self._ops)
            return self._lineage_cache
        pa = parent_a.tolist()
        if parent_b.size and parent_b.max() < 0:
            parents = [(a,) if a >= 0 else () for a in pa]
        else:
            parents = [() if a < 0 else (a,) if b < 0 else (a, b) for a, b in zip(pa, parent_b.tolist())]
        names = self._op_names
        return parents, [names[o] for o in ops.tolist()]

    def _initial(self, initial):
        cfg, spec = self.config, self.spec
        n = cfg.population_size
        rng = keys.keyed(self.seed, 0, keys.INIT)
        none = np.full(n, -1, np.int64)
        if initial is None:
            return (
                self._breeder.initial(),
                none,
                none.copy(),
                np.full(n, RANDOM, np.int8),
            )
        if isinstance(initial, np.ndarray) and (
            initial.ndim == 2 or (initial.ndim == 3 and initial.shape[1:] == (spec.bodies, 3))
        ):
            given = [spec.validate(initial, "initial")]
        elif isinstance(initial, (list, tuple)) or (isinstance(initial, np.ndarray) and initial.ndim == 3):
            if len(initial) == 0:
                raise ConfigError("initial", "[]", "None, one genome, or a non-empty list of genomes")
            given = [spec.validate(g, f"initial[{i}]") for i, g in enumerate(initial[:n])]
        else:
            raise ConfigError("initial", type(initial).__name__, "None, one genome (n, size), or a list of genomes")
        ops = np.full(n, SEEDED_MUTATED, np.int8)
        ops[: len(given)] = SEEDED
        genomes = [given[i % len(given)] for i in range(n)]
        pop = Population.from_genomes(genomes, spec.size, self._code_dtype)
        start = int(pop.lengths[: len(given)].sum())
        if start < pop.genes.shape[0]:
            # Fill the population with mutated copies so that generation 0 is not n clones.
            tail = pop.genes[start:]
            self._mut.func(tail, cfg.mutation.rate, rng, spec, **cfg.mutation.kwargs, out=tail)
        return pop, none, none.copy(), ops

    def _grow(self, genes_appended, n) -> Population:
        pop = self._pop
        if genes_appended is None:
            return pop
        try:
            counts = np.array(genes_appended)
        except (TypeError, ValueError):
            counts = np.array([None])
        if counts.shape != (n,) or not (np.issubdtype(counts.dtype, np.integer) or counts.size == 0):
            raise ConfigError("tell.genes_appended", genes_appended, f"None or {n} non-negative integers")
        if (counts < 0).any():
            i = int(np.flatnonzero(counts < 0)[0])
            raise ConfigError(f"tell.genes_appended[{i}]", int(counts[i]), "an integer >= 0")
        if not counts.any():
            return pop
        return grown(pop, self._seeds, counts, self.spec, self._code_dtype).frozen()

    @property
    def rebuildable(self) -> str:
        """How others can rebuild the current generation (recipes.Rebuilder): 'random' from the
        seed (generation 0), 'bred' from `last_parents`, '' only from the genomes themselves
        (seeded from given genomes, or restored by from_bytes, which keeps no parents)."""
        if self.last_parents is not None:
            return BRED_KIND
        if self.generation == 0 and bool(np.all(self._ops == RANDOM)):
            return RANDOM_KIND
        return ""

    def hashes(self) -> np.ndarray:
        """Return the (population_size,) uint64 hash of each current genome (genome_hash.py)."""
        if self._hashes is None:
            self._hashes = population_hashes(self._pop)
        return self._hashes

    @property
    def population(self) -> list[np.ndarray]:
        """Return the current genomes (read-only views), e.g. to save a population."""
        return self._pop.genomes()


def check_fitness(fitness, n: int) -> np.ndarray:
    """Return `fitness` as (n,) float64, or raise ConfigError: wrong length, not numbers, or infinite."""
    try:
        fit = np.array(fitness, dtype=np.float64)
    except (TypeError, ValueError):
        raise ConfigError("tell.fitness", fitness, f"a sequence of {n} numbers (NaN for a failed evaluation)") from None
    if fit.ndim != 1 or fit.shape[0] != n:
        raise ConfigError("tell.fitness", f"shape {fit.shape}", f"a sequence of population_size = {n} values")
    bad = np.isinf(fit)
    if bad.any():
        i = int(np.flatnonzero(bad)[0])
        raise ConfigError(f"tell.fitness[{i}]", float(fit[i]), "finite, or NaN for a failed evaluation")
    return fit


def stop_reason(engine, wall_time) -> str | None:
    """Return why `engine` (this module's Engine, or any engine with its counters) stops after its generation.

    Read after the generation's counters are updated and before `generation` moves on.
    """
    cfg = engine.config
    if cfg.target_fitness is not None and engine.best_fitness >= cfg.target_fitness:
        return "target_fitness"
    if cfg.max_generations is not None and engine.generation + 1 >= cfg.max_generations:
        return "max_generations"
    if cfg.max_evaluations is not None and engine.evaluations >= cfg.max_evaluations:
        return "max_evaluations"
    if cfg.wall_time is not None and wall_time is not None and wall_time >= cfg.wall_time:
        return "wall_time"
    if cfg.stagnation is not None and engine.since_improvement >= cfg.stagnation:
        return "stagnation"
    return None
