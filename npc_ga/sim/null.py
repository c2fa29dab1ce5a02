"""The `null` simulator backend (`sim.backend: null`): a fitness from the genome alone, in microseconds.

It stands in for DART where the rest of the system is what is measured: the
coordinator, DDS and the bag, with workers that cost next to nothing
(bench/coordinator_capacity.py). Its score imitates the paper's R = L x T on the
genome's own numbers:

    L = (mean gene value - low) / (high - low)   in [0, 1], the genome's range
    T = the genome's length in genes
    fitness = L x T    (L alone with sim.fitness: distance)

so that selection has something to climb, and it is a pure function of the
genome: a run stays a pure function of its seed on any number of workers. A
controller genome's N episodes score alike; `evaluate` combines them with
result.expectation, as the coordinator combines episode tasks. Nothing is
simulated: no trajectory, no growth, and every episode runs to its length.
"""

from __future__ import annotations

import time

import numpy as np

from npc_ga.errors import ConfigError
from npc_ga.sim.result import EndReason, EpisodeResult, expectation


class NullSimulator:
    """Score genomes of one run without physics; the Simulator's interface.

    Args:
        config: the run config (its genome, sim and controller sections).
    """

    def __init__(self, config):
        self.config = config
        self.spec = config.genome
        self.control_dt = config.sim.control_dt
        self._times_steps = config.sim.fitness == "distance_x_steps"  # else L alone, as DART's
        if self.spec.kind == "controller":
            from npc_ga.sim.controller.policies import family

            self.episodes = config.controller.episodes
            self._max_genes = len(family(config.controller.family)[0])
        else:
            self.episodes = 1
            self._max_genes = config.sim.max_genes

    @property
    def max_genes(self) -> int:
        """The longest genome accepted: sim.max_genes, or a controller's parameter count."""
        return self._max_genes

    def _genes(self, genome) -> np.ndarray:
        genes = self.spec.validate(genome)
        if len(genes) > self._max_genes:
            raise ConfigError("genome.shape", tuple(genes.shape), f"at most {self._max_genes} genes")
        return genes

    def _episode(self, genes: np.ndarray, start: float) -> EpisodeResult:
        spec = self.spec
        length = len(genes)
        share = (float(genes.mean(dtype=np.float64)) - spec.low) / (spec.high - spec.low)
        return EpisodeResult(
            fitness=share * length if self._times_steps else share,
            distance=share,
            steps=length,
            end_reason=EndReason.MAX_LENGTH,
            genes_appended=0,
            sim_time=length * self.control_dt,
            wall_time=time.perf_counter() - start,
        )

    def evaluate(self, genome, growth_seed: int = 0, record: bool = False, generation: int = 0) -> EpisodeResult:
        """Score a genome (growth_seed and generation do not change a null score).

        Raises:
            ConfigError: a bad genome, or `record`: there is no trajectory without physics.
        """
        if record:
            raise ConfigError("sim.backend", "null", "'dart' to record a trajectory: the null backend has no physics")
        start = time.perf_counter()
        genes = self._genes(genome)
        if self.episodes == 1:
            return self._episode(genes, start)
        return expectation([self._episode(genes, start) for _ in range(self.episodes)])

    def evaluate_episode(self, genome, generation: int, episode: int) -> EpisodeResult:
        """Score episode `episode` of a controller genome alone (an episode task).

        Raises:
            ConfigError: a bad genome or episode index.
        """
        if isinstance(episode, bool) or not isinstance(episode, (int, np.integer)) or not 0 <= episode < self.episodes:
            raise ConfigError("episode", episode, f"an episode index in [0, {self.episodes - 1}]")
        return self._episode(self._genes(genome), time.perf_counter())
