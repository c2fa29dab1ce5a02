"""Check a URDF before it is simulated, so that a bad description fails with its file, element and fault.

DART accepts much that cannot walk: a negative mass, an inertia that is not
positive definite, a robot fixed to the world. It warns on stderr or crashes
later. These checks name the problem before anything starts. A link with zero
mass on a fixed joint, or a zero-mass root, is a frame (npc_ga.sim.robot.prepare
welds it), not an error, and a point mass (zero inertia) on a fixed joint is
welded into its parent's body; a missing effort limit is only a warning (the run says which).
"""

from __future__ import annotations

import xml.etree.ElementTree as ET  # noqa: S405 (a user's own robot description, not untrusted input)

import numpy as np

from npc_ga.sim.robot.errors import ModelError
from npc_ga.sim.robot.geometry import floats

JOINT_TYPES = ("revolute", "continuous", "prismatic", "fixed", "floating", "planar")
MOVING = ("revolute", "continuous", "prismatic", "floating", "planar")


def parse_xml(text: str, source: str, root_tag: str | None = "robot") -> ET.Element:
    """Parse description text; a syntax error names its line and column.

    Raises:
        ModelError: bad XML, or a root element other than `root_tag`.
    """
    try:
        root = ET.fromstring(text)  # noqa: S314 (a user's own robot description)
    except ET.ParseError as exc:
        line, column = exc.position
        raise ModelError(
            source, f"line {line}, column {column + 1}", f"bad XML: {exc.msg.split(': line ')[0]}"
        ) from None
    if root_tag and root.tag != root_tag:
        raise ModelError(source, f"<{root.tag}>", f"the root element is <{root.tag}>, not <{root_tag}>")
    return root


def inertial_mass(link) -> float | None:
    """Return the mass of a link's <inertial> (None: the link has no <inertial>; 0 where it has no <mass>)."""
    inertial = link.find("inertial")
    if inertial is None:
        return None
    mass = inertial.find("mass")
    return 0.0 if mass is None else float(mass.get("value", "0"))


def tree(root: ET.Element, source: str) -> tuple[dict, dict, str]:
    """Return (links by name, joints by child link name, root link name) of a URDF, checked to be one tree.

    Raises:
        ModelError: a nameless or repeated link, a joint naming a link that does not
            exist, a link with two parents, no root or several.
    """
    links = {}
    for link in root.findall("link"):
        name = link.get("name")
        if not name:
            raise ModelError(source, "<link>", "a link has no name")
        if name in links:
            raise ModelError(source, f"link {name!r}", "the name is used by two links")
        links[name] = link
    by_child = {}
    for joint in root.findall("joint"):
        jname = joint.get("name") or "(no name)"
        for end in ("parent", "child"):
            el = joint.find(end)
            ref = None if el is None else el.get("link")
            if ref is None:
                raise ModelError(source, f"joint {jname!r}", f"has no <{end} link=...>")
            if ref not in links:
                raise ModelError(source, f"joint {jname!r}", f"its {end} link {ref!r} does not exist")
        child = joint.find("child").get("link")
        if child in by_child:
            raise ModelError(
                source, f"link {child!r}", f"has two parent joints, {by_child[child].get('name')!r} and {jname!r}"
            )
        by_child[child] = joint
    roots = [n for n in links if n not in by_child]
    if not links:
        raise ModelError(source, "<robot>", "no links")
    if not roots:
        raise ModelError(source, "<robot>", "no root link: the joints form a cycle")
    if len(roots) > 1:
        raise ModelError(source, "<robot>", f"several root links {roots}: a URDF must be one tree")
    return links, by_child, roots[0]


def check_urdf(root: ET.Element, source: str) -> list[str]:
    """Check a URDF's tree, floating base, joints and inertias; return its warnings.

    A <limit> without effort gets effort="0" written in (urdfdom refuses it otherwise).

    Raises:
        ModelError: the first problem found (see the module docstring).
    """
    links, by_child, root_name = tree(root, source)
    children = [by_child[n].find("parent").get("link") for n in by_child]
    if root_name == "world":
        joint = next(j for j in by_child.values() if j.find("parent").get("link") == "world")
        if joint.get("type") != "floating" or children.count("world") > 1:
            raise ModelError(
                source,
                f"joint {joint.get('name')!r}",
                f"no floating base: the robot is fixed to the world by this {joint.get('type')!r} joint "
                "(remove the 'world' link and its joint, so that the robot can move)",
            )
    warnings = []
    for joint in by_child.values():
        warnings += _check_joint(joint, source)
    for name, link in links.items():
        joint = by_child.get(name)
        moving = name == root_name or (joint is not None and joint.get("type") in MOVING)
        _check_inertial(link, source, moving, joint)
    return warnings


