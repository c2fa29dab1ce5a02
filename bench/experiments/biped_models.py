"""The Unitree G1 and the human model of example-robot-data, prepared and mapped BY HAND.

A stand-in until npc_ga.sim.robot's loader and map inference land: the URDF text is
prepared here as ../shared/notes/models.md describes, and the biped maps are
written from the URDFs' joint names, with each sign checked against the joint's
world axis in the standing pose.

- G1: waist, arm and hand joints welded; visuals stripped; collision only on the 4
  foot spheres of each *_ankle_roll_link (radius 5 mm, centres 0.03 m below the link).
- human: every joint but the legs' welded; visuals stripped; the model is y-up, so its
  root is turned by Rx(+90 deg); 4 spheres of 1 cm per foot added at the sole
  (0.0765 m below the ankle), x in {-0.05, 0.19}, z in {+-0.045} in the foot's frame.
- Both: a link without <inertial> (DART would give it 1 kg) gets 0.01 kg.
"""

from __future__ import annotations

import math
import os
import re
import site

import numpy as np

from npc_ga.sim.controller.biped_episode import BipedModel, parse
from npc_ga.sim.robot.biped_map import LEG_ROLES, ROLE_AXES, BipedMap, JointRole, LegMap

TINY_INERTIAL = (
    '<inertial><origin xyz="0 0 0" rpy="0 0 0"/><mass value="0.01"/>'
    '<inertia ixx="1e-6" ixy="0" ixz="0" iyy="1e-6" iyz="0" izz="1e-6"/></inertial>'
)


def data_root() -> str:
    """Return the example-robot-data share directory inside site-packages."""
    for base in site.getsitepackages():
        path = os.path.join(base, "cmeel.prefix", "share", "example-robot-data")
        if os.path.isdir(path):
            return path
    raise FileNotFoundError("example-robot-data is not installed (pip install example-robot-data==6.0.0)")


def _weld_all_but(text: str, keep: set) -> str:
    def weld(m):
        return m.group(0) if m.group(1) in keep else m.group(0).replace(m.group(2), 'type="fixed"')

    return re.sub(r'<joint name="([^"]+)"\s+(type="(?:revolute|continuous|prismatic)")', weld, text)


def _links(text: str, edit) -> str:
    """Apply edit(name, body) to every <link>...</link> and <link/>; fill missing inertials."""

    def full(m):
        body = edit(m.group(1), m.group(2))
        if "<inertial" not in body:
            body = TINY_INERTIAL + body
        return f'<link name="{m.group(1)}">{body}</link>'

    text = re.sub(r'<link name="([^"]+)"\s*>(.*?)</link>', full, text, flags=re.S)
    return re.sub(
        r'<link name="([^"]+)"\s*/>',
        lambda m: f'<link name="{m.group(1)}">{edit(m.group(1), "")}{TINY_INERTIAL}</link>',
        text,
    )


def _strip(text: str, tag: str) -> str:
    return re.sub(rf"<{tag}>.*?</{tag}>", "", text, flags=re.S)


def _sphere(x: float, y: float, z: float, r: float) -> str:
    return f'<collision><origin xyz="{x} {y} {z}" rpy="0 0 0"/><geometry><sphere radius="{r}"/></geometry></collision>'


def _leg(skel, side: str, names: dict, signs: dict, foot: str, contacts) -> LegMap:
    roles = {}
    for role in LEG_ROLES:
        jname = names[role]
        joint = skel.getJoint(jname)
        roles[role] = JointRole(jname, int(joint.getIndexInSkeleton(0)), float(signs[role]))
    return LegMap(side=side, foot=foot, contacts=np.asarray(contacts, dtype=np.float64), **roles)


def check_signs(skel, biped_map: BipedMap, rest) -> None:
    """Raise if a hand-written sign disagrees with the joint's world axis in the standing pose."""
    skel.setPositions(np.asarray(rest))
    for leg in biped_map.legs:
        for role in LEG_ROLES:
            r = leg.role(role)
            if r is None:
                continue
            joint = skel.getJoint(r.joint)
            child = joint.getChildBodyNode()
            axis = (
                child.getWorldTransform().rotation()
                @ joint.getTransformFromChildBodyNode().rotation()
                @ joint.getAxis()
            )
            dot = float(np.dot(axis, ROLE_AXES[role]))
            if abs(dot) < 0.8 or math.copysign(1.0, dot) != r.sign:
                raise ValueError(f"{r.joint}: world axis {axis.round(3)} against role {role} sign {r.sign}")


def _finish(name, text, uri, packages, skel_map, root_rotation, physics_dt) -> BipedModel:
    model = BipedModel(name, text, uri, packages, skel_map, tuple(root_rotation), physics_dt)
    return model


def _geometry(skel, rest, biped_map_args):
    """Standing height (pelvis origin above the lowest sole point), leg length (hip pitch joint to sole)."""
    skel.setPositions(np.asarray(rest))
    lows = []
    for foot, contacts in biped_map_args:
        tf = skel.getBodyNode(foot).getWorldTransform()
        lows += [float((tf.rotation() @ c + tf.translation())[2]) for c in np.asarray(contacts)]
    sole = min(lows)
    pelvis_z = float(skel.getRootBodyNode().getWorldTransform().translation()[2])
    return pelvis_z - sole, sole


