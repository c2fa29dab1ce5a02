"""Determinism and stability: bit-identical episodes after thousands of others and in another process."""

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np

from npc_ga.genes import GeneSpec
from npc_ga.sim import EndReason, SimConfig, Simulator

from .helpers import fingerprint

ROOT = Path(__file__).resolve().parents[2]


def reference_genomes():
    """Return a few seeded random genomes of different lengths, with growth seeds."""
    rng = np.random.default_rng(7)
    spec = GeneSpec()
    return [(spec.draw(rng, n), seed) for n, seed in ((1, 3), (20, 5), (60, 0), (120, 11))]


def reference_fingerprints(sim) -> list:
    """Return the fingerprints of the reference episodes, recorded."""
    return [fingerprint(sim.evaluate(g, growth_seed=s, record=True)) for g, s in reference_genomes()]


SUBPROCESS = """
import json, sys
sys.path.insert(0, {test_dir!r})
from npc_ga.sim import Simulator
from sim.test_determinism import reference_fingerprints
print(json.dumps(reference_fingerprints(Simulator())))
"""


def test_repeated_calls_are_bit_identical(sim):
    assert reference_fingerprints(sim) == reference_fingerprints(sim)


def test_kept_world_equals_a_fresh_world(sim):
    kept = reference_fingerprints(sim)
    fresh = [fingerprint(Simulator().evaluate(g, growth_seed=s, record=True)) for g, s in reference_genomes()]
    assert kept == fresh


def test_another_process_gives_the_same_bits(sim):
    code = SUBPROCESS.format(test_dir=str(Path(__file__).parent.parent))
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, env=env, cwd=ROOT, timeout=120, check=True
    )
    assert json.loads(out.stdout.strip().splitlines()[-1]) == reference_fingerprints(sim)


def test_thousands_of_random_genomes_are_stable_and_change_nothing(sim):
    """2,000 random paper-mode genomes at the default settings (short genomes, growth after)."""
    before = reference_fingerprints(sim)
    rng = np.random.default_rng(1000)
    spec = sim.gene_spec
    max_speed2 = sim.cfg.max_speed**2
    counts = {reason: 0 for reason in EndReason}
    for i in range(2000):
        res = sim.evaluate(spec.draw(rng, int(rng.integers(1, 30))), growth_seed=i)
        counts[res.end_reason] += 1
        assert np.isfinite(res.fitness) and res.fitness >= 0.0 and res.distance >= 0.0
        if res.end_reason is EndReason.UNSTABLE:
            assert res.fitness == 0.0
        else:
            assert res.fitness == res.distance * res.steps
            # an episode that did not end as unstable left a sane state behind
            q, v = sim.skeleton.getPositions(), sim.skeleton.getVelocities()
            assert np.all(np.isfinite(q)) and v.dot(v) < max_speed2 and np.abs(q).max() < 1e3
    assert counts[EndReason.FALL] > 1000  # random forces topple the NPC
    assert reference_fingerprints(sim) == before


def test_other_configs_do_not_leak_into_this_one(sim):
    before = reference_fingerprints(sim)
    other = Simulator(SimConfig(actuation="joint_torque", physics_dt=0.005, friction=1.0))
    reference_fingerprints(other)
    assert reference_fingerprints(sim) == before
