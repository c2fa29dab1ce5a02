"""What one episode returns: the fitness, why it ended, and its timings; and E(b) of several."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from enum import StrEnum

import numpy as np

from npc_ga.errors import ConfigError
from npc_ga.sim.trajectory import Trajectory


class EndReason(StrEnum):
    """Why an episode ended."""

    FALL = "fall"  # torso, head or arms touch the ground, or the pelvis drops too low
    FLIGHT = "flight"  # the pelvis rises too high or no foot touches the ground for too long
    UNSTABLE = "unstable"  # the state is not finite or its velocity is huge: the physics broke
    MAX_LENGTH = "max_length"  # max_genes control steps were survived


@dataclass(frozen=True)
class EpisodeResult:
    """The outcome of one episode.

    Attributes:
        fitness: R = L * T (the paper's eq. 18), or L with sim.fitness 'distance'; 0 when
            the episode is 'unstable'.
        distance: L, forward (+x) displacement of the pelvis in metres, clamped at 0.
        steps: T, control steps survived (the step in which the ending was seen
            is not counted; for 'flight' the count stops at the last step on the ground).
        end_reason: why the episode ended.
        genes_appended: growth genes used after the genome ran out (the caller
            regenerates them with GeneSpec.growth_genes(growth_seed, genes_appended)).
        sim_time: simulated seconds (control steps simulated * control_dt).
        wall_time: wall-clock seconds of the episode.
        trajectory: the recorded poses if asked for, else None.
    """

    fitness: float
    distance: float
    steps: int
    end_reason: EndReason
    genes_appended: int
    sim_time: float
    wall_time: float
    trajectory: Trajectory | None = None


# Which ending an evaluation reports: the gravest of its episodes'.
_GRAVITY = {EndReason.UNSTABLE: 0, EndReason.FALL: 1, EndReason.FLIGHT: 2, EndReason.MAX_LENGTH: 3}


def expectation(results: Sequence[EpisodeResult]) -> EpisodeResult:
    """Return E(b) of a genome from its N episodes' results, given in episode order.

    fitness is their mean, distance the mean signed distance clamped at 0, steps
    the rounded mean, end_reason the gravest ending among them, sim_time and
    wall_time their sums. The coordinator combines episode tasks with this too,
    so where the episodes ran never changes the number.

    Raises:
        ConfigError: no results.
    """
    if len(results) == 0:
        raise ConfigError("episode results", 0, "at least one")
    return EpisodeResult(
        fitness=float(np.mean([r.fitness for r in results])),
        distance=max(0.0, float(np.mean([r.distance for r in results]))),
        steps=int(round(float(np.mean([r.steps for r in results])))),
        end_reason=min((r.end_reason for r in results), key=_GRAVITY.__getitem__),
        genes_appended=0,
        sim_time=float(sum(r.sim_time for r in results)),
        wall_time=float(sum(r.wall_time for r in results)),
    )
