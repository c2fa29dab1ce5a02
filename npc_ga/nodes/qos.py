"""Topic names and QoS profiles of the live system, shared by every node."""

from rclpy.qos import (DurabilityPolicy, HistoryPolicy, QoSProfile,
                       ReliabilityPolicy)

from npc_ga.record.topics import (TOPIC_EVALUATIONS, TOPIC_GENERATIONS,  # noqa: F401
                                  TOPIC_GENOMES, TOPIC_RUN, TOPIC_WORKERS)

TOPIC_BEST = "/npc_ga/best"  # the best genome of each generation, for live watching

# Latched: a worker that starts late still receives the run it must simulate.
RUN_QOS = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.TRANSIENT_LOCAL, history=HistoryPolicy.KEEP_LAST)
# Reliable KEEP_LAST silently overwrites the oldest sample when a burst exceeds
# the depth (see notes): size it far above what is ever in flight.
RESULTS_QOS = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.VOLATILE, history=HistoryPolicy.KEEP_LAST)
GENOME_QOS = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE,
                        durability=DurabilityPolicy.VOLATILE, history=HistoryPolicy.KEEP_LAST)
STATUS_QOS = QoSProfile(depth=50, reliability=ReliabilityPolicy.RELIABLE,
                        durability=DurabilityPolicy.VOLATILE, history=HistoryPolicy.KEEP_LAST)
BEST_QOS = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.TRANSIENT_LOCAL, history=HistoryPolicy.KEEP_LAST)


def worker_genome_topic(worker: str) -> str:
    """Return the topic on which worker `worker` receives its genomes."""
    return f"/npc_ga/worker/{worker}/genomes"


def valid_worker_name(name: str) -> bool:
    """Return whether `name` can be part of a topic name (letters, digits, _)."""
    return bool(name) and name[0].isalpha() and all(c.isalnum() or c == "_" for c in name)
