"""Play node: re-simulate an individual and publish its walk for RViz, at real time x a time scale.

    play SOURCE [--best | --generation G [--individual I]] [--time-scale X] [--loop]
    play --live                     # the best of each generation of a running evolution

SOURCE is a bag, a genome file (npc-ga export) or a saved trajectory (.npz).
Once, latched (transient local, as robot_state_publisher does):

    /robot_description  std_msgs/String: the URDF of the robot simulated (the NPC's,
                      or the carried description of a robot from its own)

Per frame of the episode (one per 0.02 s control step) it publishes, all with
the same stamp:

    /joint_states     sensor_msgs/JointState: the 29 DoFs (the root's rotation
                      vector and translation first), in rad and m
    /tf               tf2_msgs/TFMessage: world -> pelvis, then parent -> child
                      for every other body (frames named as the bodies)
    /npc_ga/markers   visualization_msgs/MarkerArray: one CUBE per body box, in
                      the world frame, plus the ground and a 1 m grid

The time scale changes only the pace (2.0 plays twice as fast); the frames and
their contents are those of the simulated episode, every one published once
per pass, in order. Stamps are start + episode time / time scale.
"""

from __future__ import annotations

import argparse
import sys
import time

import numpy as np
from builtin_interfaces.msg import Time
from geometry_msgs.msg import Point, TransformStamped
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.task import Future
from sensor_msgs.msg import JointState
from std_msgs.msg import ColorRGBA, String
from visualization_msgs.msg import Marker, MarkerArray

from npc_ga.argtypes import positive_float
from npc_ga.nodes.lifecycle import run_node, run_script
from npc_ga.nodes.qos import BEST_QOS, RUN_QOS, TOPIC_BEST, TOPIC_ROBOT_DESCRIPTION, TOPIC_RUN
from npc_ga.watch.bvh import local_rotations
from npc_ga.watch.render import body_colour, quaternion_matrices
from npc_ga_msgs.msg import Genome, RunDescription

try:  # not in the ROS PyPI wheels: msg_defs/tf2_msgs builds it for the venv
    from tf2_msgs.msg import TFMessage
except ImportError:  # pragma: no cover - depends on the installation
    TFMessage = None

TOPIC_JOINTS = "/joint_states"
TOPIC_TF = "/tf"
TOPIC_MARKERS = "/npc_ga/markers"
STREAM_QOS = QoSProfile(
    depth=200,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.VOLATILE,
    history=HistoryPolicy.KEEP_LAST,
)
GROUND_HALF = 20.0  # m: the ground marker spans x, y in [-20, 20]


def _quats_xyzw(rot: np.ndarray) -> np.ndarray:
    from npc_ga.sim.trajectory import rotations_to_quaternions

    q = rotations_to_quaternions(rot)  # (..., 4) w, x, y, z
    return np.concatenate([q[..., 1:], q[..., :1]], axis=-1)


