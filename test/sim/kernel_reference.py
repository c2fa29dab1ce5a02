"""The compiled kernels' steps written out in Python: their oracles, bit for bit.

- ReferenceStep: the SIMBICON control step as npc_ga.sim.controller.simbicon
  documents it, on the tables a SimbiconPolicy builds (_simbicon.c).
- torso_cos_tilt: the torso's tilt from the generalized positions (_episode.c).
- MlpReference: the neural-network policy's control step as npc_ga.sim.controller.mlp
  documents it, from its parameter vector (_mlp.c).
"""

import math

from npc_ga.sim.controller import mlp
from npc_ga.sim.controller.simbicon import GAINS, LEFT, RIGHT


class ReferenceStep:
    """The state machine and P torques of `policy`'s parameters, in Python floats."""

    def __init__(self, policy):
        self.p, self.dt, self.legs = policy.p, policy.dt, policy.legs
        self.fixed = {(s, e): policy._fixed_servos(s, e) for s in (LEFT, RIGHT) for e in (True, False)}
        self.stance, self.phase, self.lifted, self.steps = RIGHT, 0.0, False, 0

    def act(self, q, com, com_vel, feet, contact, p_torque) -> bool:
        p = self.p
        T = p["step_time"]
        self.phase += self.dt
        swing = 1 - self.stance
        switched = False
        if not contact[swing]:
            self.lifted = True
        if (self.lifted and contact[swing] and self.phase >= p["min_phase"] * T) or self.phase >= 2.0 * T:
            self.stance, swing = swing, self.stance
            self.phase, self.lifted, switched = 0.0, False, True
            self.steps += 1
        early = self.phase < p["knee_switch"] * T
        st, sw = self.legs[self.stance], self.legs[swing]
        side = 1.0 if swing == LEFT else -1.0
        r = pelvis_rotation(q)
        r00, r10, r02, r12, r22 = r["00"], r["10"], r["02"], r["12"], r["22"]
        yaw = math.atan2(r10, r00)
        cy, sy = math.cos(yaw), math.sin(yaw)
        pitch = math.atan2(cy * r02 + sy * r12, r22)
        roll = math.atan2(sy * r02 - cy * r12, r22)
        foot = feet[self.stance]
        dx, dy = com[0] - foot[0], com[1] - foot[1]
        d_fwd, d_lat = cy * dx + sy * dy, (-sy * dx + cy * dy) * side
        v_fwd = cy * com_vel[0] + sy * com_vel[1]
        v_lat = (-sy * com_vel[0] + cy * com_vel[1]) * side
        hip_kp = p["swing_hip_kp"]
        fwd = p["swing_hip_base"] + p["swing_hip_cd"] * d_fwd + p["swing_hip_cv"] * v_fwd
        out = p["lateral_base"] + p["lateral_cd"] * d_lat + p["lateral_cv"] * v_lat
        p_torque[sw[0]] = hip_kp * (-fwd - pitch - q[sw[0]])
        p_torque[sw[1]] = hip_kp * (roll - side * out - q[sw[1]])
        p_torque[sw[2]] = -GAINS["swing_hip_twist"][0] * q[sw[2]]
        tkp = p["torso_kp"]
        p_torque[st[0]] = tkp * (pitch - p["pelvis_pitch"])
        p_torque[st[1]] = -tkp * roll
        p_torque[st[2]] = GAINS["stance_hip_twist"][0] * yaw
        i = sw[4]
        p_torque[i] = GAINS["swing_ankle_pitch"][0] * (p["swing_foot_pitch"] - pitch - q[sw[0]] - q[sw[3]] - q[i])
        i = sw[5]
        p_torque[i] = GAINS["swing_ankle_roll"][0] * (q[sw[1]] - roll - q[i])
        i = st[5]
        p_torque[i] = GAINS["stance_ankle_roll"][0] * (q[st[1]] - roll - q[i])
        for i, kp, target in self.fixed[(self.stance, early)]:
            p_torque[i] = kp * (target - q[i])
        return switched


def torso_cos_tilt(q) -> float:
    """Return the cosine of the torso's angle from vertical, from the generalized positions.

    The torso hangs on the pelvis (root rotation vector q[0:3]) by the waist's Euler
    XYZ joint (q[6:9]) in a frame turned 90 deg about z: its z axis in the pelvis
    frame is (cos b sin a, sin b, cos b cos a).
    """
    r = pelvis_rotation(q)
    r20, r21, r22 = r["20"], r["21"], r["22"]
    a, b = q[6], q[7]
    cb = math.cos(b)
    return r20 * cb * math.sin(a) + r21 * math.sin(b) + r22 * cb * math.cos(a)


