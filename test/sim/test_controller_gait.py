"""Gait facts on constructed trajectories with known answers (no DART needed)."""

import math

import numpy as np
import pytest

from npc_ga.errors import ConfigError
from npc_ga.sim.controller.gait import gait_facts, touchdowns
from npc_ga.sim.trajectory import Trajectory

NAMES = ("pelvis", "torso", "foot_l", "foot_r")
FOOT_SIZE = (0.24, 0.09, 0.06)
DOWN_Z, UP_Z = 0.03, 0.10  # foot centre heights: lowest corner at 0.0 (down) or 0.07 (up)


def make(feet, dt=0.01, pelvis_x=None, torso_pitch_deg=None, pelvis_z=None):
    """Build a trajectory from a list of (left down, right down) per frame."""
    frames = len(feet)
    pos = np.zeros((frames, len(NAMES), 3))
    pos[:, 0, 2] = 0.97 if pelvis_z is None else pelvis_z
    pos[:, 1, 2] = 1.3
    pos[:, 0, 0] = 0.0 if pelvis_x is None else pelvis_x
    for f, (left, right) in enumerate(feet):
        pos[f, 2] = (0.0, 0.09, DOWN_Z if left else UP_Z)
        pos[f, 3] = (0.0, -0.09, DOWN_Z if right else UP_Z)
    quat = np.zeros((frames, len(NAMES), 4))
    quat[..., 0] = 1.0
    if torso_pitch_deg is not None:
        half = np.radians(np.asarray(torso_pitch_deg, float)) / 2
        quat[:, 1, 0], quat[:, 1, 2] = np.cos(half), np.sin(half)
    return Trajectory(
        times=np.arange(frames) * dt,
        positions=pos,
        orientations=quat,
        joint_positions=np.zeros((frames, 1)),
        body_names=NAMES,
        dof_names=("x",),
        parents=np.array([-1, 0, 0, 0], np.int32),
        box_body=np.array([0, 1, 2, 3], np.int32),
        box_sizes=np.array([(0.16, 0.3, 0.16), (0.18, 0.34, 0.42), FOOT_SIZE, FOOT_SIZE]),
        box_offsets=np.zeros((4, 3)),
    )


def test_two_step_motion_has_two_alternating_touchdowns():
    feet = [(1, 1)] * 5 + [(0, 1)] * 5 + [(1, 1)] * 5 + [(1, 0)] * 5 + [(1, 1)] * 5
    g = gait_facts(make(feet))
    assert g.touchdowns == 2
    assert g.alternating_touchdowns == 2
    assert not g.flew
    assert g.flight_time == 0.0


def test_same_foot_twice_is_one_alternating_touchdown():
    feet = [(1, 1)] * 3 + [(0, 1)] * 3 + [(1, 1)] * 3 + [(0, 1)] * 3 + [(1, 1)] * 3
    g = gait_facts(make(feet))
    assert (g.touchdowns, g.alternating_touchdowns) == (2, 1)


def test_many_alternating_steps_are_counted():
    cycle = [(1, 1)] * 2 + [(0, 1)] * 4 + [(1, 1)] * 2 + [(1, 0)] * 4
    g = gait_facts(make([(1, 1)] + cycle * 12 + [(1, 1)]))
    assert (g.touchdowns, g.alternating_touchdowns) == (24, 24)


def test_flight_longer_than_the_limit_is_flying():
    feet = [(1, 1)] * 5 + [(0, 0)] * 16 + [(1, 1)] * 5  # 16 frames up: 0.16 s with both feet up
    g = gait_facts(make(feet))
    assert g.longest_flight == pytest.approx(0.16)
    assert g.flight_time == pytest.approx(0.16)
    assert g.flew


def test_short_flight_is_not_flying():
    feet = [(1, 1)] * 5 + [(0, 0)] * 5 + [(1, 1)] * 5
    g = gait_facts(make(feet))
    assert g.longest_flight == pytest.approx(0.05)
    assert not g.flew


def test_high_pelvis_is_flying():
    g = gait_facts(make([(1, 1)] * 10, pelvis_z=np.r_[np.full(5, 0.97), np.full(5, 1.30)]))
    assert g.flew
    assert g.max_pelvis_height == pytest.approx(1.30)


def test_distance_speed_and_tilt():
    frames = 101
    g = gait_facts(
        make([(1, 1)] * frames, pelvis_x=np.linspace(0.0, 1.5, frames), torso_pitch_deg=np.linspace(0.0, 30.0, frames))
    )
    assert g.survival_time == pytest.approx(1.0)
    assert g.distance == pytest.approx(1.5)
    assert g.mean_speed == pytest.approx(1.5)
    assert g.max_tilt_deg == pytest.approx(30.0)


def test_touchdowns_of_a_table():
    down = np.array([[1, 1], [0, 1], [1, 0], [1, 1]], bool)
    assert touchdowns(down) == (2, 2)
    assert touchdowns(np.ones((5, 2), bool)) == (0, 0)


def test_too_short_or_wrong_trajectory_is_refused():
    with pytest.raises(ConfigError, match="trajectory.frames"):
        gait_facts(make([(1, 1)]))
    t = make([(1, 1)] * 3)
    bad = Trajectory(**{**t.__dict__, "body_names": ("a", "b", "c", "d")})
    with pytest.raises(ConfigError, match="foot_l"):
        gait_facts(bad)


def test_facts_dict_is_plain():
    d = gait_facts(make([(1, 1)] * 3)).to_dict()
    assert set(d) >= {"touchdowns", "alternating_touchdowns", "max_tilt_deg", "flew"}
    assert all(isinstance(v, (int, float, bool)) for v in d.values())
    assert not math.isnan(d["mean_speed"])
