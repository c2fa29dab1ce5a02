"""Controller policies and their episodes: tables, decoding, torque limits, determinism."""

import hashlib
import json
import math
import subprocess
import sys

import numpy as np
import pytest

from npc_ga.errors import ConfigError
from npc_ga.sim.controller import conditions, simbicon
from npc_ga.sim.controller.config import ControllerConfig
from npc_ga.sim.controller.params import decode, encode, table_markdown
from npc_ga.sim.controller.policies import family
from npc_ga.sim.controller.reward import Reward

SHORT = {"episode_time": 1.0}


def fingerprint(facts) -> str:
    """Return a digest of every simulated number of an episode, bit for bit (wall time excluded)."""
    h = hashlib.sha256()
    h.update(np.array([facts.fitness, facts.reward, facts.distance, facts.sim_time, facts.max_tilt_deg]).tobytes())
    h.update(f"{facts.steps} {facts.end_reason.value} {facts.touchdowns}".encode())
    for name in ("times", "positions", "orientations", "joint_positions"):
        h.update(getattr(facts.trajectory, name).tobytes())
    return h.hexdigest()


def test_simbicon_table_is_well_formed():
    table, cls = family("simbicon")
    assert table is simbicon.PARAMETERS and cls is simbicon.SimbiconPolicy
    names = [p.name for p in table]
    assert len(names) == len(set(names)) == 23
    assert all(p.low < p.high and p.meaning for p in table)
    assert table_markdown(table).count("\n") == len(table) + 1


def test_decode_maps_zero_and_one_to_the_ends(rng):
    table = simbicon.PARAMETERS
    assert np.array_equal(decode(table, np.zeros(len(table))), [p.low for p in table])
    assert np.allclose(decode(table, np.ones(len(table))), [p.high for p in table])
    genes = rng.uniform(0, 1, len(table))
    assert np.allclose(encode(table, dict(zip((p.name for p in table), decode(table, genes)))), genes)


@pytest.mark.parametrize(
    "genes, field, allowed",
    [
        (np.full(22, 0.5), "controller.genes.shape", "(23,)"),
        (np.r_[np.full(22, 0.5), 1.5], "controller.genes[22] (arm_swing)", "[0, 1]"),
        (np.r_[-0.1, np.full(22, 0.5)], "controller.genes[0] (step_time)", "[0, 1]"),
        (np.r_[np.full(5, 0.5), np.nan, np.full(17, 0.5)], "controller.genes[5] (lateral_base)", "finite"),
    ],
)
def test_bad_genes_name_the_field_value_and_range(genes, field, allowed):
    with pytest.raises(ConfigError) as err:
        decode(simbicon.PARAMETERS, genes)
    assert err.value.field == field
    assert allowed in err.value.allowed


def test_encode_refuses_unknown_names_and_out_of_range_values():
    with pytest.raises(ConfigError, match="one of"):
        encode(simbicon.PARAMETERS, {"speed": 1.0})
    with pytest.raises(ConfigError, match="step_time"):
        encode(simbicon.PARAMETERS, {"step_time": 5.0})


def test_unknown_family_is_refused():
    with pytest.raises(ConfigError, match="controller.family"):
        family("spline")


def test_torques_stay_within_the_limits(csim, rng):
    """The servo's torque of any P term at any velocity is within each joint's limit."""
    for _ in range(20):
        policy = csim.policy(rng.uniform(0, 1, len(csim.table)))
        q = csim._q0 + rng.normal(0, 0.3, csim.dofs)
        v = rng.normal(0, 5.0, csim.dofs)
        p_torque = np.zeros(csim.dofs)
        policy.act(
            q,
            rng.normal(0, 0.1, 3),
            rng.normal(0, 1, 3),
            rng.normal(0, 0.1, 3),
            rng.normal(0, 0.1, 3),
            bool(rng.integers(2)),
            bool(rng.integers(2)),
            p_torque,
        )
        csim.servo.set_gains(*policy.gains())
        tau = csim.servo.torques(p_torque, v)
        assert np.all(np.isfinite(tau))
        assert np.all(tau[:6] == 0.0)
        assert np.all(np.abs(tau) <= csim.torque_limits + 1e-9)
        assert np.any(np.abs(tau) == csim.torque_limits)  # large errors saturate


def test_servo_clips_then_couples():
    from npc_ga.sim.controller.servo import Servo

    servo = Servo(np.array([1.0, 1.0, 1.0]), physics_dt=0.01)
    kd = np.array([0.0, 100.0, 0.0])
    assert servo.effective_gain(kd)[1] == pytest.approx(100.0 / 2.0)  # kd I / (I + kd dt)
    limit = np.array([10.0, 10.0, 4.0])
    servo.set_gains(kd, limit, ((2, 0),))  # DoF 2 cancels DoF 0's torque
    tau = servo.torques(np.array([30.0, 1.0, 1.0]), np.array([0.0, 0.1, 0.0]))
    assert tau[0] == 10.0  # clipped
    assert tau[1] == pytest.approx(1.0 - 50.0 * 0.1)
    assert tau[2] == -4.0  # 1 - 10, then clipped to its own limit
    tau = servo.torques(np.array([3.0, 0.0, 5.0]), np.zeros(3))
    assert tau[2] == pytest.approx(2.0)  # 5 - 3 within the limit: not clipped before the coupling


