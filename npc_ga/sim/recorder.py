"""Record the poses of an episode frame by frame and make them a Trajectory (both simulators share it)."""

from __future__ import annotations

import numpy as np

from npc_ga.sim.body import BODY_NAMES, PARENTS, box_table
from npc_ga.sim.trajectory import Trajectory, rotations_to_quaternions


class PoseRecorder:
    """Take one frame per control step of a world's biped; `trajectory()` stacks them.

    Args:
        world: the DART world (its time stamps the frames).
        skeleton: the biped (its generalized positions are recorded too).
        nodes: the biped's BodyNodes in `body_names` order.
        dof_names: the skeleton's DoF names, in DART's order.
        body_names, parents, boxes: the bodies, their parents' indices and their boxes as
            box_table() gives them; the NPC's if None.
        roles: Trajectory's feet, pelvis, torso and standing_height; the NPC's if None.
    """

    def __init__(self, world, skeleton, nodes, dof_names, body_names=None, parents=None, boxes=None, roles=None):
        self._world, self._skeleton, self._nodes, self._dof_names = world, skeleton, nodes, tuple(dof_names)
        self._boxes = box_table() if boxes is None else boxes
        self._body_names = BODY_NAMES if body_names is None else tuple(body_names)
        self._parents = PARENTS if parents is None else tuple(parents)
        self._roles = roles or {}
        self.frames: list = []

    def take(self) -> None:
        """Record the current pose: time, each body's position and rotation, the generalized positions."""
        rot = np.empty((len(self._nodes), 3, 3))
        pos = np.empty((len(self._nodes), 3))
        for i, node in enumerate(self._nodes):
            tf = node.getWorldTransform()
            rot[i] = tf.rotation()
            pos[i] = tf.translation()
        self.frames.append((self._world.getTime(), pos, rot, self._skeleton.getPositions()))

    def trajectory(self) -> Trajectory:
        """Return the frames taken as a Trajectory."""
        box_body, box_sizes, box_offsets = self._boxes
        frames = self.frames
        return Trajectory(
            times=np.array([f[0] for f in frames]),
            positions=np.stack([f[1] for f in frames]),
            orientations=rotations_to_quaternions(np.stack([f[2] for f in frames])),
            joint_positions=np.stack([f[3] for f in frames]),
            body_names=self._body_names,
            dof_names=self._dof_names,
            parents=np.array(self._parents, dtype=np.int32),
            box_body=box_body,
            box_sizes=box_sizes,
            box_offsets=box_offsets,
            **self._roles,
        )
