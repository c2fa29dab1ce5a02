"""The play node: JointState, TF and markers of a known episode agree with the simulator's poses."""

import os
import subprocess
import sys
import time

import numpy as np
import pytest
from rclpy.executors import SingleThreadedExecutor
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState
from visualization_msgs.msg import Marker, MarkerArray

from npc_ga.nodes.play import TOPIC_JOINTS, TOPIC_MARKERS, TOPIC_TF, LiveNode, PlayNode, TFMessage
from npc_ga.watch.render import quaternion_matrices
from watch.helpers import GROWTH_SEED, private_domain, spin_until

QOS = QoSProfile(
    depth=1000,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.VOLATILE,
    history=HistoryPolicy.KEEP_LAST,
)


class Listener:
    """Collect what the play node publishes (a node in the same private context)."""

    def __init__(self, context):
        from rclpy.node import Node

        self.node = Node("watch_test_listener", context=context)
        self.joints, self.tf, self.markers = [], [], []
        self.node.create_subscription(JointState, TOPIC_JOINTS, self.joints.append, QOS)
        self.node.create_subscription(MarkerArray, TOPIC_MARKERS, self.markers.append, QOS)
        if TFMessage is not None:
            self.node.create_subscription(TFMessage, TOPIC_TF, self.tf.append, QOS)


def _ns(stamp) -> int:
    return stamp.sec * 1_000_000_000 + stamp.nanosec


def _quat_wxyz(q) -> np.ndarray:
    return np.array([q.w, q.x, q.y, q.z])


def world_poses(tfs: dict) -> dict:
    """Compose TF transforms {child: TransformStamped} up to the world frame: {frame: (position, rotation)}."""
    pose = {"world": (np.zeros(3), np.eye(3))}

    def world_pose(name):
        if name not in pose:
            tf = tfs[name]
            parent_pos, parent_rot = world_pose(tf.header.frame_id)
            tr = tf.transform.translation
            rot = quaternion_matrices(_quat_wxyz(tf.transform.rotation))
            pose[name] = (parent_pos + parent_rot @ [tr.x, tr.y, tr.z], parent_rot @ rot)
        return pose[name]

    for name in tfs:
        world_pose(name)
    return pose


def _play(context, trajectory, time_scale):
    listener = Listener(context)
    node = PlayNode(trajectory, time_scale=time_scale, wait_subscribers=5.0, context=context)
    ex = SingleThreadedExecutor(context=context)
    ex.add_node(node)
    ex.add_node(listener.node)
    start = time.monotonic()
    assert spin_until(ex, node.finished.done, 30.0)
    took = time.monotonic() - start
    n = trajectory.frames
    spin_until(
        ex,
        lambda: (
            len(listener.joints) >= n and len(listener.markers) >= n and (TFMessage is None or len(listener.tf) >= n)
        ),
        5.0,
    )
    node.destroy_node()
    listener.node.destroy_node()
    return listener, took


