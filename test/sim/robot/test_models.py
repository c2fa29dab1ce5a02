"""Maps inferred from structure and axes: the NPC's URDF, the G1, the human model and a URDF of meaningless names."""

import json
import re
import xml.etree.ElementTree as ET  # noqa: S405 (our own text)

import numpy as np
import pytest

from npc_ga.cli import main
from npc_ga.sim.robot.biped_map import LEG_ROLES
from npc_ga.sim.robot.model import NPC_URDF, ModelConfig, RobotModel
from npc_ga.sim.robot.npc import npc_urdf

from .conftest import G1, HUMAN


def _roles(leg):
    return {r: (None if leg.role(r) is None else (leg.role(r).joint, leg.role(r).sign)) for r in LEG_ROLES}


def test_the_shipped_npc_urdf_is_the_generators_output_of_body_py():
    assert NPC_URDF.read_text() == npc_urdf()


def test_npc_map_masses_and_standing_pose(npc):
    m = npc.map
    assert (m.pelvis, m.torso, m.left.foot, m.right.foot) == ("pelvis", "torso", "foot_l", "foot_r")
    assert _roles(m.left) == {
        "hip_pitch": ("hip_l_flex", 1.0),
        "hip_roll": ("hip_l_abd", -1.0),
        "hip_yaw": ("hip_l_twist", 1.0),
        "knee": ("knee_l_flex", 1.0),
        "ankle_pitch": ("ankle_l_pitch", 1.0),
        "ankle_roll": ("ankle_l_roll", 1.0),
    }
    assert m.mass == pytest.approx(60.0) and len(npc.masses) == 12
    assert m.standing_height == pytest.approx(0.97)  # body.py's STANDING_PELVIS_HEIGHT
    assert npc.num_dofs == 29 and len(npc.frames) == 12  # 5 Euler joints x 2 + 2 ankles x 1 frame links
    skel = npc.build_skeleton()
    assert skel.getBodyNode("foot_l").getWorldTransform().translation()[2] == pytest.approx(0.08)
    assert np.allclose(m.left.contacts[:, 2], -0.08) and len(m.left.contacts) == 4


def test_g1_map_frames_and_mass(g1):
    m = g1.map
    assert g1.up_axis == "z" and g1.forward_axis == "x"
    assert (m.pelvis, m.torso) == ("pelvis", "torso_link")
    for side in ("left", "right"):
        leg = getattr(m, side)
        assert leg.foot == f"{side}_ankle_roll_link"
        assert _roles(leg) == {
            r: (f"{side}_{r}_joint" if r != "knee" else f"{side}_knee_joint", 1.0) for r in LEG_ROLES
        }
        assert len(leg.contacts) == 4 and np.allclose(leg.contacts[:, 2], -0.035)  # 4 sphere bottoms
    assert m.mass == pytest.approx(33.34, abs=0.01)  # not 37.3: 4 phantom sensor frames welded
    assert sorted(f.link for f in g1.frames) == ["d435_link", "imu_in_pelvis", "imu_in_torso", "mid360_link"]
    assert g1.num_dofs == 35 and m.standing_height == pytest.approx(0.757 + 0.035, abs=0.002)
    assert g1.effort_limits[m.left.knee.dof] == 139 and g1.effort_limits[m.left.ankle_pitch.dof] == 35
    assert list(g1.effort_limits[:6]) == [0.0] * 6


