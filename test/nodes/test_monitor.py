"""The progress node hears a run's summaries even when it matches the coordinator late."""

import time

from rclpy.node import Node

from npc_ga.nodes.executor import make_executor
from npc_ga.nodes.monitor import ProgressNode
from npc_ga.nodes.qos import SUMMARY_QOS, TOPIC_GENERATIONS
from npc_ga_msgs.msg import GenerationSummary


def test_a_late_progress_node_hears_the_summaries_already_published_and_only_its_runs(context):
    coordinator = Node("summaries", context=context)
    pub = coordinator.create_publisher(GenerationSummary, TOPIC_GENERATIONS, SUMMARY_QOS)
    for run_id, generations in (("run_a", 5), ("run_b", 2)):
        for g in range(generations):
            pub.publish(GenerationSummary(run_id=run_id, generation=g, best_fitness=float(g)))
    # the progress node starts after every summary was sent, as one that discovers the coordinator late
    progress = ProgressNode("run_a", context=context)
    executor = make_executor(context)
    executor.add_node(coordinator)
    executor.add_node(progress)
    try:
        deadline = time.monotonic() + 10.0
        while len(progress.summaries) < 5 and time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.1)
        for _ in range(5):  # a summary of the other run would arrive by now
            executor.spin_once(timeout_sec=0.05)
        assert [(s.run_id, s.generation) for s in progress.summaries] == [("run_a", g) for g in range(5)]
    finally:
        executor.shutdown()
        progress.destroy_node()
        coordinator.destroy_node()
