"""One robot as the simulator uses it: built from a `model` config section, mapped, with its limits.

RobotModel holds everything a worker needs and nothing that needs a file: the
prepared URDF text (for /robot_description, visuals kept), the simulator's text
(no visuals, so no mesh file), the biped map, the standing pose and the per-DoF
limits. A worker rebuilds the skeleton from the text alone (build_skeleton).
"""

from __future__ import annotations

import copy
import dataclasses
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from npc_ga.errors import ConfigError
from npc_ga.sim.robot import infer, prepare
from npc_ga.sim.robot.biped_map import LEG_ROLES, SIDES
from npc_ga.sim.robot.description import (
    Description,
    build_skeleton,
    package_directories,
    read_description,
    resolve_uri,
)
from npc_ga.sim.robot.errors import ModelError
from npc_ga.sim.robot.validate import check_urdf, parse_xml

PREFIX = "model"
NPC_URDF = Path(__file__).with_name("npc.urdf")
ROLE_KEYS = tuple(f"{s}.{r}" for s in SIDES for r in (*LEG_ROLES, "foot")) + ("torso",)


@dataclass(frozen=True)
class ModelConfig:
    """Which robot is simulated, and how its description is prepared.

    Attributes:
        urdf, sdf, mjcf: the description file (a path or package://NAME/...); at
            most one. None of them (or builtin) is the project's own NPC.
        builtin: the paper's 12-body NPC (npc_ga/sim/robot/npc.urdf).
        package_dirs: directories `package://` URIs resolve through (NAME=DIR or
            DIR); the installed example-robot-data is always one.
        lock: regular expressions; moving joints whose whole name matches one
            become fixed at position 0.
        collision: 'feet' (only the feet collide), 'primitives' (every link, meshes
            as their bounding boxes) or 'all' (every collision element as published).
        up, forward: the model's up and forward axes ('x', '-y', ...); None infers them.
        roles: ((role, name), ...) overrides of the inferred map: 'left.knee' ->
            joint name, 'left.foot' -> body name, 'torso' -> body name.
        text: the description itself, prepared (RobotModel.text), in place of the
            file: what a run carries in its run description, so that a worker on
            another machine needs no file. Preparing a prepared text again changes
            nothing. Set by the coordinator (`carried`), not by hand.
    """

    urdf: str | None = None
    sdf: str | None = None
    mjcf: str | None = None
    builtin: bool = False
    package_dirs: tuple = ()
    lock: tuple = ()
    collision: str = "feet"
    up: str | None = None
    forward: str | None = None
    roles: tuple = field(default=())
    text: str | None = None

    def __post_init__(self):
        files = [f for f in ("urdf", "sdf", "mjcf") if getattr(self, f) is not None]
        for name in files:
            if not isinstance(getattr(self, name), str) or not getattr(self, name):
                raise ConfigError(f"{PREFIX}.{name}", getattr(self, name), "a file path or package:// URI")
        if len(files) > 1:
            raise ConfigError(f"{PREFIX}.{files[1]}", getattr(self, files[1]), f"unset when model.{files[0]} is set")
        if not isinstance(self.builtin, bool):
            raise ConfigError(f"{PREFIX}.builtin", self.builtin, "true or false")
        if self.text is not None and (not isinstance(self.text, str) or not self.text.strip()):
            raise ConfigError(f"{PREFIX}.text", str(self.text)[:40], "a robot description's text, or unset")
        if self.builtin and files:
            raise ConfigError(f"{PREFIX}.builtin", self.builtin, f"false when model.{files[0]} is set")
        if not files:
            object.__setattr__(self, "builtin", True)
        for name in ("package_dirs", "lock"):
            value = getattr(self, name)
            if isinstance(value, str) or not all(isinstance(v, str) for v in value):
                raise ConfigError(f"{PREFIX}.{name}", value, "a list of strings")
            object.__setattr__(self, name, tuple(value))
        if self.collision not in prepare.COLLISION_MODES:
            raise ConfigError(f"{PREFIX}.collision", self.collision, f"one of {prepare.COLLISION_MODES}")
        for name in ("up", "forward"):
            value = getattr(self, name)
            if value is not None and value not in infer.AXIS_NAMES:
                raise ConfigError(f"{PREFIX}.{name}", value, f"one of {infer.AXIS_NAMES} (or unset: inferred)")
        if self.up and self.forward and abs(infer.axis_vector(self.up) @ infer.axis_vector(self.forward)) > 0.5:
            raise ConfigError(f"{PREFIX}.forward", self.forward, f"an axis at right angles to model.up={self.up}")
        roles = self.roles.items() if isinstance(self.roles, dict) else self.roles
        pairs = []
        for pair in roles:
            key, value = pair
            if key not in ROLE_KEYS:
                raise ConfigError(f"{PREFIX}.roles.{key}", value, f"a role, one of {ROLE_KEYS}")
            if not isinstance(value, str) or not value:
                raise ConfigError(f"{PREFIX}.roles.{key}", value, "a joint or body name")
            pairs.append((key, value))
        object.__setattr__(self, "roles", tuple(sorted(pairs)))

    @property
    def format(self) -> str:
        """'urdf', 'sdf' or 'mjcf' (the built-in NPC is URDF)."""
        return next((f for f in ("urdf", "sdf", "mjcf") if getattr(self, f) is not None), "urdf")

    @property
    def path(self) -> str:
        """The description file as the config names it (the NPC's shipped URDF for builtin)."""
        return str(NPC_URDF) if self.builtin else getattr(self, self.format)

    def replace(self, **changes) -> ModelConfig:
        """Return a copy with `changes` applied (validated again)."""
        return dataclasses.replace(self, **changes)

    @classmethod
    def from_dict(cls, data: dict) -> ModelConfig:
        """Build a config from a plain dict (YAML); `roles` may be flat ('left.knee': J) or nested (left: {knee: J}).

        Raises:
            ConfigError: an unknown key or a bad value, named 'model.<key>'.
        """
        if not isinstance(data, dict):
            raise ConfigError(PREFIX, data, "a mapping of setting names to values")
        known = {f.name for f in dataclasses.fields(cls)}
        values = {}
        for key, value in data.items():
            if key not in known:
                raise ConfigError(f"{PREFIX}.{key}", value, f"a known key, one of {sorted(known)}")
            if key in ("package_dirs", "lock") and isinstance(value, list):
                value = tuple(value)
            if key == "roles":
                value = _flat_roles(value)
            values[key] = value
        return cls(**values)

    def to_dict(self) -> dict:
        """Return the config as a plain JSON-able dict (roles flat)."""
        out = dataclasses.asdict(self)
        out["package_dirs"], out["lock"], out["roles"] = list(self.package_dirs), list(self.lock), dict(self.roles)
        return out