class PlayNode(Node):
    """Publish a trajectory frame by frame; `finished` completes after the last frame (never with loop).

    With no trajectory the node waits for `play()` (the live mode gives it one per generation).
    """

    def __init__(
        self,
        trajectory=None,
        *,
        time_scale: float = 1.0,
        loop: bool = False,
        frame_id: str = "world",
        wait_subscribers: float = 0.0,
        context=None,
        node_name: str = "npc_ga_play",
        robot_description: str | None = None,
    ):
        super().__init__(node_name, context=context)
        # latched, as robot_state_publisher does: RViz's RobotModel and Foxglove's 3D panel draw the
        # robot from it and the links' frames on /tf
        self.robot_pub = self.create_publisher(String, TOPIC_ROBOT_DESCRIPTION, RUN_QOS)
        if robot_description is not None:
            self.robot_pub.publish(String(data=robot_description))
        if not time_scale > 0:
            raise ValueError(f"time_scale={time_scale} is invalid: must be a number > 0")
        self.time_scale, self.loop, self.frame_id = float(time_scale), loop, frame_id
        self.joint_pub = self.create_publisher(JointState, TOPIC_JOINTS, STREAM_QOS)
        self.tf_pub = self.create_publisher(TFMessage, TOPIC_TF, STREAM_QOS) if TFMessage else None
        if TFMessage is None:
            self.get_logger().warning("tf2_msgs is not installed: no TF on /tf (pip install ./msg_defs/tf2_msgs)")
        self.marker_pub = self.create_publisher(MarkerArray, TOPIC_MARKERS, STREAM_QOS)
        self.published = 0  # frames published, over all passes
        self.passes = 0  # completed passes over the trajectory
        self.finished = Future()
        self._wait_until = time.monotonic() + wait_subscribers
        self._traj = None
        self._timer = None
        if trajectory is not None:
            self.play(trajectory)

    # -- set up ---------------------------------------------------------------
    def play(self, trajectory, loop: bool | None = None) -> None:
        """Start publishing `trajectory` from its first frame (replacing what was playing)."""
        if loop is not None:
            self.loop = loop
        t = trajectory
        world = quaternion_matrices(t.orientations)  # (F, 12, 3, 3)
        self._traj = t
        self._world_quat = _quats_xyzw(world)
        self._local_quat = _quats_xyzw(local_rotations(t, from_standing=False))  # TF: each link's own frame
        # translation of each body in its parent's frame, the root's in the world
        local_pos = t.positions.copy()
        for i, p in enumerate(t.parents):
            if p >= 0:
                local_pos[:, i] = np.einsum("fji,fj->fi", world[:, p], t.positions[:, i] - t.positions[:, p])
        self._local_pos = local_pos
        self._box_pos = t.positions[:, t.box_body] + np.einsum("fsij,sj->fsi", world[:, t.box_body], t.box_offsets)
        self._box_quat = self._world_quat[:, t.box_body]
        self._static = self._ground_markers()
        self._next_frame = 0
        self._t0 = None
        if self._timer is None:
            dt = float(t.times[1] - t.times[0]) if t.frames > 1 else 0.02
            self._timer = self.create_timer(max(0.002, dt / self.time_scale / 2), self._tick)

    def _ready(self) -> bool:
        if time.monotonic() >= self._wait_until:
            return True
        pubs = [self.joint_pub, self.marker_pub] + ([self.tf_pub] if self.tf_pub else [])
        return all(p.get_subscription_count() > 0 for p in pubs)

    # -- publishing -----------------------------------------------------------
    def _tick(self) -> None:
        t = self._traj
        if t is None or (self._t0 is None and not self._ready()):
            return
        if self._t0 is None:
            self._t0 = time.monotonic()
            self._t0_ros = self.get_clock().now().nanoseconds
        elapsed = (time.monotonic() - self._t0) * self.time_scale  # episode seconds due
        while self._next_frame < t.frames and t.times[self._next_frame] - t.times[0] <= elapsed:
            self._publish(self._next_frame)
            self._next_frame += 1
        if self._next_frame >= t.frames:
            dt = float(t.times[1] - t.times[0]) if t.frames > 1 else 0.02
            if elapsed < t.times[-1] - t.times[0] + dt:
                return  # show the last frame for one frame period
            self.passes += 1
            if self.loop:
                self._next_frame, self._t0 = 0, None
            elif not self.finished.done():
                self._traj = None
                self.finished.set_result(self.published)

    def stamp_of(self, frame: int) -> Time:
        """Return the stamp of `frame` in the current pass: start + episode time / time scale."""
        t = self._traj
        ns = self._t0_ros + int(round((t.times[frame] - t.times[0]) / self.time_scale * 1e9))
        return Time(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)

    def _publish(self, i: int) -> None:
        t = self._traj
        stamp = self.stamp_of(i)
        js = JointState()
        js.header.stamp = stamp
        js.header.frame_id = self.frame_id
        js.name = list(t.dof_names)
        js.position = [float(v) for v in t.joint_positions[i]]
        self.joint_pub.publish(js)
        if self.tf_pub is not None:
            msg = TFMessage()
            for b, name in enumerate(t.body_names):
                tf = TransformStamped()
                tf.header.stamp = stamp
                tf.header.frame_id = self.frame_id if t.parents[b] < 0 else str(t.body_names[t.parents[b]])
                tf.child_frame_id = str(name)
                x, y, z = (float(v) for v in self._local_pos[i, b])
                tf.transform.translation.x, tf.transform.translation.y, tf.transform.translation.z = x, y, z
                q = tf.transform.rotation
                q.x, q.y, q.z, q.w = (float(v) for v in self._local_quat[i, b])
                msg.transforms.append(tf)
            self.tf_pub.publish(msg)
        arr = MarkerArray()
        for s in range(len(t.box_body)):
            m = Marker()
            m.header.stamp = stamp
            m.header.frame_id = self.frame_id
            m.ns, m.id, m.type, m.action = "npc_ga/bodies", s, Marker.CUBE, Marker.ADD
            p = m.pose.position
            p.x, p.y, p.z = (float(v) for v in self._box_pos[i, s])
            o = m.pose.orientation
            o.x, o.y, o.z, o.w = (float(v) for v in self._box_quat[i, s])
            m.scale.x, m.scale.y, m.scale.z = (float(v) for v in t.box_sizes[s])
            r, g, b = body_colour(str(t.body_names[t.box_body[s]]))
            m.color = ColorRGBA(r=r / 255, g=g / 255, b=b / 255, a=1.0)
            arr.markers.append(m)
        for m in self._static:
            m.header.stamp = stamp
            arr.markers.append(m)
        self.marker_pub.publish(arr)
        self.published += 1

    def _ground_markers(self) -> list:
        ground = Marker()
        ground.header.frame_id = self.frame_id
        ground.ns, ground.id, ground.type, ground.action = "npc_ga/ground", 0, Marker.CUBE, Marker.ADD
        ground.pose.position.z = -0.005  # top face at z = 0, as in the simulator
        ground.pose.orientation.w = 1.0
        ground.scale.x = ground.scale.y = 2 * GROUND_HALF
        ground.scale.z = 0.01
        ground.color = ColorRGBA(r=0.77, g=0.75, b=0.67, a=1.0)
        grid = Marker()
        grid.header.frame_id = self.frame_id
        grid.ns, grid.id, grid.type, grid.action = "npc_ga/ground", 1, Marker.LINE_LIST, Marker.ADD
        grid.pose.orientation.w = 1.0
        grid.scale.x = 0.01
        grid.color = ColorRGBA(r=0.45, g=0.43, b=0.37, a=1.0)
        for k in range(-int(GROUND_HALF), int(GROUND_HALF) + 1):
            h = GROUND_HALF
            grid.points += [
                Point(x=float(k), y=-h, z=0.001),
                Point(x=float(k), y=h, z=0.001),
                Point(x=-h, y=float(k), z=0.001),
                Point(x=h, y=float(k), z=0.001),
            ]
        return [ground, grid]


