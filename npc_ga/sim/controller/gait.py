"""Gait facts of a recorded trajectory: survival, distance, steps, tilt, flight.

Pure numpy on a Trajectory, so a gait can be checked without DART, and on
constructed trajectories with known answers.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from npc_ga.errors import ConfigError
from npc_ga.sim.trajectory import Trajectory

FOOT_DOWN = 0.02  # m: a foot is down when its lowest box corner is below this
FLIGHT_TIME = 0.1  # s: both feet up longer than this is flight
FLIGHT_MARGIN = 0.25  # m above standing height: the project's flight rule


@dataclass(frozen=True)
class GaitFacts:
    """What a trajectory shows about its gait.

    Attributes:
        survival_time: s from the first to the last frame.
        distance: m, forward (+x) displacement of the pelvis.
        mean_speed: m/s, distance / survival_time.
        lateral_drift: m, final |y| displacement of the pelvis.
        touchdowns: foot touchdowns (up -> down) of either foot.
        alternating_touchdowns: touchdowns by the other foot than the previous touchdown's.
        max_tilt_deg: largest torso angle from vertical.
        max_pelvis_height: m.
        flight_time: s with both feet up, in all.
        longest_flight: s, the longest stretch with both feet up.
        flew: longest_flight > FLIGHT_TIME, or the pelvis rose FLIGHT_MARGIN above standing height.
    """

    survival_time: float
    distance: float
    mean_speed: float
    lateral_drift: float
    touchdowns: int
    alternating_touchdowns: int
    max_tilt_deg: float
    max_pelvis_height: float
    flight_time: float
    longest_flight: float
    flew: bool

    def to_dict(self) -> dict:
        """Return the facts as a JSON-able dict, floats rounded to 4 digits."""
        return {k: (round(v, 4) if isinstance(v, float) else v) for k, v in dataclasses.asdict(self).items()}


def _rotations(quat: np.ndarray) -> np.ndarray:
    """Return (..., 3, 3) rotation matrices of unit quaternions (..., 4) as (w, x, y, z)."""
    w, x, y, z = np.moveaxis(quat, -1, 0)
    return np.stack(
        [
            np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)], -1),
            np.stack([2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)], -1),
            np.stack([2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)], -1),
        ],
        -2,
    )


def foot_heights(traj: Trajectory) -> np.ndarray:
    """Return (F, 2) the lowest box-corner height of the left and right foot in every frame."""
    out = np.empty((traj.frames, 2))
    signs = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)], float)
    for k, name in enumerate(traj.feet):
        b = traj.body_names.index(name)
        rot = _rotations(traj.orientations[:, b])  # (F, 3, 3)
        low = np.full(traj.frames, np.inf)
        for s in np.flatnonzero(traj.box_body == b):
            corners = traj.box_offsets[s] + 0.5 * traj.box_sizes[s] * signs  # (8, 3) body frame
            z = np.einsum("fj,cj->fc", rot[:, 2, :], corners) + traj.positions[:, b, 2:3]
            low = np.minimum(low, z.min(axis=1))
        out[:, k] = low
    return out


def touchdowns(down: np.ndarray) -> tuple[int, int]:
    """Count touchdowns in a (F, 2) boolean foot-down table.

    A touchdown is a frame where a foot is down and was up in the frame before.

    Returns:
        (all touchdowns, alternating touchdowns: those by the other foot than the last one).
    """
    events = []
    for f in range(1, len(down)):
        for k in (0, 1):
            if down[f, k] and not down[f - 1, k]:
                events.append(k)
    alternating = sum(1 for i, k in enumerate(events) if i == 0 or k != events[i - 1])
    return len(events), alternating


def gait_facts(traj: Trajectory, foot_down: float = FOOT_DOWN, flight_time: float = FLIGHT_TIME) -> GaitFacts:
    """Read the gait facts of a trajectory.

    Args:
        traj: the recorded episode (frame 0 the start).
        foot_down: m, a foot is down when its lowest corner is below this.
        flight_time: s, both feet up for longer than this counts as flying.

    Returns:
        The facts.

    Raises:
        ConfigError: the trajectory has fewer than 2 frames or lacks the feet, pelvis or torso.
    """
    for name in (*traj.feet, traj.pelvis, traj.torso):
        if name not in traj.body_names:
            raise ConfigError("trajectory.body_names", traj.body_names, f"names including {name!r}")
    if traj.frames < 2:
        raise ConfigError("trajectory.frames", traj.frames, "at least 2 frames")
    times = traj.times
    pelvis = traj.positions[:, traj.body_names.index(traj.pelvis)]
    torso_q = traj.orientations[:, traj.body_names.index(traj.torso)]
    if tuple(traj.torso_up) == (0.0, 0.0, 1.0):
        cos_tilt = 1.0 - 2.0 * (torso_q[:, 1] ** 2 + torso_q[:, 2] ** 2)  # R[2, 2]
    else:  # the world z of the torso's own standing up axis
        cos_tilt = _rotations(torso_q)[:, 2, :] @ np.asarray(traj.torso_up, dtype=float)
    down = foot_heights(traj) < foot_down
    both_up = ~down.any(axis=1)
    dt = np.diff(times)
    # a frame's state holds until the next frame
    flight = float(np.sum(dt[both_up[:-1]]))
    longest = run = 0.0
    for up, d in zip(both_up[:-1], dt):
        run = run + d if up else 0.0
        longest = max(longest, run)
    total, alternating = touchdowns(down)
    survival = float(times[-1] - times[0])
    distance = float(pelvis[-1, 0] - pelvis[0, 0])
    top = float(pelvis[:, 2].max())
    return GaitFacts(
        survival_time=survival,
        distance=distance,
        mean_speed=distance / survival if survival > 0 else 0.0,
        lateral_drift=float(abs(pelvis[-1, 1] - pelvis[0, 1])),
        touchdowns=total,
        alternating_touchdowns=alternating,
        max_tilt_deg=float(np.degrees(np.arccos(np.clip(cos_tilt, -1.0, 1.0)).max())),
        max_pelvis_height=top,
        flight_time=flight,
        longest_flight=longest,
        flew=bool(longest > flight_time or top > traj.standing_height + FLIGHT_MARGIN),
    )
