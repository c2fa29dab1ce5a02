"""Build the paper's 12-body biped (npc_ga.sim.body) and its ground as DART skeletons.

Every body's frame sits at its centre of mass and is aligned with the world in
the standing pose, so a gene's force on a body is applied at the origin of its
frame and makes no torque about the centre of mass.
"""

from __future__ import annotations

import math

import dartpy as dart
import numpy as np

from npc_ga.sim.body import (
    BODY_NAMES,
    BODY_SPECS,
    FALL_BODIES,
    FOOT_BODIES,
    GROUND_SIZE,
    PARENTS,
    STANDING_PELVIS_HEIGHT,
    BodySpec,
    body_inertia,
    body_masses,
    box_table,
)
from npc_ga.sim.config import SimConfig

__all__ = [
    "BODY_NAMES",
    "BODY_SPECS",
    "FALL_BODIES",
    "FOOT_BODIES",
    "GROUND_SIZE",
    "PARENTS",
    "STANDING_PELVIS_HEIGHT",
    "BodySpec",
    "body_masses",
    "box_table",
    "build_biped",
    "build_ground",
    "standing_positions",
]

# Euler joints use the XYZ order in a joint frame turned 90 deg about z, so that
# the first DoF turns about the lateral (y) axis: flexion, the joint's large range,
# is first and the middle DoF, where Euler angles lock at 90 deg, is the small
# abduction range.
_EULER_FRAME = np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])


def _iso(rotation: np.ndarray, translation) -> dart.math.Isometry3:
    iso = dart.math.Isometry3()
    iso.set_rotation(rotation)
    iso.set_translation(np.asarray(translation, dtype=float))
    return iso


def build_biped(cfg: SimConfig) -> tuple[dart.dynamics.Skeleton, np.ndarray]:
    """Build the biped skeleton in its standing pose.

    Args:
        cfg: mass, friction, damping and drag come from here.

    Returns:
        (skeleton, body centres of mass in world coordinates, (12, 3)).
    """
    skel = dart.dynamics.Skeleton("npc")
    masses = body_masses(cfg)
    nodes: dict[str, dart.dynamics.BodyNode] = {}
    coms = {}
    for spec in BODY_SPECS:
        com, inertia = body_inertia(spec, masses[spec.name])
        coms[spec.name] = com
        parent = nodes.get(spec.parent)
        if spec.joint == "free":
            joint, body = skel.createFreeJointAndBodyNodePair()
        elif spec.joint == "euler":
            joint, body = skel.createEulerJointAndBodyNodePair(parent)
            # XYZ is DART's default order (dartpy 6.20 does not bind the AxisOrder enum).
        elif spec.joint == "revolute":
            joint, body = skel.createRevoluteJointAndBodyNodePair(parent)
            joint.setAxis(np.array([0.0, 1.0, 0.0]))
        else:
            joint, body = skel.createUniversalJointAndBodyNodePair(parent)
            joint.setAxis1(np.array([0.0, 1.0, 0.0]))
            joint.setAxis2(np.array([1.0, 0.0, 0.0]))
        body.setName(spec.name)
        joint.setName(spec.joint_name)
        if spec.joint == "free":
            # The root is placed by its positions (reset); its frames stay identity.
            pass
        else:
            rot = _EULER_FRAME if spec.joint == "euler" else np.eye(3)
            pos = np.asarray(spec.joint_pos)
            joint.setTransformFromParentBodyNode(_iso(rot, pos - coms[spec.parent]))
            joint.setTransformFromChildBodyNode(_iso(rot, pos - com))
        body.setInertia(dart.dynamics.Inertia(masses[spec.name], np.zeros(3), inertia))
        for i, name in enumerate(spec.dof_names):
            joint.setDofName(i, name)
            translational = spec.joint == "free" and i >= 3
            joint.setDampingCoefficient(i, cfg.linear_drag * cfg.total_mass if translational else cfg.joint_damping)
        if spec.limits_deg:
            joint.setLimitEnforcement(True)
            for i, (low, high) in enumerate(spec.limits_deg):
                joint.setPositionLowerLimit(i, math.radians(low))
                joint.setPositionUpperLimit(i, math.radians(high))
        for size, centre in spec.boxes:
            node = body.createShapeNode(dart.dynamics.BoxShape(np.asarray(size, dtype=float)))
            node.setRelativeTranslation(np.asarray(centre, dtype=float) - com)
            node.createVisualAspect()
            node.createCollisionAspect()
            dyn = node.createDynamicsAspect()
            if spec.name in FOOT_BODIES:
                dyn.setFrictionCoeff(cfg.friction)
        nodes[spec.name] = body
    com_array = np.array([coms[n] for n in BODY_NAMES])
    return skel, com_array


def standing_positions(skel: dart.dynamics.Skeleton, coms: np.ndarray) -> np.ndarray:
    """Return the generalized positions of the standing pose (root at the pelvis centre)."""
    q = np.zeros(skel.getNumDofs())
    q[3:6] = coms[0]  # FreeJoint: rotation first, then translation
    return q


def build_ground(cfg: SimConfig) -> dart.dynamics.Skeleton:
    """Build the static ground box whose top face is z = 0."""
    ground = dart.dynamics.Skeleton("ground")
    joint, body = ground.createWeldJointAndBodyNodePair()
    joint.setTransformFromParentBodyNode(_iso(np.eye(3), (0.0, 0.0, -GROUND_SIZE[2] / 2)))
    node = body.createShapeNode(dart.dynamics.BoxShape(np.asarray(GROUND_SIZE)))
    node.createVisualAspect()
    node.createCollisionAspect()
    # Friction between two shapes is the lower of their coefficients: set it here too.
    node.createDynamicsAspect().setFrictionCoeff(cfg.friction)
    return ground
