"""The compiled per-step kernels equal their Python forms bit for bit, and refuse bad arrays."""

import numpy as np
import pytest

from npc_ga.sim.controller import _episode
from npc_ga.sim.controller._servo import ServoKernel
from npc_ga.sim.controller._simbicon import SimbiconCore
from npc_ga.sim.controller.config import ControllerConfig
from npc_ga.sim.controller.reward import Reward
from npc_ga.sim.controller.servo import Servo

from .helpers import random_policy_states
from .kernel_reference import ReferenceStep, torso_cos_tilt


def numpy_servo(p, v, kd_eff, limit, couplings):
    """The servo law of servo.py in numpy: clip, then each coupling, then its own clip."""
    hi = limit.copy()
    for d, _ in couplings:
        hi[d] = np.inf
    tau = np.maximum(np.minimum(p - kd_eff * v, hi), -hi)
    for d, s in couplings:
        tau[d] = np.clip(tau[d] - tau[s], -limit[d], limit[d])
    return tau


def test_servo_equals_its_numpy_law(rng):
    n = 30
    servo = Servo(rng.uniform(0.005, 5.0, n), physics_dt=0.005)
    for _ in range(200):
        kd = rng.uniform(0, 200, n) * (rng.uniform(size=n) < 0.9)
        limit = rng.uniform(0, 300, n) * (rng.uniform(size=n) < 0.8)
        dst = rng.choice(n, 3, replace=False)
        couplings = tuple((int(d), int(s)) for d, s in zip(dst, (dst + 1) % n))
        servo.set_gains(kd, limit, couplings)
        p, v = rng.normal(0, 400, n), rng.normal(0, 20, n)
        got = servo.torques(p, v)
        assert np.array_equal(got, numpy_servo(p, v, servo.effective_gain(kd), limit, couplings))


def test_servo_keeps_nan_so_that_the_episode_sees_it():
    servo = Servo(np.ones(3), physics_dt=0.01)
    servo.set_gains(np.ones(3), np.full(3, 5.0), ())
    assert np.isnan(servo.torques(np.array([np.nan, 1.0, 100.0]), np.zeros(3))).tolist() == [True, False, False]


@pytest.mark.parametrize(
    "p, v, match",
    [
        (np.zeros(2), np.zeros(3), "p: expected 3 contiguous float64"),
        (np.zeros(3), np.zeros(3, dtype=np.float32), "v: expected 3 contiguous float64"),
        (np.zeros(6)[::2], np.zeros(3), "contiguous"),
    ],
)
def test_servo_kernel_names_a_bad_array(p, v, match):
    kernel = ServoKernel(np.zeros(3), np.zeros(3), np.ones(3))
    with pytest.raises((ValueError, BufferError), match=match):
        kernel.torques(p, v)


def test_servo_kernel_refuses_couplings_outside_the_dofs():
    kernel = ServoKernel(np.zeros(3), np.zeros(3), np.ones(3))
    with pytest.raises(ValueError, match=r"pairs\[0\]: DoF indices \(3, 0\) outside 0..2"):
        kernel.set(np.zeros(3), np.zeros(3), np.zeros(3), ((3, 0, 1.0),))


def test_simbicon_step_equals_the_python_reference(csim, rng):
    """Random genomes driven through random states and contacts: the same torques and stances."""
    d = csim.dofs
    for _ in range(40):
        policy = csim.policy(rng.uniform(0, 1, len(csim.table)))
        ref = ReferenceStep(policy)
        got, want = np.zeros(d), np.zeros(d)
        for q, com, com_v, feet, contact in random_policy_states(rng, csim._q0, 150):
            switched = policy.act(q, com, com_v, *feet, *contact, got)
            assert switched == ref.act(q.tolist(), com, com_v, feet, contact, want)
            assert got.tobytes() == want.tobytes()
            assert (policy.stance, policy.steps) == (ref.stance, ref.steps)


