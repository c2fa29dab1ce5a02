"""Controller episodes of any mapped biped: ControllerSimulator's interface over biped_episode's simulator.

The 'biped' family (biped.py) drives a robot from its description through its
biped map. This module gives its episodes the interface that BehaviourSimulator,
the workers, validation, `gait`, `render` and `play` use for the NPC's own
controllers: the same seeded Conditions (conditions.draw), the same EpisodeFacts
and the same Trajectory, with the model's bodies, boxes and roles in it.

What a run's conditions mean here: the push's impulse (controller.push_impulse) is
per 60 kg and scaled by the model's mass, as biped_episode does (so 20 N s is
12.4 N s on the 37 kg G1); the friction is drawn as for the NPC. The pose and
velocity noise are not applied: a mapped episode starts from its policy's
standing pose.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np

from npc_ga.errors import ConfigError
from npc_ga.sim.controller import biped
from npc_ga.sim.controller.biped_episode import REF_IMPULSE, BipedModel, BipedSimulator
from npc_ga.sim.controller.biped_episode import Conditions as PushConditions
from npc_ga.sim.controller.conditions import Conditions, nominal
from npc_ga.sim.controller.params import decode
from npc_ga.sim.recorder import PoseRecorder
from npc_ga.sim.result import EndReason

RECORD_DT = 0.02  # s between recorded frames, as the NPC's control step


@dataclass(frozen=True)
class MappedPolicy:
    """A genome of the 'biped' family, checked: BipedSimulator builds the policy itself at each episode."""

    genes: np.ndarray
    steps: int = 0


def rotation_vector(rot: np.ndarray) -> np.ndarray:
    """Return the rotation vector (axis times angle) of a 3x3 rotation matrix."""
    rot = np.asarray(rot, dtype=float)
    cos = max(-1.0, min(1.0, (np.trace(rot) - 1.0) / 2.0))
    angle = math.acos(cos)
    if angle < 1e-12:
        return np.zeros(3)
    if math.pi - angle < 1e-6:
        # near 180 deg the skew part vanishes: the axis is the dominant column of R + I
        m = (rot + np.eye(3)) / 2.0
        axis = m[:, int(np.argmax(np.diag(m)))]
        return angle * axis / np.linalg.norm(axis)
    axis = np.array([rot[2, 1] - rot[1, 2], rot[0, 2] - rot[2, 0], rot[1, 0] - rot[0, 1]]) / (2.0 * math.sin(angle))
    return angle * axis


def model_boxes(model, skeleton) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Return the box table of a RobotModel for trajectories: each shape as its bounding box in its body's frame.

    Visual shapes come from the description's text with its visuals (meshes as their
    boxes), collision shapes from the simulated skeleton; a description whose meshes
    cannot be found here is drawn by its collision shapes alone.
    """
    from npc_ga.sim.robot.description import build_skeleton
    from npc_ga.sim.robot.errors import ModelError

    sources = [skeleton]
    try:
        sources.append(build_skeleton(model.description, model.text))
    except (ModelError, RuntimeError):
        pass
    names = [skeleton.getBodyNode(i).getName() for i in range(skeleton.getNumBodyNodes())]
    signs = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)], float)
    body, sizes, offsets = [], [], []
    for k, skel in enumerate(sources):
        for i in range(skel.getNumBodyNodes()):
            node = skel.getBodyNode(i)
            for shape_node in node.getShapeNodes():
                if k == 0 and not shape_node.hasCollisionAspect():
                    continue
                if k == 1 and not shape_node.hasVisualAspect():
                    continue
                box = shape_node.getShape().getBoundingBox()
                lo, hi = np.asarray(box.getMin()), np.asarray(box.getMax())
                tf = shape_node.getRelativeTransform()
                corners = (lo + hi) / 2 + signs * (hi - lo) / 2
                corners = corners @ np.asarray(tf.rotation()).T + np.asarray(tf.translation())
                body.append(names.index(node.getName()))
                sizes.append(corners.max(axis=0) - corners.min(axis=0))
                offsets.append((corners.max(axis=0) + corners.min(axis=0)) / 2)
    return np.array(body, dtype=np.int32), np.array(sizes, float), np.array(offsets, float)


def biped_model(model, physics_dt: float, friction: float) -> BipedModel:
    """Return biped_episode's model of a RobotModel: its simulator text, map and standing rotation."""
    return BipedModel(
        name=model.source,
        urdf=model.sim_text,
        uri=model.description.base,
        packages=dict(model.description.packages),
        biped_map=model.map,
        root_rotation=tuple(float(x) for x in rotation_vector(model.root_rotation)),
        physics_dt=physics_dt,
        friction=friction,
    )