def test_joint_states_tf_and_markers_agree_with_the_simulator(ros_context, trajectory):
    t = trajectory
    got, _ = _play(ros_context, t, time_scale=10.0)
    assert len(got.joints) == len(got.markers) == t.frames
    stamps = [_ns(m.header.stamp) for m in got.joints]
    # stamps: start + episode time / time scale
    assert np.allclose(np.diff(stamps) / 1e9, np.diff(t.times) / 10.0, atol=1e-6)
    world_rot = quaternion_matrices(t.orientations)
    for f, js in enumerate(got.joints):
        assert list(js.name) == list(t.dof_names)
        assert np.array_equal(np.asarray(js.position), t.joint_positions[f])
    for f, arr in enumerate(got.markers):
        bodies = [m for m in arr.markers if m.ns == "npc_ga/bodies"]
        assert len(bodies) == len(t.box_body)
        assert {(m.ns, m.type) for m in arr.markers if m.ns == "npc_ga/ground"} == {
            ("npc_ga/ground", Marker.CUBE),
            ("npc_ga/ground", Marker.LINE_LIST),
        }
        assert all(_ns(m.header.stamp) == stamps[f] for m in arr.markers)
        for s, m in enumerate(bodies):
            b = t.box_body[s]
            centre = t.positions[f, b] + world_rot[f, b] @ t.box_offsets[s]
            p = m.pose.position
            assert np.allclose([p.x, p.y, p.z], centre, atol=1e-9)
            assert np.allclose(quaternion_matrices(_quat_wxyz(m.pose.orientation)), world_rot[f, b], atol=1e-9)
            assert np.allclose([m.scale.x, m.scale.y, m.scale.z], t.box_sizes[s])
    if TFMessage is None:
        pytest.skip("tf2_msgs not installed: TF not checked")
    assert len(got.tf) == t.frames
    for f, msg in enumerate(got.tf):
        tfs = {tf.child_frame_id: tf for tf in msg.transforms}
        assert set(tfs) == set(t.body_names)
        poses = world_poses(tfs)
        for b, name in enumerate(t.body_names):
            assert _ns(tfs[name].header.stamp) == stamps[f]
            pos, rot = poses[name]
            assert np.allclose(pos, t.positions[f, b], atol=1e-9), (f, name)
            assert np.allclose(rot, world_rot[f, b], atol=1e-9), (f, name)
        parents = {name: tfs[name].header.frame_id for name in t.body_names}
        assert parents["pelvis"] == "world" and parents["shin_l"] == "thigh_l"


def test_time_scale_changes_only_the_pace(ros_context, trajectory):
    t = trajectory
    duration = t.times[-1] - t.times[0]
    fast, took_fast = _play(ros_context, t, time_scale=4.0)
    assert duration / 4.0 * 0.9 < took_fast < duration / 4.0 + 1.5
    faster, took_faster = _play(ros_context, t, time_scale=16.0)
    # paced: never sooner than the scaled episode (a loaded machine can only make it later),
    # and stamped at the scaled pace
    assert took_faster > duration / 16.0 * 0.9
    for got, scale in ((fast, 4.0), (faster, 16.0)):
        stamps = [_ns(m.header.stamp) for m in got.joints]
        assert np.allclose(np.diff(stamps) / 1e9, np.diff(t.times) / scale, atol=1e-6)
    assert [list(m.position) for m in fast.joints] == [list(m.position) for m in faster.joints]
    assert len(fast.joints) == t.frames


def test_live_mode_plays_each_new_best(ros_context, simulator, run_config, genome):
    from rclpy.node import Node

    from npc_ga.nodes.qos import BEST_QOS, RUN_QOS, TOPIC_BEST, TOPIC_RUN
    from npc_ga_msgs.msg import Genome, RunDescription

    coord = Node("fake_coordinator", context=ros_context)
    run_pub = coord.create_publisher(RunDescription, TOPIC_RUN, RUN_QOS)
    best_pub = coord.create_publisher(Genome, TOPIC_BEST, BEST_QOS)
    # the best arrives first: the live node must wait for the (latched) run description
    best_pub.publish(
        Genome(
            run_id="liverun00001",
            generation=4,
            individual=2,
            gene_count=len(genome),
            body_count=12,
            growth_seed=GROWTH_SEED,
            forces=np.asarray(genome, np.float32).reshape(-1).tolist(),
        )
    )
    listener = Listener(ros_context)
    live = LiveNode(time_scale=20.0, context=ros_context)
    ex = SingleThreadedExecutor(context=ros_context)
    for n in (coord, listener.node, live):
        ex.add_node(n)
    spin_until(ex, lambda: False, 0.3)
    assert live.shown == []
    run_pub.publish(
        RunDescription(
            run_id="liverun00001", seed=run_config.seed, config_json=run_config.to_json(), body_count=12, gene_size=36
        )
    )
    want = simulator.evaluate(genome, growth_seed=GROWTH_SEED, record=True).trajectory
    # it loops (the live node does not wait for subscribers): check a whole later pass
    assert spin_until(ex, lambda: len(listener.joints) >= 3 * want.frames, 15.0)
    assert live.shown == [("liverun00001", 4, 2)]
    got = [np.asarray(m.position) for m in listener.joints]
    starts = [k for k, p in enumerate(got) if k and np.array_equal(p, want.joint_positions[0])]
    assert starts and starts[0] + want.frames <= len(got)
    one_pass = got[starts[0] : starts[0] + want.frames]
    assert all(np.array_equal(a, b) for a, b in zip(one_pass, want.joint_positions))
    for n in (coord, listener.node, live):
        n.destroy_node()


