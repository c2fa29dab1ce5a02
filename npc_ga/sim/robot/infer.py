"""Infer a biped's map from its structure and its joint axes in world, never from names.

- The legs: of all pairs of leaf bodies, the two that hang farthest below the body
  where their chains meet (the pelvis), along the down axis. Hands and fingers
  lose: fingers meet in the hand, a few cm above them; the arms of a T-pose do not
  both point the same way.
- Up: the model axis (+-x, +-y, +-z) along which such a pair hangs farthest
  (human.urdf is y-up, the G1 z-up), unless the config sets it.
- Forward: knees bend backward (a knee's range is one-sided: in its middle the
  foot has swung behind); where the knees do not tell, toes point forward (the
  feet's geometry reaches farther ahead of the ankle than behind it). Left = up x
  forward.
- Roles: in the standing pose, each single-DoF joint of a leg turns about one world
  axis (within 45 deg): y pitch, x roll, z yaw. The first pitch joint is the hip,
  the knee is the pitch joint nearest half the hip's height (within 25-75 %), the
  ankle the next pitch joint below it; roll and yaw joints above the knee are the
  hip's, a roll joint below it the ankle's.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from npc_ga.errors import ConfigError
from npc_ga.sim.robot.biped_map import LEG_ROLES, ROLE_AXES, SIDES, BipedMap, JointRole, LegMap
from npc_ga.sim.robot.errors import ModelError

AXIS_NAMES = ("x", "y", "z", "-x", "-y", "-z", "+x", "+y", "+z")
MIN_AXIS_COSINE = 0.7  # a joint axis within about 45 deg of a world axis plays that axis's role
CONTACT_TOLERANCE = 0.005  # m: sole points this close to the lowest one touch the ground standing
LEAF_MIN_MASS = 1e-3  # kg: lighter leaves are frames, not feet
_CLASS = {0: "roll", 1: "pitch", 2: "yaw"}


def axis_vector(name: str) -> np.ndarray:
    """Return the unit vector of an axis name ('x', '-y', '+z', ...).

    Raises:
        ValueError: an unknown name.
    """
    if name not in AXIS_NAMES:
        raise ValueError(f"{name!r} is not one of {AXIS_NAMES}")
    vec = np.zeros(3)
    vec["xyz".index(name[-1])] = -1.0 if name.startswith("-") else 1.0
    return vec


def axis_name(vec) -> str:
    """Return the name of a unit axis vector ('x', '-y', ...)."""
    k = int(np.argmax(np.abs(vec)))
    return ("-" if vec[k] < 0 else "") + "xyz"[k]


def _bodies(skel) -> list:
    return [skel.getBodyNode(i) for i in range(skel.getNumBodyNodes())]


def _ancestors(body) -> list:
    """Return [body, its parent, ..., the root]."""
    out = []
    while body is not None:
        out.append(body)
        body = body.getParentBodyNode()
    return out


def _meet(a, b):
    """Return the body where the chains of `a` and `b` from the root part."""
    up = {x.getName() for x in _ancestors(a)}
    return next(x for x in _ancestors(b) if x.getName() in up)


@dataclass(frozen=True)
class Legs:
    """The two feet found, in no order, and the model's up axis (model frame, zero pose)."""

    feet: tuple
    up: np.ndarray
    score: float


def find_legs(skel, source: str, up: str | None = None, feet: tuple | None = None) -> Legs:
    """Find the two legs (their feet) and which way is up, in a skeleton at its zero pose with the root at identity.

    Args:
        up: the model's up axis name, or None to infer it.
        feet: two foot body names that override the search.

    Raises:
        ModelError: no two legs found.
    """
    skel.setPositions(np.zeros(skel.getNumDofs()))
    bodies = _bodies(skel)
    leaves = [b for b in bodies if b.getNumChildBodyNodes() == 0 and b.getMass() >= LEAF_MIN_MASS]
    downs = [-axis_vector(up)] if up else [-axis_vector(n) for n in ("x", "y", "z", "-x", "-y", "-z")]
    pos = {b.getName(): b.getWorldTransform().translation() for b in bodies}
    best = (-np.inf, None, None)
    for down in downs:
        if feet:
            pairs = [tuple(skel.getBodyNode(n) for n in feet)]
        else:
            pairs = [(a, b) for i, a in enumerate(leaves) for b in leaves[i + 1 :]]
        for a, b in pairs:
            meet = _meet(a, b)
            if meet.getName() in (a.getName(), b.getName()):
                continue
            score = min(pos[a.getName()] @ down, pos[b.getName()] @ down) - pos[meet.getName()] @ down
            if score > best[0]:
                best = (score, (a.getName(), b.getName()), -down)
    if best[1] is None or best[0] <= 0:
        raise ModelError(
            source,
            "legs",
            "no two legs found: no two leaf bodies hang below the body where their chains meet"
            + (f" along -{up}" if up else " along any axis"),
        )
    return Legs(best[1], best[2], float(best[0]))


