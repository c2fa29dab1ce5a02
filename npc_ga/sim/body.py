"""The paper's 12-body biped as data: bodies, joints, limits, masses and boxes. numpy only.

World axes: x forward (the walking direction), y to the NPC's left, z up; the
ground's top face is z = 0. Every body's frame sits at its centre of mass and is
aligned with the world in the standing pose. npc_ga.sim.model builds these
bodies in DART; everything that only needs to know the body (the config's
checks, rendering, BVH export) reads them here, without loading DART.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

# Segment mass fractions of the whole body after Winter, "Biomechanics and Motor
# Control of Human Movement" (table 4.1): pelvis 0.142, thorax + abdomen 0.355,
# head and neck 0.081, upper arm 0.028, forearm and hand 0.022, thigh 0.100,
# leg 0.0465, foot 0.0145 -- they sum to 1.
_FRAC = {
    "pelvis": 0.142,
    "torso": 0.355 + 0.081,
    "upper_arm": 0.028,
    "forearm": 0.022,
    "thigh": 0.100,
    "shin": 0.0465,
    "foot": 0.0145,
}


@dataclass(frozen=True)
class BodySpec:
    """One rigid body: its boxes, where it sits standing, and its parent joint."""

    name: str
    parent: str | None
    joint: str  # 'free', 'euler', 'revolute' or 'universal'
    joint_name: str
    joint_pos: tuple  # world position of the joint in the standing pose
    boxes: tuple  # ((size_xyz, centre_xyz_world), ...); the first is the body's main box
    fraction: str  # key of _FRAC
    limits_deg: tuple  # ((low, high), ...) one pair per DoF of the parent joint
    dof_names: tuple
    torque_group: str | None  # SimConfig.torque_<group>, None for the unactuated root
    box_weights: tuple = ()  # share of the body's mass per box; empty: by volume


def _lr(side: str) -> float:
    return 1.0 if side == "l" else -1.0


def _specs() -> list[BodySpec]:
    """List the 12 bodies, parents before children (a 1.71 m tall standing pose)."""
    out = [
        BodySpec(
            "pelvis",
            None,
            "free",
            "root",
            (0.0, 0.0, 0.97),
            (((0.16, 0.30, 0.16), (0.0, 0.0, 0.97)),),
            "pelvis",
            (),
            ("root_rot_x", "root_rot_y", "root_rot_z", "root_x", "root_y", "root_z"),
            None,
        ),
        # The torso carries the head (two boxes, a rigid neck): the paper's 12 bodies
        # leave no room for a head of its own next to forearms and feet.
        # Euler DoFs of every 3-DoF joint: flexion about the lateral axis (+ bends the
        # trunk forward, swings a limb backward), side bend/abduction, twist about z.
        BodySpec(
            "torso",
            "pelvis",
            "euler",
            "waist",
            (0.0, 0.0, 1.05),
            (((0.18, 0.34, 0.42), (0.0, 0.0, 1.26)), ((0.19, 0.16, 0.22), (0.0, 0.0, 1.60))),
            "torso",
            ((-30, 80), (-30, 30), (-40, 40)),
            ("waist_flex", "waist_side", "waist_twist"),
            "waist",
            (0.355, 0.081),
        ),
    ]
    for s in ("l", "r"):
        y = 0.22 * _lr(s)
        # abduction (away from the midline) is negative for the left side in the joint frame
        abd = (-80, 30) if s == "l" else (-30, 80)
        out += [
            BodySpec(
                f"upper_arm_{s}",
                "torso",
                "euler",
                f"shoulder_{s}",
                (0.0, y, 1.43),
                (((0.08, 0.08, 0.30), (0.0, y, 1.28)),),
                "upper_arm",
                ((-170, 50), abd, (-80, 80)),
                (f"shoulder_{s}_flex", f"shoulder_{s}_abd", f"shoulder_{s}_twist"),
                "shoulder",
            ),
            BodySpec(
                f"forearm_{s}",
                f"upper_arm_{s}",
                "revolute",
                f"elbow_{s}",
                (0.0, y, 1.13),
                (((0.07, 0.07, 0.40), (0.0, y, 0.93)),),
                "forearm",
                ((-150, 0),),
                (f"elbow_{s}_flex",),
                "elbow",
            ),
        ]
    for s in ("l", "r"):
        y = 0.09 * _lr(s)
        abd = (-45, 25) if s == "l" else (-25, 45)
        out += [
            BodySpec(
                f"thigh_{s}",
                "pelvis",
                "euler",
                f"hip_{s}",
                (0.0, y, 0.92),
                (((0.13, 0.13, 0.42), (0.0, y, 0.71)),),
                "thigh",
                ((-120, 30), abd, (-40, 40)),
                (f"hip_{s}_flex", f"hip_{s}_abd", f"hip_{s}_twist"),
                "hip",
            ),
            BodySpec(
                f"shin_{s}",
                f"thigh_{s}",
                "revolute",
                f"knee_{s}",
                (0.0, y, 0.50),
                (((0.09, 0.09, 0.42), (0.0, y, 0.29)),),
                "shin",
                ((0, 150),),
                (f"knee_{s}_flex",),
                "knee",
            ),
            BodySpec(
                f"foot_{s}",
                f"shin_{s}",
                "universal",
                f"ankle_{s}",
                (0.0, y, 0.08),
                (((0.24, 0.09, 0.06), (0.05, y, 0.03)),),
                "foot",
                ((-20, 50), (-25, 25)),
                (f"ankle_{s}_pitch", f"ankle_{s}_roll"),
                "ankle",
            ),
        ]
    return out


BODY_SPECS = tuple(_specs())
BODY_NAMES = tuple(b.name for b in BODY_SPECS)
PARENTS = tuple(-1 if b.parent is None else BODY_NAMES.index(b.parent) for b in BODY_SPECS)
FOOT_BODIES = ("foot_l", "foot_r")
# Touching the ground with any of these is a fall (the torso body includes the head).
FALL_BODIES = ("torso", "upper_arm_l", "upper_arm_r", "forearm_l", "forearm_r")
STANDING_PELVIS_HEIGHT = 0.97
GROUND_SIZE = (1000.0, 1000.0, 1.0)


def body_inertia(spec: BodySpec, mass: float) -> tuple[np.ndarray, np.ndarray]:
    """Return (centre of mass in world, inertia about it) of a body's boxes of uniform density."""
    weights = np.array(spec.box_weights or [np.prod(size) for size, _ in spec.boxes], dtype=float)
    masses = mass * weights / weights.sum()
    centres = np.array([c for _, c in spec.boxes], dtype=float)
    com = (masses[:, None] * centres).sum(axis=0) / mass
    inertia = np.zeros((3, 3))
    for m, (size, centre) in zip(masses, spec.boxes):
        a, b, c = size
        own = m / 12.0 * np.diag([b * b + c * c, a * a + c * c, a * a + b * b])
        d = np.asarray(centre) - com
        inertia += own + m * (d @ d * np.eye(3) - np.outer(d, d))
    return com, inertia


def body_masses(cfg) -> dict[str, float]:
    """Return the mass in kg of every body under `cfg.total_mass` (a SimConfig)."""
    return {b.name: cfg.total_mass * _FRAC[b.fraction] for b in BODY_SPECS}


def box_table() -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Return every box as (body index (S,), size (S, 3), centre in the body frame (S, 3))."""
    body, sizes, offsets = [], [], []
    for i, spec in enumerate(BODY_SPECS):
        com, _ = body_inertia(spec, 1.0)
        for size, centre in spec.boxes:
            body.append(i)
            sizes.append(size)
            offsets.append(np.asarray(centre) - com)
    return np.array(body, dtype=np.int32), np.array(sizes, float), np.array(offsets, float)
