"""A small neural-network policy: observations -> one tanh hidden layer -> PD targets.

The general family beside SIMBICON's: no state machine, no balance law, no gait
built in. Its only structure is a clock, sin and cos of 2 pi t / period, among its
inputs, so that a periodic motion needs no recurrent state.

What it observes, once per control step (INPUTS, each scaled to about unit size):
the pelvis's pitch and roll in the heading frame and their rates (differences over
the last control step);
the centre of mass's velocity and its position against each foot, in the heading
frame; which feet touch the ground; the clock; the hip flexion and the knee of
each leg. A hidden layer of HIDDEN tanh units maps them to OUTPUTS, the PD
targets of the legs and the waist's flexion:

    h = tanh(W1 x + b1)
    target_j = centre_j + amplitude_j * tanh(W2 h + b2)_j

a knee's never below 0, its joint's limit. Every other actuated DoF (hip and waist twist,
waist side, the arms) holds a fixed target. The P torques are the gains of GAINS
times the errors; `servo.Servo` adds the D part at every physics step and clips
to the joint limits. All weights and biases at 0 (every gene 0.5) stand still in
the standing pose, where `ga.cma_mean: center` starts a search.

The control step runs in compiled code (_mlp.c); test/sim/kernel_reference.py has
its numpy form.
"""

from __future__ import annotations

import math

import numpy as np

from npc_ga.errors import ConfigError
from npc_ga.sim.controller._mlp import MlpCore
from npc_ga.sim.controller.params import Param

INPUTS = (
    "pelvis_pitch",  # rad, + forward
    "pelvis_roll",  # rad
    "pitch_rate",  # rad/s x 0.3, over the last control step
    "roll_rate",  # rad/s x 0.3
    "com_v_fwd",  # m/s, heading frame
    "com_v_lat",  # m/s, heading frame, + left
    "com_l_fwd",  # m x 3: the centre of mass ahead of the left foot
    "com_l_lat",  # m x 3: left of it
    "com_r_fwd",
    "com_r_lat",
    "contact_l",  # 1 if the foot touches the ground, else 0
    "contact_r",
    "clock_sin",  # sin(2 pi t / period)
    "clock_cos",
    "hip_l_flex",  # rad
    "hip_r_flex",
    "knee_l_flex",
    "knee_r_flex",
)
SENSED = ("hip_l_flex", "hip_r_flex", "knee_l_flex", "knee_r_flex")  # the last four INPUTS
HIDDEN = 8
# (DoF, centre rad, amplitude rad, kp N m/rad, kd N m s/rad) of each output
OUTPUTS = (
    ("hip_l_flex", 0.0, 0.8, 300.0, 30.0),
    ("hip_l_abd", 0.0, 0.3, 300.0, 30.0),
    ("knee_l_flex", 0.1, 0.9, 300.0, 20.0),
    ("ankle_l_pitch", 0.0, 0.4, 200.0, 20.0),
    ("ankle_l_roll", 0.0, 0.25, 60.0, 3.0),
    ("hip_r_flex", 0.0, 0.8, 300.0, 30.0),
    ("hip_r_abd", 0.0, 0.3, 300.0, 30.0),
    ("knee_r_flex", 0.1, 0.9, 300.0, 20.0),
    ("ankle_r_pitch", 0.0, 0.4, 200.0, 20.0),
    ("ankle_r_roll", 0.0, 0.25, 60.0, 3.0),
    ("waist_flex", 0.0, 0.3, 300.0, 30.0),
)
# (DoF, target rad, kp, kd) of the actuated DoFs no output drives
FIXED = (
    ("hip_l_twist", 0.0, 150.0, 15.0),
    ("hip_r_twist", 0.0, 150.0, 15.0),
    ("waist_side", 0.0, 300.0, 30.0),
    ("waist_twist", 0.0, 100.0, 10.0),
    ("shoulder_l_flex", 0.0, 60.0, 5.0),
    ("shoulder_l_abd", -0.1, 60.0, 5.0),  # outward, off the thigh (left abduction is negative)
    ("shoulder_l_twist", 0.0, 5.0, 0.5),
    ("elbow_l_flex", -0.3, 20.0, 2.0),
    ("shoulder_r_flex", 0.0, 60.0, 5.0),
    ("shoulder_r_abd", 0.1, 60.0, 5.0),
    ("shoulder_r_twist", 0.0, 5.0, 0.5),
    ("elbow_r_flex", -0.3, 20.0, 2.0),
)
WEIGHT = 1.0  # every weight and bias spans [-WEIGHT, WEIGHT]


