"""The biped: 12 bodies, 60 kg by human mass fractions, limits, friction, standing pose."""

import numpy as np
import pytest

from npc_ga.sim import BODY_NAMES, SimConfig, model


@pytest.fixture(scope="module")
def built():
    cfg = SimConfig()
    skel, coms = model.build_biped(cfg)
    skel.setPositions(model.standing_positions(skel, coms))
    return cfg, skel, coms


def test_twelve_bodies_in_gene_order(built):
    _, skel, _ = built
    assert len(BODY_NAMES) == 12 == skel.getNumBodyNodes()
    assert [skel.getBodyNode(i).getName() for i in range(12)] == list(BODY_NAMES)
    assert BODY_NAMES[0] == "pelvis"
    for i, parent in enumerate(model.PARENTS):
        node = skel.getBodyNode(i).getParentBodyNode()
        assert (node is None) if parent < 0 else node.getName() == BODY_NAMES[parent]


def test_mass_is_split_by_segment_fractions(built):
    cfg, skel, _ = built
    assert skel.getMass() == pytest.approx(cfg.total_mass)
    masses = model.body_masses(cfg)
    assert masses["thigh_l"] == pytest.approx(6.0)
    assert masses["pelvis"] == pytest.approx(0.142 * 60)
    assert masses["foot_r"] == pytest.approx(0.0145 * 60)
    heavy = model.body_masses(SimConfig(total_mass=90.0))
    assert sum(heavy.values()) == pytest.approx(90.0)


def test_standing_pose_puts_feet_on_ground_and_frames_at_com(built):
    _, skel, coms = built
    for i, name in enumerate(BODY_NAMES):
        node = skel.getBodyNode(name)
        assert np.allclose(node.getWorldTransform().translation(), coms[i])
        assert np.allclose(node.getLocalCOM(), 0.0)
    foot = skel.getBodyNode("foot_l")
    bottom = coms[BODY_NAMES.index("foot_l")][2] - foot.getShapeNode(0).getShape().getSize()[2] / 2
    assert bottom == pytest.approx(0.0)
    assert coms[0][2] == pytest.approx(model.STANDING_PELVIS_HEIGHT)


def test_joints_have_enforced_human_limits(built):
    _, skel, _ = built
    knee = skel.getJoint("knee_l")
    assert knee.areLimitsEnforced()
    assert knee.getPositionLowerLimit(0) == pytest.approx(0.0)
    assert knee.getPositionUpperLimit(0) == pytest.approx(np.radians(150))
    hip = skel.getJoint("hip_r")
    assert hip.getNumDofs() == 3 and hip.areLimitsEnforced()
    # the standing pose lies within every limit
    q = skel.getPositions()
    lo, hi = skel.getPositionLowerLimits(), skel.getPositionUpperLimits()
    assert np.all(q[6:] >= lo[6:]) and np.all(q[6:] <= hi[6:])


def test_friction_on_feet_and_ground_and_damping(built):
    cfg, skel, _ = built
    for name in model.FOOT_BODIES:
        dyn = skel.getBodyNode(name).getShapeNode(0).getDynamicsAspect()
        assert dyn.getFrictionCoeff() == cfg.friction
    ground = model.build_ground(cfg)
    assert ground.getBodyNode(0).getShapeNode(0).getDynamicsAspect().getFrictionCoeff() == cfg.friction
    root = skel.getJoint(0)
    assert root.getDampingCoefficient(0) == cfg.joint_damping  # rotation: angular drag
    assert root.getDampingCoefficient(3) == 0.0  # translation: no linear drag
    assert skel.getJoint("elbow_l").getDampingCoefficient(0) == cfg.joint_damping


def test_box_table_covers_every_body():
    body, sizes, offsets = model.box_table()
    assert set(body.tolist()) == set(range(12))
    assert sizes.shape == offsets.shape == (len(body), 3)
    assert np.all(sizes > 0)
