"""Episodes: every ending from a constructed genome, the fitness arithmetic, growth, actuation."""

import numpy as np
import pytest

from npc_ga.genes import GeneSpec
from npc_ga.sim import BODY_NAMES, EndReason, SimConfig, Simulator

from .helpers import constant_genome, fingerprint

ALL_UP = {name: (0.0, 0.0, 100.0) for name in BODY_NAMES}
ALL_FORWARD = {name: (60.0, 0.0, 0.0) for name in BODY_NAMES}


def test_fall_when_pushed_backward_scores_zero(sim):
    res = sim.evaluate(constant_genome(100, {"torso": (-100.0, 0.0, 0.0)}), record=True)
    assert res.end_reason is EndReason.FALL
    assert 0 < res.steps < 100
    # the pelvis moved backward, and L is clamped at 0 so roulette weights stay >= 0
    assert res.trajectory.positions[-1, 0, 0] < -0.05
    assert res.distance == 0.0 and res.fitness == 0.0


def test_fall_forward_scores_distance_times_steps(sim):
    res = sim.evaluate(constant_genome(100, ALL_FORWARD), record=True)
    assert res.end_reason is EndReason.FALL
    assert res.distance > 0.1
    assert res.fitness == res.distance * res.steps
    # L and T are read at the last step survived: frame `steps` of the trajectory
    traj = res.trajectory
    assert res.distance == traj.positions[res.steps, 0, 0] - traj.positions[0, 0, 0]
    assert traj.frames == res.steps + 2  # standing pose + survived steps + the step of the fall
    assert res.sim_time == pytest.approx((res.steps + 1) * 0.02)


def test_distance_fitness_scores_the_same_episode_by_l_alone(sim):
    genome = constant_genome(100, ALL_FORWARD)
    times = sim.evaluate(genome)
    alone = Simulator(SimConfig(fitness="distance")).evaluate(genome)
    # the same episode, scored by L instead of L x T
    assert (alone.distance, alone.steps, alone.end_reason) == (times.distance, times.steps, times.end_reason)
    assert alone.fitness == times.distance > 0.1
    assert times.fitness == times.distance * times.steps != alone.fitness


def test_flight_when_lifted_never_scores_the_air(sim):
    res = sim.evaluate(constant_genome(100, ALL_UP), record=True)
    assert res.end_reason is EndReason.FLIGHT
    # 1200 N up against 589 N of weight: T stops at the last step on the ground
    assert res.steps < round(res.sim_time / 0.02) - 1
    assert res.trajectory.positions[res.steps, 0, 2] < 0.97 + 0.25
    assert res.trajectory.positions[-1, 0, 2] > 0.97 + 0.25 - 0.05  # it did rise
    assert res.fitness == res.distance * res.steps < 0.01


def test_flight_by_airborne_time_alone():
    # a hover that lifts the feet but stays below the height margin ends by the airborne time
    cfg = SimConfig(flight_margin=5.0, max_airborne_time=0.1)
    res = Simulator(cfg).evaluate(constant_genome(100, ALL_UP), record=True)
    assert res.end_reason is EndReason.FLIGHT
    assert res.trajectory.positions[:, 0, 2].max() < 0.97 + 5.0
    assert res.sim_time <= 0.02 * (res.steps + 0.1 / 0.02 + 2)


def test_max_length_when_standing_to_the_end():
    sim = Simulator(SimConfig(max_genes=20))
    res = sim.evaluate(np.zeros((20, 36), np.float32))
    assert res.end_reason is EndReason.MAX_LENGTH
    assert res.steps == 20 == sim.max_genes
    assert res.genes_appended == 0
    assert res.sim_time == pytest.approx(0.4)
    assert res.fitness == res.distance * 20


def test_unstable_when_forces_blow_up_the_state(rng):
    huge = GeneSpec(low=-1e7, high=1e7, encoding="float")
    sim = Simulator(SimConfig(max_genes=20), huge)
    res = sim.evaluate(huge.draw(rng, 20), record=True)
    assert res.end_reason is EndReason.UNSTABLE
    assert res.fitness == 0.0
    # the blown-up state is not recorded: every frame is finite and sane
    assert np.all(np.isfinite(res.trajectory.positions))
    assert np.abs(res.trajectory.positions).max() < 10.0
    # the same simulator is still good for the next episode
    normal = sim.evaluate(np.zeros((20, 36)))
    assert normal.end_reason is EndReason.MAX_LENGTH
    assert fingerprint(normal) == fingerprint(Simulator(SimConfig(max_genes=20)).evaluate(np.zeros((20, 36))))