def _check_joint(joint, source: str) -> list[str]:
    name = joint.get("name")
    where = f"joint {name!r}"
    kind = joint.get("type")
    if kind not in JOINT_TYPES:
        raise ModelError(source, where, f"unknown joint type {kind!r}: one of {JOINT_TYPES}")
    if kind in ("revolute", "continuous", "prismatic"):
        axis = joint.find("axis")
        try:
            vec = floats(None if axis is None else axis.get("xyz"), 3, 0.0) if axis is not None else np.eye(3)[0]
        except ValueError as exc:
            raise ModelError(source, where, f"bad <axis xyz>: {exc}") from None
        if np.linalg.norm(vec) < 1e-9:
            raise ModelError(source, where, "its axis is zero")
        limit = joint.find("limit")
        if limit is None and kind != "continuous":
            raise ModelError(source, where, f"a {kind} joint needs a <limit> (lower, upper, effort, velocity)")
        try:
            lower = float(limit.get("lower", "0")) if limit is not None else 0.0
            upper = float(limit.get("upper", "0")) if limit is not None else 0.0
            effort = float(limit.get("effort", "0")) if limit is not None else 0.0
        except ValueError as exc:
            raise ModelError(source, where, f"bad <limit>: {exc}") from None
        if kind != "continuous" and limit is not None and upper < lower:
            raise ModelError(source, where, f"its lower limit {lower} is above its upper limit {upper}")
        if effort <= 0:
            if limit is not None:
                limit.set("effort", "0")  # urdfdom refuses a <limit> without one; 0 reads as none (RobotModel)
                limit.set("velocity", limit.get("velocity", "0"))
            return [f"joint {name!r} has no effort limit: its torque is not limited"]
    return []


def _check_inertial(link, source: str, moving: bool, joint) -> None:
    name = link.get("name")
    where = f"link {name!r}"
    inertial = link.find("inertial")
    if inertial is None:
        return  # a frame: prepare.weld_frames deals with it
    try:
        mass = inertial_mass(link)
    except ValueError:
        raise ModelError(source, where, f"bad mass {inertial.find('mass').get('value')!r}") from None
    if not np.isfinite(mass) or mass < 0:
        raise ModelError(source, where, f"negative mass {mass} kg" if mass < 0 else f"mass {mass} is not finite")
    if mass == 0:
        if moving and joint is not None:
            how = "it is the root" if joint is None else f"joint {joint.get('name')!r} is {joint.get('type')}"
            raise ModelError(source, where, f"zero mass on a link that moves ({how})")
        return  # a frame on a fixed joint
    el = inertial.find("inertia")
    if el is None:
        raise ModelError(source, where, f"mass {mass} kg but no <inertia>")
    try:
        xx, xy, xz, yy, yz, zz = (float(el.get(k, "0")) for k in ("ixx", "ixy", "ixz", "iyy", "iyz", "izz"))
    except ValueError as exc:
        raise ModelError(source, where, f"bad <inertia>: {exc}") from None
    tensor = np.array([[xx, xy, xz], [xy, yy, yz], [xz, yz, zz]])
    eig = np.linalg.eigvalsh(tensor) if np.all(np.isfinite(tensor)) else np.array([np.nan])
    # On a fixed joint a point mass (zero inertia) is welded into its parent's body: harmless.
    fixed_point_mass = not moving and np.all(eig >= -1e-12 * max(1.0, float(np.abs(eig).max())))
    if not (np.all(eig > 0) or fixed_point_mass):
        raise ModelError(
            source,
            where,
            f"its inertia is not positive definite (ixx={xx:g} iyy={yy:g} izz={zz:g} ixy={xy:g} ixz={xz:g} "
            f"iyz={yz:g}; eigenvalues {np.round(eig, 9).tolist()})",
        )
