"""Transforms of URDF text before DART parses it: locked joints, frames, collision geometry, no visuals.

Each one exists because DART's URDF loader, given the text as published, would
simulate something else or something slower:

- lock_joints: joints matched by `lock` become fixed at their rest pose (0), to cut
  DoFs and cost (arms, hands, head). A fixed joint costs nothing; DART's LOCKED
  actuator holds a joint by a constraint and did not lower the cost.
- weld_frames: DART gives every link without <inertial> a mass of 1 kg (human.urdf
  has 19 such virtual links, 19 phantom kg; the G1 has 4 sensor frames). A frame
  on a fixed joint is merged into its parent (its geometry and child joints move
  there); so is a link with no geometry on a fixed joint (Talos's sole and
  camera links carry token masses), its mass and inertia added exactly; a frame
  on a moving joint gets a negligible mass, FRAME_MASS.
- set_collision: by default only the feet collide, from their own primitives; a
  mesh that must collide becomes its bounding box (a mesh collider costs about 3x
  the step, and FCL's mesh contacts are noisy); a foot with no collision geometry
  (human.urdf has none at all) takes the bounding box of its visual geometry.
- strip_visuals: the simulator needs no mesh, so its text loads fast and needs no
  mesh file on a worker's machine.
"""

from __future__ import annotations

import re
import xml.etree.ElementTree as ET  # noqa: S405 (a user's own robot description, not untrusted input)
from dataclasses import dataclass

import numpy as np

from npc_ga.errors import ConfigError
from npc_ga.sim.robot.errors import ModelError
from npc_ga.sim.robot.geometry import element_points, floats, origin_pose, read_mesh_vertices, set_origin
from npc_ga.sim.robot.validate import MOVING, inertial_mass

COLLISION_MODES = ("feet", "primitives", "all")
FRAME_MASS = 1e-5  # kg: negligible beside any body, yet no singular articulated inertia
FRAME_INERTIA = 1e-9  # kg m^2 on each axis


@dataclass(frozen=True)
class Frame:
    """A link without a body of its own (no <inertial>, or zero mass on a fixed joint).

    Attributes:
        link: its name.
        joint: the joint it hangs on (None for the root).
        action: 'welded' (merged into `into`) or 'weighted' (given FRAME_MASS, its joint moves).
        into: the link it was merged into ('welded'), else None.
    """

    link: str
    joint: str | None
    action: str
    into: str | None = None
    mass: float = 0.0

    def describe(self) -> str:
        """One line: what was done with the frame."""
        if self.action == "welded":
            held = f", its {self.mass:g} kg added" if self.mass else ""
            return f"{self.link}: welded into {self.into} (fixed joint {self.joint}{held})"
        how = "the root" if self.joint is None else f"joint {self.joint} moves"
        return f"{self.link}: given {FRAME_MASS:g} kg ({how})"


def to_text(root: ET.Element) -> str:
    """Return the URDF element tree as text."""
    return ET.tostring(root, encoding="unicode")


def _parent(joint) -> str:
    return joint.find("parent").get("link")


def _child(joint) -> str:
    return joint.find("child").get("link")


def lock_joints(root: ET.Element, patterns) -> list[str]:
    """Turn every moving joint whose name fully matches one of `patterns` into a fixed joint at position 0.

    Returns:
        The locked joints' names, in file order.

    Raises:
        ConfigError: 'model.lock' for a bad regular expression or one that matches no moving joint.
    """
    compiled = []
    for pattern in patterns:
        try:
            compiled.append((pattern, re.compile(pattern)))
        except (re.error, TypeError) as exc:
            raise ConfigError("model.lock", pattern, f"a regular expression ({exc})") from None
    locked, used = [], set()
    for joint in root.findall("joint"):
        # a fixed joint that matches is one locked before: a run's carried text was prepared already
        if joint.get("type") not in (*MOVING, "fixed") or joint.get("type") == "floating":
            continue
        hits = [p for p, rx in compiled if rx.fullmatch(joint.get("name", ""))]
        if hits:
            used.update(hits)
            joint.set("type", "fixed")
            locked.append(joint.get("name"))
    for pattern, _ in compiled:
        if pattern not in used:
            raise ConfigError("model.lock", pattern, "a regular expression that fully matches a moving joint's name")
    return locked


def _is_frame(link) -> bool:
    mass = inertial_mass(link)
    return mass is None or mass == 0.0


def _weldable(link) -> bool:
    """A frame, or a link with no geometry at all (a sole or sensor link given a token mass, as Talos's)."""
    return _is_frame(link) or not (link.findall("visual") or link.findall("collision"))