def test_human_is_y_up_its_frames_are_weighed_and_its_mass_is_its_bodies(human):
    m = human.map
    assert human.up_axis == "y" and human.forward_axis == "x"
    assert m.mass == pytest.approx(74.712)  # not 93.7: the 19 virtual links are frames
    assert len([f for f in human.frames if f.action == "weighted"]) == 19
    assert (m.left.hip_pitch.joint, m.left.knee.joint, m.left.ankle_pitch.joint) == (
        "left_hip_Z",
        "left_knee_Z",
        "left_ankle_Z",
    )
    # hip_Z and knee_Z + = flexion: the thigh forward (against +y), the shin back (along +y)
    assert (m.left.hip_pitch.sign, m.left.knee.sign) == (-1.0, 1.0)
    assert m.left.hip_roll.sign == -m.right.hip_roll.sign  # mirrored axes
    # the foot mesh's box: its sole 0.0765 m below the ankle, 0.27 m long
    assert np.allclose(m.left.contacts[:, 1], -0.0765, atol=1e-3)
    assert np.ptp(m.left.contacts[:, 0]) == pytest.approx(0.27, abs=0.01)
    skel = human.build_skeleton()
    for leg in m.legs:
        tf = skel.getBodyNode(leg.foot).getWorldTransform()
        z = (leg.contacts @ tf.rotation().T + tf.translation())[:, 2]
        assert np.allclose(z, 0.0, atol=1e-6)
    assert skel.getBodyNode(m.left.foot).getWorldTransform().translation()[1] > 0  # left is +y


def _renamed_npc(tmp_path):
    """Write the NPC's URDF with every name meaningless and the right leg's elements before the left's."""
    robot = ET.fromstring(npc_urdf())  # noqa: S314 (our own text)
    names = sorted(el.get("name") for el in robot if el.tag in ("link", "joint"))
    rename = {n: f"q{i:02d}" for i, n in enumerate(names)}
    elements = list(robot)
    right = [el for el in elements if re.search(r"_r(_|$)", el.get("name", ""))]
    for el in robot.iter():
        for key in ("name", "link"):
            if el.get(key) in rename:
                el.set(key, rename[el.get(key)])
    for el in elements:
        robot.remove(el)
    robot.extend(elements[:1] + right + [el for el in elements[1:] if el not in right])
    path = tmp_path / "x.urdf"
    path.write_text(ET.tostring(robot, encoding="unicode"))
    return path, rename


def test_a_urdf_of_meaningless_names_and_swapped_legs_maps_the_same(tmp_path, npc):
    path, rename = _renamed_npc(tmp_path)
    text = path.read_text()
    assert "knee" not in text and text.index(rename["hip_r_flex"]) < text.index(rename["hip_l_flex"])
    model = RobotModel(ModelConfig(urdf=str(path)))
    for side in ("left", "right"):
        want, got = getattr(npc.map, side), getattr(model.map, side)
        assert got.foot == rename[want.foot]
        for r in LEG_ROLES:
            assert (got.role(r).joint, got.role(r).sign) == (rename[want.role(r).joint], want.role(r).sign)
    assert model.map.torso == rename["torso"] and model.map.mass == pytest.approx(60.0)


def test_overrides_up_and_forward(tmp_path, human):
    roles = {"left": {"hip_yaw": "left_hip_X", "hip_roll": "left_hip_Y"}}
    model = RobotModel(ModelConfig.from_dict({"urdf": HUMAN, "up": "y", "forward": "x", "roles": roles}))
    assert (model.map.left.hip_yaw.joint, model.map.left.hip_roll.joint) == ("left_hip_X", "left_hip_Y")
    assert model.map.right.knee == human.map.right.knee


def test_lock_welds_joints_at_zero_and_keeps_the_mass(g1):
    model = RobotModel(ModelConfig(urdf=G1, lock=(r"waist_.*", r".*_(shoulder|elbow|wrist)_.*")))
    assert model.num_dofs == 6 + 12 and len(model.locked) == 17
    assert model.map.mass == pytest.approx(g1.map.mass)
    assert model.map.torso == "pelvis"  # no moving trunk joint left
    assert model.map.left.knee.joint == "left_knee_joint"


def _collision_shapes(skel):
    out = {}
    for i in range(skel.getNumBodyNodes()):
        body = skel.getBodyNode(i)
        kinds = [n.getShape().getType() for n in body.getShapeNodes() if n.hasCollisionAspect()]
        if kinds:
            out[body.getName()] = sorted(kinds)
    return out


