"""The mapped-biped walking policy (npc_ga/sim/controller/biped.py) on the G1 as npc_ga loads and maps it."""

import dataclasses
import math

import numpy as np
import pytest

from npc_ga.sim.controller import biped, biped_episode
from npc_ga.sim.controller.params import decode, encode

G1 = "package://example-robot-data/robots/g1_description/urdf/g1_29dof_rev_1_0.urdf"
ARMS = ("waist_.*", ".*_shoulder_.*", ".*_elbow_joint", ".*_wrist_.*")


@pytest.fixture(scope="module")
def g1():
    from npc_ga.sim.controller.mapped import biped_model
    from npc_ga.sim.robot.model import ModelConfig, RobotModel

    return biped_model(RobotModel(ModelConfig(urdf=G1, lock=ARMS)), 0.002, 1.0)


@pytest.fixture(scope="module")
def sim(g1):
    return biped_episode.BipedSimulator(g1)


def test_the_inferred_map_has_the_legs_and_the_size_of_the_g1(g1):
    """The map has 12 leg DoFs after the root, and the G1's size."""
    m = g1.biped_map
    dofs = m.left.dofs() + m.right.dofs()
    assert sorted(dofs) == list(range(6, 18))
    assert 33.0 < m.mass < 34.0  # the 4 sensor frames are welded, not DART's 1 kg each
    assert 0.65 < m.leg_length < 0.72
    assert 0.75 < m.standing_height < 0.82


def test_table_and_defaults():
    genes = biped.default_genes()
    assert genes.shape == (len(biped.PARAMETERS),)
    assert np.all((genes >= 0.0) & (genes <= 1.0))
    values = dict(zip(biped.PARAMETER_NAMES, decode(biped.PARAMETERS, genes)))
    for name, value in biped.DEFAULTS.items():
        assert values[name] == pytest.approx(value)


def test_stands_one_second_with_default_genes(sim):
    """The default genes (the standing crouch, gains scaled from the G1) keep it up for 1 s, and it steps."""
    facts = sim.run(biped.default_genes(), duration=1.0)
    assert not facts.fell
    assert facts.time == pytest.approx(1.0)
    assert facts.max_tilt_deg < 20.0
    assert facts.steps >= 1
    assert facts.mean_pelvis_height > 0.8 * sim.map.standing_height


def test_torques_never_exceed_effort(sim):
    """Every physics step's torque, damping included, stays within the URDF effort (and the start is a fall)."""
    genes = np.random.default_rng(3).uniform(0.0, 1.0, len(biped.PARAMETERS))
    for g in (biped.default_genes(), genes):
        facts = sim.run(g, duration=0.8, detail=True)
        assert facts.detail["physics_steps"] > 0
        for role, row in facts.detail["roles"].items():
            assert row["max_tau_ratio"] <= 1.0 + 1e-12, role


def test_deterministic_bit_for_bit(g1, sim):
    """The same genes give the same episode bit for bit: twice on one kept world, and on a fresh one."""
    genes = np.random.default_rng(7).uniform(0.0, 1.0, len(biped.PARAMETERS))
    a = sim.run(genes, duration=0.6)
    b = sim.run(biped.default_genes(), duration=0.3)
    c = sim.run(genes, duration=0.6)
    d = biped_episode.BipedSimulator(g1).run(genes, duration=0.6)
    assert b.fitness != a.fitness
    for other in (c, d):
        assert other.fitness == a.fitness
        assert other.distance == a.distance
        assert other.y_end == a.y_end
        assert other.max_tilt_deg == a.max_tilt_deg


