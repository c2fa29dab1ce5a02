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
"""

from __future__ import annotations

import math

import numpy as np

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


class SimbiconPolicy:
    """The controller of one parameter vector; `act` fills the torques of one control step.

    Args:
        params: the PARAMETERS values in their physical units (see params.decode).
        dof_names: the skeleton's DoF names, in its order.
        torque_limits: (D,) N m per DoF, 0 for the unactuated root.
        control_dt: seconds between calls of `act`.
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
        self._fixed = {
            (stance, early): self._fixed_servos(stance, early) for stance in (LEFT, RIGHT) for early in (True, False)
        }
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
        return self._gains[self.stance]

    def reset(self) -> None:
        """Start a new episode: the left leg swings first, phase 0."""
        self.stance = RIGHT
        self.phase = 0.0
        self.lifted = False
        self.steps = 0

    def act(self, q, v, com, com_vel, feet, contact, p_torque: np.ndarray) -> bool:
        """Compute the P torques of one control step into `p_torque`.

        Args:
            q: generalized positions (a sequence of floats, DART order).
            v: generalized velocities (unused: the D terms are the servo's).
            com: centre of mass (x, y, z) in world.
            com_vel: its velocity.
            feet: (left foot centre, right foot centre), world.
            contact: (left touches, right touches), booleans.
            p_torque: (D,) float64 array written in place, N m per DoF (the root's stay 0).

        Returns:
            True if the stance changed (the caller then applies `gains()`).
        """
        p = self.p
        T = p["step_time"]
        # ---- state machine
        self.phase += self.dt
        swing = 1 - self.stance
        switched = False
        if not contact[swing]:
            self.lifted = True
        if (self.lifted and contact[swing] and self.phase >= p["min_phase"] * T) or self.phase >= 2.0 * T:
            self.stance, swing = swing, self.stance
            self.phase = 0.0
            self.lifted = False
            self.steps += 1
            switched = True
        early = self.phase < p["knee_switch"] * T
        st, sw = self.legs[self.stance], self.legs[swing]
        side = 1.0 if swing == LEFT else -1.0  # +1: the swing foot's outward direction is +y

        # ---- pelvis orientation from its rotation vector (Rodrigues), in the heading frame
        rx, ry, rz = q[0], q[1], q[2]
        th = math.sqrt(rx * rx + ry * ry + rz * rz)
        if th > 1e-12:
            kx, ky, kz = rx / th, ry / th, rz / th
            c, s = math.cos(th), math.sin(th)
            C = 1.0 - c
            r00 = c + kx * kx * C
            r10 = ky * kx * C + kz * s
            r02 = kx * kz * C + ky * s
            r12 = ky * kz * C - kx * s
            r22 = c + kz * kz * C
        else:
            r00, r10, r02, r12, r22 = 1.0, 0.0, 0.0, 0.0, 1.0
        yaw = math.atan2(r10, r00)
        cy, sy = math.cos(yaw), math.sin(yaw)
        pitch = math.atan2(cy * r02 + sy * r12, r22)
        roll = math.atan2(sy * r02 - cy * r12, r22)

        # ---- centre of mass against the stance foot, heading frame
        foot = feet[self.stance]
        dx, dy = com[0] - foot[0], com[1] - foot[1]
        d_fwd = cy * dx + sy * dy
        d_lat = (-sy * dx + cy * dy) * side
        v_fwd = cy * com_vel[0] + sy * com_vel[1]
        v_lat = (-sy * com_vel[0] + cy * com_vel[1]) * side

        # ---- swing hip: world-frame thigh angles with SIMBICON's balance feedback
        hip_kp = p["swing_hip_kp"]
        fwd = p["swing_hip_base"] + p["swing_hip_cd"] * d_fwd + p["swing_hip_cv"] * v_fwd
        out = p["lateral_base"] + p["lateral_cd"] * d_lat + p["lateral_cv"] * v_lat
        p_torque[sw[0]] = hip_kp * (-fwd - pitch - q[sw[0]])
        p_torque[sw[1]] = hip_kp * (roll - side * out - q[sw[1]])
        p_torque[sw[2]] = -GAINS["swing_hip_twist"][0] * q[sw[2]]

        # ---- stance hip: pelvis pitch, roll and yaw in world; the servo subtracts the
        # swing hip's torque. The hip applies +tau to the thigh and -tau to the pelvis;
        # the abduction axis is -x.
        tkp = p["torso_kp"]
        p_torque[st[0]] = tkp * (pitch - p["pelvis_pitch"])
        p_torque[st[1]] = -tkp * roll
        p_torque[st[2]] = GAINS["stance_hip_twist"][0] * yaw

        # ---- ankles whose targets follow the body: the swing foot world-flat
        # (toe up if swing_foot_pitch < 0), the stance foot's roll flat
        i = sw[4]
        p_torque[i] = GAINS["swing_ankle_pitch"][0] * (p["swing_foot_pitch"] - pitch - q[sw[0]] - q[sw[3]] - q[i])
        i = sw[5]
        p_torque[i] = GAINS["swing_ankle_roll"][0] * (q[sw[1]] - roll - q[i])
        i = st[5]
        p_torque[i] = GAINS["stance_ankle_roll"][0] * (q[st[1]] - roll - q[i])

        # ---- knees, stance ankle pitch, waist and arms: fixed targets of this stance and phase
        for i, kp, target in self._fixed[(self.stance, early)]:
            p_torque[i] = kp * (target - q[i])
        return switched
