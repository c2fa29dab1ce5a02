"""Episode conditions: common random numbers within a generation, new ones across generations."""

import numpy as np
import pytest

from npc_ga.errors import ConfigError
from npc_ga.sim.controller import conditions
from npc_ga.sim.controller.config import ControllerConfig

DOFS = 29


def same(a, b):
    return all(
        np.array_equal(getattr(a, f), getattr(b, f)) for f in ("pose_noise", "velocity_noise", "push_force")
    ) and (a.push_start, a.push_duration, a.friction) == (b.push_start, b.push_duration, b.friction)


def test_same_keys_give_identical_conditions():
    cfg = ControllerConfig()
    assert same(conditions.draw(cfg, 5, 3, 1, DOFS), conditions.draw(cfg, 5, 3, 1, DOFS))


def test_generations_episodes_seeds_and_purposes_differ():
    cfg = ControllerConfig()
    base = conditions.draw(cfg, 5, 3, 1, DOFS)
    for other in (
        conditions.draw(cfg, 5, 4, 1, DOFS),
        conditions.draw(cfg, 5, 3, 2, DOFS),
        conditions.draw(cfg, 6, 3, 1, DOFS),
        conditions.draw(cfg, 5, 3, 1, DOFS, conditions.TEST),
    ):
        assert not same(base, other)


def test_ranges_follow_the_config():
    cfg = ControllerConfig(
        push_impulse=30.0,
        push_duration=0.1,
        push_start_min=2.0,
        push_start_max=3.0,
        friction_low=0.5,
        friction_high=2.0,
        pose_noise=0.01,
    )
    for e in range(50):
        c = conditions.draw(cfg, 1, 0, e, DOFS)
        assert np.linalg.norm(c.push_force) == pytest.approx(300.0)
        assert c.push_force[2] == 0.0
        assert 2.0 <= c.push_start <= 3.0
        assert 0.5 <= c.friction <= 2.0
        assert np.all(c.pose_noise[:6] == 0.0)
        assert np.abs(c.pose_noise).max() < 0.1
        assert c.pushed


def test_changing_the_push_leaves_the_other_draws():
    a = conditions.draw(ControllerConfig(), 1, 2, 0, DOFS)
    b = conditions.draw(ControllerConfig(push_impulse=0.0), 1, 2, 0, DOFS)
    assert np.array_equal(a.pose_noise, b.pose_noise) and a.friction == b.friction
    assert not b.pushed


def test_nominal_has_nothing_random():
    c = conditions.nominal(DOFS)
    assert not c.pushed and c.friction is None
    assert not c.pose_noise.any() and not c.velocity_noise.any()


@pytest.mark.parametrize("key", ["seed", "generation", "episode"])
def test_bad_keys_are_refused(key):
    kwargs = {"seed": 1, "generation": 0, "episode": 0}
    kwargs[key] = -1
    with pytest.raises(ConfigError) as err:
        conditions.draw(ControllerConfig(), dofs=DOFS, **kwargs)
    assert err.value.field == f"conditions.{key}" and err.value.value == -1


def test_the_push_curriculum_scales_training_pushes_by_generation_only():
    cfg = ControllerConfig(push_from_generation=10, push_ramp_generations=4, push_impulse=20.0)
    assert [cfg.push_scale(g) for g in (0, 9, 10, 11, 13, 50)] == [0.0, 0.0, 0.25, 0.5, 1.0, 1.0]
    full = 20.0 / cfg.push_duration
    for g, scale in ((9, 0.0), (11, 0.5), (13, 1.0)):
        train = conditions.draw(cfg, 3, g, 0, 29)
        assert np.linalg.norm(train.push_force) == pytest.approx(scale * full)
        # the rest of the episode is what it would be without the curriculum
        plain = conditions.draw(ControllerConfig(push_impulse=20.0), 3, g, 0, 29)
        assert np.array_equal(train.pose_noise, plain.pose_noise) and train.push_start == plain.push_start
        # held-out trials always get the whole push
        assert np.linalg.norm(conditions.draw(cfg, 3, g, 0, 29, conditions.TEST).push_force) == pytest.approx(full)


def test_train_push_factor_scales_training_pushes_only():
    cfg = ControllerConfig(push_from_generation=10, push_ramp_generations=4, train_push_factor=1.5)
    assert [cfg.push_scale(g) for g in (9, 10, 13, 50)] == [0.0, 0.375, 1.5, 1.5]
    full = cfg.push_impulse / cfg.push_duration
    assert np.linalg.norm(conditions.draw(cfg, 3, 50, 0, 29).push_force) == pytest.approx(1.5 * full)
    for purpose in (conditions.VALIDATE, conditions.TEST):
        assert np.linalg.norm(conditions.draw(cfg, 3, 50, 0, 29, purpose).push_force) == pytest.approx(full)
    # at 1 (the default) the curriculum is unchanged bit for bit
    plain = ControllerConfig(push_from_generation=10, push_ramp_generations=4)
    assert [plain.push_scale(g) for g in (10, 11, 13)] == [0.25, 0.5, 1.0]


def test_a_bad_train_push_factor_is_named():
    with pytest.raises(ConfigError) as err:
        ControllerConfig(train_push_factor=-1.0)
    assert err.value.field == "controller.train_push_factor"
