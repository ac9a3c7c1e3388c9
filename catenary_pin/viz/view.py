"""Where the camera looks from: a direction that keeps the robot in view among obstacles.

The viewer frames a scene from a fixed diagonal (:data:`DEFAULT`). With obstacles (a shelf's
side wall, a pillar) that diagonal may put the robot behind them. :func:`clear_direction` then
looks at the robot's points from a ring of directions around the scene, the default first, and
takes the one from which the fewest sight lines (eye to point, segments) pass through an
obstacle (coal's signed distance of the bare segment, below ``-tol``). A tie keeps the earlier
direction, so a clear default stays the default.
"""

from __future__ import annotations

import math
from collections.abc import Iterable

import numpy as np

DEFAULT = (1.0, 0.75, 0.55)  # from the front right, above: the viewer's usual diagonal
ELEVATIONS = (0.55, 1.2, 0.25)  # direction z against a unit horizontal part, tried in turn
TURNS = 16  # directions per elevation, about the vertical through the scene's centre


def candidates(default=DEFAULT) -> list[np.ndarray]:
    """The default direction, then rings about z at each elevation (its own first)."""
    d = np.asarray(default, dtype=float)
    base = math.atan2(d[1], d[0])
    horizontal = math.hypot(d[0], d[1])
    out = [d / np.linalg.norm(d)]
    for lift in (d[2] / horizontal if horizontal > 0 else 1.0,) + ELEVATIONS:
        for k in range(TURNS):
            a = base + 2.0 * math.pi * k / TURNS
            v = np.array([math.cos(a), math.sin(a), lift])
            out.append(v / np.linalg.norm(v))
    return out


def occluded(eye, points, obstacles: Iterable, tol: float = 1e-6) -> int:
    """How many of ``points`` an obstacle hides from ``eye`` (their sight segments cross it)."""
    from catenary_pin.obstacles.distance import _coal_distance, _link_shape

    eye = np.asarray(eye, dtype=float)
    obs = list(obstacles)
    hidden = 0
    for p in np.asarray(points, dtype=float):
        shape, T = _link_shape(eye, p, 0.0)
        hidden += any(_coal_distance(shape, T, o.geometry, o.transform)[0] < -tol for o in obs)
    return hidden


def clear_direction(points, obstacles, center, distance: float, default=DEFAULT) -> np.ndarray:
    """The direction (unit, world frame) from ``center`` at ``distance`` from which the fewest
    of the robot's ``points`` are hidden by ``obstacles`` (shapes of
    :mod:`catenary_pin.obstacles.shapes`); ``default`` when nothing hides any of them."""
    obs = list(obstacles)
    dirs = candidates(default)
    if not obs or len(points) == 0:
        return dirs[0]
    center = np.asarray(center, dtype=float)
    best, best_hidden = dirs[0], None
    for d in dirs:
        hidden = occluded(center + distance * d, points, obs)
        if best_hidden is None or hidden < best_hidden:
            best, best_hidden = d, hidden
        if hidden == 0:
            break
    return best
