"""The `npc-ga model` subcommand: load a robot description and print what the simulator makes of it.

A user checks the inferred map (which joint is which knee, and its sign), the
masses, the frames welded and the standing height before a run, as text or JSON.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

FORMAT_OF_SUFFIX = {".urdf": "urdf", ".sdf": "sdf", ".xml": "mjcf", ".mjcf": "mjcf"}


def add_model_command(sub, command) -> None:
    """Add `npc-ga model` to the subparsers `sub` (`command` is cli._command)."""
    p = command(
        sub,
        "model",
        "load a robot description and print its biped map, masses, DoFs, frames and standing height",
        "FILE is a URDF, SDF or MJCF path or a package://NAME/... URI; without FILE, the built-in NPC. "
        "The options are those of the config's model section.",
    )
    p.add_argument("file", nargs="?", help="description file or package:// URI (default: the built-in NPC)")
    p.add_argument("--format", choices=("urdf", "sdf", "mjcf"), help="default: from the file's suffix (else urdf)")
    p.add_argument("--json", action="store_true", help="print JSON")
    p.add_argument("--lock", action="append", default=[], metavar="REGEX", help="weld joints matching REGEX")
    p.add_argument("--collision", choices=("feet", "primitives", "all"), default="feet", help="default feet")
    p.add_argument("--up", help="the model's up axis: x, y, z, -x, -y, -z (default: inferred)")
    p.add_argument("--forward", help="the model's forward axis (default: inferred from the feet)")
    p.add_argument("--package-dir", action="append", default=[], metavar="[NAME=]DIR", help="package:// roots")
    p.add_argument("--role", action="append", default=[], metavar="ROLE=NAME", help="e.g. left.knee=J7")
    p.set_defaults(func=cmd_model)


def model_config(args):
    """Return the ModelConfig of the command's arguments."""
    from npc_ga.errors import ConfigError
    from npc_ga.sim.robot.model import ModelConfig

    data = {
        "package_dirs": list(args.package_dir),
        "lock": list(args.lock),
        "collision": args.collision,
        "up": args.up,
        "forward": args.forward,
    }
    roles = {}
    for item in args.role:
        key, sep, name = item.partition("=")
        if not sep:
            raise ConfigError("model.roles", item, "ROLE=NAME, e.g. left.knee=J7")
        roles[key] = name
    data["roles"] = roles
    if args.file:
        fmt = args.format or FORMAT_OF_SUFFIX.get(Path(args.file).suffix.lower(), "urdf")
        data[fmt] = args.file
    return ModelConfig.from_dict(data)


def _role(r) -> tuple[str, str]:
    return ("-", "") if r is None else (r.joint, f"{r.sign:+.0f}")


def describe(model) -> str:
    """Return the text that `npc-ga model` prints."""
    from npc_ga.sim.robot.biped_map import LEG_ROLES

    m = model.map
    actuated = model.num_dofs - 6
    lines = [
        f"model: {model.source} ({model.config.format}), up {model.up_axis}, forward {model.forward_axis}",
        f"mass {m.mass:.2f} kg in {len(model.masses)} bodies; {model.num_dofs} DoFs "
        f"({actuated} joints + 6 of the root); standing height {m.standing_height:.3f} m, "
        f"leg length {m.leg_length:.3f} m",
        f"pelvis {m.pelvis}, torso {m.torso}",
    ]
    width = max(len(_role(leg.role(r))[0]) for leg in m.legs for r in LEG_ROLES)
    width = max(width, len(m.left.foot), len(m.right.foot), 4)
    lines.append(f"  {'role':<12} {'left':<{width}} sign  {'right':<{width}} sign")
    for r in LEG_ROLES:
        (lj, ls), (rj, rs) = _role(m.left.role(r)), _role(m.right.role(r))
        lines.append(f"  {r:<12} {lj:<{width}} {ls:<4}  {rj:<{width}} {rs}")
    lines.append(f"  {'foot':<12} {m.left.foot:<{width}}       {m.right.foot}")
    for leg in m.legs:
        pts = leg.contacts
        lines.append(
            f"  {leg.side} contacts: {len(pts)} points (foot frame) "
            + " ".join("(" + ", ".join(f"{v:+.3f}" for v in p) + ")" for p in pts)
        )
    lines.append(f"frames ({len(model.frames)}):" + "".join(f"\n  {f.describe()}" for f in model.frames))
    lines.append(f"locked ({len(model.locked)}): {', '.join(model.locked) or '-'}")
    lines.append(f"collision {model.config.collision}" + "".join(f"\n  {n}" for n in model.collision_notes))
    lines.append("masses (kg): " + ", ".join(f"{n} {kg:.3f}" for n, kg in model.masses.items()))
    if model.warnings:
        lines.append(f"warnings ({len(model.warnings)}):" + "".join(f"\n  {w}" for w in model.warnings))
    return "\n".join(lines)


def cmd_model(args: argparse.Namespace) -> int:
    """Load the description and print its summary (a bad one raises a ModelError, printed by cli.main)."""
    from npc_ga.sim.robot.model import RobotModel

    model = RobotModel(model_config(args))
    if args.json:
        print(json.dumps(model.summary(), indent=2))
    else:
        print(describe(model))
    return 0
