r"""Separating constraints from a configuration that may collide: the local constraints of
Section 3.2 extended so that a few convex solves move a colliding chain out of the obstacles.

:func:`~catenary_pin.obstacles.local_constraints` needs a collision-free configuration (the balls
(33)-(34) have the clearances as radii). A single-query solve starts instead from the field's
free solution, which may cross an obstacle. The plane argument of (45)-(48) does not need a
clearance: for *any* unit :math:`n`, the half-space :math:`n^\top x \ge h_O(n) + r` (with
:math:`h_O(n) = \max_{x\in\mathcal O} n^\top x` the support function) contains no point within
:math:`r` of the convex obstacle, and it is convex in the node positions; if both nodes of link
:math:`i` satisfy it, so does the whole centre segment, and the capsule is clear. So:

* the links that penetrate an obstacle (their most penetrating one) all get *one* plane of that
  obstacle, :math:`n^\top p_j \ge h_O(n) + r_i + \text{push}` on their free nodes, so that the
  constraints of neighbouring links agree. :math:`n` is the direction that separates their nodes
  from the obstacle with the least motion, :math:`\min_n\, h_O(n) + r - \min_j n^\top p_j`
  over sampled directions (in the plane for a planar chain; on the sphere, with coal's normals
  of least penetration, in 3-D), among those that the held nodes (the base, the target), which
  cannot move, already satisfy. When no direction suits the held nodes, each link gets its own
  plane: coal's normal, or the normal at its held end;
* a clear link keeps the constraints of (45)-(48): the plane of its closest obstacle with the
  margin :math:`\mu` of the clearance, and balls (trust regions) for the other active obstacles.

A solve with these constraints moves every penetrating link to the far side of a supporting
plane of the obstacle it crossed. It may bring another link onto another obstacle (the balls only
protect the links that were clear); the caller iterates, each iteration one convex solve, and
accepts a configuration only after the independent coal check.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from catenary_pin.errors import InvalidArgumentError
from catenary_pin.nodes.constraints import INACTIVE_OFFSET, INACTIVE_RADIUS
from catenary_pin.obstacles.distance import _link_distance, _link_radii, _obstacle_list
from catenary_pin.obstacles.local import LocalConstraints, _normalise_fixed
from catenary_pin.obstacles.shapes import Box, Capsule, Obstacle, Sphere
from catenary_pin.validate import as_points, embed3, positive, real_number

__all__ = ["separating_constraints", "support_many"]

_PLANAR_DIRECTIONS = 180  # sampled separating directions in the plane
_SPHERE_DIRECTIONS = 400  # and on the sphere (3-D)


def support_many(obstacle: Obstacle, U: np.ndarray) -> np.ndarray:
    r"""The support function :math:`h(u) = \max_{x \in \mathcal O} u^\top x` for the rows of
    ``U`` (k, 3) at once."""
    if isinstance(obstacle, Box):
        return U @ obstacle.center + np.abs(U @ obstacle.rotation) @ obstacle.half_extents
    if isinstance(obstacle, Sphere):
        return U @ obstacle.center + obstacle.radius * np.linalg.norm(U, axis=1)
    if isinstance(obstacle, Capsule):
        return (U @ obstacle.center + obstacle.half_length * np.abs(U @ obstacle.axis)
                + obstacle.radius * np.linalg.norm(U, axis=1))
    return np.max(U @ obstacle.hull_vertices.T, axis=1)


def _in_plane_normal(a: np.ndarray, b: np.ndarray, r: float, o: Obstacle) -> np.ndarray:
    r"""The unit ``n`` in the plane ``z = 0`` that separates the segment ``a``-``b`` (radius
    ``r``) from ``o`` with the least motion: the minimiser over sampled directions of the
    translation :math:`h_O(n) + r - \min(n^\top a, n^\top b)` that the link needs along ``n``
    (its minimum over all directions is the penetration depth)."""
    t = np.linspace(0.0, 2.0 * np.pi, _PLANAR_DIRECTIONS, endpoint=False)
    U = np.stack([np.cos(t), np.sin(t), np.zeros_like(t)], axis=1)
    need = support_many(o, U) + r - np.minimum(U @ a, U @ b)
    return U[int(np.argmin(need))]


def separating_constraints(
    nodes: ArrayLike,
    link_radius: float | ArrayLike,
    obstacles: Sequence[Obstacle],
    activation_distance: float = math.inf,
    fixed: Iterable[int] = (0,),
    margin: float = 1e-3,
    push: float = 0.0,
) -> LocalConstraints:
    """Local constraints (same arrays as :func:`~catenary_pin.obstacles.local_constraints`)
    from ``nodes`` that may collide; see the module docstring.

    Args:
        nodes: ``(m, dim)`` node positions (dim 2: planar, at ``z = 0``).
        link_radius: capsule radius, one number or one per link.
        obstacles: the convex obstacles.
        activation_distance: clear links get constraints only from obstacles nearer than this.
        fixed: nodes the solver holds (no constraint is written for them).
        margin: :math:`\\mu` of the clear links' constraints.
        push: extra clearance asked of a penetrating link's plane (length).

    ``records`` lists the constraints as in :func:`local_constraints`, with ``kind``
    ``"separating"`` for the plane of a penetrating link.
    """
    P = as_points(nodes, "nodes", minimum=2)
    m, dim = P.shape
    radii = _link_radii(link_radius, m - 1)
    obs = _obstacle_list(obstacles)
    act = real_number(activation_distance, "activation_distance")
    if not act > 0:
        raise InvalidArgumentError("activation_distance", f"must be > 0, got {act}")
    mu = positive(margin, "margin", allow_zero=True)
    push = positive(push, "push", allow_zero=True)
    held = _normalise_fixed(fixed, m)
    P3 = embed3(P)
    ball_radius = np.full(m, INACTIVE_RADIUS)
    plane_normal = np.zeros((m, 2, dim))
    plane_offset = np.full((m, 2), INACTIVE_OFFSET)
    records: list[dict[str, Any]] = []
    links = [i for i in range(m - 1) if any(j not in held for j in (i, i + 1))] if obs else []
    ws = {i: sorted(((k, _link_distance(P3[i], P3[i + 1], float(radii[i]), o))
                     for k, o in enumerate(obs)), key=lambda kw: kw[1].distance) for i in links}
    # The penetrating links, grouped by the obstacle they penetrate most: one plane per group.
    groups: dict[int, list[int]] = {}
    for i in links:
        if ws[i][0][1].distance <= 0.0:
            groups.setdefault(ws[i][0][0], []).append(i)
    common = {k: _common_normal(P3, group, radii, obs[k], held, push, dim,
                                [ws[i][0][1].normal for i in group])
              for k, group in groups.items()}

    def plane(i: int, a_vec: np.ndarray, offset: float) -> None:
        for j in (i, i + 1):
            if j not in held:
                plane_normal[j, 1 if j == i else 0] = a_vec
                plane_offset[j, 1 if j == i else 0] = offset

    for i in links:
        k_bar, w = ws[i][0]
        if w.distance >= act:
            continue
        r = float(radii[i])
        o = obs[k_bar]
        free = [j for j in (i, i + 1) if j not in held]
        if w.distance <= 0.0:
            n = common[k_bar]
            if n is None:  # no plane suits the held nodes: coal's, or the one at the held end
                n = _in_plane_normal(P3[i], P3[i + 1], r, o) if dim == 2 else w.normal
                for j in (i, i + 1):
                    if j in held and n @ P3[j] - o.support(n) - r < push:
                        n = _link_distance(P3[j], P3[j], r, o).normal
            offset, kind = o.support(n) + r + push, "separating"
        else:
            n = w.normal
            h = o.support(n)
            clearance = max(float(min(n @ P3[i], n @ P3[i + 1])) - h - r, 0.0)
            offset, kind = h + r + mu * clearance, "plane"
        a_vec = -n[:dim]  # (-n).p <= -offset
        plane(i, a_vec, -offset)
        records.append({"link": i, "obstacle": k_bar, "kind": kind, "distance": w.distance,
                        "nodes": free, "normal": a_vec.tolist(), "offset": -offset,
                        "point_on_link": w.point_on_link.tolist(),
                        "point_on_obstacle": w.point_on_obstacle.tolist(),
                        "witness_normal": n.tolist()})
        if w.distance <= 0.0:
            continue  # balls would hold the link where it collides
        for k, wk in ws[i][1:]:
            if wk.distance >= act or wk.distance <= 0.0:
                continue
            rad = (1.0 - mu) * wk.distance
            for j in free:
                ball_radius[j] = min(ball_radius[j], rad)
            records.append({"link": i, "obstacle": k, "kind": "ball", "distance": wk.distance,
                            "nodes": free, "radius": rad})
    return LocalConstraints(ball_center=P.copy(), ball_radius=ball_radius,
                            plane_normal=plane_normal, plane_offset=plane_offset,
                            records=records, mode="planes", activation_distance=act, margin=mu)


def _directions(dim: int, extra: list[np.ndarray]) -> np.ndarray:
    if dim == 2:
        t = np.linspace(0.0, 2.0 * np.pi, _PLANAR_DIRECTIONS, endpoint=False)
        return np.stack([np.cos(t), np.sin(t), np.zeros_like(t)], axis=1)
    k = np.arange(_SPHERE_DIRECTIONS) + 0.5
    z = 1.0 - 2.0 * k / _SPHERE_DIRECTIONS
    phi = np.pi * (3.0 - np.sqrt(5.0)) * k
    s = np.sqrt(1.0 - z * z)
    U = np.stack([s * np.cos(phi), s * np.sin(phi), z], axis=1)
    return np.vstack([U, *[e[None] for e in extra]]) if extra else U


def _common_normal(P3, group, radii, o: Obstacle, held, push, dim, coal_normals
                   ) -> np.ndarray | None:
    """The direction whose supporting plane separates all nodes of the links ``group`` from
    ``o`` with the least motion of the free ones, among the directions the held ones satisfy
    (None when none does)."""
    U = _directions(dim, [] if dim == 2 else list(coal_normals))
    h = support_many(o, U)
    r = max(float(radii[i]) for i in group)
    nodes = sorted({j for i in group for j in (i, i + 1)})
    ok = np.ones(len(U), dtype=bool)
    need = np.zeros(len(U))
    for j in nodes:
        proj = U @ P3[j]
        if j in held:
            ok &= proj - h - r >= push
        else:
            need = np.maximum(need, h + r + push - proj)
    if not ok.any():
        return None
    need[~ok] = np.inf
    return U[int(np.argmin(need))]
