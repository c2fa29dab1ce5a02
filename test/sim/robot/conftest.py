"""Shared data of the robot-description tests: the public models and small URDFs written per test."""

import pytest

from npc_ga.sim.robot.model import ModelConfig, RobotModel

G1 = "package://example-robot-data/robots/g1_description/urdf/g1_29dof_rev_1_0.urdf"
HUMAN = "package://example-robot-data/robots/human_description/robots/human.urdf"
BOX = '<inertial><mass value="{m}"/><inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial>'


def link(name, mass=1.0, extra=""):
    """Return a link with a small inertia (and `extra` XML inside)."""
    return f'<link name="{name}">{BOX.format(m=mass)}{extra}</link>'


def joint(name, parent, child, xyz="0 0 0", axis="0 1 0", kind="revolute"):
    """Return a joint with limits of +-1 rad and 50 N m."""
    return (
        f'<joint name="{name}" type="{kind}"><origin xyz="{xyz}" rpy="0 0 0"/><parent link="{parent}"/>'
        f'<child link="{child}"/><axis xyz="{axis}"/><limit lower="-1" upper="1" effort="50" velocity="10"/></joint>'
    )


def biped_parts():
    """Return (links, joints) of a small z-up biped: 3-DoF hips, knees, 2-DoF ankles, box feet."""
    foot = '<collision><origin xyz="0.05 0 -0.04"/><geometry><box size="0.2 0.08 0.02"/></geometry></collision>'
    links, joints = [link("pelvis", 5.0)], []
    for side, y in (("l", 0.1), ("r", -0.1)):
        links += [link(f"{side}_h1", 0.0), link(f"{side}_h2", 0.0)]
        links += [link(f"{side}_thigh", 3.0), link(f"{side}_shin", 2.0), link(f"{side}_a1", 0.0)]
        links.append(link(f"{side}_foot", 1.0, foot))
        joints += [
            joint(f"{side}_hip_yaw", "pelvis", f"{side}_h1", f"0 {y} -0.05", "0 0 1"),
            joint(f"{side}_hip_roll", f"{side}_h1", f"{side}_h2", axis="1 0 0"),
            joint(f"{side}_hip_pitch", f"{side}_h2", f"{side}_thigh", axis="0 1 0"),
            joint(f"{side}_knee", f"{side}_thigh", f"{side}_shin", "0 0 -0.4", "0 1 0"),
            joint(f"{side}_ankle_pitch", f"{side}_shin", f"{side}_a1", "0 0 -0.4", "0 1 0"),
            joint(f"{side}_ankle_roll", f"{side}_a1", f"{side}_foot", axis="1 0 0"),
        ]
    # knees bend backward: flexion is positive about +y
    return links, [j.replace('lower="-1" upper="1"', 'lower="0" upper="2"') if "_knee" in j else j for j in joints]


def write_urdf(tmp_path, links, joints, name="robot.urdf"):
    """Write a URDF of these links and joints (empty <inertial> of mass 0 removed) and return its path."""
    text = "<robot name='t'>" + "".join(links) + "".join(joints) + "</robot>"
    text = text.replace(BOX.format(m=0.0), "")
    path = tmp_path / name
    path.write_text(text)
    return path


@pytest.fixture(scope="session")
def g1():
    """The Unitree G1 of example-robot-data, loaded once."""
    return RobotModel(ModelConfig(urdf=G1))


@pytest.fixture(scope="session")
def human():
    """The human model of example-robot-data, loaded once."""
    return RobotModel(ModelConfig(urdf=HUMAN))


@pytest.fixture(scope="session")
def npc():
    """The built-in NPC through its URDF."""
    return RobotModel(ModelConfig())
