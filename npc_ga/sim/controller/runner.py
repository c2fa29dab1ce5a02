"""Run controller episodes: one kept DART world per process, reset bit-identically per episode."""

from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Sequence
from dataclasses import dataclass

import dartpy as dart
import numpy as np

from npc_ga.errors import ConfigError
from npc_ga.sim import model
from npc_ga.sim.config import SimConfig
from npc_ga.sim.controller._episode import FALL, UNSTABLE, EpisodeKernel
from npc_ga.sim.controller.conditions import Conditions, nominal
from npc_ga.sim.controller.config import ControllerConfig
from npc_ga.sim.controller.params import decode
from npc_ga.sim.controller.policies import family
from npc_ga.sim.controller.reward import Reward
from npc_ga.sim.controller.servo import Servo, effective_inertia
from npc_ga.sim.recorder import PoseRecorder
from npc_ga.sim.result import EndReason
from npc_ga.sim.trajectory import Trajectory

MAX_POSITION_NORM = 1e4  # |q| above this is a blown-up state (DART hides NaN behind huge values)


@dataclass(frozen=True)
class EpisodeFacts:
    """What one controller episode did.

    Attributes:
        fitness: the episode's score (ControllerConfig.fitness).
        reward: the summed reward (also when fitness is 'distance_x_steps').
        distance: m, forward (+x) displacement of the pelvis, signed.
        steps: control steps survived (the step in which the end was seen is not counted).
        end_reason: why it ended.
        sim_time: s simulated.
        touchdowns: steps the state machine completed.
        max_tilt_deg: largest torso tilt seen.
        max_torque_ratio: largest |tau| / limit over every physics step, if the torques
            were recorded (<= 1 by construction: servo.Servo clips them), else None.
        wall_time: s of wall clock.
        trajectory: poses after every control step, if recorded.
        torques: (physics steps acted, D) the joint torques applied, if recorded.
    """

    fitness: float
    reward: float
    distance: float
    steps: int
    end_reason: EndReason
    sim_time: float
    touchdowns: int
    max_tilt_deg: float
    max_torque_ratio: float | None
    wall_time: float
    trajectory: Trajectory | None = None
    torques: np.ndarray | None = None


@dataclass(frozen=True)
class Evaluation:
    """The fitness of one genome: the mean over its episodes, and each episode's facts."""

    fitness: float
    episodes: tuple


def _new_detector():
    """Return a fresh FCL detector: a kept one carries state and breaks bit-identical resets (dart.md)."""
    return dart.collision.FCLCollisionDetector()


