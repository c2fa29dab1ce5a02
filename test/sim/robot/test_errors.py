"""Bad descriptions fail with the file, the element and what is wrong; frames and point masses do not."""

import pytest

from npc_ga.errors import ConfigError
from npc_ga.sim.robot.errors import ModelError
from npc_ga.sim.robot.model import ModelConfig, RobotModel

from .conftest import biped_parts, joint, link, write_urdf


def _load(path, **kw):
    return RobotModel(ModelConfig(urdf=str(path), **kw))


def _error(path, **kw) -> ModelError:
    with pytest.raises(ModelError) as info:
        _load(path, **kw)
    assert str(path) in str(info.value)
    return info.value


def test_bad_xml_names_its_line(tmp_path):
    path = tmp_path / "bad.urdf"
    path.write_text("<robot name='t'>\n<link name='a'>\n</robot>\n")
    err = _error(path)
    assert err.element == "line 3, column 3"
    assert "bad XML: mismatched tag" in str(err)


def test_a_missing_file_and_an_unknown_package(tmp_path):
    err = _error(tmp_path / "nothing.urdf")
    assert "cannot read the file" in str(err) and "nothing.urdf does not exist" in str(err)
    with pytest.raises(ModelError, match="package 'no_such_pkg' is unknown"):
        RobotModel(ModelConfig(urdf="package://no_such_pkg/robot.urdf"))


def test_a_robot_fixed_to_the_world_has_no_floating_base(tmp_path):
    links, joints = biped_parts()
    links.append('<link name="world"/>')
    joints.append(joint("anchor", "world", "pelvis", kind="fixed"))
    err = _error(write_urdf(tmp_path, links, joints))
    assert err.element == "joint 'anchor'"
    assert "no floating base: the robot is fixed to the world by this 'fixed' joint" in err.problem


def test_two_roots_and_a_dangling_joint(tmp_path):
    links, joints = biped_parts()
    links.append(link("stray"))
    assert "several root links ['pelvis', 'stray']" in str(_error(write_urdf(tmp_path, links, joints)))
    links, joints = biped_parts()
    joints.append(joint("loose", "pelvis", "ghost"))
    err = _error(write_urdf(tmp_path, links, joints))
    assert (err.element, err.problem) == ("joint 'loose'", "its child link 'ghost' does not exist")


def test_a_negative_mass_and_a_non_positive_inertia(tmp_path):
    links, joints = biped_parts()
    links[links.index(link("l_shin", 2.0))] = link("l_shin", -2.0)
    err = _error(write_urdf(tmp_path, links, joints))
    assert (err.element, err.problem) == ("link 'l_shin'", "negative mass -2.0 kg")
    links, joints = biped_parts()
    bad = link("l_shin", 2.0).replace('ixx="0.01"', 'ixx="-0.01"')
    links[links.index(link("l_shin", 2.0))] = bad
    err = _error(write_urdf(tmp_path, links, joints))
    assert err.element == "link 'l_shin'" and "its inertia is not positive definite (ixx=-0.01" in err.problem


def test_zero_mass_on_a_moving_link_is_an_error_but_on_a_fixed_joint_a_frame(tmp_path):
    links, joints = biped_parts()
    links[links.index(link("l_shin", 2.0))] = link("l_shin", 0.0).replace("<link", "<link ")
    text_links = [
        s.replace('<link  name="l_shin">', '<link name="l_shin"><inertial><mass value="0"/></inertial>') for s in links
    ]
    err = _error(write_urdf(tmp_path, text_links, joints))
    assert (err.element, err.problem) == (
        "link 'l_shin'",
        "zero mass on a link that moves (joint 'l_knee' is revolute)",
    )
    links, joints = biped_parts()
    links.append('<link name="camera"><inertial><mass value="0"/></inertial></link>')
    joints.append(joint("camera_joint", "pelvis", "camera", "0.1 0 0.1", kind="fixed"))
    model = _load(write_urdf(tmp_path, links, joints))
    assert [f.describe() for f in model.frames if f.link == "camera"] == [
        "camera: welded into pelvis (fixed joint camera_joint)"
    ]


def test_no_two_legs(tmp_path):
    links = [link("pelvis", 5.0), link("arm", 1.0)]
    joints = [joint("shoulder", "pelvis", "arm", "0 0.2 0")]
    err = _error(write_urdf(tmp_path, links, joints))
    assert err.element == "legs" and err.problem.startswith("no two legs found")


def test_a_role_that_cannot_be_found_is_named(tmp_path):
    links, joints = biped_parts()
    joints = [j.replace('type="revolute"', 'type="fixed"') if '"l_knee"' in j else j for j in joints]
    err = _error(write_urdf(tmp_path, links, joints))
    assert err.element == "role left.knee"
    assert "cannot be found" in err.problem and "set model.roles: {left.knee: JOINT}" in err.problem


def test_mjcf_is_refused_with_the_reason(tmp_path):
    path = tmp_path / "m.xml"
    path.write_text("<mujoco><worldbody><body><freejoint/></body></worldbody></mujoco>")
    with pytest.raises(ModelError, match="dartpy 6.20: its MjcfParser welds the root body to the world"):
        RobotModel(ModelConfig(mjcf=str(path)))


def test_config_errors_are_named(tmp_path):
    with pytest.raises(ConfigError, match=r"^model\.collision='none' is invalid"):
        ModelConfig(collision="none")
    with pytest.raises(ConfigError, match=r"^model\.sdf="):
        ModelConfig(urdf="a.urdf", sdf="a.sdf")
    with pytest.raises(ConfigError, match=r"^model\.roles\.left\.elbow="):
        ModelConfig.from_dict({"roles": {"left": {"elbow": "j"}}})
    with pytest.raises(ConfigError, match=r"^model\.forward='z' is invalid: must be an axis at right angles"):
        ModelConfig(up="z", forward="z")
    with pytest.raises(ConfigError, match=r"^model\.colour="):
        ModelConfig.from_dict({"colour": "red"})
    path = write_urdf(tmp_path, *biped_parts())
    with pytest.raises(ConfigError, match=r"^model\.lock='arm_.\*' is invalid: must be a regular expression that"):
        _load(path, lock=("arm_.*",))


def test_missing_effort_limits_are_warnings(tmp_path):
    links, joints = biped_parts()
    joints = [j.replace('effort="50"', "") if '"r_knee"' in j else j for j in joints]
    model = _load(write_urdf(tmp_path, links, joints))
    assert model.warnings == ["joint 'r_knee' has no effort limit: its torque is not limited"]
    knee = model.map.right.knee.dof
    assert model.effort_limits[knee] == float("inf") and model.effort_limits[model.map.left.knee.dof] == 50.0