class MappedControllerSimulator:
    """A robot from its description, driven by the 'biped' family; build one per process.

    Args:
        cfg: the controller settings (physics_dt, control_dt, episode_time, fitness, fall tilt).
        sim: the sim settings (the nominal friction).
        model: the RobotModel (npc_ga.sim.robot.model).

    Raises:
        ConfigError: a family other than 'biped'.
    """

    def __init__(self, cfg, sim, model):
        if cfg.family != "biped":
            raise ConfigError("controller.family", cfg.family, "'biped' for a mapped model")
        self.cfg, self.sim, self.model = cfg, sim, model
        self.table = biped.PARAMETERS
        self._sim = BipedSimulator(biped_model(model, cfg.physics_dt, sim.friction), control_dt=cfg.control_dt)
        skel = self._sim.skel
        self.dofs = self._sim.n
        self.dof_names = tuple(skel.getDof(i).getName() for i in range(self.dofs))
        self.torque_limits = np.where(np.isfinite(self._sim.effort), self._sim.effort, 0.0)
        self.mass = model.map.mass
        self._nodes = [skel.getBodyNode(i) for i in range(skel.getNumBodyNodes())]
        self._body_names = tuple(n.getName() for n in self._nodes)
        parents = []
        for n in self._nodes:
            p = n.getParentBodyNode()
            parents.append(-1 if p is None else self._body_names.index(p.getName()))
        self._parents = tuple(parents)
        self._boxes = None  # built at the first recorded episode (it may read meshes)
        m = model.map
        # the torso's up axis in its own frame, as it stands (a y-up model's links are y-up)
        standing = model.build_skeleton()
        up = np.asarray(standing.getBodyNode(m.torso).getWorldTransform().rotation()).T @ np.array([0.0, 0.0, 1.0])
        self._roles = {
            "feet": (m.left.foot, m.right.foot),
            "pelvis": m.pelvis,
            "torso": m.torso,
            "standing_height": float(m.standing_height),
            "torso_up": tuple(float(x) for x in up),
        }

    @property
    def world(self):
        """The kept world (for inspection; do not modify)."""
        return self._sim.world

    @property
    def skeleton(self):
        """The robot (for inspection; do not modify)."""
        return self._sim.skel

    def nominal(self) -> Conditions:
        """Return the nominal conditions (no push, the sim's friction)."""
        return nominal(self.dofs)

    def policy(self, genes) -> MappedPolicy:
        """Check a genome (genes in [0, 1], one per parameter of the family).

        Raises:
            ConfigError: a bad genome.
        """
        decode(self.table, genes)
        return MappedPolicy(np.asarray(genes, dtype=np.float64))

    def evaluate(self, genes, conditions, steps: int | None = None):
        """Score a genome: the mean fitness over one episode per conditions (ControllerSimulator.evaluate)."""
        from npc_ga.sim.controller.runner import Evaluation

        if len(conditions) == 0:
            raise ConfigError("conditions", conditions, "at least one episode's conditions")
        policy = self.policy(genes)
        facts = tuple(self.run(policy, cond, steps) for cond in conditions)
        return Evaluation(float(np.mean([f.fitness for f in facts])), facts)

    def role_limits(self, genes, seconds: float) -> dict:
        """Run the nominal episode of `genes` for `seconds`, measuring each joint role's limits: max |tau| /
        effort, the shares of physics steps at the torque clip and at a position limit, max |qdot| /
        velocity limit and the share of steps above it."""
        facts = self._sim.run(self.policy(genes).genes, PushConditions(), seconds, detail=True)
        return facts.detail.get("roles", {})

    def _push(self, cond: Conditions) -> PushConditions:
        force = float(np.linalg.norm(cond.push_force))
        scale = force * cond.push_duration / REF_IMPULSE if force > 0 else 0.0
        direction = math.degrees(math.atan2(cond.push_force[1], cond.push_force[0])) if force > 0 else 0.0
        return PushConditions(scale, direction, cond.push_start, cond.push_duration or 0.2, cond.friction)

    def run(self, policy, cond: Conditions, steps: int | None = None, record: bool = False, record_torques=False):
        """Simulate one episode of `policy` (a MappedPolicy) under `cond` (ControllerSimulator.run).

        Returns:
            The episode's runner.EpisodeFacts; max_torque_ratio is measured with record_torques.
        """
        from npc_ga.sim.controller.runner import EpisodeFacts

        cdt = self._sim.control_dt
        duration = self.cfg.episode_time if steps is None else int(steps) * self.cfg.control_dt
        if duration <= 0:
            raise ConfigError("steps", steps, "an integer >= 1")
        start = time.perf_counter()
        recorder, on_step = None, None
        if record:
            if self._boxes is None:
                self._boxes = model_boxes(self.model, self._sim.skel)
            recorder = PoseRecorder(
                self._sim.world,
                self._sim.skel,
                self._nodes,
                self.dof_names,
                self._body_names,
                self._parents,
                self._boxes,
                self._roles,
            )
            every = max(1, int(round(RECORD_DT / cdt)))

            def on_step(t: int) -> None:
                if (t + 1) % every == 0:
                    recorder.take()

        push = self._push(cond)
        if record:
            # frame 0 is the start state: the episode's own reset returns to it bit for bit
            self._sim.reset(self._sim.policy(policy.genes), push)
            recorder.take()
        facts = self._sim.run(policy.genes, push, duration, detail=record_torques, on_step=on_step)
        end = EndReason.FALL if facts.fell else EndReason.MAX_LENGTH
        survived = int(round(facts.time / self.cfg.control_dt))
        if self.cfg.fitness == "reward":
            fitness = facts.fitness
        else:
            fitness = max(0.0, facts.distance) * survived
        ratio = None
        if record_torques and facts.detail:
            ratio = max(r["max_tau_ratio"] for r in facts.detail["roles"].values())
        return EpisodeFacts(
            fitness=float(fitness),
            reward=float(facts.fitness),
            distance=float(facts.distance),
            steps=survived,
            end_reason=end,
            sim_time=float(facts.time),
            touchdowns=int(facts.steps),
            max_tilt_deg=float(facts.max_tilt_deg),
            max_torque_ratio=ratio,
            wall_time=time.perf_counter() - start,
            trajectory=recorder.trajectory() if record else None,
        )
