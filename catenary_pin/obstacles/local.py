"""The local convex collision constraints of Section 3.2 (balls and separating planes).

See :mod:`catenary_pin.obstacles.distance` for the derivation and coal's conventions.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from catenary_pin.errors import InvalidArgumentError
from catenary_pin.nodes.constraints import INACTIVE_OFFSET, INACTIVE_RADIUS
from catenary_pin.obstacles.distance import (
    _CONTACT_TOL,
    Witness,
    _link_distance,
    _link_radii,
    _obstacle_list,
)
from catenary_pin.obstacles.shapes import Obstacle
from catenary_pin.validate import as_array, as_points, embed3, real_number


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
        P = as_array(nodes, "nodes", (self.n_nodes, self.dim))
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
    P = as_points(nodes, "nodes", minimum=2)
    m, dim = P.shape
    radii = _link_radii(link_radius, m - 1)
    obs = _obstacle_list(obstacles)
    act = real_number(activation_distance, "activation_distance")
    if math.isnan(act) or act <= 0:
        raise InvalidArgumentError("activation_distance", f"must be > 0, got {act}")
    if mode not in ("planes", "balls"):
        raise InvalidArgumentError("mode", f"expected 'planes' or 'balls', got {mode!r}")
    mu = real_number(margin, "margin")
    if not 0.0 <= mu < 1.0:
        raise InvalidArgumentError("margin", f"must be in [0, 1), got {mu}")
    fixed_set = _normalise_fixed(fixed, m)

    P3 = embed3(P)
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

