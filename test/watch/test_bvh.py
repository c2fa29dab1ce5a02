"""BVH export: the hierarchy parses, the counts are right, angles and positions round-trip."""

import numpy as np
import pytest

from npc_ga.errors import ConfigError
from npc_ga.watch.bvh import (
    ORDERS,
    _axes,
    _joint_points,
    euler_to_matrix,
    local_rotations,
    matrix_to_euler,
    parse_bvh,
    write_bvh,
)
from npc_ga.watch.render import quaternion_matrices


@pytest.fixture(params=["y", "z"])
def up(request):
    return request.param


def test_hierarchy_channels_and_frames(trajectory, tmp_path, up):
    info = write_bvh(trajectory, tmp_path / "w.bvh", up=up)
    bvh = parse_bvh(tmp_path / "w.bvh")
    names = [j.name for j in bvh.joints]
    assert sorted(names) == sorted(trajectory.body_names) and names[0] == "pelvis"
    assert bvh.joints[0].parent == -1
    for j in bvh.joints[1:]:
        parent = trajectory.parents[list(trajectory.body_names).index(j.name)]
        assert names[j.parent] == trajectory.body_names[parent]
    order = ORDERS[up]
    assert bvh.joints[0].channels == ["Xposition", "Yposition", "Zposition"] + [f"{c}rotation" for c in order]
    assert all(j.channels == [f"{c}rotation" for c in order] for j in bvh.joints[1:])
    assert bvh.channel_count == 6 + 3 * 11 == info["channels"] == 39
    assert bvh.motion.shape == (trajectory.frames, 39) == (info["frames"], 39)
    assert bvh.frame_time == pytest.approx(0.02)
    ends = {j.name for j in bvh.joints if j.end_site is not None}
    assert ends == {"forearm_l", "forearm_r", "foot_l", "foot_r"}
    assert np.allclose(bvh.motion[0, 3:], 0.0, atol=1e-6)  # frame 0 is the rest (standing) pose


def test_joint_angles_round_trip(trajectory, tmp_path, up):
    write_bvh(trajectory, tmp_path / "w.bvh", up=up)
    bvh = parse_bvh(tmp_path / "w.bvh")
    axes = _axes(up)
    want = axes @ local_rotations(trajectory) @ axes.T
    for b, name in enumerate(trajectory.body_names):
        got = bvh.local_rotations(name)
        assert np.abs(got - want[:, b]).max() < 1e-5, name
    # a hinge's BVH flexion angle is DART's joint angle
    for body, dof in (("shin_l", "knee_l_flex"), ("forearm_r", "elbow_r_flex")):
        col = bvh.channel_slice(body).start + ORDERS[up].index("X" if up == "y" else "Y")
        k = trajectory.dof_names.index(dof)
        assert np.abs(bvh.motion[:, col] - np.degrees(trajectory.joint_positions[:, k])).max() < 1e-5


def test_forward_kinematics_reproduces_the_simulated_joints(trajectory, tmp_path, up):
    write_bvh(trajectory, tmp_path / "w.bvh", up=up, scale=100.0)
    bvh = parse_bvh(tmp_path / "w.bvh")
    rest = _joint_points(trajectory)  # standing pose, world
    rot = quaternion_matrices(trajectory.orientations)
    # each joint point moves rigidly with its body
    sim = trajectory.positions + np.einsum("fbij,bj->fbi", rot, rest - trajectory.positions[0])
    order = [list(trajectory.body_names).index(j.name) for j in bvh.joints]
    want = sim[:, order] @ _axes(up).T * 100.0
    assert np.abs(bvh.world_positions() - want).max() < 1e-3  # cm: 6 decimals written


@pytest.mark.parametrize("order", ["XYZ", "XZY", "YXZ", "YZX", "ZXY", "ZYX"])
def test_euler_round_trip(order, rng):
    angles = rng.uniform([-179, -89, -179], [179, 89, 179], size=(200, 3))
    assert np.abs(matrix_to_euler(euler_to_matrix(angles, order), order) - angles).max() < 1e-9


def test_bad_options_and_existing_files(trajectory, tmp_path):
    with pytest.raises(ConfigError, match="up"):
        write_bvh(trajectory, tmp_path / "a.bvh", up="x")
    with pytest.raises(ConfigError, match="scale"):
        write_bvh(trajectory, tmp_path / "a.bvh", scale=0)
    (tmp_path / "b.bvh").write_text("keep")
    with pytest.raises(FileExistsError):
        write_bvh(trajectory, tmp_path / "b.bvh")
    (tmp_path / "c.bvh").write_text(
        "HIERARCHY ROOT p { OFFSET 0 0 0 CHANNELS 1 Xposition } MOTION Frames: 2 Frame Time: 0.1 1"
    )
    with pytest.raises(ConfigError, match="2 frames x 1 channels"):
        parse_bvh(tmp_path / "c.bvh")


