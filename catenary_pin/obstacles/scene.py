"""Scenes as JSON files: obstacles with poses, meshes by path, an optional pose path.

A scene file is one JSON object::

    {
      "name": "shelf",                       # optional
      "units": "m",                          # optional, informational
      "robot": "iiwa14",                     # optional: the robot it was made for
      "link_radius": 0.07,                   # optional: capsule radius, or one per segment
      "obstacles": [
        {"name": "table", "type": "box", "center": [0.7, 0, -0.02],
         "half_extents": [0.4, 0.6, 0.02], "rpy": [0, 0, 0]},
        {"type": "sphere", "center": [0.5, 0.3, 0.6], "radius": 0.08},
        {"type": "capsule", "center": [...], "radius": 0.05, "half_length": 0.2,
         "rotation": [[1, 0, 0], [0, 1, 0], [0, 0, 1]]},
        {"type": "mesh", "file": "bin.obj", "scale": 0.5, "center": [...], "rpy": [...]},
        {"type": "mesh", "vertices": [[x, y, z], ...]}
      ],
      "path": [{"position": [x, y, z], "rpy": [r, p, y]}, {"position": [x, y, z]}, ...]
    }

Poses: ``center`` (``position`` is accepted too) and at most one of ``rotation`` (3x3),
``rpy`` (roll, pitch, yaw in rad, URDF's convention ``Rz(yaw) Ry(pitch) Rx(roll)``) or
``quaternion`` (``[x, y, z, w]``); no orientation is the identity. A capsule's axis is its local
z axis. A ``mesh`` is a convex obstacle: the convex hull of its vertices, given in the file
(world frame) or read from ``file`` (any format coal's mesh loader reads: .obj, .stl, .dae...;
relative paths are relative to the scene file), scaled, rotated and then translated by its
pose. A path entry without an orientation is a position-only target.

:func:`load_scene` reads a file or a bundled scene by name (``workcell``, ``shelf``:
:mod:`catenary_pin.obstacles.files`), :func:`scene_from_dict` a parsed document,
:meth:`Scene.to_dict` / :func:`save_scene` write one (meshes as world-frame vertices, so the
file stands alone), and :func:`load_path` reads a pose path (a list of entries, or an object with
``"path"``). Every error is an :class:`~catenary_pin.InvalidArgumentError` naming the field, e.g.
``obstacles[2].half_extents``.
"""

from __future__ import annotations

import json
import math
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from catenary_pin.errors import InvalidArgumentError
from catenary_pin.obstacles.files import read_json, resolve_file
from catenary_pin.obstacles.shapes import Box, Capsule, ConvexMesh, Obstacle, Sphere
from catenary_pin.validate import as_array, as_rotation

__all__ = ["Pose", "Scene", "dumps", "load_path", "load_scene", "path_from_list",
           "rpy_matrix", "save_scene", "scene_from_dict"]

_TYPES = ("box", "sphere", "capsule", "mesh")
_KEYS = {
    "box": {"half_extents"},
    "sphere": {"radius"},
    "capsule": {"radius", "half_length"},
    "mesh": set(),
}
_POSE_KEYS = {"center", "position", "rotation", "rpy", "quaternion"}
_COMMON = {"type", "name", "color"}


@dataclass(frozen=True)
class Pose:
    """A path target: ``position`` and an optional ``rotation`` (None: position only)."""

    position: np.ndarray
    rotation: np.ndarray | None = None

    def to_dict(self) -> dict[str, Any]:
        out: dict[str, Any] = {"position": self.position.tolist()}
        if self.rotation is not None:
            out["rotation"] = self.rotation.tolist()
        return out


@dataclass
class Scene:
    """Obstacles (with names), and what the file says about the run it was made for."""

    obstacles: list[Obstacle]
    names: list[str] = field(default_factory=list)
    name: str = ""
    robot: str | None = None
    link_radius: float | list[float] | None = None
    path: list[Pose] = field(default_factory=list)
    source: Path | None = None

    def __post_init__(self) -> None:
        if not self.names:
            self.names = [f"{_kind(o)} {k}" for k, o in enumerate(self.obstacles)]
        if len(self.names) != len(self.obstacles):
            raise InvalidArgumentError("names", f"{len(self.names)} names for "
                                       f"{len(self.obstacles)} obstacles")

    def label(self, k: int) -> str:
        """``obstacle k 'name' (type)`` for messages."""
        return f"obstacle {k} {self.names[k]!r} ({_kind(self.obstacles[k])})"

    def to_dict(self) -> dict[str, Any]:
        doc: dict[str, Any] = {"name": self.name, "units": "m"}
        if self.robot is not None:
            doc["robot"] = self.robot
        if self.link_radius is not None:
            doc["link_radius"] = self.link_radius
        obs = []
        for n, o in zip(self.names, self.obstacles, strict=True):
            d = o.to_dict()
            d.pop("rotation", None) if d["type"] == "sphere" else None
            obs.append({"name": n, **d})
        doc["obstacles"] = obs
        if self.path:
            doc["path"] = [p.to_dict() for p in self.path]
        return doc


