"""One loopable walk cycle of a trajectory: a stride from one left touchdown to the next.

Animation tools loop a cycle of a walk rather than the whole episode. The cycle
chosen is the stride whose last pose comes closest to its first (joint angles,
pelvis height and torso attitude), after the start-up steps; it is returned as
a trajectory of its own, from time 0 and with the pelvis starting at x = y = 0,
so that a loop advances by the stride length.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from npc_ga.errors import ConfigError

SKIP_SECONDS = 2.0  # start-up steps are no cycle: look from here on (or from the middle of shorter walks)


@dataclass(frozen=True)
class Cycle:
    """A stride cut from a trajectory."""

    trajectory: object  # npc_ga.sim.Trajectory
    start: float  # s, in the source trajectory
    duration: float  # s
    stride: float  # m, forward pelvis advance over the stride
    mismatch: float  # rad, RMS difference of the joint angles between the cycle's ends


def left_touchdowns(traj) -> np.ndarray:
    """Return the frames where the left foot touches down (it is down there and was up the frame before)."""
    from npc_ga.sim.controller.gait import FOOT_DOWN, foot_heights

    down = foot_heights(traj)[:, 0] < FOOT_DOWN
    return np.flatnonzero(down[1:] & ~down[:-1]) + 1


def walk_cycle(traj, skip: float = SKIP_SECONDS) -> Cycle:
    """Cut the most loopable stride out of `traj`.

    Raises:
        ConfigError: the motion has no whole stride (two left touchdowns) after the start-up.
    """
    touches = left_touchdowns(traj)
    skip = min(skip, float(traj.times[-1]) / 2)
    touches = touches[traj.times[touches] >= skip]
    if len(touches) < 2:
        raise ConfigError(
            "--cycle",
            f"{len(touches)} left touchdowns after {skip:g} s",
            "a walk with at least one whole stride (two left touchdowns) to loop",
        )
    joints = traj.joint_positions[:, 6:]
    pelvis = traj.body_names.index("pelvis")
    best = None
    for a, b in zip(touches[:-1], touches[1:]):
        angles = joints[b] - joints[a]
        height = traj.positions[b, pelvis, 2] - traj.positions[a, pelvis, 2]
        mismatch = float(np.sqrt(np.mean(angles**2) + height**2))
        if best is None or mismatch < best[2]:
            best = (int(a), int(b), mismatch)
    a, b, mismatch = best
    return Cycle(
        cut(traj, a, b),
        float(traj.times[a]),
        float(traj.times[b] - traj.times[a]),
        float(traj.positions[b, pelvis, 0] - traj.positions[a, pelvis, 0]),
        mismatch,
    )


def cut(traj, a: int, b: int):
    """Return frames a..b-1 of `traj` (frame b is the loop's first frame again), from t = 0 and x = y = 0."""
    offset = np.zeros(3)
    offset[:2] = traj.positions[a, traj.body_names.index("pelvis"), :2]
    joints = traj.joint_positions[a:b].copy()
    joints[:, 3:5] -= offset[:2]  # the root's translation (rotation first, then x, y, z)
    return dataclasses.replace(
        traj,
        times=traj.times[a:b] - traj.times[a],
        positions=traj.positions[a:b] - offset,
        orientations=traj.orientations[a:b],
        joint_positions=joints,
    )
