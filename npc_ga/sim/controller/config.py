"""Settings of controller episodes: one frozen, validated record (docs in its docstring)."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

from npc_ga.errors import ConfigError
from npc_ga.ranges import check_ranges, record_from_dict

FAMILIES = ("simbicon", "mlp", "biped")
FITNESS_KINDS = ("reward", "distance_x_steps")
PREFIX = "controller"

# name: (low, high, low_open); checked by __post_init__
_RANGES = {
    "episodes": (1, 1000, False),
    "push_from_generation": (0, 10**9, False),
    "push_ramp_generations": (0, 10**9, False),
    "episode_time": (0.0, 3600.0, True),
    "control_dt": (0.0, 1.0, True),
    "physics_dt": (0.0, 1.0, True),
    "target_speed": (0.0, 10.0, True),
    "w_progress": (0.0, 100.0, False),
    "w_track": (0.0, 100.0, False),
    "w_alive": (0.0, 100.0, False),
    "w_upright": (0.0, 100.0, False),
    "w_effort": (0.0, 100.0, False),
    "fall_penalty": (0.0, 1e4, False),
    "fall_tilt_deg": (0.0, 180.0, True),
    "pose_noise": (0.0, 0.5, False),
    "velocity_noise": (0.0, 5.0, False),
    "push_impulse": (0.0, 1e3, False),
    "train_push_factor": (0.0, 100.0, False),
    "push_duration": (0.0, 10.0, True),
    "push_start_min": (0.0, 3600.0, False),
    "push_start_max": (0.0, 3600.0, False),
    "friction_low": (0.0, 1e3, True),
    "friction_high": (0.0, 1e3, True),
    "validate_top": (0, 10**6, False),
    "validate_episodes": (0, 1000, False),
    "validate_seconds": (10.0, 3600.0, False),
}
_INTEGER_FIELDS = ("episodes", "push_from_generation", "push_ramp_generations", "validate_top", "validate_episodes")


@dataclass(frozen=True)
class ControllerConfig:
    """How a controller genome is scored.

    Attributes:
        family: the policy family, one of FAMILIES.
        episodes: N, episodes per evaluation; the fitness is their mean.
        episode_time: s, length of a training episode (it ends earlier at a fall).
        control_dt: s between policy calls; the torques are held in between.
        physics_dt: s per DART step; control_dt must be a whole multiple of it.
        fitness: 'reward' (the per-step reward below, summed over the episode) or
            'distance_x_steps' (the project's R = L x T: forward pelvis metres times
            control steps survived).
        target_speed: m/s, the forward speed the reward tracks.
        w_progress: per second, times min(v, target_speed) (v: forward CoM speed).
        w_track: per second, times -(v - target_speed)^2.
        w_alive: per second alive with a foot on the ground; below
            w_track * target_speed^2, so that standing still scores below zero.
        w_upright: per second, times -(torso tilt in rad)^2.
        w_effort: per second, times -mean over actuated DoFs of (tau / limit)^2.
        fall_penalty: subtracted once when an episode ends by fall, flight or blow-up.
        fall_tilt_deg: a torso tilt beyond this ends the episode as a fall.
        pose_noise: rad, std of the Gaussian noise on every joint angle at start.
        velocity_noise: rad/s and m/s, std of the noise on every initial velocity.
        push_impulse: N s of one horizontal push on the torso per randomized
            episode, spread over push_duration; 0 for none.
        push_duration: s.
        push_from_generation: training episodes have no push before this
            generation (a curriculum: first learn to walk, then to withstand).
        push_ramp_generations: from push_from_generation on, the push grows
            linearly to push_impulse over this many generations (0: at once).
            Held-out trials always get the whole push_impulse.
        train_push_factor: training pushes end the curriculum at this times
            push_impulse, held-out ones stay at push_impulse: above 1, a
            controller is trained on harder pushes than it is tested on, for a
            margin.
        push_start_min, push_start_max: s, the push starts uniformly in this window.
        friction_low, friction_high: the ground and feet's friction coefficient
            of a randomized episode, log-uniform in this range.
        validate_top: the coordinator validates each generation's leader whose
            training fitness ranks among the run's validate_top best leaders so far
            (0: none), and the run's best is the best validated one
            (npc_ga/nodes/validation.py).
        validate_episodes: pushed VALIDATE episodes of a validation (10 s each, the
            same for every leader), besides the nominal one.
        validate_seconds: s of the validation's nominal episode (no noise, no push).
    """

    family: str = "simbicon"
    episodes: int = 2
    episode_time: float = 6.0
    control_dt: float = 0.02
    physics_dt: float = 0.005
    fitness: str = "reward"
    target_speed: float = 1.0
    w_progress: float = 1.0
    w_track: float = 1.0
    w_alive: float = 0.5
    w_upright: float = 1.0
    w_effort: float = 0.1
    fall_penalty: float = 0.0
    fall_tilt_deg: float = 45.0
    pose_noise: float = 0.02
    velocity_noise: float = 0.05
    push_impulse: float = 20.0
    push_duration: float = 0.2
    push_from_generation: int = 0
    push_ramp_generations: int = 0
    train_push_factor: float = 1.0
    push_start_min: float = 1.0
    push_start_max: float = 4.0
    friction_low: float = 0.8
    friction_high: float = 10.0
    validate_top: int = 10
    validate_episodes: int = 5
    validate_seconds: float = 20.0

    def __post_init__(self):
        if self.family not in FAMILIES:
            raise ConfigError(f"{PREFIX}.family", self.family, f"one of {FAMILIES}")
        if self.fitness not in FITNESS_KINDS:
            raise ConfigError(f"{PREFIX}.fitness", self.fitness, f"one of {FITNESS_KINDS}")
        check_ranges(PREFIX, self, _RANGES, _INTEGER_FIELDS)
        ratio = self.control_dt / self.physics_dt
        if abs(ratio - round(ratio)) > 1e-9 * ratio:
            raise ConfigError(
                f"{PREFIX}.physics_dt", self.physics_dt, f"control_dt / n for a whole n (control_dt={self.control_dt})"
            )
        if self.push_start_max < self.push_start_min:
            raise ConfigError(
                f"{PREFIX}.push_start_max", self.push_start_max, f">= push_start_min={self.push_start_min}"
            )
        if self.friction_high < self.friction_low:
            raise ConfigError(f"{PREFIX}.friction_high", self.friction_high, f">= friction_low={self.friction_low}")

    def push_scale(self, generation: int) -> float:
        """Return the multiple of push_impulse that training episodes of `generation` get (the curriculum)."""
        if generation < self.push_from_generation:
            return 0.0
        if self.push_ramp_generations == 0:
            return self.train_push_factor
        ramp = min(1.0, (generation - self.push_from_generation + 1) / self.push_ramp_generations)
        return ramp * self.train_push_factor

    @property
    def substeps(self) -> int:
        """Physics steps per control step."""
        return int(round(self.control_dt / self.physics_dt))

    @property
    def control_steps(self) -> int:
        """Control steps of a training episode."""
        return int(round(self.episode_time / self.control_dt))

    def replace(self, **changes) -> ControllerConfig:
        """Return a copy with `changes` applied (validated again)."""
        return dataclasses.replace(self, **changes)

    @classmethod
    def from_dict(cls, data: dict) -> ControllerConfig:
        """Build a config from a plain dict; missing keys keep their defaults.

        Args:
            data: mapping of field name to value, e.g. from YAML.

        Returns:
            The validated config.

        Raises:
            ConfigError: an unknown key or a bad value, named 'controller.<key>'.
        """
        return record_from_dict(cls, PREFIX, data, _RANGES, _INTEGER_FIELDS)

    def to_dict(self) -> dict:
        """Return the config as a plain JSON-able dict."""
        return dataclasses.asdict(self)