def shape_points(body, down_in_body: np.ndarray | None = None) -> np.ndarray:
    """Return the points bounding a body's collision shapes (visual ones if it has none), in its frame.

    Spheres give their lowest point along `down_in_body` (all 6 axis ends if None);
    every other shape the 8 corners of its bounding box.
    """
    nodes = body.getShapeNodes()
    use = [n for n in nodes if n.hasCollisionAspect()] or [n for n in nodes if n.hasVisualAspect()]
    out = []
    for node in use:
        shape, tf = node.getShape(), node.getRelativeTransform()
        rot, trans = tf.rotation(), tf.translation()
        if shape.getType() == "SphereShape" and down_in_body is not None:
            out.append(trans + shape.getRadius() * down_in_body)
            continue
        bb = shape.getBoundingBox()
        lo, hi = bb.getMin(), bb.getMax()
        corners = np.array([[(lo, hi)[i >> k & 1][k] for k in range(3)] for i in range(8)])
        out.extend(corners @ rot.T + trans)
    return np.array(out).reshape(-1, 3)


def find_forward(skel, feet, up: np.ndarray, source: str) -> np.ndarray:
    """Infer the forward axis (model frame) from the feet: their geometry reaches farther ahead of the ankle.

    Falls back to the feet's centres of mass where their geometry is symmetric.

    Raises:
        ModelError: neither tells a direction.
    """
    skel.setPositions(np.zeros(skel.getNumDofs()))
    candidates = [axis_vector(n) for n in ("x", "y", "z", "-x", "-y", "-z")]
    candidates = [c for c in candidates if abs(c @ up) < 0.5]
    scores = np.zeros(len(candidates))
    com_scores = np.zeros(len(candidates))
    for name in feet:
        body = skel.getBodyNode(name)
        tf = body.getWorldTransform()
        pts = shape_points(body) @ tf.rotation().T + tf.translation()
        ankle = tf.translation()
        for i, c in enumerate(candidates):
            if len(pts):
                d = (pts - ankle) @ c
                scores[i] += d.max() - (-d).max()
            com_scores[i] += (body.getCOM() - ankle) @ c
    knee = _knee_scores(skel, feet, up, candidates)
    for s in (knee, scores, com_scores):
        if s.max() > 1e-3:
            return candidates[int(np.argmax(s))]
    raise ModelError(
        source, f"feet {list(feet)}", "cannot tell forward: the feet reach as far ahead as behind; set model.forward"
    )


def _knee_scores(skel, feet, up: np.ndarray, candidates) -> np.ndarray:
    """Score forward candidates by the knees: in the middle of its range a knee has swung the foot backward.

    The knee is a single-axis joint across the legs' forward plane (axis at right
    angles to up) between 25 % and 75 % of the hip's height above the foot. Knee
    ranges are one-sided (they bend one way only); where they are not, the
    scores are 0 and the feet decide.
    """
    out = np.zeros(len(candidates))
    for name in feet:
        foot = skel.getBodyNode(name)
        end = foot.getWorldTransform().translation()
        chain = [j for j in _chain(foot) if _single_axis(j)]
        if not chain:
            continue
        top = (_joint_world(chain[0])[0] - end) @ up
        for joint in chain:
            where, axis = _joint_world(joint)
            share = ((where - end) @ up) / top if top > 0 else 0.0
            low, high = joint.getPositionLowerLimit(0), joint.getPositionUpperLimit(0)
            if abs(axis @ up) > 0.3 or not 0.25 <= share <= 0.75 or not np.isfinite(low + high):
                continue
            swing = (low + high) / 2 * np.cross(axis, end - where)
            out += np.array([-(swing @ c) for c in candidates])
            break
    return out


