"""Recording of npc_ga runs as rosbag2 bags: writer, reader, repair, reports, genome export.

Depends on rosbags, numpy and matplotlib only (never rclpy).
`typestore` is the rosbags typestore with npc_ga_msgs registered (built on first use).
"""

from npc_ga.record.errors import BagError
from npc_ga.record.reader import BagReader, Generation
from npc_ga.record.repair import repair_bag
from npc_ga.record.writer import BagWriter

__all__ = ["BagError", "BagReader", "BagWriter", "Generation", "repair_bag", "typestore", "get_typestore"]


def get_typestore():
    """Return the rosbags typestore (ROS 2 Jazzy + npc_ga_msgs)."""
    from npc_ga.record.msgtypes import get_npc_typestore

    return get_npc_typestore()


def __getattr__(name):
    if name == "typestore":
        return get_typestore()
    raise AttributeError(f"module 'npc_ga.record' has no attribute {name!r}")