def test_collision_settings(g1):
    assert _collision_shapes(g1.build_skeleton()) == {
        f"{s}_ankle_roll_link": ["SphereShape"] * 4 for s in ("left", "right")
    }
    prim = RobotModel(ModelConfig(urdf=G1, collision="primitives"))
    shapes = _collision_shapes(prim.build_skeleton())
    assert len(shapes) > 10 and not any("MeshShape" in k for k in shapes.values())
    assert "BoxShape" in shapes["torso_link"]
    assert any("replaced by its bounding box" in n for n in prim.collision_notes)


def test_human_feet_get_the_box_of_their_visual_mesh(human):
    assert _collision_shapes(human.build_skeleton()) == {"left_foot": ["BoxShape"], "right_foot": ["BoxShape"]}
    assert human.collision_notes == [
        f"{s}_foot: no collision geometry, given the bounding box of its visuals" for s in ("left", "right")
    ]
    assert "<visual>" in human.text and "<visual>" not in human.sim_text and "package://" not in human.sim_text


def test_npc_ga_model_prints_the_map_as_text_and_json(capsys):
    assert main(["model", HUMAN]) == 0
    out = capsys.readouterr().out
    assert "up y, forward x" in out and "mass 74.71 kg in 18 bodies; 42 DoFs" in out
    assert re.search(r"knee\s+left_knee_Z\s+\+1\s+right_knee_Z\s+\+1", out)
    assert "frames (19):" in out
    assert main(["model", G1, "--json", "--lock", "waist_.*"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["map"]["left"]["knee"]["joint"] == "left_knee_joint" and data["dofs"] == 32
    assert data["locked"] == ["waist_yaw_joint", "waist_roll_joint", "waist_pitch_joint"]
    assert data["mass"] == pytest.approx(33.34, abs=0.01) and len(data["frames"]) == 4


def test_npc_ga_model_prints_the_exact_error(tmp_path, capsys):
    (tmp_path / "bad.urdf").write_text("<robot><link name='a'></robot>")
    assert main(["model", str(tmp_path / "bad.urdf")]) == 2
    err = capsys.readouterr().err
    assert err == f"npc-ga model: bad config: {tmp_path / 'bad.urdf'}: line 1, column 25: bad XML: mismatched tag\n"


def test_the_npc_through_the_urdf_path_has_the_built_in_bodies(npc):
    """Every body of npc.urdf, standing, has the built-in NPC's mass, centre of mass and inertia (world axes),
    and its joints' limits: the same robot through the loader as through npc_ga/sim/body.py."""
    from npc_ga.sim import model as builtin
    from npc_ga.sim.config import SimConfig

    ref, _ = builtin.build_biped(SimConfig())
    ref.setPositions(builtin.standing_positions(ref, _))
    skel = npc.build_skeleton()
    for name in builtin.BODY_NAMES:
        a, b = ref.getBodyNode(name), skel.getBodyNode(name)
        assert b.getMass() == pytest.approx(a.getMass(), rel=1e-9), name
        assert np.allclose(b.getCOM(), a.getCOM(), atol=1e-9), name
        rot_a, rot_b = a.getWorldTransform().rotation(), b.getWorldTransform().rotation()
        inertia_a = rot_a @ a.getInertia().getMoment() @ rot_a.T
        inertia_b = rot_b @ b.getInertia().getMoment() @ rot_b.T
        assert np.allclose(inertia_b, inertia_a, atol=1e-9), name
    for i in range(6, ref.getNumDofs()):
        dof = ref.getDof(i)
        other = skel.getDof(dof.getName())
        assert other is not None, dof.getName()
        assert other.getPositionLowerLimit() == pytest.approx(dof.getPositionLowerLimit())
        assert other.getPositionUpperLimit() == pytest.approx(dof.getPositionUpperLimit())
