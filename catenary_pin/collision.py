r"""Obstacles and the local convex collision constraints of Section 3 of the paper.

Pure geometry on top of `coal <https://github.com/coal-library/coal>`_ (the renamed hpp-fcl); no
convex-programming code lives here. The functions return numbers in fixed-shape arrays that a
cvxpy problem with a fixed number of ``Parameter`` slots can consume.

Conventions
-----------
* Every obstacle lives in 3-D world coordinates. A planar robot lives in the plane ``z = 0``; its
  obstacles are 3-D shapes cut by that plane (:func:`box_2d` builds the usual extruded box). Node
  arrays may be ``(m, 2)`` (planar) or ``(m, 3)``; 2-D points are embedded as ``(x, y, 0)``.
* A link is the capsule of radius ``link_radius`` around the segment between consecutive nodes.
  All distances are coal's *signed* capsule-obstacle distances (negative = penetration).
* A :class:`HalfSpace` is the set :math:`\{x : n^\top x \le o\}` with :math:`\|n\| = 1`.

coal's ``DistanceResult`` (checked on coal 3.0.3, see ``tests/test_collision.py``): with
``coal.distance(g1, T1, g2, T2, request, result)`` the nearest points ``getNearestPoint1/2()`` are
in the *world* frame, ``getNearestPoint1`` lies on the surface of ``g1`` (for a capsule: on the
swept-sphere surface, not on the centre segment), and ``result.normal`` is the unit vector pointing
from ``g1`` towards ``g2``, such that ``p2 - p1 = d * normal`` both when separated (``d > 0``) and
when penetrating (``d < 0``). :func:`link_distance` passes the link as ``g1`` and returns
``-result.normal`` (from the obstacle towards the link).

Local constraints (Section 3.2)
-------------------------------
Let the current, collision-free configuration be :math:`p'_0, \dots, p'_{m-1}` and :math:`d_{ik}`
the distance between the capsule of link :math:`i` (segment :math:`p'_i p'_{i+1}`, radius
:math:`r`) and obstacle :math:`\mathcal O_k`.

*Balls*, constraints (33)-(34) and (39)-(40): if both endpoints move by less than :math:`d_{ik}`,
:math:`\|p_i - p'_i\| < d_{ik}` and :math:`\|p_{i+1} - p'_{i+1}\| < d_{ik}`, then every point
:math:`\lambda p_i + (1-\lambda) p_{i+1}` of the segment moves by at most
:math:`\lambda\|p_i - p'_i\| + (1-\lambda)\|p_{i+1} - p'_{i+1}\| < d_{ik}` (triangle
inequality). The centre segment was at distance :math:`d_{ik} + r` from the obstacle, so it stays at
distance :math:`> r` and the capsule stays clear.

*Planes*, constraints (45)-(48) and Figure 17: the closest obstacle :math:`\bar k_i` of link
:math:`i` is instead handled by a half-space that keeps the link on its side. With coal's witness
points :math:`w_L` (on the capsule), :math:`w_O` (on the obstacle) and the unit normal
:math:`n = (w_L - w_O)/d` from the obstacle towards the link, the hyperplane
:math:`\{x : n^\top x = n^\top w_O\}` supports the convex obstacle (every obstacle point has
:math:`n^\top x \le n^\top w_O`; first-order optimality of the closest-point pair) and the centre
segment lies in :math:`n^\top x \ge n^\top w_O + d + r`. The constraint imposed on both nodes of the
link is

.. math::  n^\top p_j \ge h_O(n) + r + \mu\, s, \qquad j \in \{i, i+1\},

written as :math:`(-n)^\top p_j \le -(h_O(n) + r + \mu s)`, where
:math:`h_O(n) = \max_{x\in\mathcal O} n^\top x` is the obstacle's support function (equal to
:math:`n^\top w_O`, but computed exactly from the shape so that the plane separates even if coal's
normal carries round-off), :math:`s \approx d_{ik}` the current clearance along :math:`n` and
:math:`\mu` the margin. By convexity the whole centre segment then satisfies the inequality, every
point of it is at distance :math:`\ge r + \mu s` from the half-space containing the obstacle,
and the capsule stays clear (with a small positive clearance, since the paper's inequalities are
strict and a solver's tolerance should not let the link touch).

Why this is Figure 17 in 2-D: the nearest-point pair of a segment and a convex polygon is attained
either (a) at a *vertex* of the polygon against an interior point of the link: then
:math:`w_L - w_O` is perpendicular to the link, the line through :math:`w_O` normal to :math:`n` is
the link's own line translated towards the obstacle by :math:`d_{ik}` (the paper's (47)-(48), our
:math:`r` shift turns the capsule distance back into the centre-line distance); or (b) on an
*edge* of the polygon (against a link endpoint, or a link parallel to that edge): then :math:`n` is
the edge's outward normal and the line is the edge's line, shifted by the link radius. The same
formula covers both cases, and it covers a vertex of the polygon against an endpoint of the link,
where the paper's "line parallel to the link" would not separate. In 3-D nothing changes: coal's
witness points and normal define the supporting plane of the obstacle at the closest point (a face,
edge or vertex of a box or mesh, the tangent plane of a sphere or capsule). For planar nodes the
constraint is the trace of that 3-D plane on ``z = 0``: the xy part of :math:`n`, left unnormalised
(it is a unit vector when the witness lies in the plane, e.g. for :func:`box_2d` obstacles; it is
short when the obstacle lies mostly above or below the plane, and the constraint is then loose).

Activation: only links whose distance to an obstacle is below ``activation_distance`` get
constraints, and only from those obstacles. An obstacle farther than that is safe as long as every
node moves by less than ``activation_distance`` in one step, which is the caller's job (a trust
region or the step size of the end-effector reference).
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from typing import Any

import coal
import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.spatial import ConvexHull, QhullError

from .errors import InvalidArgumentError

__all__ = [
    "INACTIVE_OFFSET",
    "INACTIVE_RADIUS",
    "Box",
    "Capsule",
    "ConvexMesh",
    "HalfSpace",
    "LocalConstraints",
    "Obstacle",
    "Sphere",
    "Witness",
    "box_2d",
    "halfplane",
    "halfspace_from_dict",
    "halfspace_violation",
    "link_distance",
    "local_constraints",
    "min_distance",
    "obstacle_from_dict",
]

#: Ball radius of a node that no obstacle constrains (finite so that solvers accept it).
INACTIVE_RADIUS = 1e6
#: Offset of an unused plane slot: the normal is zero, so the slot reads ``0 <= 1``.
INACTIVE_OFFSET = 1.0

_ROTATION_TOL = 1e-9
# coal 3.0.3 underestimates capsule-box distances by up to ~1.3e-10 (measured; exact to 1e-15 for
# spheres, capsules, meshes): a penetration smaller than this is read as contact, not collision.
_CONTACT_TOL = 1e-9


# ----------------------------------------------------------------------------------------------
# Validation helpers
# ----------------------------------------------------------------------------------------------


def _array(value: Any, argument: str, shape: tuple[int | None, ...]) -> NDArray[np.float64]:
    """``value`` as a finite float array of the given shape (``None`` = any length)."""
    try:
        arr = np.array(value, dtype=float)
    except (TypeError, ValueError, OverflowError) as exc:
        raise InvalidArgumentError(argument, f"not an array of numbers ({exc})") from None
    wrong = arr.ndim != len(shape) or any(
        s is not None and s != n for s, n in zip(shape, arr.shape, strict=True)
    )
    if wrong:
        want = "(" + ", ".join("k" if s is None else str(s) for s in shape) + ")"
        raise InvalidArgumentError(argument, f"expected shape {want}, got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise InvalidArgumentError(argument, "contains NaN or infinite values")
    return arr


def _positive(value: Any, argument: str, allow_zero: bool = False) -> float:
    if isinstance(value, bool):
        raise InvalidArgumentError(argument, "expected a number, got a bool")
    try:
        x = float(value)
    except (TypeError, ValueError, OverflowError):
        raise InvalidArgumentError(argument, f"expected a number, got {value!r}") from None
    if not math.isfinite(x):
        raise InvalidArgumentError(argument, f"must be finite, got {x}")
    if x < 0 or (x == 0 and not allow_zero):
        raise InvalidArgumentError(argument, f"must be {'>= 0' if allow_zero else '> 0'}, got {x}")
    return x


def _rotation(value: Any, argument: str = "rotation") -> NDArray[np.float64]:
    R = _array(value, argument, (3, 3))
    err = float(np.max(np.abs(R.T @ R - np.eye(3))))
    if err > _ROTATION_TOL:
        raise InvalidArgumentError(argument, f"not orthonormal (max |R^T R - I| = {err:.3g})")
    if np.linalg.det(R) < 0:
        raise InvalidArgumentError(argument, "determinant -1: a reflection, not a rotation")
    return R


def _frozen(arr: NDArray[np.float64]) -> NDArray[np.float64]:
    arr = np.array(arr, dtype=float)
    arr.flags.writeable = False
    return arr


def _points(value: Any, argument: str, minimum: int = 1) -> NDArray[np.float64]:
    """An ``(m, dim)`` array of at least ``minimum`` points, dim 2 or 3."""
    arr = _array(value, argument, (None, None))
    if arr.shape[1] not in (2, 3):
        raise InvalidArgumentError(argument, f"points must be 2-D or 3-D, got dim {arr.shape[1]}")
    if arr.shape[0] < minimum:
        what = "one point" if minimum == 1 else f"{minimum} points (a chain with a link)"
        raise InvalidArgumentError(argument, f"needs at least {what}, got {arr.shape[0]}")
    return arr


def _embed3(p: NDArray[np.float64]) -> NDArray[np.float64]:
    """Pad 2-D points with ``z = 0`` (works on a point or on an array of points)."""
    if p.shape[-1] == 3:
        return p
    return np.concatenate([p, np.zeros(p.shape[:-1] + (1,))], axis=-1)


def _transform(rotation: NDArray[np.float64], translation: NDArray[np.float64]) -> coal.Transform3s:
    return coal.Transform3s(np.ascontiguousarray(rotation), np.ascontiguousarray(translation))


# ----------------------------------------------------------------------------------------------
# Obstacles
# ----------------------------------------------------------------------------------------------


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
        center = _array(self.center, "center", (3,))
        half = _array(self.half_extents, "half_extents", (3,))
        if np.any(half <= 0):
            raise InvalidArgumentError("half_extents", f"must be > 0, got {half.tolist()}")
        R = _rotation(self.rotation)
        object.__setattr__(self, "center", _frozen(center))
        object.__setattr__(self, "half_extents", _frozen(half))
        object.__setattr__(self, "rotation", _frozen(R))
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
        center = _array(self.center, "center", (3,))
        radius = _positive(self.radius, "radius")
        object.__setattr__(self, "center", _frozen(center))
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
        center = _array(self.center, "center", (3,))
        radius = _positive(self.radius, "radius")
        half_length = _positive(self.half_length, "half_length")
        R = _rotation(self.rotation)
        object.__setattr__(self, "center", _frozen(center))
        object.__setattr__(self, "radius", radius)
        object.__setattr__(self, "half_length", half_length)
        object.__setattr__(self, "rotation", _frozen(R))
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
        V = _array(self.vertices, "vertices", (None, 3))
        if V.shape[0] < 4:
            raise InvalidArgumentError("vertices", f"needs at least 4 points, got {V.shape[0]}")
        scale = float(np.max(np.ptp(V, axis=0)))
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
        object.__setattr__(self, "vertices", _frozen(V))
        object.__setattr__(self, "_hull_vertices", _frozen(hv))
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
    c = _array(center_xy, "center_xy", (2,))
    h = _array(half_extents_xy, "half_extents_xy", (2,))
    if np.any(h <= 0):
        raise InvalidArgumentError("half_extents_xy", f"must be > 0, got {h.tolist()}")
    try:
        a = float(angle)
    except (TypeError, ValueError, OverflowError):
        raise InvalidArgumentError("angle", f"expected a number, got {angle!r}") from None
    if not math.isfinite(a):
        raise InvalidArgumentError("angle", "must be finite")
    t = _positive(thickness, "thickness")
    ca, sa = math.cos(a), math.sin(a)
    R = np.array([[ca, -sa, 0.0], [sa, ca, 0.0], [0.0, 0.0, 1.0]])
    return Box([c[0], c[1], 0.0], [h[0], h[1], 0.5 * t], R)


# ----------------------------------------------------------------------------------------------
# Half-spaces (convex admissible workspace, Section 3.1)
# ----------------------------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class HalfSpace:
    r"""The set :math:`\{x : n^\top x \le o\}`, with ``normal`` scaled to unit length.

    A 2-D normal describes a half-plane (the paper's (30)); applied to 3-D points it is the vertical
    half-space ``(n_x, n_y, 0)``. A 3-D normal applied to 2-D points reads them as ``(x, y, 0)``.
    """

    normal: NDArray[np.float64]
    offset: float

    def __post_init__(self) -> None:
        n = _array(self.normal, "normal", (None,))
        if n.shape[0] not in (2, 3):
            raise InvalidArgumentError("normal", f"must have 2 or 3 components, got {n.shape[0]}")
        if isinstance(self.offset, bool):
            raise InvalidArgumentError("offset", "expected a number, got a bool")
        try:
            o = float(self.offset)
        except (TypeError, ValueError, OverflowError):
            problem = f"expected a number, got {self.offset!r}"
            raise InvalidArgumentError("offset", problem) from None
        if not math.isfinite(o):
            raise InvalidArgumentError("offset", "must be finite")
        norm = float(np.linalg.norm(n))
        if norm < 1e-12:
            raise InvalidArgumentError("normal", "is (numerically) zero")
        object.__setattr__(self, "normal", _frozen(n / norm))
        object.__setattr__(self, "offset", o / norm)

    @property
    def dim(self) -> int:
        return int(self.normal.shape[0])

    def values(self, points: ArrayLike) -> NDArray[np.float64] | float:
        r""":math:`n^\top p - o` for one point ``(dim,)`` or many ``(k, dim)`` (<= 0 inside)."""
        p = np.asarray(points, dtype=float)
        single = p.ndim == 1
        p2 = _points(p[None, :] if single else p, "points")
        n = self.normal
        if p2.shape[1] != n.shape[0]:
            # Pad the shorter side with zeros: planar points sit at z = 0, half-planes are vertical.
            p2, n = _embed3(p2), _embed3(n)
        v = p2 @ n - self.offset
        return float(v[0]) if single else v

    def contains(self, points: ArrayLike, tol: float = 0.0) -> NDArray[np.bool_] | bool:
        r"""Whether :math:`n^\top p \le o + tol` (a bool, or a bool array for ``(k, dim)``)."""
        v = self.values(points)
        return bool(v <= tol) if isinstance(v, float) else v <= tol

    def to_dict(self) -> dict[str, Any]:
        return {"type": "halfspace", "normal": self.normal.tolist(), "offset": self.offset}

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, HalfSpace):
            return NotImplemented
        return self.to_dict() == other.to_dict()

    def __hash__(self) -> int:
        return hash(repr(self.to_dict()))


def halfplane(a: float, b: float, c: float) -> HalfSpace:
    r"""The paper's (30): :math:`\{(x, y) : a x + b y + c \le 0\}` as a normalised half-space."""
    return HalfSpace([a, b], -c)


def halfspace_from_dict(data: dict[str, Any]) -> HalfSpace:
    try:
        return HalfSpace(data["normal"], data["offset"])
    except (KeyError, TypeError):
        raise InvalidArgumentError("data", "expected {'normal': [...], 'offset': o}") from None


def halfspace_violation(nodes: ArrayLike, halfspaces: Iterable[HalfSpace]) -> float:
    r""":math:`\max_{i,j} (n_j^\top p_i - o_j)`: <= 0 when every node is in every half-space.

    Since the admissible region (30) is convex, nodes inside it keep the whole links inside
    (constraint (31)); ``-inf`` when there are no half-spaces.
    """
    P = _points(nodes, "nodes")
    worst = -math.inf
    for h in halfspaces:
        if not isinstance(h, HalfSpace):
            raise InvalidArgumentError("halfspaces", f"expected HalfSpace, got {type(h).__name__}")
        worst = max(worst, float(np.max(h.values(P))))
    return worst


# ----------------------------------------------------------------------------------------------
# Link-obstacle distance
# ----------------------------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class Witness:
    """Signed distance between a link capsule and an obstacle, with coal's witness pair.

    ``point_on_link`` is on the capsule *surface*; ``point_on_obstacle`` on the obstacle's surface;
    ``normal`` is the unit vector from the obstacle towards the link, so that
    ``point_on_link - point_on_obstacle = distance * normal`` (also when ``distance < 0``).
    All three are 3-D world coordinates, also for planar links.
    """

    distance: float
    point_on_link: NDArray[np.float64]
    point_on_obstacle: NDArray[np.float64]
    normal: NDArray[np.float64]


def _frame_z_to(u: NDArray[np.float64]) -> NDArray[np.float64]:
    """A rotation whose third column is the unit vector ``u`` (written out: numpy's general
    ``cross`` costs ~10x more on 3-vectors, and this runs for every link at every step)."""
    x, y, z = float(u[0]), float(u[1]), float(u[2])
    if abs(x) < 0.9:  # e1 = e_x x u
        e1 = (0.0, -z, y)
    else:  # e1 = e_y x u
        e1 = (z, 0.0, -x)
    n = math.sqrt(e1[0] ** 2 + e1[1] ** 2 + e1[2] ** 2)
    a, b, c = e1[0] / n, e1[1] / n, e1[2] / n
    # e2 = u x e1
    return np.array([[a, y * c - z * b, x],
                     [b, z * a - x * c, y],
                     [c, x * b - y * a, z]])


def _link_shape(
    a: NDArray[np.float64], b: NDArray[np.float64], radius: float
) -> tuple[coal.Capsule, coal.Transform3s]:
    """A coal capsule between 3-D points ``a`` and ``b``.

    ``coal.Capsule(0, L)`` is accepted and treated as the bare segment (swept-sphere radius 0;
    checked against analytic distances in the tests), so zero-radius links need no special case. A
    zero-length link is a capsule of half-length 0, i.e. a ball (or a point).
    """
    v = b - a
    length = float(np.linalg.norm(v))
    R = _frame_z_to(v / length) if length > 1e-15 else np.eye(3)
    return coal.Capsule(radius, length), _transform(R, 0.5 * (a + b))


def _coal_distance(
    g1: coal.CollisionGeometry, T1: coal.Transform3s, g2: coal.CollisionGeometry, T2: Any
) -> tuple[float, NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    request = coal.DistanceRequest()
    request.enable_signed_distance = True
    result = coal.DistanceResult()
    d = coal.distance(g1, T1, g2, T2, request, result)
    p1 = np.array(result.getNearestPoint1(), dtype=float)
    p2 = np.array(result.getNearestPoint2(), dtype=float)
    return float(d), p1, p2, np.array(result.normal, dtype=float)


def _check_obstacle(obstacle: Any, argument: str) -> None:
    if not isinstance(obstacle, _ObstacleBase):
        raise InvalidArgumentError(
            argument, f"expected Box, Sphere, Capsule or ConvexMesh, got {type(obstacle).__name__}"
        )


def link_distance(a: ArrayLike, b: ArrayLike, link_radius: float, obstacle: Obstacle) -> Witness:
    """Signed distance (coal) between the capsule of radius ``link_radius`` around ``a``-``b``
    and ``obstacle``.

    ``a`` and ``b`` are 3-D points, or 2-D points read as ``(x, y, 0)``. The link is a
    ``coal.Capsule`` centred at ``(a + b) / 2`` with its local ``z`` axis along ``b - a``; a
    zero radius is passed to coal as is (``coal.Capsule(0, L)`` is the bare segment, checked against
    analytic distances in the tests), which gives the paper's segment links.
    """
    pa = _array(a, "a", (None,))
    pb = _array(b, "b", (None,))
    if pa.shape[0] not in (2, 3):
        raise InvalidArgumentError("a", f"must be a 2-D or 3-D point, got shape {pa.shape}")
    if pa.shape != pb.shape:
        problem = f"a and b must both be 2-D or 3-D, got {pa.shape} and {pb.shape}"
        raise InvalidArgumentError("b", problem)
    r = _positive(link_radius, "link_radius", allow_zero=True)
    _check_obstacle(obstacle, "obstacle")
    return _link_distance(_embed3(pa), _embed3(pb), r, obstacle)


def _link_distance(
    a: NDArray[np.float64], b: NDArray[np.float64], r: float, obstacle: Obstacle
) -> Witness:
    shape, T = _link_shape(a, b, r)
    d, p_link, p_obs, n12 = _coal_distance(shape, T, obstacle.geometry, obstacle.transform)
    # coal's normal points from g1 (link) to g2 (obstacle): flip it.
    normal = -n12
    norm = float(np.linalg.norm(normal))
    if not np.isfinite(norm) or norm < 0.5:
        # Never observed; fall back on the witness pair so that the plane stays meaningful.
        diff = p_link - p_obs
        dn = float(np.linalg.norm(diff))
        normal = diff / dn if dn > 0 else np.array([0.0, 0.0, 1.0])
    else:
        normal = normal / norm
    return Witness(d, p_link, p_obs, normal)


def _link_radii(link_radius: float | ArrayLike, n_links: int) -> NDArray[np.float64]:
    try:
        arr = None if isinstance(link_radius, bool) else np.asarray(link_radius, dtype=float)
    except (TypeError, ValueError, OverflowError):
        arr = None
    if arr is None or arr.ndim > 1:
        raise InvalidArgumentError("link_radius", "expected a number or one number per link")
    if arr.ndim == 0:
        return np.full(n_links, _positive(float(arr), "link_radius", allow_zero=True))
    if arr.shape[0] != n_links:
        raise InvalidArgumentError("link_radius", f"expected {n_links} radii, got {arr.shape[0]}")
    for x in arr:
        _positive(x, "link_radius", allow_zero=True)
    return arr.copy()


def _obstacle_list(obstacles: Iterable[Obstacle]) -> list[Obstacle]:
    if isinstance(obstacles, _ObstacleBase):
        raise InvalidArgumentError("obstacles", "expected a list of obstacles, got one obstacle")
    try:
        out = list(obstacles)
    except TypeError:
        raise InvalidArgumentError(
            "obstacles", f"expected a list of obstacles, got {type(obstacles).__name__}"
        ) from None
    for obstacle in out:
        _check_obstacle(obstacle, "obstacles")
    return out


def min_distance(
    nodes: ArrayLike, link_radius: float | ArrayLike, obstacles: Iterable[Obstacle]
) -> tuple[float, int, int]:
    """Smallest signed capsule-obstacle distance over all links and obstacles, by coal.

    Returns ``(distance, link_index, obstacle_index)``; ``(inf, -1, -1)`` when there is no link or
    no obstacle. This is the independent check of a solution (it ignores activation and planes).
    """
    P = _embed3(_points(nodes, "nodes"))
    radii = _link_radii(link_radius, P.shape[0] - 1)
    obs = _obstacle_list(obstacles)
    best = (math.inf, -1, -1)
    for i in range(P.shape[0] - 1):
        shape, T = _link_shape(P[i], P[i + 1], float(radii[i]))
        for k, o in enumerate(obs):
            d = _coal_distance(shape, T, o.geometry, o.transform)[0]
            if d < best[0]:
                best = (d, i, k)
    return best


# ----------------------------------------------------------------------------------------------
# Local constraints (Section 3.2)
# ----------------------------------------------------------------------------------------------


@dataclass(eq=False)
class LocalConstraints:
    """Local convex constraints on the node positions, in fixed-shape arrays.

    For node ``j`` (``m`` nodes in dimension ``dim``) a new position ``p_j`` is admissible when

    * ``||p_j - ball_center[j]|| <= ball_radius[j]`` (ball ``(m,)``; ``INACTIVE_RADIUS`` if unused),
    * ``plane_normal[j, s] @ p_j <= plane_offset[j, s]`` for ``s = 0, 1``; slot 0 comes from link
      ``j - 1`` (ending at node ``j``), slot 1 from link ``j`` (starting at node ``j``); an unused
      slot has a zero normal and offset ``INACTIVE_OFFSET`` (``0 <= 1``).

    Shapes: ``ball_center (m, dim)``, ``ball_radius (m,)``, ``plane_normal (m, 2, dim)``,
    ``plane_offset (m, 2)``; they depend only on ``m`` and ``dim``.

    ``records`` lists the active constraints as JSON-ready dicts (for drawing, Figure 19), in link
    order: ``link``, ``obstacle`` (index in the obstacle list), ``kind`` (``"plane"`` or
    ``"ball"``), ``distance`` (signed capsule distance :math:`d_{ik}`), ``nodes`` (the free nodes
    it constrains); a ball adds ``radius``; a plane adds ``normal`` and ``offset`` (the constraint
    ``normal @ p <= offset`` in ``dim`` coordinates; ``normal`` points from the link towards the
    obstacle), ``point_on_link``, ``point_on_obstacle`` and ``witness_normal`` (coal's witness pair
    and the unit normal from the obstacle towards the link, always 3-D).
    """

    ball_center: NDArray[np.float64]
    ball_radius: NDArray[np.float64]
    plane_normal: NDArray[np.float64]
    plane_offset: NDArray[np.float64]
    records: list[dict[str, Any]]
    mode: str = "planes"
    activation_distance: float = math.inf
    margin: float = 1e-3

    @property
    def n_nodes(self) -> int:
        return int(self.ball_center.shape[0])

    @property
    def dim(self) -> int:
        return int(self.ball_center.shape[1])

    def violation(self, nodes: ArrayLike) -> float:
        """Largest violation of the constraints by ``nodes`` ``(m, dim)``; <= 0 means satisfied."""
        P = _array(nodes, "nodes", (self.n_nodes, self.dim))
        ball = np.linalg.norm(P - self.ball_center, axis=1) - self.ball_radius
        planes = np.einsum("jsd,jd->js", self.plane_normal, P) - self.plane_offset
        return float(max(ball.max(), planes.max()))

    def satisfied(self, nodes: ArrayLike, tol: float = 1e-12) -> bool:
        return self.violation(nodes) <= tol


def _normalise_fixed(fixed: Iterable[int], m: int) -> set[int]:
    out: set[int] = set()
    try:
        items = list(fixed)
    except TypeError:
        raise InvalidArgumentError("fixed", "expected a sequence of node indices") from None
    for j in items:
        if isinstance(j, bool) or not isinstance(j, int | np.integer):
            raise InvalidArgumentError("fixed", f"node indices must be integers, got {j!r}")
        if not -m <= int(j) < m:
            raise InvalidArgumentError("fixed", f"node index {j} out of range for {m} nodes")
        out.add(int(j) % m)
    return out


def local_constraints(
    nodes: ArrayLike,
    link_radius: float | ArrayLike,
    obstacles: Sequence[Obstacle],
    activation_distance: float,
    mode: str = "planes",
    fixed: Iterable[int] = (0,),
    margin: float = 1e-3,
) -> LocalConstraints:
    r"""Local convex constraints keeping every link capsule clear of the nearby obstacles.

    Parameters
    ----------
    nodes
        ``(m, dim)`` current, collision-free node positions (dim 2: planar, at ``z = 0``).
    link_radius
        Capsule radius, one number or one per link (``m - 1``); 0 gives the paper's segments.
    obstacles
        Convex obstacles (:class:`Box`, :class:`Sphere`, :class:`Capsule`, :class:`ConvexMesh`).
    activation_distance
        A link gets constraints from an obstacle only if their distance :math:`d_{ik}` is below
        this (``inf`` allowed). Farther obstacles stay clear if nodes move less than this per step.
    mode
        ``"balls"``: every active obstacle gives balls, (39)-(40): node :math:`j` may move less
        than :math:`\min d_{ik}` over its links :math:`i \in \{j-1, j\}` and their active
        obstacles. ``"planes"``: the closest obstacle of each link gives the half-space (47)-(48)
        on both of its nodes, the other active obstacles give balls, (45)-(46).
    fixed
        Nodes the solver does not move (the base by default): no constraint is written for them.
    margin
        :math:`\mu \in [0, 1)`. The strict inequalities of the paper become
        :math:`\|p_j - p'_j\| \le (1-\mu) d`, and planes keep a clearance :math:`\mu d` (see the
        module docstring), so that a solver's tolerance (and coal's ~1e-10 distance error) does not
        let a link touch an obstacle.

    Raises
    ------
    InvalidArgumentError
        On malformed input, or (argument ``nodes``) when a link penetrates an active obstacle: the
        method needs a collision-free starting configuration.

    Notes
    -----
    The ball argument: moving both endpoints of a segment by less than :math:`d` moves every point
    of it by less than :math:`d` (triangle inequality on the convex combination), so a capsule that
    was at distance :math:`d` from an obstacle stays clear of it. The plane argument (why one rule
    covers both cases of Figure 17 in 2-D and extends to 3-D) is in the module docstring.
    """
    P = _points(nodes, "nodes", minimum=2)
    m, dim = P.shape
    radii = _link_radii(link_radius, m - 1)
    obs = _obstacle_list(obstacles)
    if isinstance(activation_distance, bool):
        raise InvalidArgumentError("activation_distance", "expected a number, got a bool")
    try:
        act = float(activation_distance)
    except (TypeError, ValueError, OverflowError):
        raise InvalidArgumentError("activation_distance", "expected a number") from None
    if math.isnan(act) or act <= 0:
        raise InvalidArgumentError("activation_distance", f"must be > 0, got {act}")
    if mode not in ("planes", "balls"):
        raise InvalidArgumentError("mode", f"expected 'planes' or 'balls', got {mode!r}")
    if isinstance(margin, bool):
        raise InvalidArgumentError("margin", "expected a number, got a bool")
    try:
        mu = float(margin)
    except (TypeError, ValueError, OverflowError):
        raise InvalidArgumentError("margin", "expected a number") from None
    if not 0.0 <= mu < 1.0:
        raise InvalidArgumentError("margin", f"must be in [0, 1), got {mu}")
    fixed_set = _normalise_fixed(fixed, m)

    P3 = _embed3(P)
    ball_radius = np.full(m, INACTIVE_RADIUS)
    plane_normal = np.zeros((m, 2, dim))
    plane_offset = np.full((m, 2), INACTIVE_OFFSET)
    records: list[dict[str, Any]] = []

    for i in range(m - 1):
        free = [j for j in (i, i + 1) if j not in fixed_set]
        if not free:
            continue  # the link does not move: nothing to constrain
        r = float(radii[i])
        active: list[tuple[int, Witness]] = []
        for k, o in enumerate(obs):
            w = _link_distance(P3[i], P3[i + 1], r, o)
            if w.distance >= act:
                continue
            if w.distance < -_CONTACT_TOL:
                raise InvalidArgumentError(
                    "nodes",
                    f"link {i} penetrates obstacle {k} (signed distance {w.distance:.3g}); "
                    "local constraints need a collision-free configuration",
                )
            active.append((k, w))
        if not active:
            continue
        active.sort(key=lambda kw: kw[1].distance)
        balls = active
        if mode == "planes":
            k_bar, w = active[0]
            balls = active[1:]
            n = w.normal
            # h_O(n) exactly from the shape: the plane separates whatever coal's round-off.
            h = obs[k_bar].support(n)
            clearance = max(float(min(n @ P3[i], n @ P3[i + 1])) - h - r, 0.0)
            # n.p >= h + r + mu*clearance, i.e. (-n).p <= -(h + r + mu*clearance).
            # Planar nodes sit at z = 0, so the xy part of n gives the same constraint. It is not
            # renormalised: for an obstacle almost above the plane it is tiny, and dividing would
            # blow up the offset. It is a unit vector whenever the witness lies in the plane.
            a_vec = -n[:dim]
            b_val = -(h + r + mu * clearance)
            for j in free:
                slot = 1 if j == i else 0
                plane_normal[j, slot] = a_vec
                plane_offset[j, slot] = b_val
            records.append(
                {
                    "link": i,
                    "obstacle": k_bar,
                    "kind": "plane",
                    "distance": w.distance,
                    "nodes": free,
                    "normal": a_vec.tolist(),
                    "offset": b_val,
                    "point_on_link": w.point_on_link.tolist(),
                    "point_on_obstacle": w.point_on_obstacle.tolist(),
                    "witness_normal": w.normal.tolist(),
                }
            )
        for k, w in balls:
            rad = (1.0 - mu) * max(w.distance, 0.0)
            for j in free:
                ball_radius[j] = min(ball_radius[j], rad)
            records.append(
                {
                    "link": i,
                    "obstacle": k,
                    "kind": "ball",
                    "distance": w.distance,
                    "nodes": free,
                    "radius": rad,
                }
            )

    return LocalConstraints(
        ball_center=P.copy(),
        ball_radius=ball_radius,
        plane_normal=plane_normal,
        plane_offset=plane_offset,
        records=records,
        mode=mode,
        activation_distance=act,
        margin=mu,
    )
