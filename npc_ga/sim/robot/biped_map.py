"""The biped map: which bodies and joints of a robot description play the roles a walking controller needs.

A controller family reads the map, never a model's names. Roles are found from
the structure and from the joint axes in world coordinates in the standing pose
(npc_ga.sim.robot.infer), so that a model whose names mean nothing, or mislead,
maps the same way.

World axes, once the model is turned to stand on DART's z-up ground: x forward
(the walking direction), y to the robot's left, z up. A role's sign says how
the joint's own positive direction relates to the role's world axis, so that a
controller writes one law for both legs, whatever way each joint was modelled.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

# The world axis of each joint role: a positive angle of a joint whose sign is +1
# turns its child body about this axis (right hand) in the standing pose.
ROLE_AXES = {
    "hip_pitch": (0.0, 1.0, 0.0),
    "hip_roll": (1.0, 0.0, 0.0),
    "hip_yaw": (0.0, 0.0, 1.0),
    "knee": (0.0, 1.0, 0.0),
    "ankle_pitch": (0.0, 1.0, 0.0),
    "ankle_roll": (1.0, 0.0, 0.0),
}
LEG_ROLES = tuple(ROLE_AXES)
SIDES = ("left", "right")


@dataclass(frozen=True)
class JointRole:
    """One single-DoF joint in a role.

    Attributes:
        joint: the joint's name in the model.
        dof: its index in the skeleton's generalized coordinates.
        sign: +1.0 if its axis, in world in the standing pose, points along the
            role's world axis (ROLE_AXES), -1.0 if against it.
    """

    joint: str
    dof: int
    sign: float


@dataclass(frozen=True)
class LegMap:
    """One leg: its joint roles from the hip down, its foot and the foot's contact points.

    Attributes:
        side: 'left' or 'right' (the side of the pelvis it stands on).
        hip_pitch, hip_roll, hip_yaw, knee, ankle_pitch, ankle_roll: the joint
            in each role; hip_yaw and ankle_roll may be None where a leg has no such joint.
        foot: name of the foot's body.
        contacts: (K, 3) points of the sole in the foot body's frame, where it meets the ground.
    """

    side: str
    hip_pitch: JointRole
    hip_roll: JointRole
    hip_yaw: JointRole | None
    knee: JointRole
    ankle_pitch: JointRole
    ankle_roll: JointRole | None
    foot: str
    contacts: np.ndarray

    def role(self, name: str) -> JointRole | None:
        """Return the joint in role `name` (one of LEG_ROLES)."""
        return getattr(self, name)

    def dofs(self) -> list[int]:
        """Return the DoF indices of the leg's joints, from the hip down (missing roles left out)."""
        return [r.dof for r in (self.role(n) for n in LEG_ROLES) if r is not None]


@dataclass(frozen=True)
class BipedMap:
    """The roles of a whole biped.

    Attributes:
        pelvis: name of the root body (on the floating joint).
        torso: name of the body the torso controller holds upright (the pelvis
            itself on a model whose trunk joints are locked or absent).
        left, right: the legs.
        standing_height: m, the pelvis origin's height above the ground in the standing pose.
        leg_length: m, hip joint to sole, standing (the length that gains and step
            targets scale with).
        mass: kg, of the whole model as simulated (frames not counted).
    """

    pelvis: str
    torso: str
    left: LegMap
    right: LegMap
    standing_height: float
    leg_length: float
    mass: float

    @property
    def legs(self) -> tuple[LegMap, LegMap]:
        """(left, right)."""
        return self.left, self.right

    def to_dict(self) -> dict:
        """Return the map as plain JSON-able data (what `npc-ga model --json` prints)."""

        def role(r: JointRole | None):
            return None if r is None else {"joint": r.joint, "dof": r.dof, "sign": r.sign}

        def leg(m: LegMap) -> dict:
            out = {"side": m.side, "foot": m.foot, "contacts": np.asarray(m.contacts).tolist()}
            out.update({n: role(m.role(n)) for n in LEG_ROLES})
            return out

        return {
            "pelvis": self.pelvis,
            "torso": self.torso,
            "left": leg(self.left),
            "right": leg(self.right),
            "standing_height": self.standing_height,
            "leg_length": self.leg_length,
            "mass": self.mass,
        }
