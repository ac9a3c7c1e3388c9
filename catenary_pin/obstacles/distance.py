r"""Link-obstacle distances through coal (GJK), the input of the local constraints.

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
from collections.abc import Iterable
from dataclasses import dataclass
from typing import Any

import coal
import numpy as np
from numpy.typing import ArrayLike, NDArray

from catenary_pin.errors import InvalidArgumentError
from catenary_pin.obstacles.shapes import Obstacle, _ObstacleBase, _transform
from catenary_pin.validate import as_array, as_points, embed3, positive, real_array

# coal 3.0.3 underestimates capsule-box distances by up to ~1.3e-10 (measured; exact to 1e-15 for
# spheres, capsules, meshes): a penetration smaller than this is read as contact, not collision.
_CONTACT_TOL = 1e-9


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
    pa = as_array(a, "a", (None,))
    pb = as_array(b, "b", (None,))
    if pa.shape[0] not in (2, 3):
        raise InvalidArgumentError("a", f"must be a 2-D or 3-D point, got shape {pa.shape}")
    if pa.shape != pb.shape:
        problem = f"a and b must both be 2-D or 3-D, got {pa.shape} and {pb.shape}"
        raise InvalidArgumentError("b", problem)
    r = positive(link_radius, "link_radius", allow_zero=True)
    _check_obstacle(obstacle, "obstacle")
    return _link_distance(embed3(pa), embed3(pb), r, obstacle)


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
    arr = real_array(link_radius, "link_radius", "radius (one number, or one per link)")
    if arr.ndim > 1:
        raise InvalidArgumentError("link_radius", "expected a number or one number per link")
    if arr.ndim == 0:
        return np.full(n_links, positive(float(arr), "link_radius", allow_zero=True))
    if arr.shape[0] != n_links:
        raise InvalidArgumentError("link_radius", f"expected {n_links} radii, got {arr.shape[0]}")
    for x in arr:
        positive(x, "link_radius", allow_zero=True)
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
    P = embed3(as_points(nodes, "nodes"))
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