def root_rotation(up: np.ndarray, forward: np.ndarray) -> np.ndarray:
    """Return the rotation that turns the model frame so that up is world z and forward world x."""
    left = np.cross(up, forward)
    return np.array([forward, left, up], dtype=float)


def _joint_world(joint):
    """Return (world position, world unit axis) of a single-axis joint in the skeleton's current pose."""
    child = joint.getChildBodyNode()
    tf = child.getWorldTransform()
    local = joint.getTransformFromChildBodyNode()
    axis = tf.rotation() @ local.rotation() @ np.asarray(joint.getAxis(), dtype=float)
    return tf.rotation() @ local.translation() + tf.translation(), axis / np.linalg.norm(axis)


def _chain(foot) -> list:
    """Return the joints from the root (not included) down to `foot`, top first."""
    bodies = _ancestors(foot)[:-1]
    return [b.getParentJoint() for b in reversed(bodies)]


def _single_axis(joint) -> bool:
    return joint.getType() == "RevoluteJoint"


def _role_error(source, side, role, chain, why):
    names = [j.getName() for j in chain]
    raise ModelError(
        source,
        f"role {side}.{role}",
        f"cannot be found: {why} (leg {side}: {' > '.join(names)}); set model.roles: {{{side}.{role}: JOINT}}",
    )


def leg_roles(skel, side: str, foot, overrides: dict, source: str) -> dict:
    """Return {role: JointRole or None} of one leg, in the skeleton's standing pose (sole at z = 0)."""
    chain = _chain(foot)
    by_name = {j.getName(): j for j in chain}
    roles: dict = {}
    taken = set()
    for role in LEG_ROLES:
        name = overrides.get(f"{side}.{role}")
        if name is not None:
            joint = by_name.get(name) or skel.getJoint(name)
            if joint is None or not _single_axis(joint):
                raise ConfigError(f"model.roles.{side}.{role}", name, "a revolute joint of the model")
            roles[role] = joint
            taken.add(name)
    info = []
    for j in chain:
        if not _single_axis(j) or j.getName() in taken:
            continue
        where, axis = _joint_world(j)
        k = int(np.argmax(np.abs(axis)))
        if abs(axis[k]) >= MIN_AXIS_COSINE:
            info.append((j, _CLASS[k], where[2]))
    pitch = [(j, h) for j, c, h in info if c == "pitch"]
    if "hip_pitch" not in roles:
        if not pitch:
            _role_error(source, side, "hip_pitch", chain, "no joint of the leg turns about the lateral (y) axis")
        roles["hip_pitch"] = pitch[0][0]
    hip_h = _joint_world(roles["hip_pitch"])[0][2]
    order = [j.getName() for j in chain]
    index = {n: i for i, n in enumerate(order)}

    def below(joint, other) -> bool:
        return index.get(joint.getName(), -1) > index.get(other.getName(), len(order))

    if "knee" not in roles:
        hip = roles["hip_pitch"]
        cands = [(abs(h / hip_h - 0.5), j) for j, h in pitch if below(j, hip) and 0.25 <= h / hip_h <= 0.75]
        if not cands:
            _role_error(source, side, "knee", chain, "no lateral-axis joint between 25 % and 75 % of the hip's height")
        roles["knee"] = min(cands, key=lambda c: c[0])[1]
    knee = roles["knee"]
    if "ankle_pitch" not in roles:
        cands = [j for j, _ in pitch if below(j, knee)]
        if not cands:
            _role_error(source, side, "ankle_pitch", chain, "no lateral-axis joint below the knee")
        roles["ankle_pitch"] = cands[0]
    for role, cls, above in (("hip_roll", "roll", True), ("hip_yaw", "yaw", True), ("ankle_roll", "roll", False)):
        if role in roles:
            continue
        cands = [j for j, c, _ in info if c == cls and (below(knee, j) if above else below(j, knee))]
        if cands:
            roles[role] = cands[0]
        elif role == "hip_roll":
            _role_error(source, side, "hip_roll", chain, "no forward-axis (x) joint above the knee")
        else:
            roles[role] = None
    out = {}
    for role in LEG_ROLES:
        joint = roles[role]
        if joint is None:
            out[role] = None
            continue
        _, axis = _joint_world(joint)
        sign = 1.0 if axis @ np.asarray(ROLE_AXES[role]) > 0 else -1.0
        out[role] = JointRole(joint.getName(), int(joint.getIndexInSkeleton(0)), sign)
    return out


