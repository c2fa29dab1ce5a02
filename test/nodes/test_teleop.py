"""npc-ga teleop: keys on a terminal become Twist commands on /cmd_vel, 10 a second, within their ranges."""

import os
import pty
import subprocess
import sys
import time

import pytest
from geometry_msgs.msg import Twist
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node

from npc_ga.launcher import pick_domain_id
from npc_ga.nodes.teleop import QOS, Command, keys


def test_keys_of_terminal_input():
    assert keys(b"w\x1b[A s\x1b[Dq") == ["up", "up", "stop", "down", "left", "quit"]
    assert keys(b"W\x1b[C\x1b[Bxyz") == ["up", "right", "down"]


def test_the_command_stays_within_its_ranges():
    c = Command(0.4, 1.2, 0.6, 0.1)
    assert (c.speed, c.turn) == (0.4, 0.0)
    for key in ["up"] * 20 + ["left"] * 20:
        c.press(key)
    assert (c.speed, c.turn) == (1.2, 0.6)
    c.press("stop")
    assert (c.speed, c.turn) == (0.4, 0.0)
    for key in ["down"] * 3 + ["right"] * 9:
        c.press(key)
    assert (c.speed, c.turn) == (0.4, -0.6)


def test_a_terminal_drives_cmd_vel_at_ten_hertz(monkeypatch):
    """The real command in a pseudo terminal, heard by a subscriber over DDS; q ends it with 0."""
    import rclpy

    # the teleop process and the listener's context share a private domain of this machine
    monkeypatch.setenv("ROS_DOMAIN_ID", str(pick_domain_id()))
    monkeypatch.setenv("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    env = dict(os.environ)
    ctx = rclpy.Context()
    rclpy.init(context=ctx)
    node = Node("teleop_listener", context=ctx)
    heard = []
    node.create_subscription(Twist, "/cmd_vel", lambda m: heard.append((time.monotonic(), m)), QOS)
    ex = SingleThreadedExecutor(context=ctx)
    ex.add_node(node)
    leader, follower = pty.openpty()
    proc = subprocess.Popen(
        [sys.executable, "-m", "npc_ga.nodes.teleop"], stdin=follower, stdout=follower, stderr=follower, env=env
    )
    try:
        deadline = time.monotonic() + 60
        while not heard and time.monotonic() < deadline:
            ex.spin_once(timeout_sec=0.1)
        assert heard, "no Twist on /cmd_vel"
        assert (heard[-1][1].linear.x, heard[-1][1].angular.z) == pytest.approx((0.4, 0.0))
        os.write(leader, b"ww\x1b[D")  # faster twice, turn left once
        start = time.monotonic()
        while time.monotonic() - start < 2.0:
            ex.spin_once(timeout_sec=0.05)
        last = heard[-1][1]
        assert (last.linear.x, last.angular.z) == pytest.approx((0.6, 0.1))
        in_two_seconds = [t for t, _ in heard if t >= start]
        assert 14 <= len(in_two_seconds) <= 26  # 10 Hz, whether or not a key is pressed
        os.write(leader, b"q")
        assert proc.wait(timeout=30) == 0
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
        os.close(leader)
        os.close(follower)
        node.destroy_node()
        rclpy.try_shutdown(context=ctx)
