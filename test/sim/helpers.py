"""Constructed genomes, random policy states and a bit-exact fingerprint of a result, shared by the sim tests."""

import hashlib

import numpy as np

from npc_ga.sim import BODY_NAMES


def constant_genome(steps: int, forces: dict) -> np.ndarray:
    """Return a (steps, 12, 3) genome holding `forces` {body: (fx, fy, fz)} at every step."""
    genome = np.zeros((steps, len(BODY_NAMES), 3), np.float32)
    for name, force in forces.items():
        genome[:, BODY_NAMES.index(name)] = force
    return genome


def fingerprint(result) -> str:
    """Return a digest of every simulated number of `result`, bit for bit (wall time excluded)."""
    h = hashlib.sha256()
    h.update(np.array([result.fitness, result.distance, result.sim_time]).tobytes())
    h.update(f"{result.steps} {result.end_reason.value} {result.genes_appended}".encode())
    if result.trajectory is not None:
        for name in ("times", "positions", "orientations", "joint_positions"):
            h.update(getattr(result.trajectory, name).tobytes())
    return h.hexdigest()


def random_policy_states(rng, q0: np.ndarray, count: int):
    """Yield `count` random (q, com, com_vel, feet, contact) inputs of a policy's act, around pose q0.

    One in twenty has an upright pelvis (q[:3] = 0), the kernels' special case.
    """
    for _ in range(count):
        q = q0 + rng.normal(0, 0.4, len(q0))
        if rng.uniform() < 0.05:
            q[:3] = 0.0
        com, com_v = rng.normal(0, 0.2, 3), rng.normal(0, 1.0, 3)
        feet = (rng.normal(0, 0.2, 3), rng.normal(0, 0.2, 3))
        yield q, com, com_v, feet, (bool(rng.integers(2)), bool(rng.integers(2)))