def test_episode_is_bit_identical_after_other_episodes(csim, rng):
    genes = rng.uniform(0, 1, len(csim.table))
    cond = conditions.draw(csim.cfg, 3, 0, 0, csim.dofs)
    first = csim.run(csim.policy(genes), cond, record=True)
    csim.run(csim.policy(rng.uniform(0, 1, len(csim.table))), conditions.draw(csim.cfg, 3, 1, 0, csim.dofs))
    again = csim.run(csim.policy(genes), cond, record=True)
    assert fingerprint(first) == fingerprint(again)


_CHILD = """
import json, sys, numpy as np
sys.path.insert(0, {test_dir!r})
from test_controller_policy import fingerprint
from npc_ga.sim.controller import conditions
from npc_ga.sim.controller.config import ControllerConfig
from npc_ga.sim.controller.runner import ControllerSimulator
sim = ControllerSimulator(ControllerConfig(**{short!r}))
genes = np.array(json.loads(sys.argv[1]))
print(fingerprint(sim.run(sim.policy(genes), conditions.draw(sim.cfg, 3, 2, 1, sim.dofs), record=True)))
"""


def fingerprint_in_child(genes, config: dict) -> str:
    """The fingerprint of episode (seed 3, generation 2, episode 1) of `genes`, simulated in a new
    process by a ControllerSimulator of ControllerConfig(**config)."""
    import os

    code = _CHILD.format(test_dir=os.path.dirname(__file__), short=config)
    out = subprocess.run(
        [sys.executable, "-c", code, json.dumps(list(genes))], capture_output=True, text=True, timeout=120, check=True
    )
    return out.stdout.strip()


def test_policy_is_deterministic_across_processes(csim):
    genes = simbicon_walker_guess()
    here = csim.run(csim.policy(genes), conditions.draw(csim.cfg, 3, 2, 1, csim.dofs), record=True)
    assert fingerprint_in_child(genes, SHORT) == fingerprint(here)


def simbicon_walker_guess() -> np.ndarray:
    """Return generic hand-set SIMBICON parameters (a start for tests, not a tuned walker)."""
    return encode(
        simbicon.PARAMETERS,
        {
            "step_time": 0.35,
            "swing_hip_base": 0.4,
            "swing_hip_cd": 0.0,
            "swing_hip_cv": 0.2,
            "lateral_base": 0.0,
            "lateral_cd": 0.5,
            "lateral_cv": 0.2,
            "swing_knee_early": 1.0,
            "swing_knee_late": 0.1,
            "knee_switch": 0.5,
            "stance_knee": 0.1,
            "stance_ankle": 0.0,
            "stance_ankle_late": 0.0,
            "swing_foot_pitch": 0.0,
            "pelvis_pitch": 0.05,
            "waist_flex": 0.0,
            "torso_kp": 800.0,
            "torso_kd": 80.0,
            "swing_hip_kp": 300.0,
            "swing_hip_cap": 0.6,
            "stance_ankle_kp": 200.0,
            "arm_swing": 0.2,
            "min_phase": 0.5,
        },
    )


def test_recorded_episode_has_a_frame_per_step_acted(csim):
    facts = csim.run(csim.policy(simbicon_walker_guess()), csim.nominal(), record=True, record_torques=True)
    assert facts.trajectory.frames == facts.steps + 1  # the start, then one per control step survived
    assert facts.torques.shape == (facts.steps * csim.cfg.substeps, csim.dofs)  # one row per physics step
    assert facts.touchdowns >= 1  # the state machine switched stance
    assert 0.0 < facts.max_torque_ratio <= 1.0 + 1e-9


def test_evaluate_is_the_mean_over_episodes(csim):
    genes = simbicon_walker_guess()
    conds = [conditions.draw(csim.cfg, 1, 0, e, csim.dofs) for e in range(2)]
    ev = csim.evaluate(genes, conds, steps=30)
    assert len(ev.episodes) == 2
    assert ev.fitness == pytest.approx(np.mean([f.fitness for f in ev.episodes]))
    with pytest.raises(ConfigError, match="conditions"):
        csim.evaluate(genes, [])
    with pytest.raises(ConfigError, match="controller.genes"):
        csim.evaluate(np.full(23, 2.0), conds)


def test_distance_times_steps_is_available():
    from npc_ga.sim.controller.runner import ControllerSimulator

    sim = ControllerSimulator(ControllerConfig(fitness="distance_x_steps", **SHORT))
    f = sim.run(sim.policy(simbicon_walker_guess()), sim.nominal(), steps=50)
    assert f.fitness == pytest.approx(max(0.0, f.distance) * f.steps)


def test_reward_ranks_walking_above_standing_and_pays_nothing_in_flight():
    r = Reward(ControllerConfig())
    walk, stand = r.step(1.0, 0.0, 0.0, True), r.step(0.0, 0.0, 0.0, True)
    assert walk > 0.0 > stand
    assert r.step(1.0, 0.0, 0.0, False) == 0.0
    assert r.step(3.0, 0.0, 0.0, True) < walk  # running past the target does not pay
    assert r.step(1.0, 0.5, 0.5, True) < walk  # tilt and effort cost
    assert math.isfinite(r.step(1.0, math.pi, 1.0, True))


def test_torso_tilt_from_positions_matches_dart(csim, rng):
    from .kernel_reference import torso_cos_tilt

    torso = csim.skeleton.getBodyNode("torso")
    for _ in range(10):
        q = csim._q0 + rng.normal(0.0, 0.5, csim.dofs)
        csim.skeleton.setPositions(q)
        assert torso_cos_tilt(q.tolist()) == pytest.approx(torso.getWorldTransform().rotation()[2, 2], abs=1e-12)
