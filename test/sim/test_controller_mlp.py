"""The neural-network policy family: its table, its compiled step against the reference, its episodes."""

import numpy as np
import pytest

from npc_ga.config import RunConfig
from npc_ga.errors import ConfigError
from npc_ga.sim.controller import conditions, mlp
from npc_ga.sim.controller._mlp import MlpCore
from npc_ga.sim.controller.config import ControllerConfig
from npc_ga.sim.controller.params import decode
from npc_ga.sim.controller.policies import family
from npc_ga.sim.controller.runner import ControllerSimulator

from .helpers import random_policy_states
from .kernel_reference import MlpReference
from .test_controller_policy import fingerprint, fingerprint_in_child

SHORT = {"family": "mlp", "episode_time": 1.0}
N_PARAMS = 1 + mlp.HIDDEN * (len(mlp.INPUTS) + 1) + len(mlp.OUTPUTS) * (mlp.HIDDEN + 1)


@pytest.fixture(scope="module")
def msim():
    return ControllerSimulator(ControllerConfig(**SHORT))


def test_mlp_table_is_well_formed():
    table, cls = family("mlp")
    assert table is mlp.PARAMETERS and cls is mlp.MlpPolicy
    names = [p.name for p in table]
    assert len(names) == len(set(names)) == N_PARAMS == 252
    assert all(p.low < p.high and p.meaning for p in table)
    # every weight and bias is 0 at gene 0.5: the centre of the search is the standing servo
    assert np.all(decode(table, np.full(N_PARAMS, 0.5))[1:] == 0.0)


def test_mlp_step_equals_the_python_reference(msim, rng):
    """Random networks through random states and contacts: the same torques, inputs and touchdowns."""
    d = msim.dofs
    for _ in range(20):
        params = decode(msim.table, rng.uniform(0, 1, N_PARAMS))
        policy = mlp.MlpPolicy(params, msim.dof_names, msim.torque_limits, 0.02)
        ref = MlpReference(params, msim.dof_names, 0.02)
        got, want = np.zeros(d), np.zeros(d)
        for q, com, com_v, feet, contact in random_policy_states(rng, msim._q0, 100):
            assert policy.act(q, com, com_v, *feet, *contact, got) is False
            x = ref.act(q.tolist(), com, com_v, feet, contact, want)
            assert got.tobytes() == want.tobytes()
            assert policy.observation() == tuple(x)
            assert policy.steps == ref.steps


def test_zero_weights_hold_the_standing_targets(msim):
    policy = msim.policy(np.full(N_PARAMS, 0.5))
    p = np.zeros(msim.dofs)
    q = msim._q0.copy()
    policy.act(q, np.zeros(3), np.zeros(3), np.zeros(3), np.zeros(3), True, True, p)
    idx = {n: i for i, n in enumerate(msim.dof_names)}
    for dof, centre, _, kp, _ in mlp.OUTPUTS:
        assert p[idx[dof]] == pytest.approx(kp * centre)
    for dof, target, kp, _ in mlp.FIXED:
        assert p[idx[dof]] == pytest.approx(kp * target)
    assert np.all(p[:6] == 0.0)
    kd, limit, couplings = policy.gains()
    actuated = msim.torque_limits > 0
    assert np.all(kd[actuated] > 0) and np.all(kd[~actuated] == 0) and couplings == ()
    assert np.array_equal(limit, msim.torque_limits)


def test_touchdowns_count_landings_after_a_step_in_the_air(msim):
    policy = msim.policy(np.full(N_PARAMS, 0.5))
    p, z = np.zeros(msim.dofs), np.zeros(3)
    # left up, left down, right up, right down, both stay: two touchdowns
    for left, right in ((False, True), (True, True), (True, False), (True, True), (True, True)):
        policy.act(msim._q0, z, z, z, z, left, right, p)
    assert policy.steps == 2
    policy.reset()
    assert policy.steps == 0


def test_mlp_core_names_bad_inputs(msim):
    policy = msim.policy(np.full(N_PARAMS, 0.5))
    d = msim.dofs
    ok = (np.zeros(d), np.zeros(3), np.zeros(3), np.zeros(3), np.zeros(3), True, True)
    with pytest.raises(ValueError, match=f"q: expected {d} contiguous float64"):
        policy.act(np.zeros(d - 1), *ok[1:], np.zeros(d))
    with pytest.raises(ValueError, match="p_torque"):
        policy.act(*ok, np.zeros(d, dtype=np.float32))
    args = dict(
        dofs=d, dt=0.02, period=1.0, w1=[0.0] * 18, b1=[0.0], w2=[0.0], b2=[0.0], out_dofs=[20], centre=[0.0],
        amplitude=[0.1], kp_out=[1.0], floor=[0.0], fixed_dofs=[], fixed_kp=[], fixed_target=[],
        sensed=[17, 23, 20, 26],
    )  # fmt: skip
    MlpCore(**args)  # one hidden unit, one output: accepted
    with pytest.raises(ValueError, match="w1: expected 18 values, got 17"):
        MlpCore(**{**args, "w1": [0.0] * 17})
    with pytest.raises(ValueError, match="out_dofs: DoF index 99 outside"):
        MlpCore(**{**args, "out_dofs": [99]})
    with pytest.raises(ValueError, match="period and dt"):
        MlpCore(**{**args, "period": 0.0})
    with pytest.raises(ConfigError, match="controller.params.shape"):
        mlp.MlpPolicy(np.zeros(N_PARAMS - 1), msim.dof_names, msim.torque_limits, 0.02)


def test_mlp_torques_stay_within_the_limits(msim, rng):
    for _ in range(20):
        policy = msim.policy(rng.uniform(0, 1, N_PARAMS))
        p = np.zeros(msim.dofs)
        q = msim._q0 + rng.normal(0, 0.3, msim.dofs)
        z = rng.normal(0, 0.1, 3)
        policy.act(q, z, rng.normal(0, 1, 3), z, z, bool(rng.integers(2)), bool(rng.integers(2)), p)
        msim.servo.set_gains(*policy.gains())
        tau = msim.servo.torques(p, rng.normal(0, 5.0, msim.dofs))
        assert np.all(tau[:6] == 0.0) and np.all(np.abs(tau) <= msim.torque_limits + 1e-9)


def test_an_mlp_run_config_needs_the_familys_gene_count():
    section = {"genome": {"kind": "controller"}, "controller": {"family": "mlp"}, "ga": {"optimizer": "cmaes"}}
    cfg = RunConfig.from_dict({**section, "ga": {"optimizer": "cmaes", "initial_genes": N_PARAMS}})
    assert cfg.controller.family == "mlp"
    with pytest.raises(ConfigError, match=str(N_PARAMS)):
        RunConfig.from_dict({**section, "ga": {"optimizer": "cmaes", "initial_genes": 23}})


def test_mlp_episode_is_deterministic_across_processes(msim, rng):
    genes = np.clip(0.5 + 0.1 * rng.standard_normal(N_PARAMS), 0, 1)
    here = msim.run(msim.policy(genes), conditions.draw(msim.cfg, 3, 2, 1, msim.dofs), record=True)
    assert here.steps > 5
    assert fingerprint_in_child(genes, SHORT) == fingerprint(here)
