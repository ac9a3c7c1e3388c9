"""Obstacle shapes in world coordinates, each with its coal geometry and placement.

Every obstacle lives in 3-D world coordinates. A planar robot lives in the plane ``z = 0``; its
obstacles are 3-D shapes cut by that plane (:func:`box_2d` builds the usual extruded box).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import coal
import numpy as np
from numpy.typing import ArrayLike, NDArray

from catenary_pin.errors import InvalidArgumentError
from catenary_pin.validate import as_array, as_rotation, frozen, positive

_ROTATION_TOL = 1e-9

#: Largest accepted coordinate or size of an obstacle (m). Beyond it a float cannot resolve a
#: robot's millimetres, and coal's distances come out as NaN or garbage (a box at 1e308 once
#: made every configuration "collide" with a NaN clearance).
COORD_BOUND = 1e6


def _bounded(value, name: str):
    """``value`` (a float or an array), refused when any entry exceeds :data:`COORD_BOUND`."""
    if float(np.max(np.abs(value))) > COORD_BOUND:
        raise InvalidArgumentError(name, f"values beyond {COORD_BOUND:g} m: an obstacle that far "
                                   "or that large leaves no float precision at a robot's scale")
    return value


def _transform(rotation: NDArray[np.float64], translation: NDArray[np.float64]) -> coal.Transform3s:
    return coal.Transform3s(np.ascontiguousarray(rotation), np.ascontiguousarray(translation))



class _ObstacleBase:
    """Shared behaviour: value equality through :meth:`to_dict`, coal geometry accessors."""

    _geometry: coal.CollisionGeometry
    _transform: coal.Transform3s

    def to_dict(self) -> dict[str, Any]:  # pragma: no cover - overridden
        raise NotImplementedError

    def support(self, direction: ArrayLike) -> float:  # pragma: no cover - overridden
        r"""The support function :math:`h(u) = \max_{x \in \mathcal O} u^\top x`."""
        raise NotImplementedError

    @property
    def geometry(self) -> coal.CollisionGeometry:
        """The coal shape, in its local frame (built once, at construction)."""
        return self._geometry

    @property
    def transform(self) -> coal.Transform3s:
        """The coal placement of :attr:`geometry` in the world frame."""
        return self._transform

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, _ObstacleBase):
            return NotImplemented
        return self.to_dict() == other.to_dict()

    def __hash__(self) -> int:
        return hash(repr(self.to_dict()))


@dataclass(frozen=True, eq=False)
class Box(_ObstacleBase):
    r"""The box :math:`\{c + R u : |u_j| \le h_j\}` (``half_extents`` = :math:`h`)."""

    center: NDArray[np.float64]
    half_extents: NDArray[np.float64]
    rotation: NDArray[np.float64] = field(default_factory=lambda: np.eye(3))
    _geometry: Any = field(init=False, repr=False, compare=False)
    _transform: Any = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        center = _bounded(as_array(self.center, "center", (3,)), "center")
        half = _bounded(as_array(self.half_extents, "half_extents", (3,)), "half_extents")
        if np.any(half <= 0):
            raise InvalidArgumentError("half_extents", f"must be > 0, got {half.tolist()}")
        R = as_rotation(self.rotation, "rotation", tol=_ROTATION_TOL, project=False)
        object.__setattr__(self, "center", frozen(center))
        object.__setattr__(self, "half_extents", frozen(half))
        object.__setattr__(self, "rotation", frozen(R))
        object.__setattr__(self, "_geometry", coal.Box(*(2.0 * half)))
        object.__setattr__(self, "_transform", _transform(R, center))

    def support(self, direction: ArrayLike) -> float:
        u = np.asarray(direction, dtype=float)
        return float(u @ self.center + np.abs(self.rotation.T @ u) @ self.half_extents)

    def to_dict(self) -> dict[str, Any]:
        return {
            "type": "box",
            "center": self.center.tolist(),
            "half_extents": self.half_extents.tolist(),
            "rotation": self.rotation.tolist(),
        }


@dataclass(frozen=True, eq=False)
class Sphere(_ObstacleBase):
    r"""The ball :math:`\{x : \|x - c\| \le \rho\}`."""

    center: NDArray[np.float64]
    radius: float
    _geometry: Any = field(init=False, repr=False, compare=False)
    _transform: Any = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        center = _bounded(as_array(self.center, "center", (3,)), "center")
        radius = _bounded(positive(self.radius, "radius"), "radius")
        object.__setattr__(self, "center", frozen(center))
        object.__setattr__(self, "radius", radius)
        object.__setattr__(self, "_geometry", coal.Sphere(radius))
        object.__setattr__(self, "_transform", _transform(np.eye(3), center))

    @property
    def rotation(self) -> NDArray[np.float64]:
        return np.eye(3)

    def support(self, direction: ArrayLike) -> float:
        u = np.asarray(direction, dtype=float)
        return float(u @ self.center + self.radius * np.linalg.norm(u))

    def to_dict(self) -> dict[str, Any]:
        return {
            "type": "sphere",
            "center": self.center.tolist(),
            "radius": self.radius,
            "rotation": np.eye(3).tolist(),
        }


@dataclass(frozen=True, eq=False)
class Capsule(_ObstacleBase):
    r"""Points within ``radius`` of the segment :math:`c \pm \ell R e_z` (``half_length`` = ℓ)."""

    center: NDArray[np.float64]
    radius: float
    half_length: float
    rotation: NDArray[np.float64] = field(default_factory=lambda: np.eye(3))
    _geometry: Any = field(init=False, repr=False, compare=False)
    _transform: Any = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        center = _bounded(as_array(self.center, "center", (3,)), "center")
        radius = _bounded(positive(self.radius, "radius"), "radius")
        half_length = _bounded(positive(self.half_length, "half_length"), "half_length")
        R = as_rotation(self.rotation, "rotation", tol=_ROTATION_TOL, project=False)
        object.__setattr__(self, "center", frozen(center))
        object.__setattr__(self, "radius", radius)
        object.__setattr__(self, "half_length", half_length)
        object.__setattr__(self, "rotation", frozen(R))
        # coal.Capsule(radius, lz) takes the FULL length of the axis segment.
        object.__setattr__(self, "_geometry", coal.Capsule(radius, 2.0 * half_length))
        object.__setattr__(self, "_transform", _transform(R, center))

    @property
    def axis(self) -> NDArray[np.float64]:
        return self.rotation[:, 2].copy()

    def support(self, direction: ArrayLike) -> float:
        u = np.asarray(direction, dtype=float)
        return float(
            u @ self.center
            + self.half_length * abs(u @ self.rotation[:, 2])
            + self.radius * np.linalg.norm(u)
        )

    def to_dict(self) -> dict[str, Any]:
        return {
            "type": "capsule",
            "center": self.center.tolist(),
            "radius": self.radius,
            "half_length": self.half_length,
            "rotation": self.rotation.tolist(),
        }


@dataclass(frozen=True, eq=False)
class ConvexMesh(_ObstacleBase):
    """The convex hull of ``vertices`` (``(k, 3)``, world frame, at least 4 affinely independent).

    The hull is computed by scipy (Qhull) first: it rejects flat or degenerate point sets, on which
    ``coal.Convex.convexHull`` 3.0.3 crashes the interpreter (segmentation fault), and only the hull
    vertices are handed to coal.
    """

    vertices: NDArray[np.float64]
    _geometry: Any = field(init=False, repr=False, compare=False)
    _transform: Any = field(init=False, repr=False, compare=False)
    _hull_vertices: Any = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        V = _bounded(as_array(self.vertices, "vertices", (None, 3)), "vertices")
        if V.shape[0] < 4:
            raise InvalidArgumentError("vertices", f"needs at least 4 points, got {V.shape[0]}")
        scale = float(np.max(np.ptp(V, axis=0)))
        from scipy.spatial import ConvexHull, QhullError  # scipy: only for meshes

        try:
            hull = ConvexHull(V)
        except QhullError:
            raise InvalidArgumentError("vertices", "degenerate (flat) point set") from None
        if scale <= 0 or hull.volume <= 1e-9 * scale**3:
            raise InvalidArgumentError("vertices", "degenerate (flat) point set")
        hv = V[hull.vertices]
        pts = coal.StdVec_Vec3s()
        for p in hv:
            pts.append(np.ascontiguousarray(p))
        object.__setattr__(self, "vertices", frozen(V))
        object.__setattr__(self, "_hull_vertices", frozen(hv))
        object.__setattr__(self, "_geometry", coal.Convex.convexHull(pts, True, None))
        object.__setattr__(self, "_transform", coal.Transform3s())

    @property
    def center(self) -> NDArray[np.float64]:
        """Mean of the hull vertices (a point inside the obstacle, for labels and drawings)."""
        return self._hull_vertices.mean(axis=0)

    @property
    def hull_vertices(self) -> NDArray[np.float64]:
        return self._hull_vertices

    def support(self, direction: ArrayLike) -> float:
        return float(np.max(self._hull_vertices @ np.asarray(direction, dtype=float)))

    def to_dict(self) -> dict[str, Any]:
        return {"type": "mesh", "vertices": self.vertices.tolist()}


Obstacle = Box | Sphere | Capsule | ConvexMesh


def obstacle_from_dict(data: dict[str, Any]) -> Obstacle:
    """Inverse of ``to_dict()`` for the four obstacle types."""
    if not isinstance(data, dict) or "type" not in data:
        raise InvalidArgumentError("data", "expected a dict with a 'type' key")
    kind = data["type"]
    try:
        if kind == "box":
            return Box(data["center"], data["half_extents"], data.get("rotation", np.eye(3)))
        if kind == "sphere":
            return Sphere(data["center"], data["radius"])
        if kind == "capsule":
            return Capsule(
                data["center"], data["radius"], data["half_length"], data.get("rotation", np.eye(3))
            )
        if kind == "mesh":
            return ConvexMesh(data["vertices"])
    except KeyError as exc:
        raise InvalidArgumentError("data", f"missing key {exc} for type {kind!r}") from None
    raise InvalidArgumentError("data", f"unknown obstacle type {kind!r}")


def box_2d(
    center_xy: ArrayLike,
    half_extents_xy: ArrayLike,
    angle: float = 0.0,
    thickness: float = 1.0,
) -> Box:
    """A box for planar robots: rectangle in ``z = 0`` rotated by ``angle`` (rad) about ``z``.

    The box spans ``z`` in ``[-thickness/2, thickness/2]``; since it is symmetric about ``z = 0``
    and only rotated about ``z``, its 3-D distance to a link in the plane equals the 2-D distance to
    the rectangle, so its witness normals lie in the plane.
    """
    c = as_array(center_xy, "center_xy", (2,))
    h = as_array(half_extents_xy, "half_extents_xy", (2,))
    if np.any(h <= 0):
        raise InvalidArgumentError("half_extents_xy", f"must be > 0, got {h.tolist()}")
    try:
        a = float(angle)
    except (TypeError, ValueError, OverflowError):
        raise InvalidArgumentError("angle", f"expected a number, got {angle!r}") from None
    if not math.isfinite(a):
        raise InvalidArgumentError("angle", "must be finite")
    t = positive(thickness, "thickness")
    ca, sa = math.cos(a), math.sin(a)
    R = np.array([[ca, -sa, 0.0], [sa, ca, 0.0], [0.0, 0.0, 1.0]])
    return Box([c[0], c[1], 0.0], [h[0], h[1], 0.5 * t], R)


