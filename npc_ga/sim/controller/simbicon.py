"""SIMBICON-style walking policy: a two-state machine with PD servos and balance feedback.

After Yin, Loken and van de Panne, "SIMBICON: simple biped locomotion control"
(SIGGRAPH 2007). Angles are in radians. The sagittal convention of the biped:
a positive flexion DoF (waist, hip, knee, ankle pitch) turns its child about +y,
which bends the trunk forward but swings a limb backward and lifts the toe
down; so a thigh's forward angle from vertical is -(pelvis pitch + hip flexion).

What it observes, once per control step: the generalized positions and
velocities, the whole body's centre of mass and its velocity, both feet's
centres and which feet touch the ground. All feedback is taken in the heading
frame (the pelvis yaw), so a turned NPC balances the same way.

Torques: the policy sets, once per control step, the P torque of every actuated
DoF (its stiffness times the error to its target) and, once per stance, the D
gains, the limits (the swing hip's capped below the hip limit, so that the stance
hip keeps authority) and the stance hip's coupling. `servo.Servo` turns them into
clipped torques at every physics step. The torso (the pelvis, world frame) is held
upright through the stance hip, which also cancels the swing hip's reaction
(SIMBICON's tau_stance = tau_torso - tau_swing).

The control step runs in compiled code (_simbicon.c), the same operations in the
same order as written out in its comments; this module builds its tables.
"""

from __future__ import annotations

import numpy as np

from npc_ga.sim.controller._simbicon import SimbiconCore
from npc_ga.sim.controller.params import Param

PARAMETERS = (
    Param(
        "step_time",
        0.25,
        0.60,
        "s; nominal step period T; a step ends at swing-foot touchdown "
        "once the foot has lifted and min_phase*T has passed, or at 2T",
    ),
    Param("min_phase", 0.3, 0.8, "fraction of T before a touchdown may end the step"),
    Param("swing_hip_base", 0.0, 0.7, "rad; swing thigh's world forward angle at d = v = 0"),
    Param("swing_hip_cd", 0.0, 1.5, "rad/m; swing thigh angle per metre of CoM ahead of the stance foot"),
    Param("swing_hip_cv", 0.0, 1.0, "rad s/m; swing thigh angle per m/s of forward CoM velocity"),
    Param("lateral_base", -0.1, 0.3, "rad; swing thigh's outward world angle at d = v = 0"),
    Param("lateral_cd", 0.0, 2.0, "rad/m; outward angle per metre of CoM toward the swing side"),
    Param("lateral_cv", 0.0, 1.0, "rad s/m; outward angle per m/s of CoM velocity toward the swing side"),
    Param("swing_knee_early", 0.2, 1.4, "rad; swing knee flexion target before knee_switch"),
    Param("swing_knee_late", 0.0, 0.6, "rad; swing knee flexion target after knee_switch"),
    Param("knee_switch", 0.2, 0.8, "fraction of T where the swing knee target changes"),
    Param("stance_knee", 0.0, 0.4, "rad; stance knee flexion target"),
    Param("stance_ankle", -0.35, 0.3, "rad; stance ankle pitch target before knee_switch (+ toe down)"),
    Param("stance_ankle_late", -0.35, 0.6, "rad; stance ankle pitch target after knee_switch (push-off)"),
    Param("swing_foot_pitch", -0.3, 0.3, "rad; swing foot's world pitch target (+ toe down); 0 is flat"),
    Param("pelvis_pitch", -0.1, 0.3, "rad; pelvis world pitch target held through the stance hip (+ forward)"),
    Param("waist_flex", -0.1, 0.3, "rad; waist flexion target (torso lean on the pelvis)"),
    Param("torso_kp", 200.0, 1500.0, "N m/rad; stance-hip gain on pelvis pitch and roll"),
    Param("torso_kd", 20.0, 150.0, "N m s/rad; stance-hip gain on pelvis pitch and roll rates"),
    Param("swing_hip_kp", 100.0, 600.0, "N m/rad; swing hip gain (its kd is 0.1 of it)"),
    Param("swing_hip_cap", 0.2, 0.9, "fraction of torque_hip the swing hip may use"),
    Param("stance_ankle_kp", 50.0, 400.0, "N m/rad; stance ankle pitch gain (its kd is 0.1 of it)"),
    Param("arm_swing", 0.0, 0.6, "rad; shoulder flexion amplitude, opposite to the legs"),
)
PARAMETER_NAMES = tuple(p.name for p in PARAMETERS)