def _stepping(times, left_down):
    """A constructed trajectory: the left foot lifted where left_down is False, the pelvis walking at 1 m/s."""
    from npc_ga.sim.body import BODY_NAMES, PARENTS, box_table
    from npc_ga.sim.trajectory import Trajectory

    frames = len(times)
    box_body, box_sizes, box_offsets = box_table()
    positions = np.zeros((frames, len(BODY_NAMES), 3))
    positions[:, :, 2] = 0.5
    foot_l = BODY_NAMES.index("foot_l")
    positions[:, foot_l, 2] = np.where(left_down, 0.03, 0.2)  # the foot box is 0.06 high: down at its centre 0.03
    positions[:, BODY_NAMES.index("foot_r"), 2] = 0.03
    positions[:, :, 0] += np.asarray(times)[:, None]
    joints = np.zeros((frames, 29))
    joints[:, 3] = times
    joints[:, 6:] = np.sin(2 * np.pi * np.asarray(times))[:, None] * 0.3  # a 1 s period
    quats = np.zeros((frames, len(BODY_NAMES), 4))
    quats[..., 0] = 1.0
    return Trajectory(
        times=np.asarray(times, float),
        positions=positions,
        orientations=quats,
        joint_positions=joints,
        body_names=BODY_NAMES,
        dof_names=tuple(f"d{i}" for i in range(29)),
        parents=np.array(PARENTS, np.int32),
        box_body=box_body,
        box_sizes=box_sizes,
        box_offsets=box_offsets,
    )


def test_walk_cycle_cuts_one_stride_between_left_touchdowns(tmp_path):
    from npc_ga.watch.cycle import left_touchdowns, walk_cycle

    times = np.round(np.arange(0, 6.0001, 0.02), 6)
    left_down = (times % 1.0) < 0.5  # the left foot lands at every whole second
    traj = _stepping(times, left_down)
    assert [float(traj.times[f]) for f in left_touchdowns(traj)] == [1.0, 2.0, 3.0, 4.0, 5.0, 6.0]
    cycle = walk_cycle(traj)
    assert cycle.start >= 2.0 and cycle.duration == pytest.approx(1.0) and cycle.stride == pytest.approx(1.0)
    assert cycle.mismatch == pytest.approx(0.0, abs=1e-9)
    assert cycle.trajectory.frames == 50 and cycle.trajectory.times[0] == 0.0
    assert cycle.trajectory.positions[0, 0, :2] == pytest.approx([0.0, 0.0])
    info = write_bvh(cycle.trajectory, tmp_path / "cycle.bvh")
    assert info["frames"] == 50


def test_walk_cycle_refuses_a_motion_without_a_stride():
    from npc_ga.errors import ConfigError
    from npc_ga.watch.cycle import walk_cycle

    times = np.round(np.arange(0, 3.0001, 0.02), 6)
    with pytest.raises(ConfigError, match="two left touchdowns"):
        walk_cycle(_stepping(times, np.ones(len(times), bool)))


def test_a_robot_from_its_description_exports_bones_of_its_kinematic_tree(tmp_path, up):
    """The G1's links are recorded at their joints, not all aligned with the world standing: the BVH's
    rest pose is the standing pose, and its forward kinematics reproduce every link's origin."""
    from npc_ga.config import load_yaml
    from npc_ga.local import default_genes
    from npc_ga.sim.behaviour import BehaviourSimulator

    sim = BehaviourSimulator(load_yaml("config/walk_g1.yaml"))
    traj = sim.nominal(default_genes("biped")[:, 0], 1.0).trajectory
    info = write_bvh(traj, tmp_path / "g1.bvh", up=up, scale=100.0)
    bvh = parse_bvh(tmp_path / "g1.bvh")
    assert info["joints"] == len(traj.body_names) and bvh.joints[0].name == "pelvis"
    assert np.allclose(bvh.motion[0, 3:], 0.0, atol=1e-6)  # frame 0: the rest pose
    order = [list(traj.body_names).index(j.name) for j in bvh.joints]
    want = traj.positions[:, order] @ _axes(up).T * 100.0
    assert np.abs(bvh.world_positions() - want).max() < 1e-2  # cm