def _parameters() -> tuple[Param, ...]:
    table = [Param("period", 0.5, 1.5, "s; period of the clock inputs (a gait cycle: two steps)")]
    for j in range(HIDDEN):
        table += [
            Param(f"h{j}.{name}", -WEIGHT, WEIGHT, f"weight of input {name} in hidden unit {j}") for name in INPUTS
        ]
        table.append(Param(f"h{j}.bias", -WEIGHT, WEIGHT, f"bias of hidden unit {j}"))
    for dof, *_ in OUTPUTS:
        table += [
            Param(f"{dof}.h{j}", -WEIGHT, WEIGHT, f"weight of hidden unit {j} in {dof}'s target") for j in range(HIDDEN)
        ]
        table.append(Param(f"{dof}.bias", -WEIGHT, WEIGHT, f"bias of {dof}'s target"))
    return tuple(table)


PARAMETERS = _parameters()


class MlpPolicy:
    """The network of one parameter vector; `act` fills the P torques of one control step.

    Built and called as every family's policy (SimbiconPolicy documents the arguments
    and `act`); its gains never change, so `act` returns False.
    """

    family = "mlp"

    def __init__(self, params, dof_names, torque_limits, control_dt: float):
        p = np.asarray(params, dtype=np.float64)
        if p.shape != (len(PARAMETERS),):
            raise ConfigError("controller.params.shape", tuple(p.shape), f"({len(PARAMETERS)},)")
        n_in = len(INPUTS)
        split = 1 + HIDDEN * (n_in + 1)
        layer1 = p[1:split].reshape(HIDDEN, n_in + 1)
        layer2 = p[split:].reshape(len(OUTPUTS), HIDDEN + 1)
        idx = {n: i for i, n in enumerate(dof_names)}
        kd = np.zeros(len(dof_names))
        kd[[idx[o[0]] for o in OUTPUTS]] = [o[4] for o in OUTPUTS]
        kd[[idx[f[0]] for f in FIXED]] = [f[3] for f in FIXED]
        self._gains = (kd, np.asarray(torque_limits, dtype=np.float64).copy(), ())
        self.period = float(p[0])
        self._core = MlpCore(
            len(dof_names),
            float(control_dt),
            self.period,
            layer1[:, :n_in].ravel().tolist(),
            layer1[:, n_in].tolist(),
            layer2[:, :HIDDEN].ravel().tolist(),
            layer2[:, HIDDEN].tolist(),
            [idx[o[0]] for o in OUTPUTS],
            [o[1] for o in OUTPUTS],
            [o[2] for o in OUTPUTS],
            [o[3] for o in OUTPUTS],
            [0.0 if o[0].startswith("knee") else -math.inf for o in OUTPUTS],  # a knee's limit
            [idx[f[0]] for f in FIXED],
            [f[2] for f in FIXED],
            [f[1] for f in FIXED],
            [idx[n] for n in SENSED],
        )
        self.act = self._core.act
        self.reset()

    def reset(self) -> None:
        """Start a new episode: the clock at 0, no touchdown counted."""
        self._core.reset()

    def gains(self) -> tuple:
        """Return (kd, limit, couplings) for servo.Servo.set_gains: fixed for the episode."""
        return self._gains

    def observation(self) -> tuple:
        """The inputs of the last `act`, INPUTS order."""
        return self._core.observation()

    @property
    def steps(self) -> int:
        """Touchdowns since reset: a foot that lands after a control step in the air."""
        return self._core.steps