def g1(physics_dt: float = 0.002) -> BipedModel:
    """The Unitree G1 (g1_29dof_rev_1_0.urdf), legs only: 18 DoFs."""
    root = data_root()
    path = os.path.join(root, "robots", "g1_description", "urdf", "g1_29dof_rev_1_0.urdf")
    with open(path) as f:
        text = f.read()
    roles = {
        "hip_pitch": "hip_pitch_joint",
        "hip_roll": "hip_roll_joint",
        "hip_yaw": "hip_yaw_joint",
        "knee": "knee_joint",
        "ankle_pitch": "ankle_pitch_joint",
        "ankle_roll": "ankle_roll_joint",
    }
    keep = {f"{s}_{j}" for s in ("left", "right") for j in roles.values()}
    text = _weld_all_but(text, keep)
    text = _strip(text, "visual")
    text = _links(text, lambda name, body: body if name.endswith("ankle_roll_link") else _strip(body, "collision"))
    packages = {"example-robot-data": root}
    probe = BipedModel("g1", text, path, packages, None)
    skel = parse(probe)
    contacts = [(x, y, -0.035) for x in (-0.05, 0.12) for y in (0.025, -0.025)]
    signs = {
        "left": {r: 1.0 for r in LEG_ROLES},
        "right": {r: 1.0 for r in LEG_ROLES},
    }
    rest = np.zeros(skel.getNumDofs())
    feet = [("left_ankle_roll_link", contacts), ("right_ankle_roll_link", contacts)]
    height, _ = _geometry(skel, rest, feet)
    skel.setPositions(rest)
    hip_z = float(skel.getJoint("left_hip_pitch_joint").getChildBodyNode().getWorldTransform().translation()[2])
    legs = [
        _leg(skel, s, {r: f"{s}_{j}" for r, j in roles.items()}, signs[s], f"{s}_ankle_roll_link", contacts)
        for s in ("left", "right")
    ]
    bmap = BipedMap(
        pelvis="pelvis",
        torso="torso_link",
        left=legs[0],
        right=legs[1],
        standing_height=height,
        leg_length=hip_z - (0.0 - height),
        mass=float(skel.getMass()),
    )
    check_signs(skel, bmap, rest)
    return _finish("g1", text, path, packages, bmap, (0.0, 0.0, 0.0), physics_dt)


def human(physics_dt: float = 0.002) -> BipedModel:
    """The human model (human.urdf), legs only: 18 DoFs, turned to stand on z."""
    root = data_root()
    path = os.path.join(root, "robots", "human_description", "robots", "human.urdf")
    with open(path) as f:
        text = f.read()
    roles = {
        "hip_pitch": "hip_Z",
        "hip_roll": "hip_X",
        "hip_yaw": "hip_Y",
        "knee": "knee_Z",
        "ankle_pitch": "ankle_Z",
        "ankle_roll": "ankle_X",
    }
    keep = {f"{s}_{j}" for s in ("left", "right") for j in roles.values()}
    text = _weld_all_but(text, keep)
    text = _strip(text, "visual")
    spheres = "".join(_sphere(x, -0.0665, z, 0.01) for x in (-0.05, 0.19) for z in (0.045, -0.045))
    text = _links(
        text, lambda name, body: body + spheres if name in ("left_foot", "right_foot") else _strip(body, "collision")
    )
    packages = {"example-robot-data": root}
    probe = BipedModel("human", text, path, packages, None)
    skel = parse(probe)
    contacts = [(x, -0.0765, z) for x in (-0.05, 0.19) for z in (0.045, -0.045)]
    # y-up model: Rx(+90 deg) maps its (x, y, z) to world (x, -z, y)
    signs = {
        "left": {"hip_pitch": -1, "hip_roll": 1, "hip_yaw": -1, "knee": 1, "ankle_pitch": -1, "ankle_roll": -1},
        "right": {"hip_pitch": -1, "hip_roll": -1, "hip_yaw": 1, "knee": 1, "ankle_pitch": -1, "ankle_roll": 1},
    }
    rest = np.zeros(skel.getNumDofs())
    rest[0] = math.pi / 2
    feet = [("left_foot", contacts), ("right_foot", contacts)]
    height, _ = _geometry(skel, rest, feet)
    skel.setPositions(rest)
    hip_z = float(skel.getJoint("left_hip_Z").getChildBodyNode().getWorldTransform().translation()[2])
    legs = [
        _leg(skel, s, {r: f"{s}_{j}" for r, j in roles.items()}, signs[s], f"{s}_foot", contacts)
        for s in ("left", "right")
    ]
    bmap = BipedMap(
        pelvis="middle_pelvis",
        torso="middle_thorax",
        left=legs[0],
        right=legs[1],
        standing_height=height,
        leg_length=hip_z + height,
        mass=float(skel.getMass()),
    )
    check_signs(skel, bmap, rest)
    return _finish("human", text, path, packages, bmap, (math.pi / 2, 0.0, 0.0), physics_dt)


MODELS = {"g1": g1, "human": human}
