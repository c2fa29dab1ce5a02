"""The simulator's settings: one frozen, validated record, the paper's values as defaults."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

from npc_ga.errors import ConfigError
from npc_ga.ranges import check_ranges, record_from_dict
from npc_ga.sim.body import STANDING_PELVIS_HEIGHT

ACTUATIONS = ("external_force", "joint_torque")
BACKENDS = ("dart", "null")
# a force genome's episode score: the paper's R = L x T (eq. 18), or L alone (an ablation)
FITNESSES = ("distance_x_steps", "distance")

# Why each default is what it is: docs/sim.md, "Parameters".
_RANGES = {
    # name: (low, high, low_open) -- numeric range checked by from_dict and __post_init__
    "control_dt": (0.0, 1.0, True),
    "physics_dt": (0.0, 1.0, True),
    "max_genes": (1, 10_000_000, False),
    "total_mass": (0.0, 1e4, True),
    "friction": (0.0, 1e3, False),
    "gravity": (-100.0, 0.0, False),
    "joint_damping": (0.0, 1e4, False),
    "linear_drag": (0.0, 1e3, False),
    "fall_height": (0.0, 2.0, False),
    "flight_margin": (0.0, 10.0, True),
    "max_airborne_time": (0.0, 1e3, True),
    "max_speed": (0.0, 1e6, True),
    "torque_waist": (0.0, 1e4, False),
    "torque_shoulder": (0.0, 1e4, False),
    "torque_elbow": (0.0, 1e4, False),
    "torque_hip": (0.0, 1e4, False),
    "torque_knee": (0.0, 1e4, False),
    "torque_ankle": (0.0, 1e4, False),
}
_INTEGER_FIELDS = ("max_genes",)


@dataclass(frozen=True)
class SimConfig:
    """Physics, model and episode settings of one simulator.

    Attributes:
        actuation: 'external_force' (the paper: a world-frame force on each body)
            or 'joint_torque' (torques on the actuated joints only).
        control_dt: seconds per gene (the paper's 0.02).
        physics_dt: seconds per DART step; control_dt must be a whole multiple.
        max_genes: maximum episode length in control steps (genome plus growth).
        total_mass: kg, split by human segment mass fractions.
        friction: Coulomb coefficient on the feet and the ground (the paper's 10).
        gravity: m/s^2 along world z.
        joint_damping: N*m*s/rad on every rotational DoF, standing for the
            paper's angular drag 0.05 (mapping in docs/sim.md).
        linear_drag: 1/s; damping of the root translation is linear_drag * total_mass.
        fall_height: m; the episode ends as 'fall' when the pelvis centre drops below it.
        flight_margin: m; 'flight' when the pelvis rises this far above standing height.
        max_airborne_time: s; 'flight' when no foot touches the ground for longer.
        max_speed: the state is 'unstable' when the norm of the velocity vector
            (all DoFs, rad/s and m/s) exceeds it, or any value is not finite.
        torque_*: N*m, torque of a gene value of +-100 in 'joint_torque' mode.
        backend: 'dart' (physics) or 'null' (no physics: a score from the genome
            alone, for measuring the rest of the system; npc_ga/sim/null.py). A
            YAML null is the 'null' backend too.
        fitness: a force genome's episode score: 'distance_x_steps' (the paper's
            R = L x T) or 'distance' (L alone). Controllers have their own
            (ControllerConfig.fitness).
    """

    actuation: str = "external_force"
    control_dt: float = 0.02
    physics_dt: float = 0.01
    max_genes: int = 500
    total_mass: float = 60.0
    friction: float = 10.0
    gravity: float = -9.81
    joint_damping: float = 0.5
    linear_drag: float = 0.0
    fall_height: float = 0.55
    flight_margin: float = 0.25
    max_airborne_time: float = 0.2
    max_speed: float = 1000.0
    torque_waist: float = 150.0
    torque_shoulder: float = 60.0
    torque_elbow: float = 40.0
    torque_hip: float = 150.0
    torque_knee: float = 150.0
    torque_ankle: float = 80.0
    backend: str = "dart"
    fitness: str = "distance_x_steps"

    def __post_init__(self):
        if self.actuation not in ACTUATIONS:
            raise ConfigError("sim.actuation", self.actuation, f"one of {ACTUATIONS}")
        if self.backend is None:
            # `backend: null` in YAML (and in a ROS parameter file) arrives as None
            object.__setattr__(self, "backend", "null")
        if self.backend not in BACKENDS:
            raise ConfigError("sim.backend", self.backend, f"one of {BACKENDS}")
        if self.fitness not in FITNESSES:
            raise ConfigError("sim.fitness", self.fitness, f"one of {FITNESSES}")
        check_ranges("sim", self, _RANGES, _INTEGER_FIELDS)
        ratio = self.control_dt / self.physics_dt
        if abs(ratio - round(ratio)) > 1e-9 * ratio:
            raise ConfigError(
                "sim.physics_dt", self.physics_dt, f"control_dt / n for a whole n (control_dt={self.control_dt})"
            )
        if self.fall_height >= self.standing_pelvis_height:
            raise ConfigError(
                "sim.fall_height",
                self.fall_height,
                f"below the standing pelvis height {self.standing_pelvis_height:.3f} m",
            )

    @property
    def substeps(self) -> int:
        """Physics steps per control step."""
        return int(round(self.control_dt / self.physics_dt))

    @property
    def standing_pelvis_height(self) -> float:
        """Height of the pelvis centre in the standing pose, in metres."""
        return STANDING_PELVIS_HEIGHT

    def torque_limit(self, group: str) -> float:
        """Return the torque limit in N*m of joint group `group` ('hip', 'knee', ...)."""
        return getattr(self, f"torque_{group}")

    @classmethod
    def from_dict(cls, data: dict) -> SimConfig:
        """Build a config from a plain dict; missing keys keep their defaults.

        Args:
            data: mapping of field name to value, e.g. from YAML or ROS parameters.

        Returns:
            The validated config.

        Raises:
            ConfigError: an unknown key or a value out of its range, named 'sim.<key>'.
        """
        return record_from_dict(cls, "sim", data, _RANGES, _INTEGER_FIELDS)

    def to_dict(self) -> dict:
        """Return the config as a plain JSON-able dict."""
        return dataclasses.asdict(self)