def find_torso(skel, feet, override: str | None = None) -> str:
    """Return the torso: down the heaviest non-leg branch of the root, to the first body that branches.

    The pelvis itself where no moving joint lies between it and that body (trunk locked or absent).
    """
    root = skel.getRootBodyNode()
    if override:
        if skel.getBodyNode(override) is None:
            raise ConfigError("model.roles.torso", override, "a body of the model")
        return override
    legs = {b.getName() for f in feet for b in _ancestors(skel.getBodyNode(f))}

    def subtree_mass(body) -> float:
        return body.getMass() + sum(subtree_mass(body.getChildBodyNode(i)) for i in range(body.getNumChildBodyNodes()))

    branches = [root.getChildBodyNode(i) for i in range(root.getNumChildBodyNodes())]
    branches = [b for b in branches if b.getName() not in legs]
    if not branches:
        return root.getName()
    body = max(branches, key=subtree_mass)
    moved = body.getParentJoint().getNumDofs() > 0
    while body.getNumChildBodyNodes() == 1:
        body = body.getChildBodyNode(0)
        moved = moved or body.getParentJoint().getNumDofs() > 0
    return body.getName() if moved else root.getName()


def standing_root(skel, rotation: np.ndarray, feet, tolerance: float = CONTACT_TOLERANCE):
    """Return (root positions, {foot: contact points in its frame}): the model turned, its soles at z = 0.

    The root is turned by `rotation` and raised so that the lowest point of the
    feet's collision shapes touches z = 0; a foot's contact points are its points
    within `tolerance` of that foot's lowest one.
    """
    import dartpy as dart

    iso = dart.math.Isometry3()
    iso.set_rotation(rotation)
    iso.set_translation(np.zeros(3))
    q = np.clip(np.zeros(skel.getNumDofs()), skel.getPositionLowerLimits(), skel.getPositionUpperLimits())
    q[:6] = dart.dynamics.FreeJoint.convertToPositions(iso)
    skel.setPositions(q)
    lowest, contacts = np.inf, {}
    for name in feet:
        body = skel.getBodyNode(name)
        tf = body.getWorldTransform()
        down = tf.rotation().T @ np.array([0.0, 0.0, -1.0])
        pts = shape_points(body, down)
        z = (pts @ tf.rotation().T + tf.translation())[:, 2]
        keep = z <= z.min() + tolerance
        contacts[name] = pts[keep]
        lowest = min(lowest, float(z.min()))
    q[5] = -lowest
    skel.setPositions(q)
    return q, contacts


def infer_map(skel, legs: Legs, forward: np.ndarray, overrides: dict, source: str, frames=()):
    """Return (BipedMap, standing positions, root rotation) of a skeleton whose legs are found.

    Args:
        overrides: {'left.knee': joint name, ..., 'torso': body name}.
        frames: names of frame bodies, whose negligible mass is not counted.
    """
    rotation = root_rotation(legs.up, forward)
    q, contacts = standing_root(skel, rotation, legs.feet)
    lateral = {n: skel.getBodyNode(n).getWorldTransform().translation()[1] for n in legs.feet}
    left, right = sorted(legs.feet, key=lambda n: -lateral[n])
    if overrides.get("left.foot") or overrides.get("right.foot"):
        left, right = overrides.get("left.foot", left), overrides.get("right.foot", right)
    maps = {}
    for side, foot in zip(SIDES, (left, right)):
        roles = leg_roles(skel, side, skel.getBodyNode(foot), overrides, source)
        maps[side] = LegMap(side=side, foot=foot, contacts=np.asarray(contacts[foot]), **roles)
    hip = np.mean([_joint_world(skel.getJoint(maps[s].hip_pitch.joint))[0][2] for s in SIDES])
    frames = set(frames)
    mass = sum(b.getMass() for b in _bodies(skel) if b.getName() not in frames)
    torso = find_torso(skel, (left, right), overrides.get("torso"))
    biped = BipedMap(
        pelvis=skel.getRootBodyNode().getName(),
        torso=torso,
        left=maps["left"],
        right=maps["right"],
        standing_height=float(q[5]),
        leg_length=float(hip),
        mass=float(mass),
    )
    return biped, q, rotation