def _inertia(inertial) -> tuple[float, np.ndarray, np.ndarray]:
    """Return (mass, centre, inertia about the centre) of an <inertial>, in its link's frame."""
    pose = origin_pose(inertial)
    el = inertial.find("inertia")
    get = (lambda k: 0.0) if el is None else (lambda k: float(el.get(k, "0")))
    own = np.array(
        [
            [get("ixx"), get("ixy"), get("ixz")],
            [get("ixy"), get("iyy"), get("iyz")],
            [get("ixz"), get("iyz"), get("izz")],
        ]
    )
    rot = pose[:3, :3]
    return float(inertial.find("mass").get("value", "0")), pose[:3, 3], rot @ own @ rot.T


def _add_mass(parent, child, pose: np.ndarray) -> float:
    """Add the child's <inertial> (placed by `pose` in the parent) to the parent's; return the mass added."""
    inertial = child.find("inertial")
    if inertial is None or inertial_mass(child) == 0.0:
        return 0.0
    m2, c2, i2 = _inertia(inertial)
    c2, i2 = pose[:3, :3] @ c2 + pose[:3, 3], pose[:3, :3] @ i2 @ pose[:3, :3].T
    old = parent.find("inertial")
    m1, c1, i1 = (0.0, np.zeros(3), np.zeros((3, 3))) if old is None else _inertia(old)
    mass = m1 + m2
    com = (m1 * c1 + m2 * c2) / mass
    total = np.zeros((3, 3))
    for m, c, i in ((m1, c1, i1), (m2, c2, i2)):
        d = c - com
        total += i + m * (d @ d * np.eye(3) - np.outer(d, d))
    if old is not None:
        parent.remove(old)
    new = ET.Element("inertial")
    ET.SubElement(new, "origin", xyz=" ".join(f"{v:.12g}" for v in com), rpy="0 0 0")
    ET.SubElement(new, "mass", value=f"{mass:.12g}")
    keys = (("ixx", 0, 0), ("ixy", 0, 1), ("ixz", 0, 2), ("iyy", 1, 1), ("iyz", 1, 2), ("izz", 2, 2))
    ET.SubElement(new, "inertia", **{k: f"{total[i, j]:.12g}" for k, i, j in keys})
    parent.insert(0, new)
    return m2


def _move_geometry(src, dst, pose: np.ndarray, tags=("visual", "collision")) -> None:
    """Move `src`'s geometry elements into `dst`, their origins composed with `pose` (src in dst)."""
    for tag in tags:
        for el in src.findall(tag):
            src.remove(el)
            set_origin(el, pose @ origin_pose(el))
            dst.append(el)


def _reparent(root, old: str, new: str, pose: np.ndarray) -> None:
    """Hang the child joints of link `old` on link `new`, their origins composed with `pose` (old in new)."""
    for joint in root.findall("joint"):
        if _parent(joint) == old:
            joint.find("parent").set("link", new)
            set_origin(joint, pose @ origin_pose(joint))


def weld_frames(root: ET.Element) -> list[Frame]:
    """Merge frames on fixed joints into their parents, weigh frames on moving joints; return what was done.

    A root frame whose one child hangs on a fixed joint takes that child's body
    (and its name), so that the root is a body and keeps a body's name.
    """
    frames: list[Frame] = []
    links = {link.get("name"): link for link in root.findall("link")}
    while True:
        by_child = {_child(j): j for j in root.findall("joint")}
        todo = [
            n for n, link in links.items() if n in by_child and by_child[n].get("type") == "fixed" and _weldable(link)
        ]
        if not todo:
            break
        name = todo[0]
        joint, link = by_child[name], links.pop(name)
        parent = links[_parent(joint)]
        pose = origin_pose(joint)
        added = _add_mass(parent, link, pose)
        _move_geometry(link, parent, pose)
        _reparent(root, name, parent.get("name"), pose)
        root.remove(joint)
        root.remove(link)
        frames.append(Frame(name, joint.get("name"), "welded", parent.get("name"), added))
    by_child = {_child(j): j for j in root.findall("joint")}
    root_name = next(n for n in links if n not in by_child)
    top = links[root_name]
    kids = [j for j in root.findall("joint") if _parent(j) == root_name]
    if _is_frame(top) and len(kids) == 1 and kids[0].get("type") == "fixed":
        joint = kids[0]
        for empty in top.findall("inertial"):
            top.remove(empty)
        child = links.pop(_child(joint))
        pose = origin_pose(joint)
        inertial = child.find("inertial")
        if inertial is not None:
            child.remove(inertial)
            set_origin(inertial, pose @ origin_pose(inertial))
            top.insert(0, inertial)
        _move_geometry(child, top, pose)
        _reparent(root, child.get("name"), root_name, pose)
        root.remove(joint)
        root.remove(child)
        frames.append(Frame(root_name, joint.get("name"), "welded", child.get("name")))
        for j in root.findall("joint"):
            if _parent(j) == root_name:
                j.find("parent").set("link", child.get("name"))
        top.set("name", child.get("name"))
        links = {link.get("name"): link for link in root.findall("link")}
    by_child = {_child(j): j for j in root.findall("joint")}
    for name, link in links.items():
        if inertial_mass(link) == FRAME_MASS and name != root_name:
            # weighed before: a run's carried text was prepared already
            joint = by_child.get(name)
            frames.append(Frame(name, None if joint is None else joint.get("name"), "weighted"))
        elif inertial_mass(link) is None or (name == root_name and _is_frame(link)):
            for empty in link.findall("inertial"):
                link.remove(empty)
            joint = by_child.get(name)
            _weigh(link)
            frames.append(Frame(name, None if joint is None else joint.get("name"), "weighted"))
    return frames


