"""CMA-ES (the `cma` package) behind the engine's ask/tell interface, for fixed-length controller genomes.

The coordinator, the local loop and resume drive it exactly as they drive the
paper's GA: `ask()` gives candidates, `tell(fitness)` takes one value per
candidate and returns GenerationStats. Every random draw comes from one
generator keyed by the run seed (cma's `randn` option), never from numpy's
global state, so a run is a pure function of its seed and a resume replays it.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from itertools import repeat

import numpy as np

from npc_ga.errors import ConfigError
from npc_ga.ga import rng as keys
from npc_ga.ga.config import GAConfig
from npc_ga.ga.engine import Candidate, check_fitness, stop_reason
from npc_ga.ga.population import Population
from npc_ga.ga.stats import GenerationStats, diversity, fitness_summary
from npc_ga.genes import GENE_DTYPE, GeneSpec

# What a failed (NaN) evaluation tells CMA-ES: worse than any real one.
FAILED = 1e30


class CMAEngine:
    """CMA-ES over P parameters in [0, 1] (genome kind 'controller'), maximizing the fitness.

    Random starts often settle in lunge-and-fall optima, so a search starts from a
    population of starting points: its first generation is `cma_batch` random
    genomes (uniform in [0, 1]^P), and CMA-ES starts at the best of them with step
    size `cma_sigma`. A search that has not improved its best by `cma_min_gain`
    for `cma_stall` generations, or whose step size fell below `cma_min_sigma`,
    restarts the same way from a fresh random batch.

    Args:
        config: GA settings; population_size is CMA-ES's lambda, initial_genes
            the parameter count P; selection, crossover and mutation do not apply.
        spec: must be of kind 'controller'.
        seed: run seed (a non-negative int).
        initial: None, or one (P, 1) genome: the first search starts there instead
            of at the best of a random batch.

    Raises:
        ConfigError: a spec of another kind, a bad seed or initial genome.
    """

    def __init__(self, config: GAConfig, spec: GeneSpec, seed: int = 0, initial=None):
        if not isinstance(spec, GeneSpec) or spec.kind != "controller":
            raise ConfigError("ga.optimizer", "cmaes", "used with genome.kind 'controller' only")
        if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
            raise ConfigError("ga.seed", seed, "a non-negative integer")
        self.config, self.spec, self.seed = config, spec, int(seed)
        self.size = config.initial_genes
        self.generation = 0
        self.evaluations = 0
        self.best_fitness = math.nan
        self.best_genome: np.ndarray | None = None
        self.best_generation = -1
        self.since_improvement = 0
        self.stop_reason: str | None = None
        self.last_stats: GenerationStats | None = None
        self.restarts = 0
        self._es = None
        self._solutions = None
        self._candidates: list[Candidate] | None = None
        if initial is not None:
            arr = spec.validate(initial, "initial")
            if arr.shape != (self.size, 1):
                raise ConfigError("initial.shape", arr.shape, f"({self.size}, 1): one value per parameter")
            self._start(arr[:, 0].astype(np.float64))
        elif config.cma_mean == "default":
            raise ConfigError("ga.cma_mean", "default", "a controller run, whose family's default genes start it")
        elif config.cma_batch == 0 and config.cma_mean == "random":
            self._start(keys.keyed(self.seed, 0, keys.INIT).uniform(0.0, 1.0, self.size))

    def _start(self, mean: np.ndarray) -> None:
        """Start a search at `mean`; its draws come from a generator keyed by the generation it starts in."""
        import cma

        draws = keys.keyed(self.seed, self.generation, keys.MUTATE)
        options = {
            "popsize": self.config.population_size,
            "bounds": [0.0, 1.0],
            "seed": math.nan,
            "verbose": -9,
            "randn": lambda *shape: draws.standard_normal(shape),
            "maxiter": math.inf,
            "tolfun": 0.0,
            "tolfunhist": 0.0,
            "tolx": 0.0,
            "tolstagnation": math.inf,
            "tolflatfitness": math.inf,
        }
        self._es = cma.CMAEvolutionStrategy(mean, self.config.cma_sigma, options)
        self._search_best = -math.inf
        self._search_stall = 0

    def ask(self) -> list[Candidate]:
        """Return the candidates of the current generation (the same list until `tell`).

        A random batch of `cma_batch` genomes while no search runs (the first
        generation and after a restart; with cma_mean 'center' a search starts at
        0.5 instead), else CMA-ES's population_size samples.
        """
        if self._candidates is None:
            if self._es is None and self.config.cma_mean == "center":
                self._start(np.full(self.size, 0.5))  # the first search, or a restart with new draws
            elif self._es is None and self.config.cma_batch == 0:
                # a restart without a batch: a new random mean, keyed by the generation it starts in
                self._start(keys.keyed(self.seed, self.generation, keys.INIT).uniform(0.0, 1.0, self.size))
            if self._es is None:
                draws = keys.keyed(self.seed, self.generation, keys.INIT)
                self._solutions = list(draws.uniform(0.0, 1.0, (self.config.cma_batch, self.size)))
                operator = "random"
            else:
                self._solutions = self._es.ask()
                operator = "cmaes"
            genomes = []
            for x in self._solutions:
                genome = np.clip(np.asarray(x, dtype=np.float64), 0.0, 1.0).astype(GENE_DTYPE).reshape(self.size, 1)
                genome.flags.writeable = False
                genomes.append(genome)
            fields = zip(repeat(self.generation), range(len(genomes)), genomes, repeat(()), repeat(operator), repeat(0))
            self._candidates = list(map(Candidate._make, fields))
        return self._candidates

    def tell(
        self, fitness: Sequence[float], genes_appended: Sequence[int] | None = None, wall_time: float | None = None
    ) -> GenerationStats:
        """Take the fitness of the current generation (NaN: failed) and update the search distribution.

        Raises:
            ConfigError: a fitness of the wrong length, or genes appended to a controller.
        """
        candidates = self.ask()
        fit = check_fitness(fitness, len(candidates))
        if genes_appended is not None and any(int(k) for k in genes_appended):
            raise ConfigError("tell.genes_appended", list(genes_appended)[:5], "all 0: controllers never grow")
        best, mean, median, worst, best_index = fitness_summary(fit)
        if self._es is None:
            self._start(self._solutions[max(best_index, 0)].copy())
            self._search_best = best if best_index >= 0 else -math.inf  # a search must beat its batch
        else:
            # cma minimizes; a failed evaluation ranks last
            self._es.tell(self._solutions, [FAILED if math.isnan(f) else -f for f in fit.tolist()])
            self._search_stall += 1
            if best_index >= 0 and best > self._search_best + self.config.cma_min_gain:
                self._search_best, self._search_stall = best, 0
            if self._search_stall >= self.config.cma_stall or self._es.sigma < self.config.cma_min_sigma:
                self._es = None  # the next generation is a fresh random batch
                self.restarts += 1
        if best_index >= 0 and not (best <= self.best_fitness):
            self.best_fitness, self.best_generation, self.since_improvement = best, self.generation, 0
            self.best_genome = candidates[best_index].genome
        else:
            self.since_improvement += 1
        self.evaluations += len(candidates)
        genes = np.concatenate([c.genome for c in candidates])
        pop = Population(genes, np.full(len(candidates), self.size, np.int64))
        stats = GenerationStats(
            generation=self.generation,
            best=best,
            mean=mean,
            median=median,
            worst=worst,
            best_index=best_index,
            diversity=diversity(pop, self.spec, self.config.diversity_sample),
            genes_min=self.size,
            genes_mean=float(self.size),
            genes_max=self.size,
            evaluations=self.evaluations,
            lineage=tuple(((), "cmaes") for _ in candidates),  # the children's: CMA-ES samples
            failed=int(np.isnan(fit).sum()),
            best_ever=self.best_fitness,
        )
        self.stop_reason = stop_reason(self, wall_time)
        self.generation += 1
        self._candidates = None
        self.last_stats = stats
        return stats

    @property
    def sigma(self) -> float:
        """CMA-ES's current overall step size (NaN while a random batch is out)."""
        return math.nan if self._es is None else float(self._es.sigma)
