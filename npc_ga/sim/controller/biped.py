"""A SIMBICON-style walking policy for any mapped biped: one law, driven by the biped map only.

After Yin, Loken and van de Panne, "SIMBICON: simple biped locomotion control"
(SIGGRAPH 2007), and Coros, Beaudoin and van de Panne, "Generalized biped walking
control" (SIGGRAPH 2010), which run one such controller on characters of many
proportions by scaling its gains with the character.

The policy never reads a joint's name: it reads the roles of
npc_ga.sim.robot.biped_map (hip pitch, roll and yaw, knee, ankle pitch and roll of
each leg, the foot and its sole points). A role angle is an angle about the role's
world axis (ROLE_AXES, x forward, y left, z up): hip pitch + swings the thigh
backward, knee + flexes, ankle pitch + lowers the toe, hip roll + swings the leg to
the left, ankle roll + tilts the sole to the left. A joint's position is
role.sign * role angle, so one law serves both legs whatever way each joint was
modelled.

Scaling (why the genes are scale-free). With m the model's mass, L its leg length
(hip to sole) and g gravity, dimensional analysis gives the units of the law:
torque tau0 = m g L, time t0 = sqrt(L / g), speed v0 = sqrt(g L). So

- a stiffness (N m/rad) is a gene times tau0, a damping (N m s/rad) a gene times
  tau0 * t0: two models of the same shape but other sizes then have the same
  dynamics in their own time unit, which is how Coros et al. scale their gains
  with the character;
- the step period is a gene times t0; the feedback gains of foot placement,
  c_d (rad/m) and c_v (rad s/m), are genes over L and over v0;
- heights (lift-off, touchdown) are fractions of L, the start velocities fractions
  of v0;
- angles (lean, knee bends, thigh angles) are scale-free already.
For the G1 (33.4 kg, L 0.69 m) tau0 is 226 N m and t0 0.26 s; for the human model
(74.9 kg, L 0.96 m) 705 N m and 0.31 s. The torque limits are the URDF's efforts,
not scaled: they are what the robot has. A gain that suits one model thus saturates
another earlier, which the search sees.

Explicit damping: the torque of DoF i is clip(p_i - kd_i * qdot_i, -limit_i, limit_i)
at every physics step (`p`, `kd`, `limit`: see BipedPolicy). An explicit D term is
unstable once kd dt / I > 2 at a light DoF (a G1 foot meets I ~ 3e-4 kg m^2), so
kd_i is the gain that implicit damping has in effect on an isolated DoF,
kd * I / (I + kd * dt), with I = 1 / (M^-1)_ii in the standing pose: stable at any
kd, and the torque applied is exactly the one clipped (damping included).

The law, once per control step (control_dt; with control_dt = physics_dt it is exact):
- State machine: the swing leg, the phase time, whether the swing foot has lifted
  (its lowest sole point above LIFT * L). A step ends at touchdown (that point
  below TOUCH * L) once the foot has lifted and min_phase * T has passed, or is
  forced to end at 2T (a timeout).
- Observations in the heading frame (the torso's yaw): the torso's pitch, roll,
  yaw and their rates; d and v, the centre of mass's offset from the stance foot's
  sole centre and its velocity.
- Swing hip: world thigh angles, forward a + c_d d + c_v v, outward
  a_lat + c_d,lat d_lat + c_v,lat v_lat (toward the swing side), minus the torso's
  pitch and roll; hip yaw turns the foot back to heading 0. Its torque is capped
  at swing_hip_cap of the effort limit, so that the stance hip keeps authority.
- Swing knee: swing_knee_early until knee_switch * T, then swing_knee_late.
  Swing ankle: the foot held at a world pitch (toe_up) and flat in roll.
- Stance knee and ankle: joint PD to stance_knee and stance_ankle.
- Torso: a world-frame PD on the torso's pitch (to lean), roll (0) and yaw (0),
  applied through the stance hip: its three joint torques solve
  A u = -tau_torso - tau_swing (A: the stance hip's joint axes in world, read from
  the Jacobian, so pitched frames such as the G1's count), so that the stance hip
  also cancels the swing hip's reaction on the pelvis (SIMBICON).
- DoFs in no role are held at their rest pose.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from npc_ga.errors import ConfigError
from npc_ga.sim.controller.params import Param, decode, encode
from npc_ga.sim.robot.biped_map import LEG_ROLES, BipedMap

GRAVITY = 9.81
LIFT = 0.03  # of L: the swing foot's lowest sole point above this has lifted (2 cm on the G1)
TOUCH = 0.0075  # of L: ... and below this after lifting is a touchdown (5 mm on the G1)

# Gains the genome does not tune, scale-free (stiffness x tau0, damping x tau0 t0).
FIXED = {
    "hip_yaw_kp": 0.3,
    "hip_yaw_kd": 0.03,
    "swing_ankle_kp": 0.08,
    "swing_ankle_kd": 0.01,
    "yaw_ratio": 0.3,  # torso yaw gains, of the pitch and roll ones
    "rest_kp": 1.0,  # DoFs in no role
    "rest_kd": 0.1,
}

PARAMETERS = (
    Param("step_time", 0.6, 2.4, "t0; nominal step period T (G1 0.16-0.63 s); a step ends at touchdown or 2T"),
    Param("min_phase", 0.2, 0.8, "fraction of T before a touchdown may end the step"),
    Param("swing_hip_base", -0.1, 0.6, "rad; swing thigh's world forward angle at d = v = 0"),
    Param("swing_hip_cd", 0.0, 2.0, "1/L; forward thigh angle per L of CoM ahead of the stance foot"),
    Param("swing_hip_cv", 0.0, 2.5, "1/v0; forward thigh angle per v0 of forward CoM velocity"),
    Param("lateral_base", -0.15, 0.25, "rad; swing thigh's outward world angle at d = v = 0"),
    Param("lateral_cd", 0.0, 2.0, "1/L; outward angle per L of CoM toward the swing side"),
    Param("lateral_cv", 0.0, 2.5, "1/v0; outward angle per v0 of CoM velocity toward the swing side"),
    Param("swing_knee_early", 0.2, 2.2, "rad; swing knee flexion before knee_switch"),
    Param("swing_knee_late", 0.0, 0.8, "rad; swing knee flexion after knee_switch"),
    Param("knee_switch", 0.2, 0.8, "fraction of T where the swing knee target changes"),
    Param("stance_knee", 0.05, 1.3, "rad; stance knee flexion (also the start's crouch)"),
    Param("stance_ankle", -0.9, 0.3, "rad; stance ankle pitch (+ toe down: - leans the shank forward)"),
    Param("toe_up", -0.3, 0.3, "rad; swing foot's world pitch, toe up"),
    Param("lean", -0.15, 0.25, "rad; torso's world pitch target, forward"),
    Param("torso_kp", 0.2, 4.0, "tau0/rad; torso pitch and roll stiffness (through the stance hip)"),
    Param("torso_kd", 0.05, 1.5, "tau0 t0/rad; torso pitch and roll damping"),
    Param("swing_hip_kp", 0.2, 3.0, "tau0/rad; swing hip pitch and roll stiffness"),
    Param("swing_hip_cap", 0.3, 1.0, "fraction of the effort limit the swing hip may use"),
    Param("knee_kp", 0.3, 3.0, "tau0/rad; knee stiffness, both legs"),
    Param("joint_kd", 0.05, 0.6, "tau0 t0/rad; swing hip and knee damping"),
    Param("stance_ankle_kp", 0.01, 1.0, "tau0/rad; stance ankle pitch stiffness (roll: half)"),
    Param("start_vx", 0.0, 0.3, "v0; forward velocity at the start"),
    Param("start_vy", -0.12, 0.12, "v0; lateral velocity at the start (- toward the right, first stance, foot)"),
)
PARAMETER_NAMES = tuple(p.name for p in PARAMETERS)

# The map's default start, scale-free like the table: one vector for every model. Found by
# CMA-ES on the G1 and the human model at once (the sum plus the minimum of both fitnesses,
# 10 s nominal episodes, 422 s from a hand-set start), then rounded to 4 decimals. With
# it the G1 walks 20 s (12.3 m, 125 alternating touchdowns, drift 0.11 m) and the human
# model 20 s (12.4 m, 108, but drift 1.5 m). Gaits are chaotic: 2-decimal rounding of the
# same values falls within 5 s.
DEFAULTS = {
    "step_time": 0.6032,
    "min_phase": 0.4515,
    "swing_hip_base": 0.3346,
    "swing_hip_cd": 0.1128,
    "swing_hip_cv": 0.9196,
    "lateral_base": -0.0485,
    "lateral_cd": 0.3919,
    "lateral_cv": 0.5903,
    "swing_knee_early": 1.6544,
    "swing_knee_late": 0.3406,
    "knee_switch": 0.61,
    "stance_knee": 0.4974,
    "stance_ankle": -0.1918,
    "toe_up": -0.1699,
    "lean": -0.0572,
    "torso_kp": 2.2482,
    "torso_kd": 0.9399,
    "swing_hip_kp": 1.7371,
    "swing_hip_cap": 0.7557,
    "knee_kp": 0.5183,
    "joint_kd": 0.2704,
    "stance_ankle_kp": 0.0617,
    "start_vx": 0.1245,
    "start_vy": -0.0671,
}

LEFT, RIGHT = 0, 1


@dataclass(frozen=True)
class Scale:
    """The units of a model: tau0 = m g L (N m), t0 = sqrt(L / g) (s), v0 = sqrt(g L) (m/s)."""

    mass: float
    leg_length: float
    tau0: float
    t0: float
    v0: float

    @classmethod
    def of(cls, biped_map: BipedMap, gravity: float = GRAVITY) -> Scale:
        """Return the units of a mapped model."""
        m, L = float(biped_map.mass), float(biped_map.leg_length)
        if not (m > 0.0 and L > 0.0):
            raise ConfigError("biped_map", (m, L), "a positive mass and leg length")
        return cls(m, L, m * gravity * L, math.sqrt(L / gravity), math.sqrt(gravity * L))

    def physical(self, params) -> dict:
        """Return the decoded parameters (scale-free) in physical units, by name."""
        p = dict(zip(PARAMETER_NAMES, (float(x) for x in params)))
        out = dict(p)
        out["step_time"] = p["step_time"] * self.t0
        out["swing_hip_cd"] = p["swing_hip_cd"] / self.leg_length
        out["lateral_cd"] = p["lateral_cd"] / self.leg_length
        out["swing_hip_cv"] = p["swing_hip_cv"] / self.v0
        out["lateral_cv"] = p["lateral_cv"] / self.v0
        for k in ("torso_kp", "swing_hip_kp", "knee_kp", "stance_ankle_kp"):
            out[k] = p[k] * self.tau0
        for k in ("torso_kd", "joint_kd"):
            out[k] = p[k] * self.tau0 * self.t0
        out["start_vx"] = p["start_vx"] * self.v0
        out["start_vy"] = p["start_vy"] * self.v0
        return out


def default_genes(biped_map: BipedMap | None = None) -> np.ndarray:
    """Return the genes of the map's default start: the DEFAULTS, whose gains scale with the model.

    The table is scale-free, so the genes are the same for every map; the map gives
    them their units when the policy is built (Scale). The argument is there so a
    caller states which model it starts.
    """
    return encode(PARAMETERS, DEFAULTS)


def _rotvec_matrix(x: float, y: float, z: float) -> tuple:
    """Return the rotation matrix (row-major 9-tuple) of rotation vector (x, y, z)."""
    th = math.sqrt(x * x + y * y + z * z)
    if th < 1e-12:
        return (1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0)
    kx, ky, kz = x / th, y / th, z / th
    c, s = math.cos(th), math.sin(th)
    C = 1.0 - c
    return (
        c + kx * kx * C,
        kx * ky * C - kz * s,
        kx * kz * C + ky * s,
        ky * kx * C + kz * s,
        c + ky * ky * C,
        ky * kz * C - kx * s,
        kz * kx * C - ky * s,
        kz * ky * C + kx * s,
        c + kz * kz * C,
    )


def _asin(x: float) -> float:
    return math.asin(-1.0 if x < -1.0 else 1.0 if x > 1.0 else x)


def _solve3(a, b) -> list:
    """Solve A u = b for A given as its 3 columns a[0..2] (each a 3-list); least squares if singular."""
    (a0, a1, a2) = a
    # A = [a0 a1 a2]; det by the scalar triple product
    c12 = (a1[1] * a2[2] - a1[2] * a2[1], a1[2] * a2[0] - a1[0] * a2[2], a1[0] * a2[1] - a1[1] * a2[0])
    det = a0[0] * c12[0] + a0[1] * c12[1] + a0[2] * c12[2]
    if abs(det) < 1e-9:
        return [a0[0] * b[0] + a0[1] * b[1] + a0[2] * b[2], a1[0] * b[0] + a1[1] * b[1] + a1[2] * b[2], 0.0]
    c20 = (a2[1] * a0[2] - a2[2] * a0[1], a2[2] * a0[0] - a2[0] * a0[2], a2[0] * a0[1] - a2[1] * a0[0])
    c01 = (a0[1] * a1[2] - a0[2] * a1[1], a0[2] * a1[0] - a0[0] * a1[2], a0[0] * a1[1] - a0[1] * a1[0])
    inv = 1.0 / det
    return [
        (c12[0] * b[0] + c12[1] * b[1] + c12[2] * b[2]) * inv,
        (c20[0] * b[0] + c20[1] * b[1] + c20[2] * b[2]) * inv,
        (c01[0] * b[0] + c01[1] * b[1] + c01[2] * b[2]) * inv,
    ]


def _solve2(a, b) -> list:
    """Least-squares u of [a0 a1] u = b (a leg without a hip yaw)."""
    a0, a1 = a
    g00 = a0[0] * a0[0] + a0[1] * a0[1] + a0[2] * a0[2]
    g01 = a0[0] * a1[0] + a0[1] * a1[1] + a0[2] * a1[2]
    g11 = a1[0] * a1[0] + a1[1] * a1[1] + a1[2] * a1[2]
    r0 = a0[0] * b[0] + a0[1] * b[1] + a0[2] * b[2]
    r1 = a1[0] * b[0] + a1[1] * b[1] + a1[2] * b[2]
    det = g00 * g11 - g01 * g01
    if abs(det) < 1e-12:
        return [r0, r1]
    return [(g11 * r0 - g01 * r1) / det, (g00 * r1 - g01 * r0) / det]


class _Leg:
    """One leg's indices and constants, precomputed from the map and the skeleton."""

    def __init__(self, leg, skel, side_sign: float):
        self.sigma = side_sign  # +1 left, -1 right: the outward direction along world y
        roles = {n: leg.role(n) for n in LEG_ROLES}
        missing = [n for n in ("hip_pitch", "hip_roll", "knee", "ankle_pitch") if roles[n] is None]
        if missing:
            raise ConfigError(f"biped_map.{leg.side}", missing, "a joint in each of these roles")
        self.dof = {n: (r.dof if r is not None else -1) for n, r in roles.items()}
        self.sign = {n: (float(r.sign) if r is not None else 1.0) for n, r in roles.items()}
        self.hip = [n for n in ("hip_pitch", "hip_roll", "hip_yaw") if roles[n] is not None]
        self.hip_dofs = [self.dof[n] for n in self.hip]
        # the deepest hip body: its world Jacobian's angular columns are the hip joints' world axes
        chain = [skel.getJoint(roles[n].joint).getChildBodyNode() for n in self.hip]
        deepest = max(chain, key=lambda b: b.getNumDependentGenCoords())
        self.hip_body = deepest
        deps = [deepest.getDependentGenCoordIndex(i) for i in range(deepest.getNumDependentGenCoords())]
        for d in self.hip_dofs:
            if d not in deps:
                raise ConfigError(f"biped_map.{leg.side}", skel.getDof(d).getName(), "hip joints in one chain")
        self.hip_cols = [deps.index(d) for d in self.hip_dofs]
        self.foot = skel.getBodyNode(leg.foot)
        if self.foot is None:
            raise ConfigError(f"biped_map.{leg.side}.foot", leg.foot, "a body of the model")
        contacts = np.asarray(leg.contacts, dtype=np.float64).reshape(-1, 3)
        if len(contacts) == 0:
            raise ConfigError(f"biped_map.{leg.side}.contacts", [], "at least one sole point")
        self.contacts = [tuple(float(x) for x in c) for c in contacts]
        self.centre = tuple(float(x) for x in contacts.mean(axis=0))


