"""Episodes of the mapped-biped walking policy (biped.py): a kept DART world, reset bit for bit.

An episode is a pure function of (model, genes, conditions): `evaluate` keeps one
BipedSimulator per model and process, and every episode starts from the same
state, with a new FCL detector (a kept one carries state between episodes, which
breaks bit-identical resets: docs of dart.md).

Physics: the model's physics_dt; DART's position-limit enforcement on every joint;
the joints' own DART damping left at the model's (the policy's damping is explicit,
so it is inside the clip); every actuated torque clip(p - kd qdot, -limit, limit) at
every physics step, limit <= the URDF effort. Falls are detected from the pelvis
height (below FALL_HEIGHT of the standing height) or the torso tilt (above
fall_tilt_deg): with only the feet colliding a fallen robot sinks through the ground,
so contacts cannot tell.

Physics step, measured (dartpy 6.20, FCL, feet-only collision, limits enforced): 0.002 s
for both models. At 0.002 all searches from random starts walked (G1 3 of 3, human 3 of
3). At 0.004 the G1's search from random seed 1 found no 20 s survival in 1,008 episodes
(2 restarts), against a valid walk after 679 at 0.002; the human's walked after 592
episodes (360 at 0.002). Walkers are tuned to their step: of the G1's 3 random-start
walkers 2 still walk 20 s at 0.001, 1 at 0.004 and none at 0.005. Random genes blow up
(|qdot| > 200 rad/s within 3 s) in 0 of 8 episodes up to 0.004 and 1 of 8 at 0.005 on the
G1; on the human model in 0 of 8 up to 0.003 and 1 of 8 at 0.004 and at 0.005.

Reward, per second of simulated time, with u = v_x / v0 the forward speed of the
centre of mass in the model's speed unit v0 = sqrt(g L), y its lateral offset from
the start, L the leg length:

    r = [min(u, U_CAP) - W_TRACK (u - U_TARGET)^2 + ALIVE] (while a foot is down)
        - W_UPRIGHT tilt - W_DRIFT |y| / L - W_HEADING |yaw|

and the fitness is the sum of r dt, minus FALL_PENALTY for a fall, END_DRIFT |y_end| / L
and TIMEOUT_PENALTY per step forced at 2T. Standing still earns
ALIVE - W_TRACK U_TARGET^2 < 0 per second; walking at U_TARGET earns 0.40 (G1: 0.72 m/s,
human: 0.86 m/s). Drift costs along the whole path, not only at the end: a fitness
that penalized only the final y let a probe's walkers drift up to 15 m.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import dartpy as dart
import numpy as np

from npc_ga.errors import ConfigError
from npc_ga.sim.controller import biped
from npc_ga.sim.controller.params import decode
from npc_ga.sim.robot.biped_map import LEG_ROLES, BipedMap

U_TARGET = 0.28
U_CAP = 0.36
W_TRACK = 2.5
ALIVE = 0.12
W_UPRIGHT = 0.1
W_DRIFT = 0.1
W_HEADING = 0.05
FALL_PENALTY = 2.0
END_DRIFT = 0.5
TIMEOUT_PENALTY = 0.3
FALL_HEIGHT = 0.6  # of the standing pelvis height
FLIGHT = 0.015  # of L: both feet's lowest sole points above this is flight
REF_IMPULSE = 20.0  # N s of a push on a 60 kg body; scaled by mass
REF_MASS = 60.0
MAX_POSITION = 1e4  # |q| above this is a blown-up state (DART hides NaN behind huge values)
GROUND_SIZE = (200.0, 200.0, 1.0)

# A valid walk (issue 32)
VALID = {"time": 20.0, "distance": 10.0, "drift": 1.0, "tilt_deg": 20.0, "alternating": 24}


@dataclass(frozen=True)
class BipedModel:
    """A prepared model: its URDF text (joints welded, collision on the feet), its map and its physics.

    Attributes:
        name: a label.
        urdf: the URDF text as DART parses it.
        uri: the file's path (relative mesh and package:// URIs resolve from it).
        packages: {package name: directory} for package:// URIs.
        biped_map: the roles, with DoF indices of the skeleton parsed from `urdf`.
        root_rotation: (3,) rotation vector of the root in the standing pose (stands a y-up model on z-up).
        physics_dt: s.
        friction: Coulomb coefficient of feet and ground.
        enforce_velocity: DART's limit enforcement holds the URDF's velocity limits as well as
            the position limits (it does both once a joint's limits are enforced), as ideal
            constraints whose impulses are not in the clipped actuator torque. False sets the
            velocity limits to infinity in the simulation, so that only the positions are held
            (the speeds are still reported against the URDF's limits). Without them the G1's
            light shanks whip: the default genes and a walker found with them fell within 1.4 s.
    """

    name: str
    urdf: str
    uri: str
    packages: dict
    biped_map: BipedMap
    root_rotation: tuple = (0.0, 0.0, 0.0)
    physics_dt: float = 0.002
    friction: float = 1.0
    enforce_velocity: bool = True


@dataclass(frozen=True)
class Conditions:
    """What varies between episodes: a horizontal push on the pelvis, and the friction.

    Attributes:
        push_scale: the push's impulse in units of 20 N s per 60 kg of the model (0: none).
        push_dir_deg: its direction in the ground plane, 0 = +x (forward), 90 = +y (left).
        push_start: s.
        push_duration: s.
        friction: overrides the model's, or None.
    """

    push_scale: float = 0.0
    push_dir_deg: float = 0.0
    push_start: float = 2.0
    push_duration: float = 0.2
    friction: float | None = None


NOMINAL = Conditions()


def pushes(count: int, seed: int, scale: float = 1.0, earliest: float = 2.0, latest: float = 8.0) -> list:
    """Return `count` pushed conditions of random direction and start, drawn from `seed`."""
    rng = np.random.default_rng(seed)
    return [
        Conditions(scale, float(rng.uniform(-180.0, 180.0)), float(rng.uniform(earliest, latest))) for _ in range(count)
    ]


@dataclass(frozen=True)
class Facts:
    """What one episode did (see BipedSimulator.run)."""

    fitness: float
    time: float
    fell: bool
    distance: float
    drift: float
    y_end: float
    max_tilt_deg: float
    steps: int
    alternating: int
    timeouts: int
    flight_time: float
    mean_pelvis_height: float
    wall_time: float
    detail: dict = field(default_factory=dict)

    @property
    def speed(self) -> float:
        """m/s, mean forward."""
        return self.distance / self.time if self.time > 0 else 0.0

    def valid(self, duration: float = VALID["time"]) -> bool:
        """A valid walk (issue 32): the whole episode, no fall, far enough, little drift and tilt,
        enough alternating touchdowns, never in flight."""
        return (
            not self.fell
            and self.time >= duration - 1e-9
            and self.distance >= VALID["distance"] * duration / VALID["time"]
            and self.drift <= VALID["drift"]
            and self.max_tilt_deg < VALID["tilt_deg"]
            and self.alternating >= VALID["alternating"] * duration / VALID["time"]
            and self.flight_time == 0.0
        )

    def summary(self) -> dict:
        """JSON-able scalars."""
        out = {
            k: getattr(self, k)
            for k in (
                "fitness",
                "time",
                "fell",
                "distance",
                "drift",
                "y_end",
                "max_tilt_deg",
                "steps",
                "alternating",
                "timeouts",
                "flight_time",
                "mean_pelvis_height",
                "wall_time",
            )
        }
        out["speed"] = self.speed
        out["valid"] = self.valid()
        out.update(self.detail)
        return out


def _new_detector():
    return dart.collision.FCLCollisionDetector()


def parse(model: BipedModel) -> dart.dynamics.Skeleton:
    """Return the model's skeleton as DART parses its text."""
    loader = dart.utils.DartLoader()
    for name, directory in model.packages.items():
        loader.addPackageDirectory(name, directory)
    skel = loader.parseSkeletonString(model.urdf, dart.common.Uri(model.uri))
    if skel is None:
        raise ConfigError(f"model {model.name}", model.uri, "a URDF that DART parses")
    return skel


class BipedSimulator:
    """One model in its kept world; build one per process and model.

    Args:
        model: the prepared model.
        control_dt: s between policy steps; the physics_dt if None (the policy's
            law is exact then).
    """

    def __init__(self, model: BipedModel, control_dt: float | None = None):
        self.model = model
        self.map = model.biped_map
        self.physics_dt = float(model.physics_dt)
        control_dt = self.physics_dt if control_dt is None else float(control_dt)
        self.substeps = max(1, int(round(control_dt / self.physics_dt)))
        self.control_dt = self.substeps * self.physics_dt
        skel = parse(model)
        self.skel = skel
        self.n = skel.getNumDofs()
        for i in range(skel.getNumJoints()):
            skel.getJoint(i).setLimitEnforcement(True)
        ground = dart.dynamics.Skeleton("ground")
        joint, body = ground.createWeldJointAndBodyNodePair()
        tf = dart.math.Isometry3()
        tf.set_translation(np.array([0.0, 0.0, -GROUND_SIZE[2] / 2]))
        joint.setTransformFromParentBodyNode(tf)
        node = body.createShapeNode(dart.dynamics.BoxShape(np.asarray(GROUND_SIZE)))
        node.createVisualAspect()
        node.createCollisionAspect()
        node.createDynamicsAspect()  # without one DART warns at every contact and steps 10x slower
        self._aspects = [node.getDynamicsAspect()]
        for leg in self.map.legs:
            foot = skel.getBodyNode(leg.foot)
            for k in range(foot.getNumShapeNodes()):
                sn = foot.getShapeNode(k)
                if sn.getDynamicsAspect() is None:
                    sn.createDynamicsAspect()
                self._aspects.append(sn.getDynamicsAspect())
        self._friction = None
        self._set_friction(model.friction)
        world = dart.simulation.World()
        world.setTimeStep(self.physics_dt)
        world.setGravity(np.array([0.0, 0.0, -biped.GRAVITY]))
        world.addSkeleton(skel)
        world.addSkeleton(ground)
        self.world = world
        self.ground = ground
        rest = np.zeros(self.n)
        rest[:3] = model.root_rotation
        self.rest = rest
        self.root = skel.getRootBodyNode()
        self.effort = np.array([0.0] * 6 + [skel.getDof(i).getForceUpperLimit() for i in range(6, self.n)])
        self.velocity_limit = np.array(
            [np.inf] * 6 + [skel.getDof(i).getVelocityUpperLimit() for i in range(6, self.n)]
        )
        if not model.enforce_velocity:
            for i in range(6, self.n):
                skel.getDof(i).setVelocityLowerLimit(-math.inf)
                skel.getDof(i).setVelocityUpperLimit(math.inf)
        self.lower = np.array([skel.getDof(i).getPositionLowerLimit() for i in range(self.n)])
        self.upper = np.array([skel.getDof(i).getPositionUpperLimit() for i in range(self.n)])
        self.roles = {}  # dof -> role name, for the facts
        for leg in self.map.legs:
            for name in LEG_ROLES:
                r = leg.role(name)
                if r is not None:
                    self.roles[r.dof] = name

    def _set_friction(self, friction: float) -> None:
        if friction != self._friction:
            for aspect in self._aspects:
                aspect.setFrictionCoeff(friction)
            self._friction = friction

    def policy(self, genes) -> biped.BipedPolicy:
        """Return the policy of genes in [0, 1] on this simulator's skeleton."""
        return biped.BipedPolicy(decode(biped.PARAMETERS, genes), self.map, self.skel, self.rest, self.control_dt)

    def reset(self, policy: biped.BipedPolicy, cond: Conditions) -> None:
        """Put the world into the policy's start state at time 0, bit for bit."""
        world, skel = self.world, self.skel
        world.reset()
        world.setTime(0.0)
        q = policy.start_positions()
        skel.setPositions(q)
        skel.setVelocities(policy.start_velocities())
        skel.resetAccelerations()
        skel.clearExternalForces()
        skel.clearInternalForces()
        skel.resetCommands()
        skel.clearConstraintImpulses()
        self._set_friction(self.model.friction if cond.friction is None else cond.friction)
        world.setCollisionDetector(_new_detector())
        policy.reset()

    def run(
        self, genes, cond: Conditions = NOMINAL, duration: float = 20.0, detail: bool = False, on_step=None
    ) -> Facts:
        """Simulate one episode of `genes` under `cond` for up to `duration` s.

        Args:
            genes: one gene in [0, 1] per biped.PARAMETERS entry.
            cond: push and friction.
            duration: s.
            detail: also measure the torques, limits and joint speeds per role (slower).
            on_step: called with the control step's index after each one's physics steps
                (a recorder of poses), or None.

        Returns:
            The episode's facts; `detail` holds, per role, max |tau| / effort, the share
            of physics steps at a torque clip and at a position limit, and max |qdot| /
            velocity limit with the share of steps above it.
        """
        start = time.perf_counter()
        policy = self.policy(genes)
        self.reset(policy, cond)
        sc = policy.scale
        skel, world = self.skel, self.world
        get_q, get_v = skel.getPositions, skel.getVelocities
        set_forces = skel.setForces
        step = world.step
        act = policy.act
        actuated = policy.actuated
        n = self.n
        forces = np.zeros(n)
        cdt = self.control_dt
        steps = int(round(duration / cdt))
        substeps = self.substeps
        fall_z = FALL_HEIGHT * self.map.standing_height
        fall_cos = math.cos(math.radians(40.0))
        flight_h = FLIGHT * sc.leg_length
        ground_h = 2.0 * biped.TOUCH * sc.leg_length
        inv_v0, inv_l = 1.0 / sc.v0, 1.0 / sc.leg_length
        push_first = push_last = -1
        push = None
        if cond.push_scale != 0.0:
            impulse = cond.push_scale * REF_IMPULSE * sc.mass / REF_MASS
            f = impulse / cond.push_duration
            a = math.radians(cond.push_dir_deg)
            push = np.array([f * math.cos(a), f * math.sin(a), 0.0])
            push_first = int(round(cond.push_start / cdt))
            push_last = push_first + max(1, int(round(cond.push_duration / cdt)))
        root = self.root

        if detail:
            eff = self.effort
            inv_eff = np.where(eff > 0, 1.0 / np.where(eff > 0, eff, 1.0), 0.0)
            inv_vel = np.where(np.isfinite(self.velocity_limit), 1.0 / self.velocity_limit, 0.0)
            lo, hi = self.lower + 1e-3, self.upper - 1e-3
            max_tau = np.zeros(n)
            at_clip = np.zeros(n)
            at_limit = np.zeros(n)
            max_vel = np.zeros(n)
            over_vel = np.zeros(n)
            frames = 0

        x0 = skel.getCOM()[0]
        y0 = skel.getCOM()[1]
        reward = 0.0
        fell = False
        max_tilt = 0.0
        drift = 0.0
        flight = 0
        height_sum = 0.0
        t_done = 0
        w_dt = cdt
        for t in range(steps):
            q = get_q()
            if t % 10 == 0 and not (abs(q).max() < MAX_POSITION):
                fell = True
                break
            ql = q.tolist()
            vl = get_v().tolist()
            if ql[5] < fall_z:
                fell = True
                break
            act(ql, vl)
            if policy.tilt > max_tilt:
                max_tilt = policy.tilt
            if math.cos(policy.tilt) < fall_cos:
                fell = True
                break
            p, kd, limit = policy.p, policy.kd, policy.limit
            pushed = push_first <= t < push_last
            for k in range(substeps):
                if k > 0:
                    vl = get_v().tolist()
                tau = []
                for i in actuated:
                    u = p[i] - kd[i] * vl[i]
                    c = limit[i]
                    tau.append(-c if u < -c else c if u > c else u)
                forces[6:] = tau
                set_forces(forces)
                if detail:
                    a_tau = np.abs(forces) * inv_eff
                    np.maximum(max_tau, a_tau, out=max_tau)
                    at_clip += a_tau >= np.asarray([0.0] * 6 + [limit[i] for i in actuated]) * inv_eff - 1e-9
                    qq = get_q()
                    at_limit += (qq <= lo) | (qq >= hi)
                    a_vel = np.abs(get_v()) * inv_vel
                    np.maximum(max_vel, a_vel, out=max_vel)
                    over_vel += a_vel > 1.0 + 1e-6
                    frames += 1
                if pushed:
                    root.setExtForce(push)
                step(False)
            if t == push_last - 1:
                root.clearExternalForces()
            # reward of the control step
            com = policy.com  # as of the act, before the physics steps
            u = policy.com_v[0] * inv_v0
            y = com[1] - y0
            ay = abs(y)
            if ay > drift:
                drift = ay
            low_l, low_r = policy.foot_low
            r = -W_UPRIGHT * policy.tilt - W_DRIFT * ay * inv_l - W_HEADING * abs(policy.yaw)
            if low_l < ground_h or low_r < ground_h:
                r += (u if u < U_CAP else U_CAP) - W_TRACK * (u - U_TARGET) ** 2 + ALIVE
            if low_l > flight_h and low_r > flight_h:
                flight += 1
            reward += r * w_dt
            height_sum += ql[5]
            t_done = t + 1
            if on_step is not None:
                on_step(t)
        com = skel.getCOM()
        y_end = float(com[1] - y0)
        distance = float(com[0] - x0)
        tds = policy.touchdowns
        alternating = sum(1 for i in range(1, len(tds)) if tds[i] != tds[i - 1]) + (1 if tds else 0)
        fitness = reward - END_DRIFT * abs(y_end) * inv_l - TIMEOUT_PENALTY * policy.timeouts
        if fell:
            fitness -= FALL_PENALTY
        info = {}
        if detail and frames:
            per_role = {}
            for d, name in self.roles.items():
                row = per_role.setdefault(
                    name,
                    {
                        "max_tau_ratio": 0.0,
                        "clip_share": 0.0,
                        "pos_limit_share": 0.0,
                        "max_vel_ratio": 0.0,
                        "over_vel_share": 0.0,
                    },
                )
                row["max_tau_ratio"] = max(row["max_tau_ratio"], float(max_tau[d]))
                row["clip_share"] = max(row["clip_share"], float(at_clip[d] / frames))
                row["pos_limit_share"] = max(row["pos_limit_share"], float(at_limit[d] / frames))
                row["max_vel_ratio"] = max(row["max_vel_ratio"], float(max_vel[d]))
                row["over_vel_share"] = max(row["over_vel_share"], float(over_vel[d] / frames))
            info = {"roles": per_role, "physics_steps": frames}
        return Facts(
            fitness=float(fitness),
            time=t_done * cdt,
            fell=fell,
            distance=distance,
            drift=float(max(drift, abs(y_end))),
            y_end=y_end,
            max_tilt_deg=math.degrees(max_tilt),
            steps=policy.steps,
            alternating=alternating,
            timeouts=policy.timeouts,
            flight_time=flight * cdt,
            mean_pelvis_height=height_sum / t_done if t_done else 0.0,
            wall_time=time.perf_counter() - start,
            detail=info,
        )


_SIMULATORS: dict = {}


def simulator(model: BipedModel) -> BipedSimulator:
    """Return this process's kept simulator of `model` (built at the first call)."""
    key = (model.name, hash(model.urdf), model.physics_dt, model.friction, model.enforce_velocity, model.root_rotation)
    sim = _SIMULATORS.get(key)
    if sim is None:
        sim = _SIMULATORS[key] = BipedSimulator(model)
    return sim


def evaluate(
    model: BipedModel, genes, cond: Conditions = NOMINAL, duration: float = 20.0, detail: bool = False
) -> Facts:
    """One episode: a pure function of (model, genes, conditions, duration)."""
    return simulator(model).run(np.asarray(genes, dtype=np.float64), cond, duration, detail)