def test_unstable_limit_is_the_velocity_norm():
    res = Simulator(SimConfig(max_speed=0.05)).evaluate(constant_genome(10, ALL_FORWARD))
    assert res.end_reason is EndReason.UNSTABLE and res.steps == 0 and res.fitness == 0.0


def test_growth_is_reproducible_by_the_caller(sim):
    genome = np.zeros((5, 36), np.float32)
    res = sim.evaluate(genome, growth_seed=42)
    assert res.genes_appended > 0
    assert res.genes_appended == round(res.sim_time / 0.02) - len(genome)
    grown = np.concatenate([genome, sim.gene_spec.growth_genes(42, res.genes_appended)])
    again = sim.evaluate(grown, growth_seed=999)  # the grown genome needs no growth
    assert again.genes_appended == 0
    assert (again.fitness, again.distance, again.steps, again.end_reason) == (
        res.fitness,
        res.distance,
        res.steps,
        res.end_reason,
    )


def test_growth_depends_on_the_seed(sim):
    genome = np.zeros((5, 36), np.float32)
    results = {fingerprint(sim.evaluate(genome, growth_seed=s, record=True)) for s in range(4)}
    assert len(results) == 4


def test_growth_stops_at_max_genes():
    sim = Simulator(SimConfig(max_genes=8))
    res = sim.evaluate(np.zeros((3, 36)), growth_seed=1)
    assert res.genes_appended <= 5 and res.sim_time <= 8 * 0.02 + 1e-12


def test_joint_torque_mode_maps_documented_values_only(rng):
    sim = Simulator(SimConfig(actuation="joint_torque"))
    mapping = sim.torque_mapping()
    used = {col for col, _, _ in mapping}
    assert len(mapping) == len(used) == 23
    unused = sorted(set(range(36)) - used)
    assert unused[:3] == [0, 1, 2]  # the pelvis has no actuator
    assert dict((dof, limit) for _, dof, limit in mapping)["knee_l_flex"] == pytest.approx(150.0)
    genome = rng.integers(-100, 101, size=(30, 36)).astype(np.float32)
    base = fingerprint(sim.evaluate(genome, record=True))
    changed_unused = genome.copy()
    changed_unused[:, unused] = 77.0
    assert fingerprint(sim.evaluate(changed_unused, record=True)) == base
    changed_used = genome.copy()
    changed_used[:, sorted(used)[0]] = -genome[:, sorted(used)[0]] + 1
    assert fingerprint(sim.evaluate(changed_used, record=True)) != base


def test_joint_torques_cannot_lift_the_body():
    # internal torques only: a full torque on every joint folds the legs, and the
    # NPC drops -- a fall, not a flight, though the feet leave the ground
    sim = Simulator(SimConfig(actuation="joint_torque", max_genes=100))
    res = sim.evaluate(np.full((100, 36), 100.0, np.float32), record=True)
    assert res.end_reason is EndReason.FALL
    assert res.trajectory.positions[:, 0, 2].max() < 0.97 + 0.25  # a kick, never a flight


def test_substeps_keep_forces_like_reapplying_them():
    # World.step(False) keeps the forces through the substeps: bit-identical to
    # applying them again before every step() (docs/sim.md, "Speed")
    cfg = SimConfig(physics_dt=0.005)
    sim = Simulator(cfg)
    genome = np.random.default_rng(3).integers(-100, 101, size=(15, 36)).astype(np.float32)
    res = sim.evaluate(genome, record=True)
    sim.reset()
    nodes = [sim.skeleton.getBodyNode(n) for n in BODY_NAMES]
    gene_rows = genome.astype(np.float64).reshape(15, 12, 3)
    for t in range(min(len(res.trajectory.times) - 1, len(genome))):
        for _ in range(cfg.substeps):
            for node, force in zip(nodes, gene_rows[t]):
                node.setExtForce(force)
            sim.world.step()
        assert sim.skeleton.getPositions().tobytes() == res.trajectory.joint_positions[t + 1].tobytes()