def _flat_roles(value) -> tuple:
    if not isinstance(value, dict):
        raise ConfigError(f"{PREFIX}.roles", value, "a mapping of role to joint or body name")
    out = []
    for key, name in value.items():
        if isinstance(name, dict) and key in SIDES:
            out += [(f"{key}.{k}", v) for k, v in name.items()]
        else:
            out.append((key, name))
    return tuple(out)


class RobotModel:
    """A robot description prepared, checked and mapped for the simulator.

    Attributes:
        config: the ModelConfig it was built from.
        description: the description as read (its original text).
        text: the prepared URDF text with visuals (what /robot_description carries).
        sim_text: the prepared text without visuals (what the simulator parses).
        map: the BipedMap.
        root_rotation: (3, 3), turns the model frame to world (z up, x forward).
        standing_positions: (DoFs,), the standing pose: root turned and raised, joints at 0.
        dof_names: (DoFs,) names.
        effort_limits, velocity_limits: (DoFs,), N m (N) and rad/s; inf where the
            description gives none; the root's 6 are 0 and inf (unactuated).
        position_lower, position_upper: (DoFs,) rad or m.
        masses: {body: kg} of the bodies (frames not counted).
        frames: prepare.Frame records of the frames found.
        locked: names of the joints locked.
        collision_notes, warnings: lines for the user.
    """

    def __init__(self, config: ModelConfig):
        self.config = config
        self.source = "npc.urdf (the built-in NPC)" if config.builtin else config.path
        if config.text is not None:
            packages = package_directories(config.package_dirs)
            self.description = Description(config.format, config.text, config.path, packages, config.path)
        else:
            self.description = read_description(config.format, config.path, config.package_dirs)
        if config.builtin:
            self.description = dataclasses.replace(self.description, source=self.source)
        if config.format == "urdf":
            self._prepare_urdf()
        else:
            self._prepare_other()
        skel = self.build_skeleton(standing=False)
        up = infer.axis_vector(config.up) if config.up else None
        legs = self._legs
        forward = infer.axis_vector(config.forward) if config.forward else None
        if forward is None:
            forward = infer.find_forward(skel, legs.feet, legs.up, self.source)
        if abs(forward @ legs.up) > 0.5:
            raise ConfigError(f"{PREFIX}.forward", config.forward, f"an axis at right angles to up={up}")
        weighted = [f.link for f in self.frames if f.action == "weighted"]
        self.map, self.standing_positions, self.root_rotation = infer.infer_map(
            skel, legs, forward, dict(config.roles), self.source, frames=weighted
        )
        self.up_axis, self.forward_axis = infer.axis_name(legs.up), infer.axis_name(forward)
        self._limits(skel)
        self.masses = {
            skel.getBodyNode(i).getName(): float(skel.getBodyNode(i).getMass())
            for i in range(skel.getNumBodyNodes())
            if skel.getBodyNode(i).getName() not in weighted
        }

    # -- preparation -----------------------------------------------------------------------------------------------
    def _prepare_urdf(self) -> None:
        cfg, src = self.config, self.source
        root = parse_xml(self.description.text, src)
        self.locked = prepare.lock_joints(root, cfg.lock)  # first: a locked link's zero mass is a frame's
        self.warnings = check_urdf(root, src)
        self.frames = prepare.weld_frames(root)
        kin = copy.deepcopy(root)
        prepare.strip_visuals(kin)
        for link in kin.findall("link"):
            for el in link.findall("collision"):
                link.remove(el)
        kin_skel = self._checked(build_skeleton(self.description, prepare.to_text(kin)))
        self._legs = infer.find_legs(kin_skel, src, cfg.up, self._feet_override())
        packages, base = self.description.packages, self.description.base
        self.collision_notes = prepare.set_collision(
            root, cfg.collision, self._legs.feet, lambda f: resolve_uri(f, packages, base), src
        )
        self.text = prepare.to_text(root)
        prepare.strip_visuals(root)
        self.sim_text = prepare.to_text(root)

    def _prepare_other(self) -> None:
        cfg, src = self.config, self.source
        if cfg.lock:
            raise ConfigError(f"{PREFIX}.lock", list(cfg.lock), f"empty for {cfg.format.upper()} (URDF only)")
        self.warnings, self.locked, self.frames, self.collision_notes = [], [], [], []
        self.text = self.sim_text = self.description.text
        skel = self._checked(build_skeleton(self.description))
        self._legs = infer.find_legs(skel, src, cfg.up, self._feet_override())
        if cfg.collision != "feet":
            self.collision_notes.append(f"collision {cfg.collision}: every collision shape as published")

    def _feet_override(self):
        roles = dict(self.config.roles)
        if "left.foot" in roles or "right.foot" in roles:
            if not ("left.foot" in roles and "right.foot" in roles):
                raise ConfigError(f"{PREFIX}.roles", roles, "left.foot and right.foot set together")
            return roles["left.foot"], roles["right.foot"]
        return None

    def _checked(self, skel):
        joint = skel.getRootJoint() if hasattr(skel, "getRootJoint") else skel.getJoint(0)
        if joint.getType() != "FreeJoint":
            raise ModelError(self.source, f"joint {joint.getName()!r}", "no floating base: the root is not free")
        for name in (v for k, v in self.config.roles if k.endswith("foot") or k == "torso"):
            if skel.getBodyNode(name) is None:
                raise ConfigError(f"{PREFIX}.roles", name, "a body of the model")
        return skel

    def _limits(self, skel) -> None:
        n = skel.getNumDofs()
        self.dof_names = [skel.getDof(i).getName() for i in range(n)]
        self.position_lower = np.array(skel.getPositionLowerLimits(), dtype=float)
        self.position_upper = np.array(skel.getPositionUpperLimits(), dtype=float)
        self.velocity_limits = np.array(skel.getVelocityUpperLimits(), dtype=float)
        effort = np.array(skel.getForceUpperLimits(), dtype=float)
        effort[effort <= 0] = np.inf
        effort[:6] = 0.0
        self.velocity_limits[:6] = np.inf
        self.effort_limits = effort

    # -- use -------------------------------------------------------------------------------------------------------
    @property
    def num_dofs(self) -> int:
        """DoFs of the skeleton, the root's 6 included."""
        return len(self.dof_names)

    @property
    def mass(self) -> float:
        """kg of the bodies (frames not counted)."""
        return self.map.mass

    def build_skeleton(self, standing: bool = True):
        """Build a new skeleton from the simulator's text: limits enforced on every joint, in the standing pose.

        SDF models with collision 'feet' lose every collision shape but the feet's here.
        """
        skel = build_skeleton(self.description, self.sim_text)
        for i in range(1, skel.getNumJoints()):
            skel.getJoint(i).setLimitEnforcement(True)
        for i in np.flatnonzero(~np.isfinite(getattr(self, "effort_limits", np.zeros(0)))):
            skel.setForceLowerLimit(int(i), -np.inf)  # no effort in the description: no limit, not 0
            skel.setForceUpperLimit(int(i), np.inf)
        if self.config.format != "urdf" and self.config.collision == "feet" and hasattr(self, "_legs"):
            for i in range(skel.getNumBodyNodes()):
                body = skel.getBodyNode(i)
                if body.getName() not in self._legs.feet:
                    for node in body.getShapeNodes():
                        if node.hasCollisionAspect():
                            node.removeCollisionAspect()
        if standing:
            skel.setPositions(self.standing_positions)
        return skel

    def summary(self) -> dict:
        """Return what `npc-ga model --json` prints: the map, masses, DoFs, frames, limits, notes."""
        return {
            "file": self.source,
            "format": self.config.format,
            "up": self.up_axis,
            "forward": self.forward_axis,
            "map": self.map.to_dict(),
            "mass": self.map.mass,
            "masses": self.masses,
            "dofs": self.num_dofs,
            "actuated_dofs": self.num_dofs - 6,
            "bodies": len(self.masses),
            "standing_height": self.map.standing_height,
            "leg_length": self.map.leg_length,
            "root_rotation": self.root_rotation.tolist(),
            "frames": [dataclasses.asdict(f) for f in self.frames],
            "locked": list(self.locked),
            "collision": self.config.collision,
            "collision_notes": list(self.collision_notes),
            "effort_limits": {
                n: (None if not np.isfinite(e) else float(e))
                for n, e in zip(self.dof_names[6:], self.effort_limits[6:])
            },
            "warnings": list(self.warnings),
        }


def load_model(config: ModelConfig | dict | None = None) -> RobotModel:
    """Build the RobotModel of a config (a ModelConfig, its dict, or None for the built-in NPC)."""
    if config is None:
        config = ModelConfig()
    elif isinstance(config, dict):
        config = ModelConfig.from_dict(config)
    return RobotModel(config)


def description_text(config: ModelConfig) -> str:
    """Return the URDF text that /robot_description carries for a model config: its carried, prepared
    text, or the built-in NPC's file (no DART needed, so a coordinator can call it)."""
    if config.text is not None:
        return config.text
    if config.builtin:
        return NPC_URDF.read_text(encoding="utf-8")
    return carried(config)[0].text


def carried(config: ModelConfig) -> tuple[ModelConfig, RobotModel]:
    """Return (the config with the prepared description as its `text`, the model): what a run carries.

    Raises:
        ModelError: the description is bad (nothing of the run has started).
    """
    model = RobotModel(config)
    return (config if config.text is not None else config.replace(text=model.text)), model


def description_of(model: RobotModel) -> Description:
    """Return a Description carrying the model's prepared simulator text (to rebuild it where no file is)."""
    d = model.description
    return Description(d.format, model.sim_text, d.base, d.packages, d.source)
