"""Bytes that are no message, on the topics a worker reads typed: refused through its logger, never as
bare lines of the C layer, and the worker serves on."""

import os
import subprocess
import sys
import time

import rclpy
from rclpy.node import Node

from npc_ga.nodes.qos import RESULTS_QOS, RUN_QOS, TOPIC_GENERATIONS, TOPIC_RUN
from npc_ga_msgs.msg import GenerationSummary, RunDescription

from .runs import private_domain


def test_garbage_on_the_run_and_summary_topics_is_refused_by_the_workers_logger(tmp_path, monkeypatch):
    monkeypatch.setenv("ROS_DOMAIN_ID", str(private_domain()))
    monkeypatch.setenv("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    log = tmp_path / "w1.log"
    with open(log, "w") as out:
        worker = subprocess.Popen(
            [sys.executable, "-m", "npc_ga.nodes.worker", "--ros-args", "-p", "worker_name:=w1"],
            stdout=out,
            stderr=subprocess.STDOUT,
            env=dict(os.environ),
        )
    ctx = rclpy.Context()
    rclpy.init(context=ctx)
    node = Node("garbage", context=ctx)
    try:
        deadline = time.monotonic() + 60
        while "waiting for a run" not in log.read_text() and time.monotonic() < deadline:
            time.sleep(0.1)
        runs = node.create_publisher(RunDescription, TOPIC_RUN, RUN_QOS)
        summaries = node.create_publisher(GenerationSummary, TOPIC_GENERATIONS, RESULTS_QOS)
        while (runs.get_subscription_count() == 0 or summaries.get_subscription_count() == 0) and (
            time.monotonic() < deadline
        ):
            time.sleep(0.1)
        garbage = [b"\x00\x01\x00\x00" + b"\xff" * 12, b"\x00\x01\x00\x00" + os.urandom(64), b"\x00\x01"]
        for data in garbage:
            runs.publish(data)
            summaries.publish(data)
        while "rejected a GenerationSummary" not in log.read_text() and time.monotonic() < deadline:
            time.sleep(0.1)
        time.sleep(0.5)
        assert worker.poll() is None  # it serves on
    finally:
        node.destroy_node()
        rclpy.try_shutdown(context=ctx)
        worker.terminate()
        worker.wait(timeout=30)
    lines = log.read_text().splitlines()
    assert any("rejected a RunDescription that does not deserialize" in line for line in lines)
    assert any("rejected a GenerationSummary that does not deserialize" in line for line in lines)
    # every line is the node's logger's: [LEVEL] [time] [node]: ...
    assert all(line.startswith("[") for line in lines if line.strip()), lines
