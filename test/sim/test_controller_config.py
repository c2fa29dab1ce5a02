"""ControllerConfig: defaults valid, round trips, and bad values named with their range."""

import pytest

from npc_ga.errors import ConfigError
from npc_ga.sim.controller.config import ControllerConfig


def test_defaults_round_trip_through_a_dict():
    cfg = ControllerConfig()
    assert ControllerConfig.from_dict(cfg.to_dict()) == cfg
    assert cfg.substeps == 4
    assert cfg.control_steps == round(cfg.episode_time / cfg.control_dt)


def test_integers_given_for_floats_keep_types():
    cfg = ControllerConfig.from_dict({"episode_time": 8, "episodes": 3.0})
    assert isinstance(cfg.episode_time, float) and cfg.episode_time == 8.0
    assert isinstance(cfg.episodes, int) and cfg.episodes == 3


@pytest.mark.parametrize(
    "key, value, allowed",
    [
        ("episodes", 0, "[1, 1000]"),
        ("episodes", 2.5, "an integer"),
        ("episode_time", -1.0, "(0.0, 3600.0]"),
        ("target_speed", float("nan"), "finite"),
        ("w_alive", "x", "a finite number"),
        ("family", "spline", "one of"),
        ("fitness", "distance", "one of"),
        ("physics_dt", 0.003, "control_dt / n"),
        ("push_start_max", 0.5, ">= push_start_min"),
        ("friction_high", 0.5, ">= friction_low"),
    ],
)
def test_bad_values_name_field_value_and_range(key, value, allowed):
    with pytest.raises(ConfigError) as err:
        ControllerConfig.from_dict({key: value})
    assert err.value.field == f"controller.{key}"
    assert allowed in err.value.allowed
    assert repr(value) in str(err.value) or str(value) in str(err.value)


def test_unknown_key_and_non_mapping_are_refused():
    with pytest.raises(ConfigError, match="controller.speed"):
        ControllerConfig.from_dict({"speed": 1.0})
    with pytest.raises(ConfigError, match="a mapping"):
        ControllerConfig.from_dict([1, 2])


def test_replace_validates_again():
    with pytest.raises(ConfigError, match="controller.episodes"):
        ControllerConfig().replace(episodes=-1)
