"""Drawing scenes, link capsules and clearances: in a meshcat :class:`~catenary_pin.viz.Viewer`
(through its public primitives and meshcat objects under its ``catenary`` root) and on
matplotlib 3-D axes.

* :func:`show_scene`: the obstacles of a :class:`~catenary_pin.obstacles.scene.Scene` (or a list).
* :func:`show_capsules`: the capsules of radius :math:`r_i` around the segments of a point chain
  (translucent cylinders with spherical caps), the collision model ``IKSolver(obstacles=...)``
  checks.
* :func:`show_clearance`: for each segment, the shortest segment from its capsule to its nearest
  obstacle (coal's witness pair), green when clear, red when it penetrates.
* :func:`draw_obstacles_3d` (matplotlib axes), :func:`scene_figure` and :func:`write_scene_plot`:
  the stroboscopic figure of a run with its obstacles drawn as wireframes.

Like the rest of :mod:`catenary_pin.viz`, nothing here imports meshcat or matplotlib before a
drawing is asked for.
"""

from __future__ import annotations

import os
from collections.abc import Iterable, Sequence
from pathlib import Path

import numpy as np

from catenary_pin.obstacles.distance import _link_distance, _link_radii
from catenary_pin.obstacles.shapes import (
    Box,
    Capsule,
    ConvexMesh,
    Obstacle,
    Sphere,
    obstacle_from_dict,
)

__all__ = ["CAPSULE_COLOR", "CLEAR_COLOR", "COLLIDING_COLOR", "draw_obstacles_3d",
           "scene_figure", "show_capsules", "show_clearance", "show_scene", "write_scene_plot"]

CAPSULE_COLOR = 0x2080FF
CLEAR_COLOR = 0x00B050
COLLIDING_COLOR = 0xFF0000


def _obstacles(scene_or_obstacles) -> list[Obstacle]:
    obs = getattr(scene_or_obstacles, "obstacles", scene_or_obstacles)
    return [o if not isinstance(o, dict) else obstacle_from_dict(o) for o in obs]


def _y_to(d: np.ndarray) -> np.ndarray:
    """A rotation taking the y axis (meshcat's cylinder axis) to the direction of ``d``."""
    n = float(np.linalg.norm(d))
    if n < 1e-12:
        return np.eye(3)
    d = d / n
    y = np.array([0.0, 1.0, 0.0])
    c = float(y @ d)
    if c < -1.0 + 1e-12:
        return np.diag([1.0, -1.0, -1.0])
    v = np.cross(y, d)
    vx = np.array([[0, -v[2], v[1]], [v[2], 0, -v[0]], [-v[1], v[0], 0]])
    return np.eye(3) + vx + vx @ vx / (1.0 + c)


def _placement(R: np.ndarray, t) -> np.ndarray:
    M = np.eye(4)
    M[:3, :3], M[:3, 3] = R, np.asarray(t, dtype=float)
    return M


def show_scene(viewer, scene, name: str = "scene") -> list[Obstacle]:
    """Draw the obstacles of ``scene`` (a Scene, obstacles or their dicts); returns them."""
    obs = _obstacles(scene)
    viewer.show_obstacles(obs, name=name)
    return obs


def show_capsules(viewer, points, radii, name: str = "capsules", color: int = CAPSULE_COLOR,
                  opacity: float = 0.35) -> None:
    """Draw the capsules of radius ``radii`` (one number or one per segment) around the segments
    of ``points`` (``(n, 3)``)."""
    import meshcat.geometry as g

    P = np.asarray(points, dtype=float).reshape(-1, 3)
    r = _link_radii(radii, len(P) - 1)
    mat = g.MeshLambertMaterial(color=color, transparent=opacity < 1.0, opacity=float(opacity))
    for i in range(len(P) - 1):
        a, b = P[i], P[i + 1]
        length = float(np.linalg.norm(b - a))
        ri = max(float(r[i]), 1e-6)
        viewer[f"{name}/{i}/body"].set_object(g.Cylinder(max(length, 1e-9), ri), mat)
        viewer[f"{name}/{i}/body"].set_transform(_placement(_y_to(b - a), 0.5 * (a + b)))
        for end, p in (("a", a), ("b", b)):
            viewer[f"{name}/{i}/{end}"].set_object(g.Sphere(ri), mat)
            viewer[f"{name}/{i}/{end}"].set_transform(_placement(np.eye(3), p))