def _weigh(link) -> None:
    inertial = ET.Element("inertial")
    ET.SubElement(inertial, "mass", value=f"{FRAME_MASS:g}")
    i = f"{FRAME_INERTIA:g}"
    ET.SubElement(inertial, "inertia", ixx=i, iyy=i, izz=i, ixy="0", ixz="0", iyz="0")
    link.insert(0, inertial)


def _mesh_box(el, link_name: str, mesh_path, source: str) -> None:
    """Replace a mesh <collision> by its bounding box in the mesh's own frame."""
    geometry = el.find("geometry")
    mesh = geometry.find("mesh")
    filename = mesh.get("filename", "")
    try:
        verts = read_mesh_vertices(mesh_path(filename)) * floats(mesh.get("scale"), 3, 1.0)
    except (OSError, ValueError) as exc:
        raise ModelError(source, f"link {link_name!r} <collision> mesh {filename!r}", str(exc)) from None
    lo, hi = verts.min(axis=0), verts.max(axis=0)
    shift = np.eye(4)
    shift[:3, 3] = (lo + hi) / 2
    set_origin(el, origin_pose(el) @ shift)
    geometry.remove(mesh)
    ET.SubElement(geometry, "box", size=" ".join(f"{v:.9g}" for v in np.maximum(hi - lo, 1e-4)))


def _visual_box(link, mesh_path, source: str) -> None:
    """Give a link without collision geometry one box: the link-aligned bounding box of its visuals."""
    name = link.get("name")
    visuals = link.findall("visual")
    if not visuals:
        raise ModelError(source, f"link {name!r}", "a foot with no collision and no visual geometry")
    pts = []
    for el in visuals:
        try:
            pts.append(element_points(el, mesh_path))
        except (OSError, ValueError) as exc:
            raise ModelError(source, f"link {name!r} <visual>", str(exc)) from None
    pts = np.vstack(pts)
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    el = ET.SubElement(link, "collision", name=f"{name}_visual_box")
    ET.SubElement(el, "origin", xyz=" ".join(f"{v:.9g}" for v in (lo + hi) / 2), rpy="0 0 0")
    ET.SubElement(ET.SubElement(el, "geometry"), "box", size=" ".join(f"{v:.9g}" for v in np.maximum(hi - lo, 1e-4)))


def set_collision(root: ET.Element, mode: str, feet, mesh_path, source: str) -> list[str]:
    """Keep the collision geometry that `mode` asks for; return one line per change made.

    Args:
        mode: 'feet' (only the feet collide, meshes as boxes), 'primitives' (every
            link, meshes as boxes) or 'all' (every element as published).
        feet: names of the foot links. In every mode a foot without collision
            geometry gets the bounding box of its visual geometry.
        mesh_path: filename -> file to read (package:// resolved).

    Raises:
        ConfigError: an unknown mode ('model.collision').
        ModelError: a mesh that must become a box cannot be read.
    """
    if mode not in COLLISION_MODES:
        raise ConfigError("model.collision", mode, f"one of {COLLISION_MODES}")
    notes = []
    for link in root.findall("link"):
        name = link.get("name")
        elements = link.findall("collision")
        if mode == "feet" and name not in feet:
            for el in elements:
                link.remove(el)
            continue
        if mode != "all":
            for el in elements:
                if el.find("geometry/mesh") is not None:
                    _mesh_box(el, name, mesh_path, source)
                    notes.append(f"{name}: a collision mesh replaced by its bounding box")
        if name in feet and not elements:
            _visual_box(link, mesh_path, source)
            notes.append(f"{name}: no collision geometry, given the bounding box of its visuals")
    return notes


def strip_visuals(root: ET.Element) -> None:
    """Remove every <visual> (the simulator draws nothing, and needs no mesh file)."""
    for link in root.findall("link"):
        for el in link.findall("visual"):
            link.remove(el)
