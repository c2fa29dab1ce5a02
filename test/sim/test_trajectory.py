"""The trajectory recorder: shapes, consistent poses, and the .npz round trip."""

import numpy as np
import pytest

from npc_ga.errors import ConfigError
from npc_ga.sim import BODY_NAMES, Trajectory
from npc_ga.sim.trajectory import rotations_to_quaternions


@pytest.fixture(scope="module")
def recorded(sim):
    genome = np.random.default_rng(4).integers(-100, 101, size=(40, 36)).astype(np.float32)
    return sim.evaluate(genome, growth_seed=1, record=True)


def test_shapes_and_names(recorded, sim):
    tr = recorded.trajectory
    f = tr.frames
    assert f == round(recorded.sim_time / 0.02) + 1
    assert tr.positions.shape == (f, 12, 3) and tr.orientations.shape == (f, 12, 4)
    assert tr.joint_positions.shape == (f, len(sim.dof_names))
    assert tr.body_names == BODY_NAMES and tr.dof_names == sim.dof_names
    assert tr.parents[0] == -1 and all(0 <= p < 12 for p in tr.parents[1:])
    assert np.allclose(np.diff(tr.times), 0.02)
    assert tr.box_sizes.shape == (len(tr.box_body), 3)


def test_poses_are_consistent(recorded):
    tr = recorded.trajectory
    assert np.allclose(np.linalg.norm(tr.orientations, axis=-1), 1.0)
    assert np.allclose(tr.orientations[0], [1, 0, 0, 0])  # standing pose: aligned with the world
    assert np.array_equal(tr.positions[:, 0], tr.joint_positions[:, 3:6])  # root translation
    assert np.any(tr.orientations[-1, :, 0] < 0.999)  # it moved


def test_quaternion_conversion_matches_known_rotations():
    angle = 2.5  # past 90 deg, where the w-branch is ill conditioned
    c, s = np.cos(angle), np.sin(angle)
    rz = np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])
    rx = np.array([[1, 0, 0], [0, c, -s], [0, s, c]])
    assert np.allclose(rotations_to_quaternions(rz), [np.cos(angle / 2), 0, 0, np.sin(angle / 2)])
    assert np.allclose(rotations_to_quaternions(rx), [np.cos(angle / 2), np.sin(angle / 2), 0, 0])
    flip = np.diag([1.0, -1.0, -1.0])  # 180 deg about x: w = 0
    assert np.allclose(np.abs(rotations_to_quaternions(flip)), [0, 1, 0, 0])


def test_save_and_load_round_trip(recorded, tmp_path):
    path = tmp_path / "episode.npz"
    recorded.trajectory.save(path)
    back = Trajectory.load(path)
    assert back.equals(recorded.trajectory)
    assert not back.equals(Trajectory(**{**back.__dict__, "times": back.times + 1.0}))


def test_load_refuses_a_foreign_file(tmp_path):
    path = tmp_path / "other.npz"
    np.savez(path, x=np.zeros(3))
    with pytest.raises(ConfigError):
        Trajectory.load(path)


def test_no_trajectory_unless_asked(sim):
    assert sim.evaluate(np.zeros((2, 36))).trajectory is None