class LiveNode(PlayNode):
    """Follow a running evolution: re-simulate each new best genome (/npc_ga/best) and play it in a loop."""

    def __init__(self, *, time_scale: float = 1.0, frame_id: str = "world", context=None):
        super().__init__(None, time_scale=time_scale, loop=True, frame_id=frame_id, context=context)
        self.runs: dict[str, str] = {}  # run id -> config JSON
        self._sims: dict[str, object] = {}
        self._pending = None
        self.shown: list[tuple[str, int, int]] = []  # (run id, generation, individual) played
        self.create_subscription(RunDescription, TOPIC_RUN, self._on_run, RUN_QOS)
        self.create_subscription(Genome, TOPIC_BEST, self._on_best, BEST_QOS)

    def _on_run(self, msg) -> None:
        self.runs[msg.run_id] = msg.config_json
        if self._pending is not None and self._pending.run_id == msg.run_id:
            pending, self._pending = self._pending, None
            self._on_best(pending)

    def _on_best(self, msg) -> None:
        from npc_ga.watch.resimulate import Individual, config_from_json, resimulate

        key = (msg.run_id, int(msg.generation), int(msg.individual))
        if self.shown and self.shown[-1] == key:
            return
        if msg.run_id not in self.runs:
            self._pending = msg  # the run description is latched too: it will come
            return
        config = config_from_json(self.runs[msg.run_id], TOPIC_RUN)
        # body_count 0: a controller genome, one parameter per gene
        genes = np.asarray(msg.forces, dtype=np.float32).reshape(int(msg.gene_count), int(msg.body_count) * 3 or 1)
        ind = Individual(
            genes=genes,
            growth_seed=int(msg.growth_seed),
            config=config,
            run_id=msg.run_id,
            generation=int(msg.generation),
            individual=int(msg.individual),
            recorded=None,
            source=f"{TOPIC_BEST}",
        )
        sim = self._sims.get(msg.run_id)
        if sim is None:
            from npc_ga.sim.behaviour import make_simulator

            sim = self._sims[msg.run_id] = make_simulator(config)
        replay = resimulate(ind, sim)
        r = replay.result
        self.get_logger().info(
            f"generation {msg.generation}: best individual {msg.individual}, "
            f"fitness {r.fitness:.3f}, {r.steps} steps, {r.end_reason.value}"
        )
        self.shown.append(key)
        self.play(replay.trajectory)


