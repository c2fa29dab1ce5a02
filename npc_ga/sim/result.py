"""What one episode returns: the fitness, why it ended, and its timings."""

from __future__ import annotations

from dataclasses import dataclass
from enum import StrEnum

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
        fitness: R = L * T (the paper's eq. 18); 0 when the episode is 'unstable'.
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
