"""Watch a live run without ros2cli: progress, the graph, and readable topic echo."""

from __future__ import annotations

import math
import sys
import time

import rclpy
from rclpy.node import Node

from npc_ga.nodes.executor import make_executor
from npc_ga.nodes.qos import (
    BEST_QOS,
    RESULTS_QOS,
    RUN_QOS,
    STATUS_QOS,
    SUMMARY_QOS,
    TOPIC_BEST,
    TOPIC_EVALUATION_BATCHES,
    TOPIC_GENERATIONS,
    TOPIC_RUN,
    TOPIC_WORKERS,
)
from npc_ga_msgs.msg import EvaluationBatch, GenerationSummary, Genome, RunDescription, WorkerStatus

ECHO_TYPES = {
    TOPIC_RUN: (RunDescription, RUN_QOS),
    TOPIC_GENERATIONS: (GenerationSummary, SUMMARY_QOS),
    TOPIC_EVALUATION_BATCHES: (EvaluationBatch, RESULTS_QOS),
    TOPIC_WORKERS: (WorkerStatus, STATUS_QOS),
    TOPIC_BEST: (Genome, BEST_QOS),
}


class ProgressNode(Node):
    """Follows the generation summaries and worker heartbeats of one run.

    Summaries are latched with their history, so a node that matches the
    coordinator late still hears the generations already done. Other runs of the
    domain are ignored.
    """

    def __init__(self, run_id: str, context=None):
        super().__init__("npc_ga_progress", context=context)
        self.run_id = run_id
        self.summaries: list = []
        self.workers: dict = {}  # name -> last heartbeat time
        self.create_subscription(GenerationSummary, TOPIC_GENERATIONS, self._on_summary, SUMMARY_QOS)
        self.create_subscription(WorkerStatus, TOPIC_WORKERS, self._on_status, STATUS_QOS)

    def _on_summary(self, msg: GenerationSummary) -> None:
        if msg.run_id == self.run_id:
            self.summaries.append(msg)

    def _on_status(self, msg: WorkerStatus) -> None:
        if msg.run_id == self.run_id:
            self.workers[msg.name] = time.monotonic()

    def workers_alive(self, timeout: float = 3.0) -> int:
        """Return how many workers sent a heartbeat within `timeout` seconds."""
        now = time.monotonic()
        return sum(1 for t in self.workers.values() if now - t <= timeout)


def progress_line(
    summary, total_generations: int, workers_alive: int, run_best: float | None = None, width: int = 24
) -> str:
    """Return one progress-bar line for the latest generation summary.

    Generations are numbered from 0, as in the summaries, the bag and the report;
    the bar counts how many of `total_generations` are done. Both the
    generation's best and the run's best so far are shown: the paper's GA keeps
    no elite, so the two differ.
    """
    done = summary.generation + 1
    frac = min(1.0, done / total_generations) if total_generations else 0.0
    bar = "#" * int(frac * width) + "." * (width - int(frac * width))
    of = f"/{total_generations}" if total_generations else ""
    best = summary.best_fitness if run_best is None else max(run_best, summary.best_fitness)
    return (
        f"gen {summary.generation} [{bar}] {done}{of} done, best {summary.best_fitness:.3f} "
        f"(run {best:.3f}) mean {summary.mean_fitness:.3f} evals/s {summary.evaluations_per_s:.1f} "
        f"workers {workers_alive}"
    )


def message_to_dict(msg) -> dict:
    """Return a ROS message as a dict of its fields (nested messages as dicts)."""
    out = {}
    for name in msg.get_fields_and_field_types():
        value = getattr(msg, name)
        if hasattr(value, "get_fields_and_field_types"):
            value = message_to_dict(value)
        elif not isinstance(value, (str, bytes, int, float, bool)):
            value = [message_to_dict(v) if hasattr(v, "get_fields_and_field_types") else v for v in value]
        out[name] = value
    return out


def format_message(msg) -> str:
    """Return a message as readable `field: value` lines; long arrays are summarised."""
    return format_message_dict(message_to_dict(msg))


def format_message_dict(fields: dict) -> str:
    """Return `field: value` lines of a message dict (nested messages indented)."""
    lines = []
    for name, value in fields.items():
        if isinstance(value, list) and value and isinstance(value[0], dict):
            value = "\n" + "\n".join("  - " + format_message_dict(v).replace("\n", "\n    ") for v in value)
        elif isinstance(value, (list, tuple)) and len(value) > 8:
            vals = [float(v) for v in value]
            finite = [v for v in vals if math.isfinite(v)]
            head = ", ".join(f"{v:g}" for v in vals[:6])
            lo = min(finite) if finite else float("nan")
            hi = max(finite) if finite else float("nan")
            value = f"[{head}, ...] ({len(vals)} values, min {lo:g}, max {hi:g})"
        elif isinstance(value, str) and len(value) > 200:
            value = value[:200] + f"... ({len(value)} chars)"
        lines.append(f"{name}: {value}")
    return "\n".join(lines)


def echo(topic: str, count: int, timeout: float, out=sys.stdout) -> int:
    """Print `count` messages of `topic` (0 = until Ctrl-C); return how many arrived."""
    if topic not in ECHO_TYPES:
        raise ValueError(f"topic {topic!r} is not an npc_ga topic: one of {sorted(ECHO_TYPES)}")
    msg_type, qos = ECHO_TYPES[topic]
    node = rclpy.create_node("npc_ga_echo")
    seen = []

    def on_msg(msg):
        seen.append(msg)
        print(format_message(msg), file=out)
        print("---", file=out, flush=True)

    node.create_subscription(msg_type, topic, on_msg, qos)
    deadline = time.monotonic() + timeout if timeout > 0 else math.inf
    # The nodes' executor, as `npc-ga evolve` spins: echo runs until Ctrl-C, and
    # rclpy's Python executor hit by it halfway through building a Task prints an
    # ignored-exception traceback at exit.
    executor = make_executor(node.context)
    executor.add_node(node)
    try:
        while (count == 0 or len(seen) < count) and time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.1)
    finally:
        executor.remove_node(node)
        node.destroy_node()
    return len(seen)


def graph(wait: float = 2.0) -> tuple[list, list]:
    """Return (nodes, topics) seen in the domain after `wait` seconds of discovery."""
    node = rclpy.create_node("npc_ga_graph")

    def others():
        return sorted(
            f"{ns.rstrip('/')}/{name}" for name, ns in node.get_node_names_and_namespaces() if name != "npc_ga_graph"
        )

    executor = make_executor(node.context)
    executor.add_node(node)
    try:
        start = time.monotonic()
        # Node names arrive by their own discovery messages, sometimes seconds after
        # the topics: an empty graph gets up to twice the wait again.
        while time.monotonic() - start < wait or (not others() and time.monotonic() - start < 3 * wait):
            executor.spin_once(timeout_sec=0.1)
        nodes = others()
        topics = sorted((name, ",".join(types)) for name, types in node.get_topic_names_and_types())
    finally:
        executor.remove_node(node)
        node.destroy_node()
    return nodes, topics
