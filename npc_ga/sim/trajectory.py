"""The recorded poses of one episode, for replay, rendering and export; saved as .npz."""

from __future__ import annotations

import json
from dataclasses import dataclass, fields

import numpy as np

from npc_ga.errors import ConfigError

_ARRAYS = ("times", "positions", "orientations", "joint_positions", "parents", "box_body", "box_sizes", "box_offsets")
_NAMES = ("body_names", "dof_names")
# which bodies a gait is read from, and the standing height: the NPC's unless a model says otherwise
_ROLES = ("feet", "pelvis", "torso", "standing_height", "torso_up")


@dataclass(frozen=True, eq=False)
class Trajectory:
    """Poses of all bodies after every simulated control step, frame 0 the standing pose.

    Attributes:
        times: (F,) seconds; F = control steps simulated + 1 (an 'unstable'
            episode leaves out its blown-up last state).
        positions: (F, 12, 3) world position of each body's centre of mass.
        orientations: (F, 12, 4) world orientation of each body, quaternion (w, x, y, z).
        joint_positions: (F, D) generalized positions, named by dof_names (the
            root's rotation vector and translation first).
        body_names: the 12 body names, in gene order.
        dof_names: the D DoF names.
        parents: (12,) index of each body's parent, -1 for the root.
        box_body: (S,) body index of each box shape (a body may have several).
        box_sizes: (S, 3) full edge lengths of each box along the body's x, y, z.
        box_offsets: (S, 3) centre of each box in its body's frame.
        feet: the (left, right) foot bodies' names.
        pelvis, torso: the root body's and the torso's names.
        standing_height: m, the pelvis's height in the standing pose.
        torso_up: the torso's up axis in its own frame, standing: (0, 0, 1) for the NPC,
            whose bodies stand aligned with the world; a description's link frames need
            not (the human model's are y-up), and its torso's tilt is measured from it.
    """

    times: np.ndarray
    positions: np.ndarray
    orientations: np.ndarray
    joint_positions: np.ndarray
    body_names: tuple
    dof_names: tuple
    parents: np.ndarray
    box_body: np.ndarray
    box_sizes: np.ndarray
    box_offsets: np.ndarray
    feet: tuple = ("foot_l", "foot_r")
    pelvis: str = "pelvis"
    torso: str = "torso"
    standing_height: float = 0.97
    torso_up: tuple = (0.0, 0.0, 1.0)

    @property
    def frames(self) -> int:
        """Number of recorded frames."""
        return len(self.times)

    def save(self, path) -> None:
        """Write the trajectory to `path` as an uncompressed .npz file."""
        arrays = {name: getattr(self, name) for name in _ARRAYS}
        names = {n: list(getattr(self, n)) for n in _NAMES}
        names.update({n: getattr(self, n) for n in _ROLES})
        arrays["names_json"] = np.array(json.dumps(names))
        with open(path, "wb") as fh:  # a file object keeps numpy from appending '.npz'
            np.savez(fh, **arrays)

    @classmethod
    def load(cls, path) -> Trajectory:
        """Read a trajectory written by `save`.

        Args:
            path: the .npz file.

        Returns:
            The trajectory.

        Raises:
            ConfigError: the file lacks a field of a trajectory.
        """
        with np.load(path, allow_pickle=False) as data:
            missing = [n for n in _ARRAYS + ("names_json",) if n not in data.files]
            if missing:
                raise ConfigError("trajectory", str(path), f"an .npz holding {missing}")
            arrays = {n: data[n] for n in _ARRAYS}
            names = json.loads(str(data["names_json"]))
        # a file saved before trajectories named their roles is of the NPC
        roles = {n: (tuple(names[n]) if n in ("feet", "torso_up") else names[n]) for n in _ROLES if n in names}
        return cls(**arrays, **{n: tuple(names[n]) for n in _NAMES}, **roles)

    def equals(self, other: Trajectory) -> bool:
        """Return True if every field of `other` is bit-identical to this one."""
        for f in fields(self):
            a, b = getattr(self, f.name), getattr(other, f.name)
            if f.name in _NAMES or f.name in _ROLES:
                if (tuple(a) if f.name in _NAMES else a) != (tuple(b) if f.name in _NAMES else b):
                    return False
            elif a.shape != b.shape or a.dtype != b.dtype or a.tobytes() != b.tobytes():
                return False
        return True


def rotations_to_quaternions(rot: np.ndarray) -> np.ndarray:
    """Convert rotation matrices (..., 3, 3) to unit quaternions (..., 4) as (w, x, y, z), w >= 0."""
    m = rot.reshape(-1, 3, 3)
    tr = m[:, 0, 0] + m[:, 1, 1] + m[:, 2, 2]
    # Each of the four candidates is well conditioned where its component is largest.
    cand = np.stack(
        [
            1.0 + tr,
            1.0 + m[:, 0, 0] - m[:, 1, 1] - m[:, 2, 2],
            1.0 - m[:, 0, 0] + m[:, 1, 1] - m[:, 2, 2],
            1.0 - m[:, 0, 0] - m[:, 1, 1] + m[:, 2, 2],
        ],
        axis=1,
    )
    k = np.argmax(cand, axis=1)
    q = np.empty((len(m), 4))
    s = np.sqrt(np.maximum(cand[np.arange(len(m)), k], 1e-300)) * 2.0  # s = 4 * |largest component|
    w = k == 0
    q[w] = np.stack(
        [
            s[w] / 4,
            (m[w, 2, 1] - m[w, 1, 2]) / s[w],
            (m[w, 0, 2] - m[w, 2, 0]) / s[w],
            (m[w, 1, 0] - m[w, 0, 1]) / s[w],
        ],
        axis=1,
    )
    x = k == 1
    q[x] = np.stack(
        [
            (m[x, 2, 1] - m[x, 1, 2]) / s[x],
            s[x] / 4,
            (m[x, 0, 1] + m[x, 1, 0]) / s[x],
            (m[x, 0, 2] + m[x, 2, 0]) / s[x],
        ],
        axis=1,
    )
    y = k == 2
    q[y] = np.stack(
        [
            (m[y, 0, 2] - m[y, 2, 0]) / s[y],
            (m[y, 0, 1] + m[y, 1, 0]) / s[y],
            s[y] / 4,
            (m[y, 1, 2] + m[y, 2, 1]) / s[y],
        ],
        axis=1,
    )
    z = k == 3
    q[z] = np.stack(
        [
            (m[z, 1, 0] - m[z, 0, 1]) / s[z],
            (m[z, 0, 2] + m[z, 2, 0]) / s[z],
            (m[z, 1, 2] + m[z, 2, 1]) / s[z],
            s[z] / 4,
        ],
        axis=1,
    )
    q *= np.where(q[:, :1] < 0, -1.0, 1.0)
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    return q.reshape(rot.shape[:-2] + (4,))
