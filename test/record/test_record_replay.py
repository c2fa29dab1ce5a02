"""The replay node delivers every recorded message, in order, to a real subscriber."""

import argparse
import random
import threading
import time

import pytest

rclpy = pytest.importorskip("rclpy")


@pytest.fixture
def ros_env(monkeypatch):
    monkeypatch.setenv("ROS_DOMAIN_ID", str(random.randint(100, 200)))
    monkeypatch.setenv("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")


@pytest.mark.parametrize("fast", [True, False])
def test_replay_delivers_every_message_in_order(small_bag, ros_env, fast):
    from rclpy.context import Context
    from rclpy.executors import SingleThreadedExecutor

    from npc_ga.nodes.replay import add_replay_arguments, message_class, qos_profile, run_replay
    from npc_ga.record import BagReader
    from npc_ga.record.topics import TOPICS

    path, written = small_bag
    with BagReader(path) as r:
        expected = [(t, d) for t, _, _, d in r.messages()]
    sub_ctx = Context()
    rclpy.init(context=sub_ctx)
    got = []
    try:
        node = rclpy.create_node("replay_listener", context=sub_ctx)
        for topic in (t for t in TOPICS if t != "/npc_ga/workers"):
            node.create_subscription(
                message_class(TOPICS[topic].msgtype),
                topic,
                lambda data, topic=topic: got.append((topic, data)),
                qos_profile(topic),
                raw=True,
            )
        executor = SingleThreadedExecutor(context=sub_ctx)
        executor.add_node(node)
        stop = threading.Event()
        spinner = threading.Thread(target=lambda: [executor.spin_once(0.05) for _ in iter(stop.is_set, True)])
        spinner.start()
        pub_ctx = Context()
        rclpy.init(context=pub_ctx)
        try:
            args = add_replay_arguments(argparse.ArgumentParser()).parse_args(
                [str(path), "--wait-subscribers", "10"] + (["--fast"] if fast else ["--rate", "20"])
            )
            t0 = time.monotonic()
            assert run_replay(args, context=pub_ctx) == 0
            elapsed = time.monotonic() - t0
        finally:
            rclpy.shutdown(context=pub_ctx)
        deadline = time.monotonic() + 5
        while len(got) < len(expected) and time.monotonic() < deadline:
            time.sleep(0.05)
        stop.set()
        spinner.join()
    finally:
        rclpy.shutdown(context=sub_ctx)
    # one subscription per topic: order is guaranteed per topic, so compare per topic
    for topic in {t for t, _ in expected}:
        assert [d for t, d in got if t == topic] == [d for t, d in expected if t == topic]
    assert len(got) == len(expected)
    if not fast:  # the bag spans 4.5 s; at rate 20 that is ~0.23 s of pacing
        assert elapsed >= 4.5 / 20