def pelvis_rotation(q) -> dict:
    """Return the pelvis's rotation matrix entries ("00" ... "22") from its rotation vector q[0:3]
    (Rodrigues), each written as the kernels compute it."""
    rx, ry, rz = q[0], q[1], q[2]
    th = math.sqrt(rx * rx + ry * ry + rz * rz)
    if not th > 1e-12:
        return {"00": 1.0, "10": 0.0, "02": 0.0, "12": 0.0, "20": 0.0, "21": 0.0, "22": 1.0}
    kx, ky, kz = rx / th, ry / th, rz / th
    c, s = math.cos(th), math.sin(th)
    C = 1.0 - c
    return {
        "00": c + kx * kx * C,
        "10": ky * kx * C + kz * s,
        "02": kx * kz * C + ky * s,
        "12": ky * kz * C - kx * s,
        "20": kz * kx * C - ky * s,
        "21": kz * ky * C + kx * s,
        "22": c + kz * kz * C,
    }


class MlpReference:
    """The observation, layers, P torques and touchdowns of the mlp family, in Python floats."""

    RATE_SCALE, OFFSET_SCALE = 0.3, 3.0

    def __init__(self, params, dof_names, dt):
        p = [float(v) for v in params]
        n_in, hidden = len(mlp.INPUTS), mlp.HIDDEN
        self.dt, self.omega = dt, 2.0 * math.pi / p[0]
        k = 1
        self.w1, self.b1 = [], []
        for _ in range(hidden):
            self.w1.append(p[k : k + n_in])
            self.b1.append(p[k + n_in])
            k += n_in + 1
        self.w2, self.b2 = [], []
        for _ in mlp.OUTPUTS:
            self.w2.append(p[k : k + hidden])
            self.b2.append(p[k + hidden])
            k += hidden + 1
        self.idx = {n: i for i, n in enumerate(dof_names)}
        self.t, self.last, self.up, self.steps = 0.0, None, [False, False], 0

    def act(self, q, com, com_vel, feet, contact, p_torque) -> list:
        """Write the P torques; return the observation."""
        r = pelvis_rotation(q)
        yaw = math.atan2(r["10"], r["00"])
        cy, sy = math.cos(yaw), math.sin(yaw)
        pitch = math.atan2(cy * r["02"] + sy * r["12"], r["22"])
        roll = math.atan2(sy * r["02"] - cy * r["12"], r["22"])
        if self.last is None:
            self.last = (pitch, roll)
        x = [pitch, roll, self.RATE_SCALE * (pitch - self.last[0]) / self.dt]
        x.append(self.RATE_SCALE * (roll - self.last[1]) / self.dt)
        self.last = (pitch, roll)
        x += [cy * com_vel[0] + sy * com_vel[1], -sy * com_vel[0] + cy * com_vel[1]]
        for foot in feet:
            dx, dy = com[0] - foot[0], com[1] - foot[1]
            x += [self.OFFSET_SCALE * (cy * dx + sy * dy), self.OFFSET_SCALE * (-sy * dx + cy * dy)]
        x += [1.0 if contact[0] else 0.0, 1.0 if contact[1] else 0.0]
        phase = self.omega * self.t
        x += [math.sin(phase), math.cos(phase)]
        x += [q[self.idx[n]] for n in mlp.SENSED]
        h = []
        for w, b in zip(self.w1, self.b1):
            a = b
            for wi, xi in zip(w, x):
                a += wi * xi
            h.append(math.tanh(a))
        for (dof, centre, amplitude, kp, _), w, b in zip(mlp.OUTPUTS, self.w2, self.b2):
            a = b
            for wj, hj in zip(w, h):
                a += wj * hj
            target = centre + amplitude * math.tanh(a)
            if dof.startswith("knee") and target < 0.0:
                target = 0.0
            d = self.idx[dof]
            p_torque[d] = kp * (target - q[d])
        for dof, target, kp, _ in mlp.FIXED:
            d = self.idx[dof]
            p_torque[d] = kp * (target - q[d])
        for side in (0, 1):
            if contact[side] and self.up[side]:
                self.steps += 1
            self.up[side] = not contact[side]
        self.t += self.dt
        return x
