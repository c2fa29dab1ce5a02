"""The conditions of a randomized episode, drawn from (run seed, generation, episode)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from npc_ga.errors import ConfigError
from npc_ga.sim.controller.config import ControllerConfig

# First spawn key: training, model-selection and held-out test episodes never share a stream.
TRAIN, TEST, VALIDATE = 0, 1, 2


@dataclass(frozen=True, eq=False)
class Conditions:
    """What varies between episodes.

    Attributes:
        pose_noise: (D,) rad added to the standing pose's joint angles (0 on the root),
            clipped to the joint limits by the simulator.
        velocity_noise: (D,) added to the initial velocities (root included).
        push_force: (3,) N, world frame, on the torso's centre during the push; zeros for none.
        push_start: s.
        push_duration: s.
        friction: Coulomb coefficient of the ground and feet, or None for SimConfig.friction.
    """

    pose_noise: np.ndarray
    velocity_noise: np.ndarray
    push_force: np.ndarray
    push_start: float
    push_duration: float
    friction: float | None

    @property
    def pushed(self) -> bool:
        """True if the episode has a push."""
        return bool(np.any(self.push_force != 0.0))

    def describe(self) -> dict:
        """Return the conditions' scalars as a JSON-able dict (for logs)."""
        return {
            "push_n": float(np.linalg.norm(self.push_force)),
            "push_dir_deg": float(math.degrees(math.atan2(self.push_force[1], self.push_force[0]))),
            "push_start": self.push_start,
            "friction": self.friction,
        }


def nominal(dofs: int) -> Conditions:
    """Return the nominal conditions: no noise, no push, the simulator's own friction."""
    zeros = np.zeros(dofs)
    return Conditions(zeros, zeros, np.zeros(3), 0.0, 0.0, None)


def draw(
    cfg: ControllerConfig, seed: int, generation: int, episode: int, dofs: int, purpose: int = TRAIN
) -> Conditions:
    """Draw the conditions of one episode.

    The same (seed, generation, episode, purpose) gives the same conditions bit for
    bit, so every individual of a generation meets the same episodes (common random
    numbers) and a run is a pure function of its seed.

    Args:
        cfg: noise, push and friction settings.
        seed: the run seed, an integer >= 0.
        generation: an integer >= 0.
        episode: index of the episode within the evaluation, an integer >= 0.
        dofs: the skeleton's number of DoFs (the first 6 are the root's).
        purpose: TRAIN, VALIDATE or TEST (held-out episodes use their own streams).

    Returns:
        The conditions.

    Raises:
        ConfigError: a key is not a non-negative integer.
    """
    for name, value in (
        ("seed", seed),
        ("generation", generation),
        ("episode", episode),
        ("purpose", purpose),
        ("dofs", dofs),
    ):
        if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 0:
            raise ConfigError(f"conditions.{name}", value, "an integer >= 0")
    rng = np.random.default_rng(
        np.random.SeedSequence(int(seed), spawn_key=(int(purpose), int(generation), int(episode)))
    )
    # Every draw is made whatever the settings, so that changing one setting
    # (say the push) leaves the other conditions of the same keys as they were.
    pose = rng.standard_normal(dofs) * cfg.pose_noise
    pose[:6] = 0.0
    vel = rng.standard_normal(dofs) * cfg.velocity_noise
    angle = rng.uniform(0.0, 2.0 * math.pi)
    start = rng.uniform(cfg.push_start_min, cfg.push_start_max)
    friction = math.exp(rng.uniform(math.log(cfg.friction_low), math.log(cfg.friction_high)))
    # Training follows the push curriculum of its generation; held-out episodes get the whole push.
    scale = cfg.push_scale(generation) if purpose == TRAIN else 1.0
    force = scale * cfg.push_impulse / cfg.push_duration
    push = np.array([force * math.cos(angle), force * math.sin(angle), 0.0])
    return Conditions(pose, vel, push, float(start), cfg.push_duration, float(friction))
