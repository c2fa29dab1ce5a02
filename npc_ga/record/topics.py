"""Topic names, message types and QoS of the live npc_ga system (shared with the nodes).

The QoS descriptions are plain data so that this module needs neither rclpy nor
rosbags; `rosbags_qos(topic)` turns one into the form a bag's metadata stores, and
the nodes build an rclpy QoSProfile from the same fields.
"""

from __future__ import annotations

from dataclasses import dataclass

PACKAGE = "npc_ga_msgs"


@dataclass(frozen=True)
class QosSpec:
    """QoS of one topic: the fields of an rclpy QoSProfile, as lower-case names."""

    reliability: str  # 'reliable' | 'best_effort'
    durability: str  # 'transient_local' | 'volatile'
    history: str  # 'keep_last' | 'keep_all'
    depth: int


@dataclass(frozen=True)
class TopicSpec:
    """One topic of the system: name, full message type, QoS, and whether a bag must hold it."""

    name: str
    msgtype: str
    qos: QosSpec
    required: bool = True


TOPIC_RUN = "/npc_ga/run"
TOPIC_GENOMES = "/npc_ga/genomes"
TOPIC_EVALUATIONS = "/npc_ga/evaluations"
TOPIC_GENERATIONS = "/npc_ga/generations"
TOPIC_WORKERS = "/npc_ga/workers"
TOPIC_AUDIT = "/npc_ga/audit"
TOPIC_PARENT_POOLS = "/npc_ga/parent_pools"
TOPIC_VALIDATION = "/npc_ga/validation"
# the robot simulated, as RViz and Foxglove read a robot (std_msgs/String of URDF text, latched)
TOPIC_ROBOT_DESCRIPTION = "/robot_description"

TYPE_RUN = f"{PACKAGE}/msg/RunDescription"
TYPE_GENOME = f"{PACKAGE}/msg/Genome"
TYPE_EVALUATION = f"{PACKAGE}/msg/Evaluation"
TYPE_SUMMARY = f"{PACKAGE}/msg/GenerationSummary"
TYPE_WORKER_STATUS = f"{PACKAGE}/msg/WorkerStatus"
TYPE_AUDIT_FINDING = f"{PACKAGE}/msg/AuditFinding"
TYPE_PARENT_POOL = f"{PACKAGE}/msg/ParentPool"
TYPE_VALIDATION = f"{PACKAGE}/msg/Validation"
TYPE_STRING = "std_msgs/msg/String"

QOS_LATCHED = QosSpec("reliable", "transient_local", "keep_last", 1)
QOS_DATA = QosSpec("reliable", "volatile", "keep_last", 1000)
# The run's record so far, kept for monitors that match late (a progress bar, `ros2 topic echo`)
QOS_HISTORY = QosSpec("reliable", "transient_local", "keep_last", 1000)
QOS_HEARTBEAT = QosSpec("best_effort", "volatile", "keep_last", 10)

TOPICS: dict[str, TopicSpec] = {
    t.name: t
    for t in (
        TopicSpec(TOPIC_RUN, TYPE_RUN, QOS_LATCHED),
        TopicSpec(TOPIC_GENOMES, TYPE_GENOME, QOS_DATA),
        TopicSpec(TOPIC_EVALUATIONS, TYPE_EVALUATION, QOS_DATA),
        TopicSpec(TOPIC_GENERATIONS, TYPE_SUMMARY, QOS_HISTORY),
        TopicSpec(TOPIC_WORKERS, TYPE_WORKER_STATUS, QOS_HEARTBEAT, required=False),
        # answers that the coordinator's audit found false (nodes/audit.py); bags of older runs have none
        TopicSpec(TOPIC_AUDIT, TYPE_AUDIT_FINDING, QOS_DATA, required=False),
        # what each generation was bred from, latched live (nodes/recipe_wire.py); in a bag of
        # coordinator.record_genomes: recipes, in place of the genomes of every bred generation
        TopicSpec(TOPIC_PARENT_POOLS, TYPE_PARENT_POOL, QOS_LATCHED, required=False),
        # a controller run's leaders on held-out episodes (nodes/validation.py); other runs have none
        TopicSpec(TOPIC_VALIDATION, TYPE_VALIDATION, QOS_HISTORY, required=False),
        # the robot's URDF once at the start of the run (bags of older runs have none)
        TopicSpec(TOPIC_ROBOT_DESCRIPTION, TYPE_STRING, QOS_LATCHED, required=False),
    )
}

MSG_NAMES = (
    "RunDescription",
    "Genome",
    "Evaluation",
    "GenerationSummary",
    "WorkerStatus",
    "AuditFinding",
    "ParentPool",
    "Validation",
)


def rosbags_qos(topic: str):
    """Return the QoS of `topic` as a list of one rosbags `Qos` (what a bag's metadata holds)."""
    from rosbags.interfaces import Qos, QosDurability, QosHistory, QosLiveliness, QosReliability, QosTime

    spec = TOPICS[topic].qos
    # rosbag2 of Jazzy writes an infinite duration as RMW_DURATION_INFINITE split like this
    infinite = QosTime(9223372036, 854775807)
    return [
        Qos(
            QosHistory[spec.history.upper()],
            spec.depth,
            QosReliability[spec.reliability.upper()],
            QosDurability[spec.durability.upper()],
            infinite,
            infinite,
            QosLiveliness.AUTOMATIC,
            infinite,
            False,
        )
    ]