def show_clearance(viewer, points, radii, obstacles, name: str = "clearance",
                   width: float | None = None) -> list[tuple[int, int, float]]:
    """Draw, for each segment of ``points``, the shortest segment between its capsule and its
    nearest obstacle (thin cylinder plus a dot on each end), green when clear, red when the
    capsule penetrates. Returns ``[(segment, obstacle, signed distance)]``."""
    import meshcat.geometry as g

    P = np.asarray(points, dtype=float).reshape(-1, 3)
    r = _link_radii(radii, len(P) - 1)
    obs = _obstacles(obstacles)
    out: list[tuple[int, int, float]] = []
    if not obs:
        return out
    scale = float(np.max(np.ptp(P, axis=0))) or 1.0
    w = 0.004 * scale if width is None else float(width)
    for i in range(len(P) - 1):
        best = min(((k, _link_distance(P[i], P[i + 1], float(r[i]), o))
                    for k, o in enumerate(obs)), key=lambda kw: kw[1].distance)
        k, wit = best
        out.append((i, k, float(wit.distance)))
        mat = g.MeshBasicMaterial(color=CLEAR_COLOR if wit.distance > 0 else COLLIDING_COLOR)
        a, b = wit.point_on_link, wit.point_on_obstacle
        length = float(np.linalg.norm(b - a))
        path = f"{name}/{i}"
        viewer[f"{path}/line"].set_object(g.Cylinder(max(length, 1e-9), w), mat)
        viewer[f"{path}/line"].set_transform(_placement(_y_to(b - a), 0.5 * (a + b)))
        for end, p in (("link", a), ("obstacle", b)):
            viewer[f"{path}/{end}"].set_object(g.Sphere(2 * w), mat)
            viewer[f"{path}/{end}"].set_transform(_placement(np.eye(3), p))
    return out


# --- matplotlib -------------------------------------------------------------------------------
def _box_edges(o: Box) -> list[np.ndarray]:
    s = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)], dtype=float)
    V = o.center + (s * o.half_extents) @ o.rotation.T
    edges = []
    for i in range(8):
        for j in range(i + 1, 8):
            if np.sum(s[i] != s[j]) == 1:
                edges.append(np.array([V[i], V[j]]))
    return edges


def _circle(c, u, v, rho, n=24) -> np.ndarray:
    t = np.linspace(0.0, 2 * np.pi, n + 1)
    return c + rho * (np.cos(t)[:, None] * u + np.sin(t)[:, None] * v)


def _outline(o: Obstacle) -> list[np.ndarray]:
    """Polylines drawing ``o`` as a wireframe."""
    ex, ey, ez = np.eye(3)
    if isinstance(o, Box):
        return _box_edges(o)
    if isinstance(o, Sphere):
        return [_circle(o.center, a, b, o.radius) for a, b in ((ex, ey), (ey, ez), (ez, ex))]
    if isinstance(o, Capsule):
        R = o.rotation
        a, b = o.center - o.half_length * R[:, 2], o.center + o.half_length * R[:, 2]
        lines = [_circle(p, R[:, 0], R[:, 1], o.radius) for p in (a, b)]
        for u in (R[:, 0], -R[:, 0], R[:, 1], -R[:, 1]):
            lines.append(np.array([a + o.radius * u, b + o.radius * u]))
        return lines
    from scipy.spatial import ConvexHull

    V = o.hull_vertices if isinstance(o, ConvexMesh) else np.asarray(o)
    hull = ConvexHull(V)
    seen, lines = set(), []
    for simplex in hull.simplices:
        for i in range(3):
            e = tuple(sorted((int(simplex[i]), int(simplex[(i + 1) % 3]))))
            if e not in seen:
                seen.add(e)
                lines.append(V[list(e)])
    return lines


def draw_obstacles_3d(ax, obstacles: Iterable, color: str = "0.45", lw: float = 0.8) -> int:
    """Draw obstacles (objects or their dicts) as wireframes on 3-D matplotlib axes; returns
    the number of polylines drawn."""
    n = 0
    for o in _obstacles(list(obstacles)):
        for line in _outline(o):
            ax.plot(line[:, 0], line[:, 1], line[:, 2], color=color, lw=lw, zorder=0)
            n += 1
    return n


def scene_figure(result, poses: int = 16, obstacles: Sequence | None = None):
    """The stroboscopic figure of a run (:func:`~catenary_pin.viz.plot.plot_result`) with the
    obstacles of ``result.extra["obstacles"]`` (or ``obstacles``) as wireframes."""
    from catenary_pin.viz.plot import plot_result

    fig = plot_result(result, poses=poses)
    obs = obstacles if obstacles is not None else (result.extra or {}).get("obstacles", [])
    if obs and fig.axes and hasattr(fig.axes[0], "zaxis"):
        draw_obstacles_3d(fig.axes[0], obs)
    return fig


def write_scene_plot(result, path: str | os.PathLike, poses: int = 16) -> Path:
    """:func:`scene_figure` into a PNG file, atomically."""
    import io

    from catenary_pin.track.output import atomic_write

    buf = io.BytesIO()
    scene_figure(result, poses=poses).savefig(buf, format="png")
    data = buf.getvalue()
    return atomic_write(path, lambda f: f.write(data), binary=True)
