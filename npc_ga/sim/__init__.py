"""The paper's 12-body biped NPC in DART: episodes, fitness, trajectories. Knows nothing of ROS."""

from npc_ga.sim.config import ACTUATIONS, SimConfig
from npc_ga.sim.episode import Simulator
from npc_ga.sim.model import BODY_NAMES
from npc_ga.sim.result import EndReason, EpisodeResult
from npc_ga.sim.trajectory import Trajectory

__all__ = ["ACTUATIONS", "BODY_NAMES", "EndReason", "EpisodeResult", "SimConfig", "Simulator", "Trajectory"]
