"""BVH export of a Trajectory (and a minimal BVH parser, for round trips and tests).

The skeleton: one BVH joint per body, at the body's parent joint (the hip for
a thigh, the knee for a shin, ...); the root is the pelvis at its centre of
mass. OFFSETs are those of the standing pose, where every body is aligned with
the world, so the rest pose is all-zero rotations. Each forearm and foot ends
in an End Site (the hand, the toes).

Channels: the root has `Xposition Yposition Zposition` and three rotations;
every other joint three rotations: its rotation relative to its parent body,
R_rel = R_parent^T R_child. With `up='y'` (the default, what Blender, Maya,
MotionBuilder and most engines' importers expect) the axes are converted
from the simulator's (x forward, y left, z up) to BVH x = left, y = up,
z = forward, a proper rotation (no mirroring), and the Euler order is
`Xrotation Zrotation Yrotation`: flexion about the lateral axis first, the
small abduction/side range in the middle (where Euler angles lock at 90 deg),
twist about the long axis last. With `up='z'` the simulator's axes are kept
and the same order reads `Yrotation Xrotation Zrotation`.

Channel order means R = R_first R_second R_third (the first channel is the
outermost rotation), the usual BVH reading. Angles in degrees, lengths in
metres times `scale` (100 for centimetres). Frame Time is the control step.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from npc_ga.errors import ConfigError
from npc_ga.watch.render import quaternion_matrices

# simulator axes -> BVH axes for up='y': x (forward) -> z, y (left) -> x, z (up) -> y
_TO_Y_UP = np.array([[0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [1.0, 0.0, 0.0]])
ORDERS = {"y": "XZY", "z": "YXZ"}
_AXES = {"X": 0, "Y": 1, "Z": 2}


def _axes(up: str) -> np.ndarray:
    if up == "y":
        return _TO_Y_UP
    if up == "z":
        return np.eye(3)
    raise ConfigError("up", up, "'y' or 'z'")


def _rot(axis: str, angle: np.ndarray) -> np.ndarray:
    """Rotation matrices (N, 3, 3) about one axis by `angle` (N,) radians."""
    c, s = np.cos(angle), np.sin(angle)
    o, z = np.ones_like(angle), np.zeros_like(angle)
    if axis == "X":
        m = [[o, z, z], [z, c, -s], [z, s, c]]
    elif axis == "Y":
        m = [[c, z, s], [z, o, z], [-s, z, c]]
    else:
        m = [[c, -s, z], [s, c, z], [z, z, o]]
    return np.moveaxis(np.array(m), (0, 1), (-2, -1))


def euler_to_matrix(angles_deg: np.ndarray, order: str) -> np.ndarray:
    """Rotation matrices (N, 3, 3) of Euler angles (N, 3) in degrees, R = R_order[0] R_order[1] R_order[2]."""
    a = np.radians(np.asarray(angles_deg, float).reshape(-1, 3))
    out = _rot(order[0], a[:, 0]) @ _rot(order[1], a[:, 1]) @ _rot(order[2], a[:, 2])
    return out


def matrix_to_euler(rot: np.ndarray, order: str) -> np.ndarray:
    """Euler angles (N, 3) in degrees of rotation matrices (N, 3, 3), the inverse of euler_to_matrix.

    For R = R_i(a) R_j(b) R_k(c) with (i, j, k) a permutation of the axes:
    b = asin(sign * R[i, k]); the middle angle is in [-90, 90] degrees.
    """
    i, j, k = (_AXES[c] for c in order)
    if len({i, j, k}) != 3:
        raise ConfigError("order", order, "a permutation of XYZ")
    # sign of the permutation (i, j, k): +1 for cyclic XYZ, YZX, ZXY
    sign = 1.0 if (j - i) % 3 == 1 else -1.0
    m = np.asarray(rot, float).reshape(-1, 3, 3)
    b = np.arcsin(np.clip(sign * m[:, i, k], -1.0, 1.0))
    a = np.arctan2(-sign * m[:, j, k], m[:, k, k])
    c = np.arctan2(-sign * m[:, i, j], m[:, i, i])
    return np.degrees(np.stack([a, b, c], axis=1))


# End Sites in the standing pose, relative to the body's joint (simulator axes, metres)
_END_SITES = {"forearm": (0.0, 0.0, -0.40), "foot": (0.17, 0.0, -0.08)}


def _is_npc(traj) -> bool:
    from npc_ga.sim import model

    return tuple(traj.body_names) == tuple(model.BODY_NAMES)


def _joint_points(traj) -> np.ndarray:
    """World positions (B, 3) in the standing pose of each body's BVH joint (the root: its centre).

    The NPC's bodies are recorded at their centres of mass, so its joints come from its
    body table; a robot from a description is recorded at its links' frames, which sit
    at their joints.
    """
    from npc_ga.sim import model

    if not _is_npc(traj):
        return np.asarray(traj.positions[0], dtype=float).copy()
    pts = np.zeros((len(traj.body_names), 3))
    for i, name in enumerate(traj.body_names):
        spec = model.BODY_SPECS[model.BODY_NAMES.index(name)]
        pts[i] = traj.positions[0][i] if spec.parent is None else spec.joint_pos
    return pts


def joint_offsets(traj) -> np.ndarray:
    """Return the standing-pose offset (12, 3) of each joint from its parent's (simulator axes, m)."""
    pts = _joint_points(traj)
    return np.array([pts[i] - (pts[p] if p >= 0 else 0.0) for i, p in enumerate(traj.parents)])


