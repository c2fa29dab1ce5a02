"""A controller genome as the paper's behaviour b, scored by E(b): the mean over the run's N episodes.

The episodes of generation g are drawn from (run seed, g, episode) and are the
same for every individual of that generation (common random numbers), so an
evaluation is a pure function of (config, genome, generation), whoever
simulates it. `BehaviourSimulator` gives it the same interface as the paper's
`Simulator`, so that workers, resume checks and viewers do not care which
genome kind a run evolves.
"""

from __future__ import annotations

import dataclasses
import time

import numpy as np

from npc_ga.errors import ConfigError
from npc_ga.sim.controller import conditions as episode_conditions
from npc_ga.sim.result import EndReason, EpisodeResult, expectation


def controller_simulator(config):
    """Return the episode simulator of a controller run: the NPC's own families, or a mapped robot's.

    Raises:
        ConfigError: the model's description is bad, or the family cannot drive it.
    """
    if config.controller.family == "biped":
        from npc_ga.sim.controller.mapped import MappedControllerSimulator
        from npc_ga.sim.robot.model import RobotModel

        return MappedControllerSimulator(config.controller, config.sim, RobotModel(config.model))
    from npc_ga.sim.controller.runner import ControllerSimulator

    return ControllerSimulator(config.controller, config.sim)


class BehaviourSimulator:
    """Evaluate controller genomes of one run (genome.kind 'controller'); build one per process.

    Args:
        config: the run config (its seed, sim, genome and controller sections).

    Raises:
        ConfigError: the config is not of a controller run.
    """

    def __init__(self, config):
        if config.genome.kind != "controller":
            raise ConfigError("genome.kind", config.genome.kind, "'controller' for a BehaviourSimulator")
        self.config = config
        self.cfg = config.controller
        self.seed = config.seed
        self.simulator = controller_simulator(config)
        self.parameters = len(self.simulator.table)

    @property
    def max_genes(self) -> int:
        """A controller genome's length: one gene per policy parameter."""
        return self.parameters

    def conditions(self, generation: int, purpose: int = episode_conditions.TRAIN) -> list:
        """Return the N episodes' conditions of `generation` (the same for every individual)."""
        dofs = self.simulator.dofs
        return [
            episode_conditions.draw(self.cfg, self.seed, generation, e, dofs, purpose) for e in range(self.cfg.episodes)
        ]

    def genes(self, genome) -> np.ndarray:
        """Return a (P,) or (P, 1) genome as the policy's (P,) genes, or raise ConfigError naming the fault."""
        arr = np.asarray(genome)
        if arr.ndim == 2 and arr.shape[1] == 1:
            arr = arr[:, 0]
        if arr.shape != (self.parameters,):
            raise ConfigError(
                "genome.shape",
                tuple(np.shape(genome)),
                f"({self.parameters}, 1): one gene per parameter of {self.cfg.family!r}",
            )
        return arr.astype(np.float64)

    def evaluate(self, genome, growth_seed: int = 0, record: bool = False, generation: int = 0) -> EpisodeResult:
        """Score a controller genome over generation `generation`'s episodes: E(b), their mean fitness.

        Args:
            genome: (P, 1) or (P,) genes in [0, 1].
            growth_seed: unused (a controller never grows); kept for the Simulator's interface.
            record: also return the trajectory of the nominal episode (no noise, no push).
            generation: whose episodes to use.

        Returns:
            The evaluation as an EpisodeResult (see `expectation`).

        Raises:
            ConfigError: a bad genome or generation; nothing was simulated.
        """
        start = time.perf_counter()
        facts = self.simulator.evaluate(self.genes(genome), self.conditions(generation)).episodes
        results = [episode_result(f) for f in facts]
        trajectory = self.nominal(genome).trajectory if record else None
        return dataclasses.replace(expectation(results), wall_time=time.perf_counter() - start, trajectory=trajectory)

    def evaluate_episode(self, genome, generation: int, episode: int) -> EpisodeResult:
        """Run episode `episode` of generation `generation` alone: one episode task.

        `expectation` of the N results, in episode order, equals `evaluate`, bit for
        bit: each episode starts from a bit-identical reset, whatever ran before.

        Returns:
            The episode as an EpisodeResult; its distance is signed (not clamped).

        Raises:
            ConfigError: a bad genome, generation or episode index; nothing was simulated.
        """
        if (
            isinstance(episode, bool)
            or not isinstance(episode, (int, np.integer))
            or not 0 <= episode < self.cfg.episodes
        ):
            raise ConfigError("episode", episode, f"an episode index in [0, {self.cfg.episodes - 1}]")
        genes = self.genes(genome)
        cond = episode_conditions.draw(self.cfg, self.seed, generation, int(episode), self.simulator.dofs)
        return episode_result(self.simulator.run(self.simulator.policy(genes), cond))

    def nominal(self, genome, seconds: float | None = None, record: bool = True):
        """Run the nominal episode (no noise, no push) of `genome` for `seconds` (the episode time if None).

        Returns:
            The episode's facts (npc_ga.sim.controller.runner.EpisodeFacts), with its trajectory.
        """
        return self.episode(genome, self.simulator.nominal(), seconds, record)

    def episode(self, genome, conditions, seconds: float | None = None, record: bool = True):
        """Run one episode of `genome` under `conditions`; return its facts."""
        steps = None if seconds is None else max(1, int(round(seconds / self.cfg.control_dt)))
        policy = self.simulator.policy(self.genes(genome))
        return self.simulator.run(policy, conditions, steps, record=record)


def episode_result(episode) -> EpisodeResult:
    """Return one episode as an EpisodeResult, its distance signed, from anything that has
    its fitness, distance, steps, end_reason, sim_time and wall_time (an EpisodeFacts, an Evaluation)."""
    return EpisodeResult(
        fitness=episode.fitness,
        distance=episode.distance,
        steps=episode.steps,
        end_reason=EndReason(episode.end_reason),
        genes_appended=0,
        sim_time=episode.sim_time,
        wall_time=episode.wall_time,
    )


def make_simulator(config):
    """Return the simulator of `config`: with sim.backend 'null' a NullSimulator, else by the
    genome kind, the paper's Simulator or a BehaviourSimulator."""
    if config.sim.backend == "null":
        from npc_ga.sim.null import NullSimulator

        return NullSimulator(config)
    if config.genome.kind == "controller":
        return BehaviourSimulator(config)
    from npc_ga.sim.episode import Simulator

    return Simulator(config.sim, config.genome)