class BipedPolicy:
    """The walking law of one parameter vector on one mapped skeleton.

    Args:
        params: the PARAMETERS values as decoded (params.decode): scale-free.
        biped_map: the model's roles (npc_ga.sim.robot.biped_map.BipedMap).
        skeleton: the model's dartpy Skeleton, the one that is simulated; the policy
            reads the centre of mass, the feet and the hip Jacobians from it.
        rest: (D,) the standing pose at zero joint angles: the root's rotation (which
            stands the model up on a z-up ground) and position, every joint at rest.
        control_dt: s between calls of `act`.
        gravity: m/s^2, for the scaling.

    Attributes:
        scale: the model's units (Scale).
        effort: (D,) list, N m, the effort limits (0 on the root).
        p, kd, limit: (D,) lists that `act` fills: the torque of DoF i at a physics
            step is clip(p[i] - kd[i] * qdot[i], -limit[i], limit[i]); kd and limit
            change only when the stance does (act returns True then).
        actuated: indices of the DoFs that take a torque.
        steps, timeouts, touchdowns: steps ended since reset, those forced at 2T,
            and the sides of the touchdowns (0 left, 1 right) in order.
        stance: LEFT or RIGHT.
        tilt, pitch, roll, yaw: the torso's, rad, as of the last act.
        foot_low: [left, right] lowest sole point height, m, as of the last act.
    """

    family = "biped_simbicon"

    def __init__(self, params, biped_map: BipedMap, skeleton, rest, control_dt: float, gravity: float = GRAVITY):
        values = np.asarray(params, dtype=np.float64)
        if values.shape != (len(PARAMETERS),):
            raise ConfigError("params.shape", tuple(values.shape), f"({len(PARAMETERS)},)")
        self.scale = sc = Scale.of(biped_map, gravity)
        self.values = dict(zip(PARAMETER_NAMES, (float(x) for x in values)))
        self.pp = pp = sc.physical(values)
        self.map = biped_map
        self.skel = skel = skeleton
        self.dt = float(control_dt)
        n = skel.getNumDofs()
        self.n = n
        self.rest = [float(x) for x in np.asarray(rest, dtype=np.float64)]
        if len(self.rest) != n:
            raise ConfigError("rest.shape", len(self.rest), f"{n}: one position per DoF")
        self.lower = [skel.getDof(i).getPositionLowerLimit() for i in range(n)]
        self.upper = [skel.getDof(i).getPositionUpperLimit() for i in range(n)]
        self.effort = [0.0] * 6 + [float(skel.getDof(i).getForceUpperLimit()) for i in range(6, n)]
        for i in range(6, n):
            if not (0.0 < self.effort[i] < math.inf):
                raise ConfigError(f"effort of {skel.getDof(i).getName()}", self.effort[i], "a finite positive limit")
        self.actuated = list(range(6, n))
        self.legs = (_Leg(biped_map.left, skel, 1.0), _Leg(biped_map.right, skel, -1.0))
        mapped = {d for leg in self.legs for d in leg.dof.values() if d >= 0}
        self.others = [i for i in range(6, n) if i not in mapped]

        # the torso: the root's orientation from q if the torso is welded to it, else its own body
        self.root = skel.getRootBodyNode()
        torso = skel.getBodyNode(biped_map.torso)
        if torso is None:
            raise ConfigError("biped_map.torso", biped_map.torso, "a body of the model")
        body = torso
        welded = True
        while body is not None and body.getName() != self.root.getName():
            if body.getParentJoint().getNumDofs() != 0:
                welded = False
                break
            body = body.getParentBodyNode()
        self.torso = None if welded else torso

        # the standing pose's orientations, so that angles are taken from the standing pose
        q_save = skel.getPositions()
        skel.setPositions(np.asarray(self.rest))
        self.r0_root = _rotvec_matrix(*self.rest[:3])
        self.r0_torso = tuple(torso.getTransform().matrix()[:3, :3].reshape(-1).tolist())
        self.r0_feet = [tuple(leg.foot.getTransform().matrix()[:3, :3].reshape(-1).tolist()) for leg in self.legs]
        inertia = 1.0 / np.diag(skel.getInvMassMatrix())
        skel.setPositions(q_save)
        self.inertia = [float(x) for x in inertia]

        # gains in physical units
        tau0, td = sc.tau0, sc.tau0 * sc.t0
        self.k_torso, self.d_torso = pp["torso_kp"], pp["torso_kd"]
        self.k_yaw, self.d_yaw = FIXED["yaw_ratio"] * pp["torso_kp"], FIXED["yaw_ratio"] * pp["torso_kd"]
        self.k_swing_hip = pp["swing_hip_kp"]
        self.k_hip_yaw, d_hip_yaw = FIXED["hip_yaw_kp"] * tau0, FIXED["hip_yaw_kd"] * td
        self.k_knee = pp["knee_kp"]
        self.k_swing_ankle, d_swing_ankle = FIXED["swing_ankle_kp"] * tau0, FIXED["swing_ankle_kd"] * td
        self.k_ankle = pp["stance_ankle_kp"]
        self.k_rest, d_rest = FIXED["rest_kp"] * tau0, FIXED["rest_kd"] * td
        d_joint = pp["joint_kd"]
        self.T = pp["step_time"]
        self.lift = LIFT * sc.leg_length
        self.touch = TOUCH * sc.leg_length

        # kd (effective, explicit) and limits per stance, built once
        self._kd, self._limit = [], []
        for stance in (LEFT, RIGHT):
            st, sw = self.legs[stance], self.legs[1 - stance]
            kd = [0.0] * n
            limit = list(self.effort)
            for i in self.others:
                kd[i] = d_rest
            # stance hip: its torque is all computed in act (kd 0); the swing hip's too,
            # since the stance hip cancels it. Knees, ankles: joint PD.
            kd[st.dof["knee"]] = kd[sw.dof["knee"]] = d_joint
            kd[sw.dof["ankle_pitch"]] = d_swing_ankle
            if sw.dof["ankle_roll"] >= 0:
                kd[sw.dof["ankle_roll"]] = d_swing_ankle
            kd[st.dof["ankle_pitch"]] = 0.1 * self.k_ankle * sc.t0
            if st.dof["ankle_roll"] >= 0:
                kd[st.dof["ankle_roll"]] = 0.05 * self.k_ankle * sc.t0
            for i in range(n):
                kd[i] = kd[i] * self.inertia[i] / (self.inertia[i] + kd[i] * self.dt) if kd[i] > 0 else 0.0
            for d in sw.hip_dofs:
                limit[d] = pp["swing_hip_cap"] * self.effort[d]
            self._kd.append(kd)
            self._limit.append(limit)
        # the swing hip's own damping, explicit in act: effective gains per DoF
        self._d_swing = []
        for leg in self.legs:
            row = {}
            for name, d in zip(leg.hip, leg.hip_dofs):
                raw = d_hip_yaw if name == "hip_yaw" else d_joint
                row[name] = raw * self.inertia[d] / (self.inertia[d] + raw * self.dt)
            self._d_swing.append(row)
        # per leg, the rows act reads: (dof, sign, rest, lower, upper)
        for side, leg in enumerate(self.legs):

            def row(name, leg=leg):
                d = leg.dof[name]
                return None if d < 0 else (d, leg.sign[name], self.rest[d], self.lower[d], self.upper[d])

            leg.knee, leg.ankle_pitch, leg.ankle_roll = row("knee"), row("ankle_pitch"), row("ankle_roll")
            swing_limit = self._limit[1 - side]  # this leg swings while the other stands
            leg.swing_hip = [
                (
                    *row(name),
                    self.k_hip_yaw if name == "hip_yaw" else self.k_swing_hip,
                    self._d_swing[side][name],
                    swing_limit[leg.dof[name]],
                )
                for name in leg.hip
            ]
            leg.stance_hip = [(leg.dof[name], self.effort[leg.dof[name]]) for name in leg.hip]
        self.fwd_base, self.fwd_cd, self.fwd_cv = pp["swing_hip_base"], pp["swing_hip_cd"], pp["swing_hip_cv"]
        self.lat_base, self.lat_cd, self.lat_cv = pp["lateral_base"], pp["lateral_cd"], pp["lateral_cv"]
        self.knee_early, self.knee_late = pp["swing_knee_early"], pp["swing_knee_late"]
        self.stance_knee, self.stance_ankle = pp["stance_knee"], pp["stance_ankle"]
        self.toe_up, self.lean = pp["toe_up"], pp["lean"]
        self.min_phase_t = pp["min_phase"] * self.T
        self.switch_t = pp["knee_switch"] * self.T
        self._get_com, self._get_com_v = skel.getCOM, skel.getCOMLinearVelocity
        self.p = [0.0] * n
        self.reset()

    # ---- episode ----

    def reset(self) -> None:
        """Start a new episode: the right leg stands, the left swings first, phase 0."""
        self.stance = RIGHT
        self.phase = 0.0
        self.lifted = False
        self.steps = 0
        self.timeouts = 0
        self.touchdowns = []
        self.kd = self._kd[RIGHT]
        self.limit = self._limit[RIGHT]
        self.tilt = self.pitch = self.roll = self.yaw = 0.0
        self.foot_low = [0.0, 0.0]
        self.p = [0.0] * self.n

    def start_positions(self) -> np.ndarray:
        """Return the start pose: the rest pose crouched to stance_knee, the feet flat, the root on the
        ground (the lowest sole point at z = 0). Reads the skeleton's kinematics; leaves it there."""
        k = self.values["stance_knee"]
        q = list(self.rest)
        for leg in self.legs:
            for name, angle in (("hip_pitch", -0.5 * k), ("knee", k), ("ankle_pitch", -0.5 * k)):
                d = leg.dof[name]
                q[d] = min(max(self.rest[d] + leg.sign[name] * angle, self.lower[d]), self.upper[d])
        skel = self.skel
        skel.setPositions(np.asarray(q))
        low = min(self._sole_heights(leg)[0] for leg in self.legs)
        q[5] -= low
        return np.asarray(q)

    def start_velocities(self) -> np.ndarray:
        """Return the start velocities: the root moving at (start_vx, start_vy) in world (DART's
        FreeJoint velocities are world-frame)."""
        v = np.zeros(self.n)
        v[3] = self.pp["start_vx"]
        v[4] = self.pp["start_vy"]
        return v

    def _sole_heights(self, leg) -> tuple:
        """(lowest sole point z, sole centre x, y, the foot's world rotation row-major) of a leg."""
        m = leg.foot.getTransform().matrix().tolist()
        r0, r1, r2 = m[0], m[1], m[2]
        a, b, c, z0 = r2
        low = math.inf
        for cx, cy, cz in leg.contacts:
            z = z0 + a * cx + b * cy + c * cz
            if z < low:
                low = z
        cx, cy, cz = leg.centre
        x = r0[3] + r0[0] * cx + r0[1] * cy + r0[2] * cz
        y = r1[3] + r1[0] * cx + r1[1] * cy + r1[2] * cz
        return low, x, y, a, b, c

    # ---- one control step ----

    def act(self, q, v) -> bool:
        """One control step from positions q and velocities v (sequences of D floats, DART order;
        the skeleton must be in that state). Fills `p`; returns True if the stance changed (then
        `kd` and `limit` are the new stance's)."""
        legs = self.legs
        fl = self._sole_heights(legs[0])
        fr = self._sole_heights(legs[1])
        self.foot_low = [fl[0], fr[0]]
        stance = self.stance
        sw_low = fr[0] if stance == LEFT else fl[0]
        changed = False
        phase = self.phase = self.phase + self.dt
        if not self.lifted and sw_low > self.lift:
            self.lifted = True
        T = self.T
        if phase > 2.0 * T or (self.lifted and phase > self.min_phase_t and sw_low < self.touch):
            if phase > 2.0 * T:
                self.timeouts += 1
            else:
                self.touchdowns.append(1 - stance)
            stance = self.stance = 1 - stance
            phase = self.phase = 0.0
            self.lifted = False
            self.steps += 1
            self.kd = self._kd[stance]
            self.limit = self._limit[stance]
            changed = True
        if stance == RIGHT:
            st, sw, st_foot, sw_foot, f0 = legs[1], legs[0], fr, fl, self.r0_feet[0]
        else:
            st, sw, st_foot, sw_foot, f0 = legs[0], legs[1], fl, fr, self.r0_feet[1]

        # torso orientation relative to standing (R = R_world R0^T; rows 0, 1 col 0 and row 2),
        # and its world angular velocity
        if self.torso is None:
            a = _rotvec_matrix(q[0], q[1], q[2])
            b = self.r0_root
            wx, wy, wz = v[0], v[1], v[2]
        else:
            a = tuple(self.torso.getTransform().matrix()[:3, :3].reshape(-1).tolist())
            b = self.r0_torso
            wx, wy, wz = self.torso.getAngularVelocity().tolist()
        r00 = a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
        r10 = a[3] * b[0] + a[4] * b[1] + a[5] * b[2]
        r20 = a[6] * b[0] + a[7] * b[1] + a[8] * b[2]
        r21 = a[6] * b[3] + a[7] * b[4] + a[8] * b[5]
        r22 = a[6] * b[6] + a[7] * b[7] + a[8] * b[8]
        pitch = _asin(-r20)
        roll = _asin(r21)
        yaw = math.atan2(r10, r00)
        self.pitch, self.roll, self.yaw = pitch, roll, yaw
        self.tilt = math.acos(-1.0 if r22 < -1.0 else 1.0 if r22 > 1.0 else r22)
        ch, sh = math.cos(yaw), math.sin(yaw)
        w_roll = ch * wx + sh * wy
        w_pitch = -sh * wx + ch * wy

        # centre of mass against the stance foot's sole centre, heading frame
        cx, cy, _ = self.com = self._get_com().tolist()
        vx, vy, _ = self.com_v = self._get_com_v().tolist()
        dx, dy = cx - st_foot[1], cy - st_foot[2]
        d_sag = ch * dx + sh * dy
        d_lat = -sh * dx + ch * dy
        v_sag = ch * vx + sh * vy
        v_lat = -sh * vx + ch * vy

        p = self.p
        # swing hip: world thigh angles minus the torso's; yaw back to heading 0
        sigma = sw.sigma
        fwd = self.fwd_base + self.fwd_cd * d_sag + self.fwd_cv * v_sag
        out = self.lat_base + sigma * (self.lat_cd * d_lat + self.lat_cv * v_lat)
        angles = (-fwd - pitch, sigma * out - roll, -yaw)
        u_sw = []
        for (d, sign, r, lo, hi, k, kd, cap), angle in zip(sw.swing_hip, angles):
            t = r + sign * angle
            t = lo if t < lo else hi if t > hi else t
            u = k * (t - q[d]) - kd * v[d]
            u = -cap if u < -cap else cap if u > cap else u
            p[d] = u
            u_sw.append(u)
        J = sw.hip_body.getWorldJacobian(_ZERO3)[:3].tolist()
        tsx = tsy = tsz = 0.0
        for u, c in zip(u_sw, sw.hip_cols):
            tsx += u * J[0][c]
            tsy += u * J[1][c]
            tsz += u * J[2][c]

        # torso PD in world through the stance hip: sum u_i a_i = -tau_torso - tau_swing
        kt, dt_ = self.k_torso, self.d_torso
        t_pitch = kt * (self.lean - pitch) - dt_ * w_pitch
        t_roll = -kt * roll - dt_ * w_roll
        t_yaw = -self.k_yaw * yaw - self.d_yaw * wz
        b = (-(ch * t_roll - sh * t_pitch) - tsx, -(sh * t_roll + ch * t_pitch) - tsy, -t_yaw - tsz)
        J = st.hip_body.getWorldJacobian(_ZERO3)[:3].tolist()
        A = [(J[0][c], J[1][c], J[2][c]) for c in st.hip_cols]
        u_st = _solve3(A, b) if len(A) == 3 else _solve2(A, b)
        for (d, cap), u in zip(st.stance_hip, u_st):
            p[d] = -cap if u < -cap else cap if u > cap else u

        # knees
        d, sign, r, lo, hi = sw.knee
        t = r + sign * (self.knee_early if phase < self.switch_t else self.knee_late)
        t = lo if t < lo else hi if t > hi else t
        p[d] = self.k_knee * (t - q[d])
        d, sign, r, lo, hi = st.knee
        t = r + sign * self.stance_knee
        t = lo if t < lo else hi if t > hi else t
        p[d] = self.k_knee * (t - q[d])

        # swing ankle: the foot at world pitch -toe_up and flat in roll, from its standing orientation
        _, _, _, fa, fb, fc = sw_foot
        f_pitch = _asin(-(fa * f0[0] + fb * f0[1] + fc * f0[2]))
        f_roll = _asin(fa * f0[3] + fb * f0[4] + fc * f0[5])
        k = self.k_swing_ankle
        d, sign, r, lo, hi = sw.ankle_pitch
        t = q[d] - sign * (f_pitch + self.toe_up)
        t = lo if t < lo else hi if t > hi else t
        p[d] = k * (t - q[d])
        if sw.ankle_roll is not None:
            d, sign, r, lo, hi = sw.ankle_roll
            t = q[d] - sign * f_roll
            t = lo if t < lo else hi if t > hi else t
            p[d] = k * (t - q[d])

        # stance ankle: joint PD
        d, sign, r, lo, hi = st.ankle_pitch
        t = r + sign * self.stance_ankle
        t = lo if t < lo else hi if t > hi else t
        p[d] = self.k_ankle * (t - q[d])
        if st.ankle_roll is not None:
            d, sign, r, lo, hi = st.ankle_roll
            p[d] = 0.5 * self.k_ankle * (r - q[d])

        for d in self.others:
            p[d] = self.k_rest * (self.rest[d] - q[d])
        return changed


_ZERO3 = np.zeros(3)


def build(genes, biped_map: BipedMap, skeleton, rest, control_dt: float) -> BipedPolicy:
    """Return the policy of genes in [0, 1] (one per PARAMETERS entry)."""
    return BipedPolicy(decode(PARAMETERS, genes), biped_map, skeleton, rest, control_dt)