def local_rotations(traj, from_standing: bool | None = None) -> np.ndarray:
    """Return each body's rotation relative to its parent (F, B, 3, 3), the root's relative to the world.

    BVH's rest pose has every joint unrotated, with the OFFSETs in world axes. The
    NPC's bodies are aligned with the world standing; a description's links need not
    be (the G1's knee frames are pitched), so each body's rotation is taken from its
    standing orientation, R(t) R(0)^T: at frame 0 all are the identity, and the
    joints' positions follow exactly from the standing OFFSETs. With from_standing=False the
    rotations are the bodies' own, relative to their parents' (what TF carries).
    """
    world = quaternion_matrices(traj.orientations)  # (F, B, 3, 3)
    if (not _is_npc(traj)) if from_standing is None else from_standing:
        world = world @ np.swapaxes(world[:1], -1, -2)
    out = world.copy()
    for i, p in enumerate(traj.parents):
        if p >= 0:
            out[:, i] = np.swapaxes(world[:, p], -1, -2) @ world[:, i]
    return out


def _children(parents) -> dict[int, list[int]]:
    kids: dict[int, list[int]] = {i: [] for i in range(len(parents))}
    for i, p in enumerate(parents):
        if p >= 0:
            kids[int(p)].append(i)
    return kids


def _fmt(v) -> str:
    return " ".join(f"{x:.6f}" for x in v)


def write_bvh(traj, path, *, scale: float = 1.0, up: str = "y") -> dict:
    """Write the trajectory as a BVH file; return {'joints', 'channels', 'frames', 'order'}.

    Args:
        traj: the Trajectory.
        path: output .bvh file (never overwritten).
        scale: length unit factor (1.0 metres, 100.0 centimetres).
        up: 'y' (BVH convention: x left, y up, z forward) or 'z' (the simulator's axes).

    Raises:
        ConfigError: bad scale or up.
        FileExistsError: `path` exists.
    """
    if not (isinstance(scale, (int, float)) and scale > 0):
        raise ConfigError("scale", scale, "a number > 0")
    axes = _axes(up)
    order = ORDERS[up]
    path = Path(path)
    if path.exists():
        raise FileExistsError(f"{path} exists (never overwritten)")
    names = [str(n) for n in traj.body_names]
    offsets = joint_offsets(traj) @ axes.T * scale
    rot_channels = " ".join(f"{c}rotation" for c in order)
    kids = _children(traj.parents)
    lines = ["HIERARCHY"]

    def emit(i: int, depth: int) -> None:
        pad = "  " * depth
        root = traj.parents[i] < 0
        lines.append(f"{pad}{'ROOT' if root else 'JOINT'} {names[i]}")
        lines.append(f"{pad}{{")
        lines.append(f"{pad}  OFFSET {_fmt([0.0, 0.0, 0.0] if root else offsets[i])}")
        if root:
            lines.append(f"{pad}  CHANNELS 6 Xposition Yposition Zposition {rot_channels}")
        else:
            lines.append(f"{pad}  CHANNELS 3 {rot_channels}")
        for c in kids[i]:
            emit(c, depth + 1)
        if not kids[i]:
            kind = names[i].split("_")[0]
            end = np.asarray(_END_SITES.get(kind, (0.0, 0.0, -0.1))) @ axes.T * scale
            lines.extend([f"{pad}  End Site", f"{pad}  {{", f"{pad}    OFFSET {_fmt(end)}", f"{pad}  }}"])
        lines.append(f"{pad}}}")

    roots = [i for i, p in enumerate(traj.parents) if p < 0]
    if len(roots) != 1:
        raise ConfigError("parents", list(traj.parents), "exactly one root body")
    emit(roots[0], 0)
    # depth-first order of the joints, as their channels appear in each frame
    dfs: list[int] = []

    def walk(i):
        dfs.append(i)
        for c in kids[i]:
            walk(c)

    walk(roots[0])
    local = axes @ local_rotations(traj) @ axes.T  # (F, 12, 3, 3), BVH axes
    frames = traj.frames
    angles = matrix_to_euler(local.reshape(-1, 3, 3), order).reshape(frames, len(names), 3)
    root_pos = traj.positions[:, roots[0]] @ axes.T * scale
    lines += ["MOTION", f"Frames: {frames}", f"Frame Time: {_frame_time(traj):.6f}"]
    for f in range(frames):
        row = [root_pos[f]] + [angles[f, i] for i in dfs]
        lines.append(_fmt(np.concatenate(row)))
    with open(path, "x", encoding="ascii") as fh:
        fh.write("\n".join(lines) + "\n")
    return {"joints": len(names), "channels": 6 + 3 * (len(names) - 1), "frames": frames, "order": order}


