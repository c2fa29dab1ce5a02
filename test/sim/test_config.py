"""SimConfig: the paper's defaults, validation naming the field, and the dict round trip."""

import json
import math

import pytest

from npc_ga.errors import ConfigError
from npc_ga.sim import SimConfig


def test_defaults_are_the_papers_values():
    cfg = SimConfig()
    assert cfg.actuation == "external_force"
    assert cfg.control_dt == 0.02
    assert cfg.total_mass == 60.0
    assert cfg.friction == 10.0
    assert cfg.gravity == -9.81
    assert cfg.linear_drag == 0.0
    assert cfg.substeps * cfg.physics_dt == pytest.approx(cfg.control_dt)


def test_round_trip_through_json():
    cfg = SimConfig(actuation="joint_torque", physics_dt=0.005, max_genes=77, friction=2.5)
    data = json.loads(json.dumps(cfg.to_dict()))
    assert SimConfig.from_dict(data) == cfg
    assert SimConfig.from_dict({}) == SimConfig()


def test_whole_numbers_are_accepted_for_floats_and_ints():
    cfg = SimConfig.from_dict({"total_mass": 70, "max_genes": 300.0})
    assert cfg.total_mass == 70.0 and isinstance(cfg.total_mass, float)
    assert cfg.max_genes == 300 and isinstance(cfg.max_genes, int)


@pytest.mark.parametrize(
    "key, value",
    [
        ("physics_dt", 0.0),
        ("physics_dt", -0.01),
        ("physics_dt", 0.003),
        ("control_dt", math.nan),
        ("max_genes", 0),
        ("max_genes", 2.5),
        ("max_genes", True),
        ("total_mass", -1.0),
        ("friction", math.inf),
        ("gravity", 9.81),
        ("joint_damping", -0.1),
        ("fall_height", 1.5),
        ("max_speed", 0.0),
        ("torque_hip", "strong"),
        ("actuation", "magic"),
        ("fitness", "reward"),
    ],
)
def test_bad_value_names_field_value_and_range(key, value):
    with pytest.raises(ConfigError) as err:
        SimConfig.from_dict({key: value})
    assert err.value.field == f"sim.{key}"
    assert err.value.value is value or err.value.value == value or (isinstance(value, float) and math.isnan(value))
    assert err.value.allowed  # the message says what is allowed
    assert f"sim.{key}" in str(err.value)


def test_unknown_key_is_refused():
    with pytest.raises(ConfigError) as err:
        SimConfig.from_dict({"phyiscs_dt": 0.01})
    assert err.value.field == "sim.phyiscs_dt"
    assert "physics_dt" in err.value.allowed


def test_not_a_mapping_is_refused():
    with pytest.raises(ConfigError):
        SimConfig.from_dict([("physics_dt", 0.01)])


def test_config_is_frozen():
    with pytest.raises(AttributeError):
        SimConfig().friction = 1.0
