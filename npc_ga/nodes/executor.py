"""The executor the coordinator and the workers spin: rclpy's events executor where it exists.

rclpy's SingleThreadedExecutor rebuilds its wait set in Python at every wake-up;
in the coordinator, which wakes for every batch of answers, every heartbeat and
every tick, that was a third of its CPU (py-spy over bench/distributed_throughput.py),
taken from the workers on the same cores. The events executor (C++, in rclpy
since 7.1.4 for Jazzy, still under `rclpy.experimental`) dispatches callbacks
from middleware events instead.
"""

from __future__ import annotations

import os

from rclpy.executors import SingleThreadedExecutor

from npc_ga.errors import ConfigError

# Set to "single" to spin with rclpy's SingleThreadedExecutor (for comparison or a workaround).
EXECUTOR_ENV = "NPC_GA_EXECUTOR"


def make_executor(context):
    """Return an executor for `context`: the events executor, unless unavailable or NPC_GA_EXECUTOR=single.

    Raises:
        ConfigError: NPC_GA_EXECUTOR is neither 'events' nor 'single'.
    """
    choice = os.environ.get(EXECUTOR_ENV, "events")
    if choice not in ("events", "single"):
        raise ConfigError(EXECUTOR_ENV, choice, "'events' or 'single'")
    if choice == "events":
        try:
            from rclpy.experimental import EventsExecutor
        except ImportError:  # an rclpy older than 7.1.4
            pass
        else:
            return EventsExecutor(context=context)
    return SingleThreadedExecutor(context=context)
