"""Joint torques of a PD policy at every physics step, always within the joint limits.

A policy decides, once per control step, a P torque per DoF (stiffness times the
error to its target, plus any feedforward) and, once per stance, a D gain per
DoF, the torque limits and the couplings of its joints. This servo turns them
into the torque of every physics step from the velocity of that step:

    tau = clip(P - kd_eff * qdot, -limit, limit)
    tau[dst] = clip(tau[dst] - tau[src], -limit[dst], limit[dst])   for each coupling

so the torque DART applies is exactly the one clipped: no actuator torque ever
exceeds its limit. (The model's own passive joint damping, a property of the
body and not an actuator, stays DART's.) A coupling is SIMBICON's stance hip,
which cancels the torque the swing hip puts on the pelvis.

An explicit D term is unstable once kd * dt / I > 2 at a light DoF (the swing
foot, I ~ 0.005 kg m^2), where DART's implicit joint damping is not; but the
implicit one acts with a velocity that is not known before the step, so it
cannot be clipped. The servo therefore uses the gain that implicit damping has
in effect on an isolated DoF, kd_eff = kd * I / (I + kd * dt), with I the
smallest inertia the DoF can meet (1 / (M^-1)_ii of the standing pose, every
other DoF free): kd_eff * dt / I < 1, stable at any kd.

The law runs at every physics step, so it is compiled (_servo.c): the same
double operations as the numpy form above, bit for bit.
"""

from __future__ import annotations

import numpy as np

from npc_ga.sim.controller._servo import ServoKernel


def effective_inertia(inverse_mass_matrix: np.ndarray) -> np.ndarray:
    """Return 1 / (M^-1)_ii per DoF: the inertia DoF i meets with every other DoF free."""
    diag = np.diag(np.asarray(inverse_mass_matrix, dtype=np.float64))
    return 1.0 / diag


class Servo:
    """The torques of one skeleton at every physics step (see the module's text).

    Args:
        inertia: (D,) effective inertia per DoF (effective_inertia).
        physics_dt: s per physics step.
        scale: (D,) factors of `scaled`; zeros if None.

    Attributes:
        torques: torques(p, v) -> the (D,) torques for P terms `p` at velocities `v`;
            the array returned is the same buffer at every call.
        scaled: (D,) the last torques times `scale` (with 1 / limit: each torque's
            share of its limit), rewritten by every call.
    """

    def __init__(self, inertia: np.ndarray, physics_dt: float, scale: np.ndarray | None = None):
        self._inertia = np.asarray(inertia, dtype=np.float64).copy()
        self._dt = float(physics_dt)
        n = len(self._inertia)
        scale = np.zeros(n) if scale is None else np.asarray(scale, dtype=np.float64)
        self.scaled = np.zeros(n)
        self._kernel = ServoKernel(np.zeros(n), self.scaled, scale)
        self.torques = self._kernel.torques
        self.set_gains(np.zeros(n), np.zeros(n), ())

    def effective_gain(self, kd: np.ndarray) -> np.ndarray:
        """Return kd_eff = kd * I / (I + kd * dt) per DoF."""
        kd = np.asarray(kd, dtype=np.float64)
        return kd * self._inertia / (self._inertia + kd * self._dt)

    def set_gains(self, kd: np.ndarray, limit: np.ndarray, couplings: tuple) -> None:
        """Use D gains `kd` (N m s/rad), limits `limit` (N m, 0 for an unactuated DoF) and
        `couplings` ((dst, src), ...) until the next call (a stance switch: a few per second)."""
        hi = np.asarray(limit, dtype=np.float64).copy()
        pairs = tuple((int(d), int(s), float(hi[d])) for d, s in couplings)
        for d, _, _ in pairs:
            hi[d] = np.inf  # clipped after its coupling
        self._kernel.set(self.effective_gain(kd), -hi, hi, pairs)
