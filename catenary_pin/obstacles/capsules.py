r"""Capsules around a chain of segments against fixed obstacles, by coal, with reused objects.

A robot's collision model here is the chain of capsules :math:`C_i = \{x : \operatorname{dist}(x,
[p_i, p_{i+1}]) \le r_i\}` around consecutive points (its nodes, and for an S-R-S arm the base
column below the shoulder). :class:`CapsuleChain` builds one ``coal.Capsule`` and one
``coal.Transform3s`` per segment once and updates them in place, so a signed distance costs one
``coal.distance`` call (about a microsecond) instead of building shapes at every query, which
matters to the elbow-circle search (:mod:`catenary_pin.obstacles.search`) that evaluates
hundreds of segment positions per query.

The distances are coal's signed capsule-obstacle distances (negative = penetration depth), the
same numbers as :func:`catenary_pin.obstacles.link_distance` (the tests hold them equal).

*Lipschitz bound* (what makes the search exact): if each endpoint of a segment moves by at most
:math:`\delta`, every point of the segment moves by at most :math:`\delta` (convex combination),
so the capsule moves within Hausdorff distance :math:`\delta`; the signed distance of two convex
sets changes by at most their Hausdorff displacement (for :math:`d > 0` by the triangle
inequality; for a penetration, separating the displaced set needs at most :math:`\delta` more
translation than the original one). Hence :math:`|d(\text{new}) - d(\text{old})| \le \delta`.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import coal
import numpy as np
from numpy.typing import ArrayLike, NDArray

from catenary_pin.errors import InvalidArgumentError
from catenary_pin.obstacles.distance import (
    Witness,
    _frame_z_to,
    _link_distance,
    _link_radii,
    _obstacle_list,
)
from catenary_pin.obstacles.shapes import Obstacle

__all__ = ["CapsuleChain", "Clearance"]


@dataclass(frozen=True)
class Clearance:
    """The smallest signed distance of a capsule chain to the obstacles and where it is.

    ``distance`` is ``inf`` (and ``segment``, ``obstacle`` are -1) without obstacles;
    ``per_segment[i]`` is segment ``i``'s smallest distance over the obstacles, and
    ``per_segment_obstacle[i]`` the obstacle attaining it."""

    distance: float
    segment: int
    obstacle: int
    per_segment: NDArray[np.float64]
    per_segment_obstacle: NDArray[np.int64]

    @property
    def clear(self) -> bool:
        return self.distance > 0.0


class CapsuleChain:
    """Capsules of radii ``radii`` (one per segment) around a point chain, against ``obstacles``.

    One instance serves one thread (its coal objects are updated in place)."""

    def __init__(self, radii: ArrayLike, obstacles: Sequence[Obstacle],
                 n_segments: int | None = None):
        obs = _obstacle_list(obstacles)
        if n_segments is None:
            arr = np.atleast_1d(np.asarray(radii, dtype=float))
            n_segments = int(arr.shape[0])
        self.radii = _link_radii(radii, n_segments)
        self.obstacles = obs
        self.n_segments = n_segments
        self._geoms = [coal.Capsule(float(r), 1.0) for r in self.radii]
        self._T = [coal.Transform3s() for _ in self.radii]
        self._req = coal.DistanceRequest()
        self._req.enable_signed_distance = True
        self._res = coal.DistanceResult()
        self._obs = [(o.geometry, o.transform) for o in obs]

    def _place(self, i: int, a: NDArray[np.float64], b: NDArray[np.float64]) -> None:
        v = b - a
        length = math.sqrt(float(v @ v))
        g, T = self._geoms[i], self._T[i]
        g.halfLength = 0.5 * length
        T.setRotation(_frame_z_to(v / length) if length > 1e-15 else np.eye(3))
        T.setTranslation(0.5 * (a + b))

    def segment_distance(self, i: int, a, b, which: Sequence[int] | None = None
                         ) -> tuple[float, int]:
        """Smallest signed distance of segment ``i``'s capsule around ``a``-``b`` (3-D points) to
        the obstacles ``which`` (indices; all by default), and the obstacle attaining it."""
        self._place(i, np.asarray(a, dtype=float), np.asarray(b, dtype=float))
        g, T, req, res = self._geoms[i], self._T[i], self._req, self._res
        best, arg = math.inf, -1
        for k in (range(len(self._obs)) if which is None else which):
            og, oT = self._obs[k]
            res.clear()  # a DistanceResult keeps the smallest distance it has seen
            d = coal.distance(g, T, og, oT, req, res)
            if d < best:
                best, arg = d, k
        return best, arg

    def clearance(self, points: ArrayLike, segments: Sequence[int] | None = None) -> Clearance:
        """The chain's clearance at ``points`` (``n_segments + 1`` 3-D points), over all segments or
        only ``segments`` (the others read ``inf``)."""
        P = np.asarray(points, dtype=float)
        if P.shape != (self.n_segments + 1, 3):
            raise InvalidArgumentError("points", f"expected shape ({self.n_segments + 1}, 3), got "
                                       f"{P.shape}")
        per = np.full(self.n_segments, math.inf)
        arg = np.full(self.n_segments, -1, dtype=np.int64)
        for i in (range(self.n_segments) if segments is None else segments):
            per[i], arg[i] = self.segment_distance(i, P[i], P[i + 1])
        i = int(np.argmin(per)) if self.n_segments else -1
        if i < 0 or not math.isfinite(per[i]):
            return Clearance(math.inf, -1, -1, per, arg)
        return Clearance(float(per[i]), i, int(arg[i]), per, arg)

    def witness(self, i: int, a, b, k: int) -> Witness:
        """coal's witness pair of segment ``i`` around ``a``-``b`` and obstacle ``k``."""
        return _link_distance(np.asarray(a, dtype=float), np.asarray(b, dtype=float),
                              float(self.radii[i]), self.obstacles[k])

    def near(self, center, radius: float) -> list[int]:
        """Obstacles closer than ``radius`` to the point ``center`` (a capsule of length 0)."""
        c = np.asarray(center, dtype=float)
        g, T = coal.Sphere(float(max(radius, 1e-12))), coal.Transform3s(np.eye(3), c)
        out = []
        for k, (og, oT) in enumerate(self._obs):
            self._res.clear()
            if coal.distance(g, T, og, oT, self._req, self._res) < 0.0:
                out.append(k)
        return out
