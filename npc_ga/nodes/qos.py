"""Topic names and QoS profiles of the live system, shared by every node.

The QoS of each topic is defined once, as plain data in npc_ga.record.topics (a
bag's metadata offers the same profiles); this module turns it into rclpy's.
"""

import re

from rclpy.event_handler import PublisherEventCallbacks, SubscriptionEventCallbacks
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from npc_ga.record.topics import (  # noqa: F401
    TOPIC_AUDIT,
    TOPIC_EVALUATIONS,
    TOPIC_GENERATIONS,
    TOPIC_GENOMES,
    TOPIC_PARENT_POOLS,
    TOPIC_ROBOT_DESCRIPTION,
    TOPIC_RUN,
    TOPIC_VALIDATION,
    TOPIC_WORKERS,
    TOPICS,
    QosSpec,
)

TOPIC_BEST = "/npc_ga/best"  # the best genome of each generation, for live watching
# Workers answer in batches (EvaluationBatch); a bag holds each evaluation on its
# own on TOPIC_EVALUATIONS, as it holds each genome on TOPIC_GENOMES.
TOPIC_EVALUATION_BATCHES = "/npc_ga/evaluation_batches"
# Runs with coordinator.genomes_on_wire: recipes (nodes/recipe_wire.py): each
# generation's parents, latched for workers that join late; a worker's requests
# for parents in full; and per worker, its recipes and the parents it asked for.
TOPIC_POOL_REQUESTS = "/npc_ga/pool_requests"


def profile(spec: QosSpec) -> QoSProfile:
    """Return the rclpy QoSProfile of a QoS description."""
    return QoSProfile(
        depth=spec.depth,
        reliability=ReliabilityPolicy[spec.reliability.upper()],
        durability=DurabilityPolicy[spec.durability.upper()],
        history=HistoryPolicy[spec.history.upper()],
    )


# Latched: a worker that starts late still receives the run it must simulate.
RUN_QOS = profile(TOPICS[TOPIC_RUN].qos)
# Reliable KEEP_LAST silently overwrites the oldest sample when a burst exceeds
# the depth (see notes): the depth is far above what is ever in flight.
RESULTS_QOS = profile(TOPICS[TOPIC_EVALUATIONS].qos)
# Latched with its history: a monitor that matches late still hears every summary
SUMMARY_QOS = profile(TOPICS[TOPIC_GENERATIONS].qos)
GENOME_QOS = profile(TOPICS[TOPIC_GENOMES].qos)
STATUS_QOS = profile(TOPICS[TOPIC_WORKERS].qos)
BEST_QOS = RUN_QOS
POOL_QOS = RUN_QOS  # the newest generation's parents, kept for a worker that joins late
REQUEST_QOS = QoSProfile(
    depth=100,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.VOLATILE,
    history=HistoryPolicy.KEEP_LAST,
)


# rclpy adds every event handler of every endpoint to the wait set at each spin
# (measured: ~0.35 ms of executor work per callback in the coordinator). The
# genome and evaluation endpoints fire a thousand times a generation, so they go
# without the default QoS-incompatibility handlers; the low-rate topics keep them.
HOT_PUBLISHER = PublisherEventCallbacks(use_default_callbacks=False)
HOT_SUBSCRIPTION = SubscriptionEventCallbacks(use_default_callbacks=False)


def worker_genome_topic(worker: str) -> str:
    """Return the topic on which worker `worker` receives its genomes."""
    return f"/npc_ga/worker/{worker}/genomes"


def worker_recipe_topic(worker: str) -> str:
    """Return the topic on which worker `worker` receives its genomes as recipes."""
    return f"/npc_ga/worker/{worker}/recipes"


def worker_pool_topic(worker: str) -> str:
    """Return the topic on which worker `worker` receives the parents in full that it asked for."""
    return f"/npc_ga/worker/{worker}/parent_pools"


# ROS topic tokens: no leading digit, no repeated or trailing underscore
_WORKER_NAME = re.compile(r"[A-Za-z][A-Za-z0-9]*(?:_[A-Za-z0-9]+)*")
MAX_WORKER_NAME = 64  # the name is a token of the worker's topic, whose whole name ROS limits


def valid_worker_name(name: str) -> bool:
    """Return whether `name` can be a token of a topic name: ASCII letters, digits and single '_', a letter first."""
    return isinstance(name, str) and len(name) <= MAX_WORKER_NAME and _WORKER_NAME.fullmatch(name) is not None