def _kind(o: Obstacle) -> str:
    return {Box: "box", Sphere: "sphere", Capsule: "capsule", ConvexMesh: "mesh"}[type(o)]


# --- orientations ---------------------------------------------------------------------------------
def rpy_matrix(roll: float, pitch: float, yaw: float) -> np.ndarray:
    """``Rz(yaw) Ry(pitch) Rx(roll)`` (URDF's fixed-axis roll-pitch-yaw)."""
    cr, sr, cp, sp, cy, sy = (math.cos(roll), math.sin(roll), math.cos(pitch), math.sin(pitch),
                              math.cos(yaw), math.sin(yaw))
    return np.array([[cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
                     [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
                     [-sp, cp * sr, cp * cr]])


def _quaternion_matrix(q: np.ndarray, where: str) -> np.ndarray:
    n = float(np.linalg.norm(q))
    if not abs(n - 1.0) < 1e-6:
        raise InvalidArgumentError(where, f"quaternion [x, y, z, w] must have norm 1, got {n:.6g}")
    x, y, z, w = q / n
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                     [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                     [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])


def _orientation(d: dict, where: str) -> np.ndarray:
    given = [k for k in ("rotation", "rpy", "quaternion") if k in d]
    if len(given) > 1:
        raise InvalidArgumentError(f"{where}.{given[1]}", f"give one of rotation, rpy or "
                                   f"quaternion, not {' and '.join(given)}")
    if not given:
        return np.eye(3)
    k = given[0]
    if k == "rotation":
        R = _arr(d[k], f"{where}.rotation", (3, 3))
        P = as_rotation(R, f"{where}.rotation")  # checked to 1e-6, projected onto SO(3)
        # A matrix already orthonormal to rounding is kept as written: files round-trip exactly.
        return R if np.abs(R.T @ R - np.eye(3)).max() < 1e-12 else P
    if k == "rpy":
        return rpy_matrix(*_arr(d[k], f"{where}.rpy", (3,)))
    return _quaternion_matrix(_arr(d[k], f"{where}.quaternion", (4,)), f"{where}.quaternion")


def _arr(value, where: str, shape) -> np.ndarray:
    if isinstance(value, (str, bytes, bool)) or value is None:
        raise InvalidArgumentError(where, f"expected numbers, got {value!r}")
    return as_array(value, where, shape)


def _number(value, where: str, positive: bool = True) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise InvalidArgumentError(where, f"expected a number, got {value!r}")
    v = float(value)
    if not math.isfinite(v) or (positive and v <= 0):
        raise InvalidArgumentError(where, f"must be a {'positive ' if positive else ''}finite "
                                   f"number, got {value!r}")
    return v


def _center(d: dict, where: str, required: bool = True) -> np.ndarray:
    if "center" in d and "position" in d:
        raise InvalidArgumentError(f"{where}.position", "give center or position, not both")
    key = "center" if "center" in d else "position"
    if key not in d:
        if required:
            raise InvalidArgumentError(f"{where}.center", "missing (the obstacle's position)")
        return np.zeros(3)
    return _arr(d[key], f"{where}.{key}", (3,))


# --- obstacles ----------------------------------------------------------------------------------
def _mesh_vertices(d: dict, where: str, base_dir: Path | None) -> np.ndarray:
    if ("file" in d) == ("vertices" in d):
        raise InvalidArgumentError(f"{where}.file", "a mesh needs exactly one of 'file' or "
                                   "'vertices'")
    if "vertices" in d:
        V = _arr(d["vertices"], f"{where}.vertices", (None, 3))
        if any(k in d for k in _POSE_KEYS | {"scale"}):
            # Vertices in the file are world coordinates unless a pose is given.
            V = _place(V, d, where)
        return V
    if not isinstance(d["file"], str) or not d["file"]:
        raise InvalidArgumentError(f"{where}.file", f"expected a file name, got {d['file']!r}")
    path = Path(d["file"]).expanduser()
    if not path.is_absolute() and base_dir is not None:
        path = base_dir / path
    if not path.is_file():
        raise InvalidArgumentError(f"{where}.file", f"mesh file {path} does not exist")
    import coal

    try:
        bvh = coal.MeshLoader().load(str(path), np.ones(3))
        V = np.array(bvh.vertices(), dtype=float).reshape(-1, 3)
    except (ValueError, RuntimeError) as e:
        first = str(e).strip().splitlines()[-1] if str(e).strip() else type(e).__name__
        raise InvalidArgumentError(f"{where}.file", f"coal cannot read {path}: {first}") from None
    if len(V) == 0:
        raise InvalidArgumentError(f"{where}.file", f"{path} has no vertices")
    return _place(V, d, where)


def _place(V: np.ndarray, d: dict, where: str) -> np.ndarray:
    scale = d.get("scale", 1.0)
    if isinstance(scale, (int, float)) and not isinstance(scale, bool):
        s = np.full(3, _number(scale, f"{where}.scale"))
    else:
        s = _arr(scale, f"{where}.scale", (3,))
        if np.any(s <= 0):
            raise InvalidArgumentError(f"{where}.scale", f"must be positive, got {s.tolist()}")
    R = _orientation(d, where)
    return (V * s) @ R.T + _center(d, where, required=False)


def obstacle_from_spec(d: Any, where: str = "obstacle", base_dir: Path | None = None
                       ) -> tuple[Obstacle, str]:
    """One obstacle entry of a scene file, and its name."""
    if not isinstance(d, dict):
        raise InvalidArgumentError(where, f"expected an object, got {type(d).__name__}")
    kind = d.get("type")
    if kind not in _TYPES:
        raise InvalidArgumentError(f"{where}.type", f"expected one of {', '.join(_TYPES)}, got "
                                   f"{kind!r}")
    allowed = _COMMON | _POSE_KEYS | _KEYS[kind] | ({"file", "vertices", "scale"} if kind == "mesh"
                                                    else set())
    unknown = sorted(set(d) - allowed)
    if unknown:
        raise InvalidArgumentError(f"{where}.{unknown[0]}", f"unknown field for a {kind}; "
                                   f"fields: {', '.join(sorted(allowed))}")
    for k in sorted(_KEYS[kind]):
        if k not in d:
            raise InvalidArgumentError(f"{where}.{k}", f"missing (a {kind} needs "
                                       f"{', '.join(sorted(_KEYS[kind]))})")
    name = d.get("name", "")
    if not isinstance(name, str):
        raise InvalidArgumentError(f"{where}.name", f"expected a string, got {name!r}")
    try:
        if kind == "box":
            o: Obstacle = Box(_center(d, where), _arr(d["half_extents"], f"{where}.half_extents",
                                                      (3,)), _orientation(d, where))
        elif kind == "sphere":
            if any(k in d for k in ("rotation", "rpy", "quaternion")):
                _orientation(d, where)  # checked, though a sphere has no orientation
            o = Sphere(_center(d, where), _number(d["radius"], f"{where}.radius"))
        elif kind == "capsule":
            o = Capsule(_center(d, where), _number(d["radius"], f"{where}.radius"),
                        _number(d["half_length"], f"{where}.half_length"), _orientation(d, where))
        else:
            o = ConvexMesh(_mesh_vertices(d, where, base_dir))
    except InvalidArgumentError as e:
        if e.argument.startswith(where):
            raise
        raise InvalidArgumentError(f"{where}.{e.argument}", e.problem) from None
    return o, name


# --- paths --------------------------------------------------------------------------------------
def path_from_list(entries: Any, where: str = "path") -> list[Pose]:
    """Pose entries (``position`` and optionally ``rotation`` / ``rpy`` / ``quaternion``)."""
    if not isinstance(entries, list):
        raise InvalidArgumentError(where, f"expected a list of poses, got {type(entries).__name__}")
    out = []
    for i, e in enumerate(entries):
        w = f"{where}[{i}]"
        if not isinstance(e, dict):
            raise InvalidArgumentError(w, f"expected an object with 'position', got {e!r}")
        unknown = sorted(set(e) - {"position", "rotation", "rpy", "quaternion", "name"})
        if unknown:
            raise InvalidArgumentError(f"{w}.{unknown[0]}", "unknown field; fields: position, "
                                       "rotation, rpy, quaternion, name")
        if "position" not in e:
            raise InvalidArgumentError(f"{w}.position", "missing")
        p = _arr(e["position"], f"{w}.position", (3,))
        has_rot = any(k in e for k in ("rotation", "rpy", "quaternion"))
        out.append(Pose(p, _orientation(e, w) if has_rot else None))
    return out


def load_path(path: str | os.PathLike) -> list[Pose]:
    """A pose path file (or a bundled one by name): a JSON list of pose entries, or an object
    with a ``"path"`` list."""
    path = resolve_file(path, "path")
    doc = read_json(path, "path")
    if isinstance(doc, dict):
        if "path" not in doc:
            raise InvalidArgumentError("path", f"{path}: expected a list of poses or an object "
                                       "with 'path'")
        doc = doc["path"]
    poses = path_from_list(doc)
    if not poses:
        raise InvalidArgumentError("path", f"{path} holds no pose")
    return poses


# --- scenes -------------------------------------------------------------------------------------
def scene_from_dict(doc: Any, base_dir: str | os.PathLike | None = None) -> Scene:
    """A :class:`Scene` from a parsed document (``base_dir``: where mesh files are looked up)."""
    if not isinstance(doc, dict):
        raise InvalidArgumentError("scene", f"expected a JSON object, got {type(doc).__name__}")
    unknown = sorted(set(doc) - {"name", "units", "robot", "link_radius", "obstacles", "path",
                                 "format", "version", "description"})
    if unknown:
        raise InvalidArgumentError(unknown[0], "unknown scene field; fields: name, units, robot, "
                                   "link_radius, obstacles, path, description")
    if doc.get("units", "m") != "m":
        raise InvalidArgumentError("units", f"only metres ('m') are supported, got "
                                   f"{doc['units']!r}")
    if "obstacles" not in doc:
        raise InvalidArgumentError("obstacles", "missing (a list of shapes)")
    if not isinstance(doc["obstacles"], list):
        raise InvalidArgumentError("obstacles", f"expected a list, got "
                                   f"{type(doc['obstacles']).__name__}")
    base = Path(base_dir) if base_dir is not None else None
    obstacles, names = [], []
    for k, d in enumerate(doc["obstacles"]):
        o, n = obstacle_from_spec(d, f"obstacles[{k}]", base)
        obstacles.append(o)
        names.append(n or f"{_kind(o)} {k}")
    radius = doc.get("link_radius")
    if radius is not None:
        if isinstance(radius, list):
            if not radius:
                raise InvalidArgumentError("link_radius", "an empty list: give one radius, or "
                                           "one per segment")
            radius = [_number(r, f"link_radius[{i}]", positive=False) for i, r in
                      enumerate(radius)]
            if any(r < 0 for r in radius):
                raise InvalidArgumentError("link_radius", "radii must be >= 0")
        else:
            radius = _number(radius, "link_radius", positive=False)
            if radius < 0:
                raise InvalidArgumentError("link_radius", f"must be >= 0, got {radius}")
    robot = doc.get("robot")
    if robot is not None and not isinstance(robot, str):
        raise InvalidArgumentError("robot", f"expected a robot name, got {robot!r}")
    name = doc.get("name", "")
    if not isinstance(name, str):
        raise InvalidArgumentError("name", f"expected a string, got {name!r}")
    path = path_from_list(doc["path"]) if "path" in doc else []
    return Scene(obstacles, names, name, robot, radius, path)


def load_scene(path: str | os.PathLike) -> Scene:
    """Read a scene file, or a bundled scene by name (see the module docstring)."""
    p = resolve_file(path, "scene")
    scene = scene_from_dict(read_json(p, "scene"), base_dir=p.parent)
    scene.source = p
    if not scene.name:
        scene.name = p.stem
    return scene


def save_scene(scene: Scene, path: str | os.PathLike) -> Path:
    """Write ``scene`` as JSON (meshes as world-frame vertices: the file needs no other file)."""
    p = Path(path)
    p.write_text(dumps(scene.to_dict()), encoding="utf-8")
    return p


def dumps(doc: dict[str, Any]) -> str:
    """A scene document as JSON text, one obstacle (and one pose) per line."""
    lines = ["{"]
    items = list(doc.items())
    for n, (k, v) in enumerate(items):
        end = "," if n < len(items) - 1 else ""
        if isinstance(v, list) and v and all(isinstance(x, dict) for x in v):
            rows = [" " + json.dumps(x, allow_nan=False) for x in v]
            lines.append(f" {json.dumps(k)}: [")
            lines += [f" {r}," for r in rows[:-1]] + [f" {rows[-1]}"]
            lines.append(f" ]{end}")
        else:
            lines.append(f" {json.dumps(k)}: {json.dumps(v, allow_nan=False)}{end}")
    return "\n".join(lines + ["}"]) + "\n"