def test_simbicon_core_names_bad_inputs(csim):
    policy = csim.policy(np.full(len(csim.table), 0.5))
    d = csim.dofs
    ok = (np.zeros(d), np.zeros(3), np.zeros(3), np.zeros(3), np.zeros(3), True, True)
    with pytest.raises(ValueError, match=f"q: expected {d} contiguous float64"):
        policy.act(np.zeros(d - 1), *ok[1:], np.zeros(d))
    with pytest.raises(ValueError, match="com_vel: expected 3"):
        policy.act(ok[0], ok[1], np.zeros(4), *ok[3:], np.zeros(d))
    with pytest.raises(ValueError, match="p_torque"):
        policy.act(*ok, np.zeros(d, dtype=np.float32))
    with pytest.raises(ValueError, match="params: expected 18 values"):
        SimbiconCore(d, 0.02, [0.0] * 3, policy.legs, [[(), ()], [(), ()]])
    with pytest.raises(ValueError, match="legs: DoF index"):
        SimbiconCore(d, 0.02, [0.0] * 18, [[d] * 10, [0] * 10], [[(), ()], [(), ()]])


def episode_kernel(cfg: ControllerConfig, dofs: int, max_v2=1e4, max_q2=1e8, fall=0.5, flight=1.3, cos_fall=0.5):
    r = Reward(cfg)
    return _episode.EpisodeKernel(
        dofs, max_v2, max_q2, fall, flight, cos_fall, r.target, r.progress, r.track, r.alive, r.upright, r.effort
    )


def test_episode_kernel_equals_the_python_tilt_and_reward(csim, rng):
    """Over random states: the same tilt, decisions and summed reward as the Python forms, bit for bit."""
    import math

    cfg = ControllerConfig()
    reward = Reward(cfg)
    kernel = episode_kernel(cfg, csim.dofs)
    x0 = float(csim._q0[3])
    kernel.reset(x0)
    total, min_cos, last_x, acted = 0.0, 1.0, x0, 0
    for _ in range(2000):
        q = csim._q0 + rng.normal(0, 0.5, csim.dofs)
        q[5] = rng.uniform(0.3, 1.5)
        if rng.uniform() < 0.05:
            q[:3] = 0.0
        v = rng.normal(0, 15.0, csim.dofs)
        state = kernel.observe(q, v)
        cos_tilt = torso_cos_tilt(q.tolist())
        if v.dot(v) >= 1e4:
            assert state == _episode.UNSTABLE
            continue
        assert kernel.cos_tilt == cos_tilt
        want = _episode.FALL if (q[5] < 0.5 or cos_tilt < 0.5) else _episode.FLIGHT if q[5] > 1.3 else _episode.OK
        assert state == want
        if state == _episode.OK:
            com_v, effort, grounded = rng.normal(0, 1.5, 3), float(rng.uniform()), bool(rng.integers(2))
            kernel.reward(com_v, effort, grounded)
            total += reward.step(float(com_v[0]), math.acos(min(cos_tilt, 1.0)), effort, grounded)
            min_cos, last_x, acted = min(min_cos, cos_tilt), float(q[3]), acted + 1
            assert (kernel.total, kernel.min_cos, kernel.last_x) == (total, min_cos, last_x)
    assert acted > 100


def test_episode_kernel_calls_nan_and_huge_states_unstable(csim):
    kernel = episode_kernel(ControllerConfig(), csim.dofs)
    q, v = csim._q0.copy(), np.zeros(csim.dofs)
    assert kernel.observe(q, v) == _episode.OK
    for bad in (np.nan, 1e5):
        v[7] = bad
        assert kernel.observe(q, v) == _episode.UNSTABLE


def test_episode_kernel_names_bad_inputs(csim):
    kernel = episode_kernel(ControllerConfig(), csim.dofs)
    with pytest.raises(ValueError, match=f"v: expected at least {csim.dofs} contiguous float64"):
        kernel.observe(csim._q0, np.zeros(3))
    with pytest.raises(ValueError, match="dofs: expected at least 9"):
        episode_kernel(ControllerConfig(), 4)