class ControllerSimulator:
    """The biped in its world, driven by a closed-loop policy; build one per process.

    Args:
        cfg: the controller episode settings.
        sim: model and physics settings; physics_dt and control_dt are taken from
            `cfg`, actuation is joint torques. SimConfig() if None.

    Raises:
        ConfigError: the configs are of the wrong type.
    """

    def __init__(self, cfg: ControllerConfig | None = None, sim: SimConfig | None = None):
        cfg = ControllerConfig() if cfg is None else cfg
        sim = SimConfig() if sim is None else sim
        if not isinstance(cfg, ControllerConfig):
            raise ConfigError("controller", type(cfg).__name__, "a ControllerConfig")
        if not isinstance(sim, SimConfig):
            raise ConfigError("sim", type(sim).__name__, "a SimConfig")
        self.sim = dataclasses.replace(
            sim, actuation="joint_torque", control_dt=cfg.control_dt, physics_dt=cfg.physics_dt
        )
        self.cfg = cfg
        self.table, self.policy_class = family(cfg.family)
        self._reward = Reward(cfg)
        skel, coms = model.build_biped(self.sim)
        self._skel = skel
        self._ground = model.build_ground(self.sim)
        world = dart.simulation.World()
        world.setTimeStep(cfg.physics_dt)
        world.setGravity(np.array([0.0, 0.0, self.sim.gravity]))
        world.addSkeleton(skel)
        world.addSkeleton(self._ground)
        self._world = world
        self.dofs = skel.getNumDofs()
        self._q0 = model.standing_positions(skel, coms)
        self.dof_names = tuple(skel.getDof(i).getName() for i in range(self.dofs))
        self._q_low = np.array([skel.getDof(i).getPositionLowerLimit() for i in range(self.dofs)])
        self._q_high = np.array([skel.getDof(i).getPositionUpperLimit() for i in range(self.dofs)])
        self._q_low[:6], self._q_high[:6] = -np.inf, np.inf
        limits = np.zeros(self.dofs)
        for spec in model.BODY_SPECS:
            if spec.torque_group is not None:
                for name in spec.dof_names:
                    limits[self.dof_names.index(name)] = self.sim.torque_limit(spec.torque_group)
        self.torque_limits = limits
        self._inv_limits = np.where(limits > 0, 1.0 / np.where(limits > 0, limits, 1.0), 0.0)
        self._actuated = int(np.count_nonzero(limits))
        self._nodes = [skel.getBodyNode(n) for n in model.BODY_NAMES]
        self._feet = [skel.getBodyNode(n) for n in model.FOOT_BODIES]
        self._torso = skel.getBodyNode("torso")
        # dartpy hands out the same wrapper for a BodyNode while one is alive, and the
        # colliding set holds those wrappers: keep the references (episode.py does too).
        self._fall_set = frozenset(skel.getBodyNode(n) for n in model.FALL_BODIES)
        self._ground_nodes = [self._ground.getBodyNode(i) for i in range(self._ground.getNumBodyNodes())]
        self._friction_aspects = [self._ground.getBodyNode(0).getShapeNode(0).getDynamicsAspect()]
        for foot in self._feet:
            for i in range(foot.getNumShapeNodes()):
                self._friction_aspects.append(foot.getShapeNode(i).getDynamicsAspect())
        self._friction = None
        skel.setPositions(self._q0)
        self.servo = Servo(effective_inertia(skel.getInvMassMatrix()), cfg.physics_dt, self._inv_limits)
        reward = self._reward
        self._kernel = EpisodeKernel(
            self.dofs,
            self.sim.max_speed**2,
            MAX_POSITION_NORM**2,
            self.sim.fall_height,
            model.STANDING_PELVIS_HEIGHT + self.sim.flight_margin,
            math.cos(math.radians(cfg.fall_tilt_deg)),
            reward.target,
            reward.progress,
            reward.track,
            reward.alive,
            reward.upright,
            reward.effort,
        )

    @property
    def world(self) -> dart.simulation.World:
        """The kept world (for baselines and inspection; do not modify)."""
        return self._world

    @property
    def skeleton(self) -> dart.dynamics.Skeleton:
        """The biped (for baselines and inspection; do not modify)."""
        return self._skel

    def nominal(self) -> Conditions:
        """Return the nominal conditions of this simulator (no noise, no push)."""
        return nominal(self.dofs)

    def policy(self, genes):
        """Build the policy of a genome (genes in [0, 1], one per parameter of the family).

        Raises:
            ConfigError: a bad genome.
        """
        params = decode(self.table, genes)
        return self.policy_class(params, self.dof_names, self.torque_limits, self.cfg.control_dt)

    def reset(self, cond: Conditions) -> None:
        """Put the world into the (noisy) standing pose at time 0, bit for bit."""
        world, skel = self._world, self._skel
        world.reset()
        world.setTime(0.0)
        q = np.clip(self._q0 + cond.pose_noise, self._q_low, self._q_high)
        skel.setPositions(q)
        skel.setVelocities(cond.velocity_noise.copy())
        skel.resetAccelerations()
        skel.clearExternalForces()
        skel.clearInternalForces()
        skel.resetCommands()
        skel.clearConstraintImpulses()
        friction = self.sim.friction if cond.friction is None else cond.friction
        if friction != self._friction:
            for aspect in self._friction_aspects:
                aspect.setFrictionCoeff(friction)
            self._friction = friction
        world.setCollisionDetector(_new_detector())

    def evaluate(self, genes, conditions: Sequence[Conditions], steps: int | None = None) -> Evaluation:
        """Score a genome: the mean fitness over one episode per conditions.

        Args:
            genes: one gene in [0, 1] per parameter of the family.
            conditions: the episodes' conditions (conditions.draw, or nominal()).
            steps: control steps per episode; the config's episode_time if None.

        Returns:
            The mean fitness and every episode's facts.

        Raises:
            ConfigError: a bad genome or no conditions.
        """
        if len(conditions) == 0:
            raise ConfigError("conditions", conditions, "at least one episode's conditions")
        policy = self.policy(genes)
        facts = tuple(self.run(policy, cond, steps) for cond in conditions)
        return Evaluation(float(np.mean([f.fitness for f in facts])), facts)

    def run(
        self, policy, cond: Conditions, steps: int | None = None, record: bool = False, record_torques: bool = False
    ) -> EpisodeFacts:
        """Simulate one episode of `policy` under `cond`.

        Args:
            policy: a policy of this simulator's family (see `policy`).
            cond: the episode's conditions.
            steps: control steps at most; the config's episode_time if None.
            record: also return the trajectory.
            record_torques: also return the torques of every physics step.

        Returns:
            The episode's facts.
        """
        steps = self.cfg.control_steps if steps is None else int(steps)
        if steps < 1:
            raise ConfigError("steps", steps, "an integer >= 1")
        start = time.perf_counter()
        self.reset(cond)
        policy.reset()
        self.servo.set_gains(*policy.gains())
        return self._loop(policy, cond, steps, record, record_torques, start)

    def _loop(self, policy, cond, steps, record, record_torques, start) -> EpisodeFacts:
        # Runs once per control step of every episode, between DART steps that evict
        # everything else from the caches: locals for everything, as few dartpy calls
        # as the observation needs, and the end checks and reward in one compiled call
        # each (_episode.c).
        cfg = self.cfg
        world, skel = self._world, self._skel
        step = world.step
        substeps = range(cfg.substeps)
        get_q, get_v = skel.getPositions, skel.getVelocities
        get_com, get_com_v = skel.getCOM, skel.getCOMLinearVelocity
        foot_l, foot_r = self._feet
        foot_l_com, foot_r_com = foot_l.getCOM, foot_r.getCOM
        torso = self._torso
        last_collisions = world.getLastCollisionResult
        fall_set = self._fall_set
        act = policy.act
        gains, set_gains = policy.gains, self.servo.set_gains
        servo = self.servo.torques
        kernel = self._kernel
        observe, reward = kernel.observe, kernel.reward
        p_torque = np.zeros(self.dofs)
        scaled = self.servo.scaled  # tau / limit of the servo's last torques
        inv_limits = self._inv_limits
        inv_actuated = 1.0 / self._actuated
        set_forces = skel.setForces
        airborne_limit = int(round(self.sim.max_airborne_time / cfg.control_dt))
        push_first = push_last = -1
        if cond.pushed:
            push_first = int(round(cond.push_start / cfg.control_dt))
            push_last = push_first + max(1, int(round(cond.push_duration / cfg.control_dt)))
        push = cond.push_force
        set_push = torso.setExtForce
        recorder = PoseRecorder(world, skel, self._nodes, self.dof_names) if record else None
        if record:
            recorder.take()
        torques = [] if record_torques else None

        x0 = self._q0.item(3)
        kernel.reset(x0)
        end = EndReason.MAX_LENGTH
        airborne = 0
        t = -1
        left = right = True  # the standing pose starts on both feet; no collision run yet
        for t in range(steps):
            q = get_q()
            v = get_v()
            state = observe(q, v)
            if state == UNSTABLE:
                end = EndReason.UNSTABLE
                break
            if t > 0:
                touching = last_collisions().getCollidingBodyNodes()
                left, right = foot_l in touching, foot_r in touching
                if not fall_set.isdisjoint(touching):
                    end = EndReason.FALL
                    break
            if state:
                end = EndReason.FALL if state == FALL else EndReason.FLIGHT
                break
            grounded = left or right
            if grounded:
                airborne = 0
            else:
                airborne += 1
                if airborne > airborne_limit:
                    end = EndReason.FLIGHT
                    break
            com_v = get_com_v()
            if act(q, get_com(), com_v, foot_l_com(), foot_r_com(), left, right, p_torque):
                set_gains(*gains())
            pushed = push_first <= t < push_last
            for k in substeps:
                # the servo's torques from this physics step's velocity
                tau = servo(p_torque, v if k == 0 else get_v())
                if k == 0:
                    effort = scaled.dot(scaled) * inv_actuated
                set_forces(tau)
                if record_torques:
                    torques.append(tau.copy())
                if pushed:
                    # DART keeps an external force in the body's frame, converted when set:
                    # set it before every physics step so it stays a world-frame push.
                    set_push(push)
                step(False)
            if t == push_last - 1:
                torso.clearExternalForces()
            reward(com_v, effort, grounded)
            if record:
                recorder.take()

        total, min_cos, last_x = kernel.total, kernel.min_cos, kernel.last_x
        if end is EndReason.MAX_LENGTH:
            survived = t + 1
        else:
            survived = t
            total -= self._reward.fall_penalty
        distance = last_x - x0
        if cfg.fitness == "reward":
            fitness = total
        else:
            fitness = 0.0 if end is EndReason.UNSTABLE else max(0.0, distance) * survived
        return EpisodeFacts(
            fitness=float(fitness),
            reward=float(total),
            distance=float(distance),
            steps=survived,
            end_reason=end,
            sim_time=(t + 1) * cfg.control_dt,
            touchdowns=policy.steps,
            max_tilt_deg=math.degrees(math.acos(min(1.0, min_cos))),
            max_torque_ratio=float(np.max(np.abs(torques) * inv_limits)) if torques else None,
            wall_time=time.perf_counter() - start,
            trajectory=recorder.trajectory() if record else None,
            torques=np.array(torques) if record_torques else None,
        )