def add_play_arguments(parser: argparse.ArgumentParser) -> argparse.ArgumentParser:
    """Add the play options to `parser` (shared by `play` and `npc-ga play`)."""
    parser.add_argument("source", nargs="?", help="bag, genome file (.json) or trajectory (.npz)")
    parser.add_argument("--best", action="store_true", help="the best individual (of --generation, or the run)")
    parser.add_argument("--generation", type=int, help="generation of the individual (bag only)")
    parser.add_argument("--individual", type=int, help="index of the individual in --generation (bag only)")
    parser.add_argument(
        "--time-scale",
        type=positive_float,
        default=1.0,
        help="pace: 1.0 real time, 2.0 twice as fast (changes nothing else)",
    )
    parser.add_argument("--loop", action="store_true", help="start over at the end, until interrupted")
    parser.add_argument("--frame-id", default="world", help="fixed frame of TF and markers (default world)")
    parser.add_argument(
        "--wait-subscribers",
        type=float,
        default=0.0,
        metavar="S",
        help="wait up to S seconds for a subscriber on every topic before starting",
    )
    parser.add_argument(
        "--live", action="store_true", help="follow a running evolution: play each generation's best (/npc_ga/best)"
    )
    return parser


def run_play(args, context=None, prog: str = "play") -> int:
    """Play as described by parsed `args` (see add_play_arguments); return an exit code.

    `prog` starts every line it prints: 'play' under ros2 run, 'npc-ga play' from the npc-ga command.
    """
    from npc_ga.errors import ConfigError
    from npc_ga.watch.resimulate import load_trajectory

    if args.live == bool(args.source):
        print(f"{prog}: give a SOURCE (bag, genome file or .npz) or --live, not both", file=sys.stderr)
        return 2
    trajectory = None
    if not args.live:
        try:
            trajectory, replay = load_trajectory(args.source, args.generation, args.individual, args.best)
        except (ConfigError, ValueError, OSError) as exc:
            print(f"{prog}: {exc}", file=sys.stderr)
            return 2
        if replay is not None:
            print(f"{prog}: {replay.individual.source}: {replay.check.describe()}", file=sys.stderr)
    robot = None
    if trajectory is not None:
        from npc_ga.sim.robot.model import ModelConfig, description_text

        # a re-simulated individual's own model; a saved trajectory of the NPC, the NPC's
        if replay is not None:
            robot = description_text(replay.individual.config.model)
        elif tuple(trajectory.body_names)[:1] == ("pelvis",) and "foot_l" in trajectory.body_names:
            robot = description_text(ModelConfig())

    def build(context):
        if args.live:
            return LiveNode(time_scale=args.time_scale, frame_id=args.frame_id, context=context)
        return PlayNode(
            trajectory,
            time_scale=args.time_scale,
            loop=args.loop,
            frame_id=args.frame_id,
            wait_subscribers=args.wait_subscribers,
            context=context,
            robot_description=robot,
        )

    # The linger lets reliable DDS deliver the last samples.
    return run_node(build, prog, context=context, linger=0.3)


def main(args=None) -> int:
    """Console script `play` (`ros2 run npc_ga play ...`)."""
    return run_script("play", __doc__.splitlines()[0], add_play_arguments, run_play, args)


if __name__ == "__main__":
    sys.exit(main())