def _frame_time(traj) -> float:
    return float(traj.times[1] - traj.times[0]) if traj.frames > 1 else 0.02


@dataclass
class BvhJoint:
    """One joint of a parsed BVH hierarchy."""

    name: str
    parent: int
    offset: np.ndarray
    channels: list
    end_site: np.ndarray | None = None


@dataclass
class Bvh:
    """A parsed BVH file: joints in file order (depth first) and the motion (frames, channels)."""

    joints: list
    frame_time: float
    motion: np.ndarray

    @property
    def channel_count(self) -> int:
        """Total channels per frame."""
        return sum(len(j.channels) for j in self.joints)

    def channel_slice(self, name: str) -> slice:
        """Return the columns of joint `name` in `motion`."""
        start = 0
        for j in self.joints:
            if j.name == name:
                return slice(start, start + len(j.channels))
            start += len(j.channels)
        raise KeyError(name)

    def rotation_order(self, name: str) -> str:
        """Return the Euler order (e.g. 'XZY') of joint `name`'s rotation channels."""
        j = self.joints[[x.name for x in self.joints].index(name)]
        return "".join(c[0] for c in j.channels if c.endswith("rotation"))

    def local_rotations(self, name: str) -> np.ndarray:
        """Return joint `name`'s rotation matrices (frames, 3, 3) from its rotation channels."""
        j = self.joints[[x.name for x in self.joints].index(name)]
        cols = self.motion[:, self.channel_slice(name)]
        rot_cols = [k for k, c in enumerate(j.channels) if c.endswith("rotation")]
        return euler_to_matrix(cols[:, rot_cols], self.rotation_order(name))

    def world_positions(self) -> np.ndarray:
        """Forward kinematics: world position of every joint (frames, joints, 3) in the file's axes."""
        frames = len(self.motion)
        pos = np.zeros((frames, len(self.joints), 3))
        rot = np.zeros((frames, len(self.joints), 3, 3))
        for k, j in enumerate(self.joints):
            local = self.local_rotations(j.name)
            cols = self.motion[:, self.channel_slice(j.name)]
            trans = np.zeros((frames, 3))
            for a, c in enumerate(j.channels):
                if c.endswith("position"):
                    trans[:, _AXES[c[0]]] = cols[:, a]
            if j.parent < 0:
                pos[:, k] = j.offset + trans
                rot[:, k] = local
            else:
                pos[:, k] = pos[:, j.parent] + np.einsum("fij,j->fi", rot[:, j.parent], j.offset)
                rot[:, k] = rot[:, j.parent] @ local
        return pos


def parse_bvh(path) -> Bvh:
    """Parse a BVH file (HIERARCHY and MOTION; one ROOT).

    Raises:
        ConfigError: the file is not BVH as this parser reads it (names the problem).
    """
    tokens = Path(path).read_text(encoding="ascii").split()
    pos = 0

    def take(expected=None):
        nonlocal pos
        if pos >= len(tokens):
            raise ConfigError("bvh", str(path), f"more input (expected {expected or 'a token'})")
        tok = tokens[pos]
        pos += 1
        if expected is not None and tok != expected:
            raise ConfigError("bvh", str(path), f"{expected!r} at token {pos}, found {tok!r}")
        return tok

    def floats(n):
        return np.array([float(take()) for _ in range(n)])

    take("HIERARCHY")
    joints: list[BvhJoint] = []

    def joint(parent: int) -> None:
        name = take()
        take("{")
        take("OFFSET")
        j = BvhJoint(name, parent, floats(3), [])
        joints.append(j)
        me = len(joints) - 1
        while True:
            tok = take()
            if tok == "CHANNELS":
                j.channels = [take() for _ in range(int(take()))]
            elif tok == "JOINT":
                joint(me)
            elif tok == "End":
                take("Site")
                take("{")
                take("OFFSET")
                j.end_site = floats(3)
                take("}")
            elif tok == "}":
                return
            else:
                raise ConfigError("bvh", str(path), f"CHANNELS, JOINT, End Site or '}}', found {tok!r}")

    take("ROOT")
    joint(-1)
    take("MOTION")
    take("Frames:")
    frames = int(take())
    take("Frame")
    take("Time:")
    frame_time = float(take())
    width = sum(len(j.channels) for j in joints)
    values = tokens[pos:]
    if len(values) != frames * width:
        raise ConfigError(
            "bvh", str(path), f"{frames} frames x {width} channels = {frames * width} values, found {len(values)}"
        )
    motion = np.array(values, dtype=float).reshape(frames, width)
    return Bvh(joints, frame_time, motion)