def test_cli_play_runs_to_the_end(genome_file, tmp_path):
    env = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    proc = subprocess.run(
        [
            sys.executable,
            "-m",
            "npc_ga.cli",
            "play",
            str(genome_file),
            "--time-scale",
            "20",
            "--domain-id",
            str(private_domain()),
        ],
        capture_output=True,
        text=True,
        timeout=60,
        env=env,
    )
    assert proc.returncode == 0, proc.stderr
    assert "reproduces the recorded evaluation exactly" in proc.stderr


def test_play_refuses_both_or_neither_source(tmp_path):
    from npc_ga.cli import main

    assert main(["play"]) == 2
    assert main(["play", "x.json", "--live"]) == 2


def test_a_robot_from_its_description_plays_as_rviz_draws_it(ros_context):
    """The G1's links on /tf compose to their simulated poses, under the names of the latched
    /robot_description's links: what RViz's RobotModel and Foxglove's 3D panel need."""
    import xml.etree.ElementTree as ET  # noqa: S405 (our own text)

    from std_msgs.msg import String

    from npc_ga.config import load_yaml
    from npc_ga.local import default_genes
    from npc_ga.sim.behaviour import BehaviourSimulator
    from npc_ga.sim.robot.model import description_text

    config = load_yaml("config/walk_g1.yaml")
    t = BehaviourSimulator(config).nominal(default_genes("biped")[:, 0], 0.2).trajectory
    text = description_text(config.model)
    latched = QoSProfile(
        depth=1,
        reliability=ReliabilityPolicy.RELIABLE,
        durability=DurabilityPolicy.TRANSIENT_LOCAL,
        history=HistoryPolicy.KEEP_LAST,
    )
    listener = Listener(ros_context)
    robots = []
    listener.node.create_subscription(String, "/robot_description", robots.append, latched)
    node = PlayNode(t, time_scale=10.0, wait_subscribers=5.0, context=ros_context, robot_description=text)
    ex = SingleThreadedExecutor(context=ros_context)
    ex.add_node(node)
    ex.add_node(listener.node)
    assert spin_until(ex, node.finished.done, 30.0)
    spin_until(ex, lambda: len(listener.tf) >= t.frames and robots, 5.0)
    node.destroy_node()
    listener.node.destroy_node()
    assert robots and robots[0].data == text
    links = {link.get("name") for link in ET.fromstring(text).findall("link")}  # noqa: S314 (our own text)
    world_rot = quaternion_matrices(t.orientations)
    assert len(listener.tf) == t.frames
    for f in (0, t.frames - 1):
        tfs = {tf.child_frame_id: tf for tf in listener.tf[f].transforms}
        assert set(tfs) == set(t.body_names) and set(tfs) <= links
        poses = world_poses(tfs)
        for b, name in enumerate(t.body_names):
            pos, rot = poses[name]
            assert np.allclose(pos, t.positions[f, b], atol=1e-9), (f, name)
            assert np.allclose(rot, world_rot[f, b], atol=1e-9), (f, name)
    assert tfs["left_knee_link"].header.frame_id == "left_hip_yaw_link"
