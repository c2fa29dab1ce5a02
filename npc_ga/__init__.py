"""npc_ga: evolve walking for a physically simulated biped NPC with a GA over ROS 2."""

__version__ = "0.1.0"