# Gains of the DoFs the genome does not tune: (kp N m/rad, kd N m s/rad); the D
# part acts through servo.Servo's effective gain, stable at any kd.
GAINS = {
    "swing_hip_twist": (30.0, 3.0),
    "stance_hip_twist": (150.0, 15.0),
    "swing_knee": (150.0, 10.0),
    "stance_knee": (300.0, 20.0),
    "swing_ankle_pitch": (30.0, 2.0),
    "swing_ankle_roll": (10.0, 0.5),
    "stance_ankle_roll": (60.0, 3.0),
    "waist": (300.0, 30.0),
    "waist_twist": (100.0, 10.0),
    "shoulder": (60.0, 5.0),
    "shoulder_twist": (5.0, 0.5),
    "elbow": (20.0, 2.0),
}
ELBOW_TARGET = -0.3  # rad, a slight bend (the elbow flexes to negative angles)
SHOULDER_ABD = 0.1  # rad outward, keeps the arms off the thighs

LEFT, RIGHT = 0, 1

# The values the control step reads, in _simbicon.c's order: parameters by name,
# then the fixed gains of GAINS (kp) by their key.
CORE_PARAMS = (
    "step_time",
    "min_phase",
    "knee_switch",
    "swing_hip_base",
    "swing_hip_cd",
    "swing_hip_cv",
    "lateral_base",
    "lateral_cd",
    "lateral_cv",
    "swing_hip_kp",
    "torso_kp",
    "pelvis_pitch",
    "swing_foot_pitch",
)
CORE_GAINS = ("swing_hip_twist", "stance_hip_twist", "swing_ankle_pitch", "swing_ankle_roll", "stance_ankle_roll")


