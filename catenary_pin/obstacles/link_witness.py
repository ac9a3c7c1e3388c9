r"""Local constraints of Section 3.2 from witness points on the robot's *real* links.

With ``geometry="urdf"`` the links between consecutive nodes carry the URDF's collision geometry
(coal convex hulls, :class:`~catenary_pin.obstacles.robot_geometry.RobotGeometry`). For node link
:math:`i` (nodes :math:`a = p_i`, :math:`b = p_{i+1}`) and obstacle :math:`\mathcal O_k`, coal's
GJK/EPA gives the signed distance :math:`d_{ik}` between the link's hulls and the obstacle, and a
witness pair :math:`(x_L, x_O)` with unit normal :math:`n` from the obstacle towards the link
(:math:`x_L - x_O = d_{ik} n`). The separating plane of eqs. (33)-(48) is
:math:`\{x : n^\top x = h_k(n)\}`, :math:`h_k(n) = \max_{y \in \mathcal O_k} n^\top y` (the
support; :math:`= n^\top x_O` for the witness normal).

The plane must keep the link's *whole* geometry on the free side, not only its node segment.
Every hull point :math:`x` is written relative to the segment as
:math:`x = a + t_c (b - a) + e_x`, with :math:`t_c \in [0, 1]` the clipped projection;
:math:`e_x = \alpha_x u + r_x` splits into an axial part (along :math:`u = (b-a)/\|b-a\|`, nonzero
beyond the ends) and a radial part :math:`r_x \perp u`. The geometry is rigid relative to its two
nodes up to the rotation about the segment (the upper-arm and forearm rotations of an S-R-S arm),
so over every such rotation

.. math::  n^\top e_x \;\ge\; \alpha_x\, n^\top u \;-\; \|r_x\| \sqrt{1 - (n^\top u)^2}
           \;=:\; -\delta_x ,

and :math:`n^\top x \ge \min(n^\top a, n^\top b) - \delta`, :math:`\delta = \max_x \delta_x`
(measured at the current configuration: the support of the hull relative to its segment along
:math:`-n`, with the rotation bounded by the hull's radius about the axis). The constraint on
the free nodes :math:`j \in \{i, i+1\}` is therefore

.. math::  n^\top p_j \;\ge\; h_k(n) + \delta + \mu_0 + \mu\, c_i ,

with :math:`\mu_0` the solver's margin, :math:`c_i \ge 0` the current slack (eq. (36)'s
:math:`\mu`-fraction of the clearance, the paper's step limit), and for a link within the margin
of the obstacle an extra push instead. Balls (eq. (38)) hold the free nodes within
:math:`(1-\mu)(d_{ik'} - \mu_0)` of where they are for the other obstacles :math:`k'` nearer than
the activation distance. Not a certificate: the links above a rotation (a shoulder hull carried
by joint 1 on the upper-arm segment) are not exactly rigid with the segment; every answer is
confirmed by the full geometry check and FK.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass

import coal
import numpy as np

from catenary_pin.nodes.constraints import INACTIVE_OFFSET, INACTIVE_RADIUS
from catenary_pin.obstacles.local import LocalConstraints
from catenary_pin.obstacles.robot_geometry import RobotGeometry

__all__ = ["LinkWitness", "geometry_points", "hull_offset", "link_assignment",
           "link_witness_constraints"]


@dataclass(frozen=True, eq=False)
class LinkWitness:
    """The nearest obstacle of one node link's real geometry: ``link`` (node link index),
    ``geometry`` (robot geometry attaining it), ``obstacle``, signed ``distance``, witness
    points and ``normal`` (unit, obstacle towards link), and the hull offset ``delta``."""

    link: int
    geometry: int
    obstacle: int
    distance: float
    point_on_link: np.ndarray
    point_on_obstacle: np.ndarray
    normal: np.ndarray
    delta: float


def link_assignment(rg: RobotGeometry, points: np.ndarray) -> np.ndarray:
    """For each robot geometry (placed: call ``rg.place(q)`` first), the segment of the chain
    ``points`` (``(n+1, 3)``) it lies nearest to (its farthest point's distance smallest)."""
    out = np.zeros(rg.n_robot, dtype=int)
    for g in range(rg.n_robot):
        P, r = rg.world_points(g)
        far = [float(np.max(_seg_dist(P, points[i], points[i + 1]))) + r
               for i in range(len(points) - 1)]
        out[g] = int(np.argmin(far))
    return out


RIM = 24  # points on each rim of a cylinder


def geometry_points(rg: RobotGeometry, g: int) -> tuple[np.ndarray, float]:
    """World points and an inflation whose Minkowski sum holds placed geometry ``g``: a
    cylinder's two rims (``RIM`` points each, inflated by the chord's sagitta), else
    :meth:`~catenary_pin.obstacles.robot_geometry.RobotGeometry.world_points` (a capsule's axis
    and radius, a sphere's centre and radius, a hull's vertices)."""
    s = rg.geom.geometryObjects[g].geometry
    if not isinstance(s, coal.Cylinder):
        return rg.world_points(g)
    M = rg.placement(g)
    R, h = float(s.radius), float(s.halfLength)
    t = np.linspace(0.0, 2.0 * math.pi, RIM, endpoint=False)
    ring = np.stack([R * np.cos(t), R * np.sin(t), np.zeros(RIM)], axis=1)
    local = np.vstack([ring + [0.0, 0.0, -h], ring + [0.0, 0.0, h]])
    return local @ M.rotation.T + M.translation, R * (1.0 - math.cos(math.pi / RIM))


def _seg_dist(P: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    v = b - a
    vv = float(v @ v)
    t = np.zeros(len(P)) if vv <= 0 else np.clip((P - a) @ v / vv, 0.0, 1.0)
    return np.linalg.norm(P - (a + np.outer(t, v)), axis=1)


def hull_offset(P: np.ndarray, inflate: float, a: np.ndarray, b: np.ndarray,
                n: np.ndarray) -> float:
    r""":math:`\delta` of the module docstring: the largest depth of the points ``P`` (inflated
    by ``inflate``) below :math:`\min(n^\top a, n^\top b)` along ``n``, over every rotation of
    the points about the segment a-b."""
    v = b - a
    L = float(np.linalg.norm(v))
    if L <= 1e-12:
        return float(np.max(np.linalg.norm(P - a, axis=1))) + inflate
    u = v / L
    s = (P - a) @ u
    t = np.clip(s, 0.0, L)
    alpha = s - t  # axial excess beyond the ends
    radial = np.linalg.norm((P - a) - np.outer(s, u), axis=1)
    nu = float(n @ u)
    sin = math.sqrt(max(0.0, 1.0 - nu * nu))
    return max(0.0, float(np.max(-alpha * nu + radial * sin))) + inflate


def _nearest(rg: RobotGeometry, g: int, k: int, req, res) -> tuple[float, np.ndarray,
                                                                     np.ndarray, np.ndarray]:
    M = rg.placement(g)
    o = rg.obstacles[k]
    res.clear()
    d = coal.distance(rg.geom.geometryObjects[g].geometry,
                      coal.Transform3s(M.rotation, M.translation), o.geometry, o.transform,
                      req, res)
    p1 = np.array(res.getNearestPoint1(), dtype=float)
    p2 = np.array(res.getNearestPoint2(), dtype=float)
    diff = p1 - p2
    if abs(d) > 1e-9 and np.linalg.norm(diff) > 1e-12:
        n = diff / d
        n = n / np.linalg.norm(n)
    else:  # coal's normal points from the first shape (the link) to the second
        n = -np.array(res.normal, dtype=float)
        n = n / max(np.linalg.norm(n), 1e-300)
    return float(d), p1, p2, n


def link_witness_constraints(rg: RobotGeometry, q: np.ndarray, points: np.ndarray,
                             offset: int, fixed: Iterable[int], margin: float, mu: float,
                             push: float, activation: float
                             ) -> tuple[LocalConstraints, list[LinkWitness]]:
    """Local constraints on the nodes (``points[offset:]``, the chain's nodes) at configuration
    ``q`` from coal's witness points between each node link's URDF geometry and the obstacles
    (see the module docstring). ``offset`` is the index of the first node in ``points`` (1 when
    a fixed base point precedes it); ``fixed``: node indices the solver holds."""
    rg.place(q)
    P = np.asarray(points, dtype=float)
    nodes = P[offset:]
    m = len(nodes)
    held = set(int(j) for j in fixed)
    owner = link_assignment(rg, P)
    req = coal.DistanceRequest()
    req.enable_signed_distance = True
    res = coal.DistanceResult()
    ball_radius = np.full(m, INACTIVE_RADIUS)
    plane_normal = np.zeros((m, 2, 3))
    plane_offset = np.full((m, 2), INACTIVE_OFFSET)
    records, wits = [], []
    for i in range(m - 1):
        free = [j for j in (i, i + 1) if j not in held]
        gs = [g for g in range(rg.n_robot) if owner[g] == offset + i]
        if not free or not gs or not rg.obstacles:
            continue
        per_k = []
        for k in range(len(rg.obstacles)):
            best = min((_nearest(rg, g, k, req, res) + (g,) for g in gs), key=lambda w: w[0])
            per_k.append((best[0], k, best))
        per_k.sort(key=lambda x: x[0])
        d, k, (_, p1, p2, n, g) = per_k[0]
        if d >= activation:
            continue
        a, b = nodes[i], nodes[i + 1]
        delta = max(hull_offset(*geometry_points(rg, gg), a, b, n) for gg in gs)
        h = rg.obstacles[k].support(n)
        base = h + delta + margin
        if d <= margin:
            level, kind = base + push, "separating"
        else:
            slack = max(float(min(n @ a, n @ b)) - base, 0.0)
            level, kind = base + mu * slack, "plane"
        for j in free:
            plane_normal[j, 1 if j == i else 0] = -n
            plane_offset[j, 1 if j == i else 0] = -level
        wits.append(LinkWitness(i, g, k, d, p1, p2, n, delta))
        records.append({"link": i, "obstacle": k, "kind": kind, "distance": d, "nodes": free,
                        "normal": (-n).tolist(), "offset": -level, "delta": delta,
                        "geometry": rg.names[g], "point_on_link": p1.tolist(),
                        "point_on_obstacle": p2.tolist(), "witness_normal": n.tolist()})
        if d <= margin:
            continue
        for dk, kk, _ in per_k[1:]:
            if dk >= activation or dk <= margin:
                continue
            rad = (1.0 - mu) * (dk - margin)
            for j in free:
                ball_radius[j] = min(ball_radius[j], rad)
            records.append({"link": i, "obstacle": kk, "kind": "ball", "distance": dk,
                            "nodes": free, "radius": rad})
    lc = LocalConstraints(ball_center=nodes.copy(), ball_radius=ball_radius,
                          plane_normal=plane_normal, plane_offset=plane_offset,
                          records=records, mode="planes", activation_distance=activation,
                          margin=mu)
    return lc, wits
