"""Poses of URDF <origin> elements and the points that bound a geometry element (boxes, spheres, meshes).

The preparation (mesh colliders turned into boxes, feet given a box) and the map
(contact points, which way the toes point) need the extent of geometry without
loading it into DART. Meshes are read here with numpy: binary and ASCII STL and
OBJ exactly; COLLADA (DAE) from its position arrays, placed by the scene's node
transforms (translate, rotate, scale, matrix) and its unit.
"""

from __future__ import annotations

import math
import re
import xml.etree.ElementTree as ET  # noqa: S405 (a user's own robot description, not untrusted input)
from pathlib import Path

import numpy as np


def rpy_matrix(rpy) -> np.ndarray:
    """Return the rotation of URDF roll-pitch-yaw angles (fixed axes x, y, z: R = Rz(y) Ry(p) Rx(r))."""
    r, p, y = rpy
    cr, sr, cp, sp, cy, sy = math.cos(r), math.sin(r), math.cos(p), math.sin(p), math.cos(y), math.sin(y)
    return np.array(
        [
            [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
            [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
            [-sp, cp * sr, cp * cr],
        ]
    )


def matrix_rpy(rot: np.ndarray) -> tuple[float, float, float]:
    """Return URDF roll-pitch-yaw angles of a rotation matrix (the inverse of rpy_matrix)."""
    pitch = math.atan2(-rot[2, 0], math.hypot(rot[0, 0], rot[1, 0]))
    if abs(math.cos(pitch)) < 1e-9:  # gimbal lock: put it all in yaw
        return 0.0, pitch, math.atan2(-rot[0, 1], rot[1, 1])
    return math.atan2(rot[2, 1], rot[2, 2]), pitch, math.atan2(rot[1, 0], rot[0, 0])


def floats(text: str | None, count: int, default: float = 0.0) -> np.ndarray:
    """Parse `count` whitespace-separated numbers (a missing attribute gives `default`s); ValueError otherwise."""
    if text is None or not text.strip():
        return np.full(count, default, dtype=float)
    values = np.array([float(v) for v in text.split()], dtype=float)
    if values.shape != (count,) or not np.all(np.isfinite(values)):
        raise ValueError(f"{text!r} is not {count} finite numbers")
    return values


def origin_pose(element) -> np.ndarray:
    """Return the 4x4 pose of an element's <origin> child (identity where it has none)."""
    pose = np.eye(4)
    origin = None if element is None else element.find("origin")
    if origin is not None:
        pose[:3, :3] = rpy_matrix(floats(origin.get("rpy"), 3))
        pose[:3, 3] = floats(origin.get("xyz"), 3)
    return pose


def set_origin(element, pose: np.ndarray) -> None:
    """Write a 4x4 pose as the element's <origin> (made where it has none)."""
    origin = element.find("origin")
    if origin is None:
        origin = ET.Element("origin")
        element.insert(0, origin)
    origin.set("xyz", " ".join(f"{v:.9g}" for v in pose[:3, 3]))
    origin.set("rpy", " ".join(f"{v:.9g}" for v in matrix_rpy(pose[:3, :3])))


def box_corners(lower, upper) -> np.ndarray:
    """Return the 8 corners of an axis-aligned box, (8, 3)."""
    lo, hi = np.asarray(lower, float), np.asarray(upper, float)
    return np.array([[(lo, hi)[i >> k & 1][k] for k in range(3)] for i in range(8)])


def read_mesh_vertices(path: Path) -> np.ndarray:
    """Return a mesh file's vertices, (N, 3) in its own units (DAE: in metres, its <unit> applied).

    Raises:
        ValueError: an unknown format or a file with no vertices.
    """
    suffix = path.suffix.lower()
    data = path.read_bytes()
    if suffix == ".stl":
        verts = _stl_vertices(data)
    elif suffix == ".obj":
        rows = [line.split()[1:4] for line in data.decode(errors="replace").splitlines() if line.startswith("v ")]
        verts = np.array(rows, dtype=float).reshape(-1, 3)
    elif suffix == ".dae":
        verts = _dae_vertices(data)
    else:
        raise ValueError(f"mesh format {suffix or path.name!r} cannot be read (STL, OBJ and DAE can)")
    if len(verts) == 0:
        raise ValueError("the mesh has no vertices")
    return verts


def _stl_vertices(data: bytes) -> np.ndarray:
    if len(data) >= 84:
        count = int.from_bytes(data[80:84], "little")
        if 84 + 50 * count == len(data):  # binary: 50 bytes per triangle
            record = np.dtype([("n", "<f4", 3), ("v", "<f4", (3, 3)), ("attr", "<u2")])
            return np.frombuffer(data, record, count, 84)["v"].reshape(-1, 3).astype(float)
    text = data.decode(errors="replace")
    rows = re.findall(r"vertex\s+(\S+)\s+(\S+)\s+(\S+)", text)
    return np.array(rows, dtype=float).reshape(-1, 3)


def _dae_vertices(data: bytes) -> np.ndarray:
    """Return a COLLADA file's vertices in metres: each geometry placed by the scene nodes that instance it."""
    root = ET.fromstring(data)  # noqa: S314 (a mesh of the user's own description)
    ns = root.tag[: root.tag.index("}") + 1] if root.tag.startswith("{") else ""
    unit = root.find(f"{ns}asset/{ns}unit")
    scale = float(unit.get("meter", "1")) if unit is not None else 1.0
    geometries = {}
    for geometry in root.iter(f"{ns}geometry"):
        out = []
        for mesh in geometry.iter(f"{ns}mesh"):
            for inp in mesh.iterfind(f"{ns}vertices/{ns}input"):
                if inp.get("semantic") == "POSITION":
                    src = mesh.find(f"{ns}source[@id='{inp.get('source', '').lstrip('#')}']")
                    arr = None if src is None else src.find(f"{ns}float_array")
                    if arr is not None and arr.text:
                        out.append(np.array(arr.text.split(), dtype=float).reshape(-1, 3))
        if out:
            geometries[geometry.get("id")] = np.concatenate(out)
    placed = []

    def walk(node, pose):
        for el in node:
            tag = el.tag[len(ns) :]
            vals = np.array(el.text.split(), dtype=float) if el.text and tag != "node" else None
            step = np.eye(4)
            if tag == "translate":
                step[:3, 3] = vals
            elif tag == "scale":
                step[:3, :3] = np.diag(vals)
            elif tag == "rotate":
                axis, angle = vals[:3] / np.linalg.norm(vals[:3]), math.radians(vals[3])
                k = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
                step[:3, :3] = np.eye(3) + math.sin(angle) * k + (1 - math.cos(angle)) * k @ k
            elif tag == "matrix":
                step = vals.reshape(4, 4)
            pose = pose @ step
        for el in node:
            if el.tag == f"{ns}instance_geometry" and el.get("url", "").lstrip("#") in geometries:
                v = geometries[el.get("url").lstrip("#")]
                placed.append(v @ pose[:3, :3].T + pose[:3, 3])
            elif el.tag == f"{ns}node":
                walk(el, pose)

    for scene in root.iter(f"{ns}visual_scene"):
        walk(scene, np.eye(4))
    if not placed:  # no scene: the geometries as they are
        placed = list(geometries.values())
    return scale * np.concatenate(placed) if placed else np.zeros((0, 3))


def geometry_points(geometry, mesh_path=None) -> np.ndarray:
    """Return points that bound a <geometry> in its element's frame (before the element's <origin>).

    Box: its 8 corners. Sphere: the 6 points of its axes' ends. Cylinder (along z)
    and capsule: the corners of their bounding box. Mesh: the corners of the
    bounding box of its vertices, its scale applied; `mesh_path(filename)` returns
    the file to read.

    Raises:
        ValueError: a shape with bad dimensions, an unknown shape, an unreadable mesh.
    """
    shape = next(iter(geometry), None)
    if shape is None:
        raise ValueError("<geometry> holds no shape")
    if shape.tag == "box":
        half = floats(shape.get("size"), 3) / 2
        return box_corners(-half, half)
    if shape.tag == "sphere":
        r = float(shape.get("radius", "nan"))
        return np.vstack([np.eye(3) * r, -np.eye(3) * r])
    if shape.tag in ("cylinder", "capsule"):
        r, length = float(shape.get("radius", "nan")), float(shape.get("length", "nan"))
        half_z = length / 2 + (r if shape.tag == "capsule" else 0.0)
        return box_corners((-r, -r, -half_z), (r, r, half_z))
    if shape.tag == "mesh":
        verts = read_mesh_vertices(Path(mesh_path(shape.get("filename", ""))))
        verts = verts * floats(shape.get("scale"), 3, 1.0)
        return box_corners(verts.min(axis=0), verts.max(axis=0))
    raise ValueError(f"unknown shape <{shape.tag}>")


def element_points(element, mesh_path=None) -> np.ndarray:
    """Return the bounding points of a <visual> or <collision> element in its link's frame, (K, 3)."""
    pts = geometry_points(element.find("geometry"), mesh_path)
    pose = origin_pose(element)
    return pts @ pose[:3, :3].T + pose[:3, 3]