class SimbiconPolicy:
    """The controller of one parameter vector; `act` fills the torques of one control step.

    Args:
        params: the PARAMETERS values in their physical units (see params.decode).
        dof_names: the skeleton's DoF names, in its order.
        torque_limits: (D,) N m per DoF, 0 for the unactuated root.
        control_dt: seconds between calls of `act`.

    Attributes:
        act: act(q, com, com_vel, foot_l, foot_r, contact_l, contact_r, p_torque) -> bool,
            one control step: q the (D,) generalized positions (float64, DART order);
            com, com_vel, foot_l, foot_r (3,) float64 in world (the centre of mass,
            its velocity, the feet's centres); contact_l, contact_r whether each foot
            touches the ground. It writes the P torque of every actuated DoF into the
            (D,) float64 `p_torque` (the root's stay 0) and returns True if the
            stance changed (the caller then applies `gains()`).

            The phase advances by control_dt; the stance switches at a touchdown of
            the lifted swing foot after min_phase * T, or at 2T. The pelvis's yaw,
            pitch and roll come from its rotation vector; the CoM's position ahead
            of the stance foot and its velocity, in the heading frame, feed the swing
            hip's targets; the stance hip holds the pelvis's pitch (pelvis_pitch),
            roll (0) and yaw (0) in world; the swing foot is held at
            swing_foot_pitch in world and both feet flat in roll; the other DoFs
            follow `_fixed_servos` of this stance and phase half.
    """

    family = "simbicon"

    def __init__(self, params, dof_names, torque_limits, control_dt: float):
        p = dict(zip(PARAMETER_NAMES, (float(x) for x in params)))
        self.p = p
        self.dt = float(control_dt)
        idx = {n: i for i, n in enumerate(dof_names)}
        self.limits = [float(x) for x in torque_limits]
        # per side: hip flex, abd, twist, knee, ankle pitch, roll, shoulder flex, abd, twist, elbow
        self.legs = []
        for s in ("l", "r"):
            self.legs.append(
                tuple(
                    idx[n]
                    for n in (
                        f"hip_{s}_flex",
                        f"hip_{s}_abd",
                        f"hip_{s}_twist",
                        f"knee_{s}_flex",
                        f"ankle_{s}_pitch",
                        f"ankle_{s}_roll",
                        f"shoulder_{s}_flex",
                        f"shoulder_{s}_abd",
                        f"shoulder_{s}_twist",
                        f"elbow_{s}_flex",
                    )
                )
            )
        self.waist = (idx["waist_flex"], idx["waist_side"], idx["waist_twist"])
        self._gains = [self._gains_of(len(dof_names), stance) for stance in (LEFT, RIGHT)]
        # Servos whose target depends only on the stance and the phase half, as
        # (dof, kp, target) per (stance, early): one plain loop per step.
        fixed = [[self._fixed_servos(stance, early) for early in (False, True)] for stance in (LEFT, RIGHT)]
        values = [p[name] for name in CORE_PARAMS] + [GAINS[name][0] for name in CORE_GAINS]
        self._core = SimbiconCore(len(dof_names), self.dt, values, self.legs, fixed)
        self.act = self._core.act
        self.reset()

    def _fixed_servos(self, stance: int, early: bool) -> tuple:
        p = self.p
        st, sw = self.legs[stance], self.legs[1 - stance]
        rows = [
            (sw[3], GAINS["swing_knee"][0], p["swing_knee_early"] if early else p["swing_knee_late"]),
            (st[3], GAINS["stance_knee"][0], p["stance_knee"]),
            (st[4], p["stance_ankle_kp"], p["stance_ankle"] if early else p["stance_ankle_late"]),
            (self.waist[0], GAINS["waist"][0], p["waist_flex"]),
            (self.waist[1], GAINS["waist"][0], 0.0),
            (self.waist[2], GAINS["waist_twist"][0], 0.0),
        ]
        # the arms swing against the legs: the stance side's arm forward (negative flexion)
        for leg, flex in ((st, -p["arm_swing"]), (sw, p["arm_swing"])):
            outward = -SHOULDER_ABD if leg is self.legs[LEFT] else SHOULDER_ABD  # left abduction is negative
            rows += [
                (leg[6], GAINS["shoulder"][0], flex),
                (leg[7], GAINS["shoulder"][0], outward),
                (leg[8], GAINS["shoulder_twist"][0], 0.0),
                (leg[9], GAINS["elbow"][0], ELBOW_TARGET),
            ]
        return tuple(rows)

    def _gains_of(self, dofs: int, stance: int) -> tuple:
        """Return (kd, limit, couplings) of a stance: the servo's D gains, the torque
        limits (the swing hip's capped) and the stance hip's cancelling of the swing hip."""
        st, sw = self.legs[stance], self.legs[1 - stance]
        limit = np.array(self.limits, dtype=np.float64)
        cap = self.p["swing_hip_cap"] * limit[sw[0]]
        limit[sw[0]] = limit[sw[1]] = limit[sw[2]] = cap
        couplings = ((st[0], sw[0]), (st[1], sw[1]), (st[2], sw[2]))
        return self._kd_of(dofs, stance), limit, couplings

    def _kd_of(self, dofs: int, stance: int) -> np.ndarray:
        p = self.p
        kd = np.zeros(dofs)
        st, sw = self.legs[stance], self.legs[1 - stance]
        kd[st[0]] = kd[st[1]] = p["torso_kd"]
        kd[st[2]] = GAINS["stance_hip_twist"][1]
        kd[sw[0]] = kd[sw[1]] = 0.1 * p["swing_hip_kp"]
        kd[sw[2]] = GAINS["swing_hip_twist"][1]
        kd[sw[3]] = GAINS["swing_knee"][1]
        kd[st[3]] = GAINS["stance_knee"][1]
        kd[sw[4]] = GAINS["swing_ankle_pitch"][1]
        kd[sw[5]] = GAINS["swing_ankle_roll"][1]
        kd[st[4]] = 0.1 * p["stance_ankle_kp"]
        kd[st[5]] = GAINS["stance_ankle_roll"][1]
        w0, w1, w2 = self.waist
        kd[w0] = kd[w1] = GAINS["waist"][1]
        kd[w2] = GAINS["waist_twist"][1]
        for leg in self.legs:
            kd[leg[6]] = kd[leg[7]] = GAINS["shoulder"][1]
            kd[leg[8]] = GAINS["shoulder_twist"][1]
            kd[leg[9]] = GAINS["elbow"][1]
        return kd

    def gains(self) -> tuple:
        """Return (kd, limit, couplings) of the current stance, for servo.Servo.set_gains."""
        return self._gains[self._core.stance]

    @property
    def stance(self) -> int:
        """The stance leg: LEFT or RIGHT."""
        return self._core.stance

    @property
    def steps(self) -> int:
        """Steps completed since reset (touchdowns that ended a step, or 2T timeouts)."""
        return self._core.steps

    def reset(self) -> None:
        """Start a new episode: the left leg swings first, phase 0."""
        core = self._core
        core.stance, core.phase, core.lifted, core.steps = RIGHT, 0.0, 0, 0