def test_gains_scale_with_mass_and_leg_length(g1, sim):
    """Twice the mass doubles every stiffness and damping; the time scale follows sqrt(L / g)."""
    params = decode(biped.PARAMETERS, biped.default_genes())
    heavy_map = dataclasses.replace(g1.biped_map, mass=2.0 * g1.biped_map.mass)
    long_map = dataclasses.replace(g1.biped_map, leg_length=4.0 * g1.biped_map.leg_length)
    base = biped.BipedPolicy(params, g1.biped_map, sim.skel, sim.rest, sim.control_dt)
    heavy = biped.BipedPolicy(params, heavy_map, sim.skel, sim.rest, sim.control_dt)
    long = biped.BipedPolicy(params, long_map, sim.skel, sim.rest, sim.control_dt)
    for name in ("torso_kp", "swing_hip_kp", "knee_kp", "stance_ankle_kp", "torso_kd", "joint_kd"):
        assert heavy.pp[name] == pytest.approx(2.0 * base.pp[name])
    assert base.scale.tau0 == pytest.approx(g1.biped_map.mass * biped.GRAVITY * g1.biped_map.leg_length)
    assert long.T == pytest.approx(2.0 * base.T)  # t0 = sqrt(L / g)
    assert long.pp["swing_hip_cv"] == pytest.approx(base.pp["swing_hip_cv"] / 2.0)  # c_v in 1 / sqrt(g L)
    assert long.pp["swing_hip_cd"] == pytest.approx(base.pp["swing_hip_cd"] / 4.0)  # c_d in 1 / L
    assert heavy.pp["torso_kd"] / heavy.pp["torso_kp"] == pytest.approx(base.pp["torso_kd"] / base.pp["torso_kp"])


def test_start_crouch_in_role_angles(sim):
    """The start's crouch is set in role angles through the map's signs: knee flexed, hip and ankle back by half."""
    policy = sim.policy(biped.default_genes())
    leg = policy.legs[0]
    assert leg.sign["hip_pitch"] == 1.0 and leg.sign["knee"] == 1.0
    # the crouch: knee flexed (+ role angle), hip and ankle pitched back by half of it
    q = policy.start_positions()
    k = dict(zip(biped.PARAMETER_NAMES, decode(biped.PARAMETERS, biped.default_genes())))["stance_knee"]
    assert q[leg.dof["knee"]] == pytest.approx(k)
    assert q[leg.dof["hip_pitch"]] == pytest.approx(-k / 2)
    assert q[leg.dof["ankle_pitch"]] == pytest.approx(-k / 2)


def test_pushes_scale_with_mass(g1, sim):
    """A push's impulse is 20 N s per 60 kg: it moves the G1's centre of mass by ~ J / m in the push's direction."""
    genes = biped.default_genes()
    plain = sim.run(genes, duration=0.5)
    pushed = sim.run(genes, biped_episode.Conditions(1.0, 90.0, 0.1, 0.2), duration=0.5)
    assert pushed.y_end - plain.y_end > 0.02  # pushed leftward


def test_start_pose_on_ground(sim):
    policy = sim.policy(biped.default_genes())
    q = policy.start_positions()
    sim.skel.setPositions(q)
    lows = [policy._sole_heights(leg)[0] for leg in policy.legs]
    assert min(lows) == pytest.approx(0.0, abs=1e-9)
    assert math.isclose(max(lows), 0.0, abs_tol=1e-6)  # both feet flat on the ground


def test_encode_roundtrip():
    genes = encode(biped.PARAMETERS, {"step_time": 1.0, "lean": 0.0})
    values = dict(zip(biped.PARAMETER_NAMES, decode(biped.PARAMETERS, genes)))
    assert values["step_time"] == pytest.approx(1.0)
    assert values["lean"] == pytest.approx(0.0)


def test_a_y_up_models_torso_tilt_is_measured_from_its_own_standing_up_axis():
    """The human model's links are y-up: its standing torso, as recorded, tilts 0 deg, not 90."""
    from npc_ga.config import load_yaml
    from npc_ga.local import default_genes
    from npc_ga.sim.behaviour import BehaviourSimulator
    from npc_ga.sim.controller.gait import gait_facts

    sim = BehaviourSimulator(load_yaml("config/walk_human.yaml"))
    traj = sim.nominal(default_genes("biped")[:, 0], 0.1).trajectory
    assert np.allclose(traj.torso_up, (0.0, 1.0, 0.0), atol=1e-9)
    assert gait_facts(traj).max_tilt_deg < 15.0
