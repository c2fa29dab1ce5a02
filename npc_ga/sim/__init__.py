"""The paper's 12-body biped NPC in DART: episodes, fitness, trajectories. Knows nothing of ROS.

Only the simulator itself loads DART, on first use of `Simulator`: configs,
results and trajectories are read by processes that never simulate (the
coordinator, report, render), which must not pay for DART or depend on it.
"""

from npc_ga.sim.body import BODY_NAMES
from npc_ga.sim.config import ACTUATIONS, SimConfig
from npc_ga.sim.result import EndReason, EpisodeResult
from npc_ga.sim.trajectory import Trajectory

__all__ = ["ACTUATIONS", "BODY_NAMES", "EndReason", "EpisodeResult", "SimConfig", "Simulator", "Trajectory"]


def __getattr__(name: str):
    if name == "Simulator":
        from npc_ga.sim.episode import Simulator

        return Simulator
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
