"""Stroboscopic figures of a run, like the paper's Figures 18, 21 and 22 (matplotlib, Agg).

A subset of the poses is drawn as polylines through the nodes: the first pose black, the last
blue, the others light grey; the target path in red (dashed), failed targets as red crosses,
and, where the attitude is set, the end-effector z axis as a short arrow at each drawn pose.
3-D axes for 3-D robots, 2-D axes (in the motion plane) for planar chains. A run whose
``extra["obstacles"]`` holds a scene (``track scene``, ``track shelf``) has its obstacles drawn as
translucent convex solids (the hull of each shape's surface points).
"""

from __future__ import annotations

import io
import os
from pathlib import Path

import numpy as np

from catenary_pin.track.output import atomic_write
from catenary_pin.track.result import TrackResult

__all__ = ["plot_result", "write_plot"]

FIRST, LAST, MIDDLE = "black", "tab:blue", "0.78"
PATH, ARROW, EE = "tab:red", "darkorange", "tab:green"


def _indices(n: int, poses: int) -> np.ndarray:
    if n == 0:
        return np.zeros(0, dtype=int)
    return np.unique(np.linspace(0, n - 1, min(n, max(2, poses))).round().astype(int))


def _equal_3d(ax, pts: np.ndarray) -> None:
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    centre, half = (lo + hi) / 2, max(float(np.max(hi - lo)) / 2, 1e-9) * 1.05
    ax.set_xlim(centre[0] - half, centre[0] + half)
    ax.set_ylim(centre[1] - half, centre[1] + half)
    ax.set_zlim(centre[2] - half, centre[2] + half)
    ax.set_box_aspect((1, 1, 1))


def _style(i: int, first: int, last: int) -> dict:
    if i == last:
        return {"color": LAST, "lw": 1.8, "zorder": 4, "ls": (0, (4, 2)) if first == last else "-"}
    if i == first:
        return {"color": FIRST, "lw": 2.6, "zorder": 3}
    return {"color": MIDDLE, "lw": 0.9, "zorder": 1}


def _ee_axes(result: TrackResult, idx) -> list[tuple[np.ndarray, np.ndarray]]:
    """(tip, z axis) of the drawn poses that have an attitude target."""
    model = result.model
    out = []
    for i in idx:
        s = result.steps[i]
        if s.get("target_rotation") is None:
            continue
        if model is not None:
            M = model.ee_pose(np.asarray(s["q"], dtype=float))
            out.append((np.asarray(M.translation), np.asarray(M.rotation)[:, 2]))
        else:
            out.append((np.asarray(s["ee_position"]), np.asarray(s["target_rotation"])[:, 2]))
    return out


OBSTACLE = "tab:brown"


def _obstacle_points(o) -> np.ndarray:
    """Surface points of an obstacle (corners of a box, points of spheres and capsules, a
    mesh's hull vertices), world frame."""
    from catenary_pin.obstacles.shapes import Box, Capsule, Sphere

    k = np.arange(96) + 0.5
    z = 1.0 - 2.0 * k / 96
    phi = np.pi * (3.0 - np.sqrt(5.0)) * k
    ball = np.stack([np.sqrt(1 - z * z) * np.cos(phi), np.sqrt(1 - z * z) * np.sin(phi), z], 1)
    if isinstance(o, Box):
        signs = np.array([[x, y, w] for x in (-1, 1) for y in (-1, 1) for w in (-1, 1)])
        return (signs * o.half_extents) @ np.asarray(o.rotation).T + o.center
    if isinstance(o, Sphere):
        return o.center + o.radius * ball
    if isinstance(o, Capsule):
        ends = np.vstack([o.radius * ball + [0, 0, o.half_length],
                          o.radius * ball - [0, 0, o.half_length]])
        return ends @ np.asarray(o.rotation).T + o.center
    return np.asarray(o.hull_vertices, dtype=float)


def _draw_obstacles(ax, result: TrackResult) -> list[np.ndarray]:
    """The scene's obstacles on 3-D axes; their points (for the axis limits)."""
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection
    from scipy.spatial import ConvexHull, QhullError

    from catenary_pin.obstacles.shapes import obstacle_from_dict

    out = []
    for d in result.extra.get("obstacles") or []:
        P = _obstacle_points(obstacle_from_dict(d))
        try:
            tris = P[ConvexHull(P).simplices]
        except QhullError:  # a flat shape: nothing to shade
            continue
        ax.add_collection3d(Poly3DCollection(tris, facecolor=OBSTACLE, edgecolor="none",
                                             alpha=0.25, zorder=0))
        out.append(P)
    return out


def _planar_coords(result: TrackResult, pts: np.ndarray) -> np.ndarray:
    m = result.model
    if m is not None and getattr(m.structure, "plane", None) is not None:
        return m.structure.plane.to_plane(pts)
    c = pts.mean(axis=0)
    _, _, vt = np.linalg.svd(pts - c)
    return (pts - c) @ vt[:2].T


def plot_result(result: TrackResult, poses: int = 16, title: str | None = None):
    """The stroboscopic figure of ``result``: a bare :class:`matplotlib.figure.Figure` (no
    pyplot state, no global backend; a notebook displays it, :func:`write_plot` saves it)."""
    from matplotlib.figure import Figure
    from matplotlib.lines import Line2D

    steps = result.steps
    planar = result.robot.get("kind") == "planar"
    delta = result.scenario == "delta" or result.robot.get("kind") == "delta"
    idx = _indices(len(steps), min(poses, 8) if delta else poses)
    first, last = (int(idx[0]), int(idx[-1])) if len(idx) else (0, 0)
    targets = np.array([s["target_position"] for s in steps
                        if s.get("target_position") is not None], dtype=float).reshape(-1, 3)
    failed = np.array([s["target_position"] for s in steps if not s["success"]
                       and s.get("target_position") is not None], dtype=float).reshape(-1, 3)
    ee_path = np.array([s["ee_position"] for s in steps if s.get("ee_position") is not None
                        and None not in s["ee_position"]], dtype=float).reshape(-1, 3)
    reach = float(result.robot.get("reach") or 1.0)

    fig = Figure(figsize=(8.5, 7.5), dpi=110)
    ax = fig.add_subplot(111) if planar else fig.add_subplot(111, projection="3d")
    seen = []

    def line(p, **kw):
        p = np.asarray(p, dtype=float)
        if planar:
            uv = _planar_coords(result, p)
            return ax.plot(uv[:, 0], uv[:, 1], **kw)
        return ax.plot(p[:, 0], p[:, 1], p[:, 2], **kw)

    order = [i for i in idx if i not in (first, last)] + [first, last]
    for i in order:
        s = steps[i]
        sty = _style(i, first, last)
        if delta:
            B, E, P = (np.asarray(s[k], dtype=float) for k in
                       ("base_joints", "elbows", "attachments"))
            if not np.all(np.isfinite(P)):
                continue
            line(np.vstack([B, B[:1]]), color="0.35", lw=1.0, zorder=0)
            for b, e, p in zip(B, E, P, strict=True):
                line(np.array([b, e, p]), marker="o", ms=2.5, **sty)
            line(np.vstack([P, P[:1]]), **sty)
            seen.extend([B, E, P])
        else:
            nodes = np.asarray(s["nodes"], dtype=float)
            line(nodes, marker="o", ms=3.0 if sty["color"] != MIDDLE else 2.0, **sty)
            seen.append(nodes)
    model = result.model
    if model is not None and not planar and steps:
        if result.robot.get("kind") == "srs":  # the base column under the shoulder
            S = np.asarray(steps[0]["nodes"][0], dtype=float)
            line(np.array([[S[0], S[1], 0.0], S]), color="0.2", lw=4, zorder=0)
            seen.append(np.array([[S[0], S[1], 0.0]]))
        elif result.robot.get("kind") == "cart":  # the track, between its limits

            lo, hi = model.chain_limits()
            q0 = model.configuration(np.zeros(len(lo)))
            n0 = model.nodes(q0)[0]
            if not model.revolute[0] and np.isfinite(lo[0]) and np.isfinite(hi[0]):
                q1 = model.configuration(np.r_[1.0, np.zeros(len(lo) - 1)])
                v = model.nodes(q1)[0] - n0
                track = np.array([n0 + lo[0] * v, n0 + hi[0] * v])
                line(track, color="0.2", lw=4, zorder=0, solid_capstyle="butt")
                seen.append(track)
    obstacles = [] if planar else _draw_obstacles(ax, result)
    seen.extend(obstacles)
    if len(targets):
        if delta:  # a grid of platform positions: points, not a path
            line(targets, color=PATH, ls="", marker=".", ms=3, zorder=5)
        else:
            line(targets, color=PATH, lw=1.4, ls="--", zorder=5)
        seen.append(targets)
    show_ee = (not delta and len(ee_path) == len(targets) and len(ee_path)
               and float(np.max(np.linalg.norm(ee_path - targets, axis=1))) > 1e-6 * reach)
    if show_ee:
        line(ee_path, color=EE, lw=1.2, ls=":", zorder=5)
    if len(failed):
        if planar:
            uv = _planar_coords(result, failed)
            ax.plot(uv[:, 0], uv[:, 1], "x", color=PATH, ms=6, zorder=6)
        else:
            ax.plot(failed[:, 0], failed[:, 1], failed[:, 2], "x", color=PATH, ms=6, zorder=6)
    arrows = _ee_axes(result, idx)
    if arrows and not planar:
        tip = np.array([a for a, _ in arrows])
        z = np.array([b for _, b in arrows])
        ax.quiver(tip[:, 0], tip[:, 1], tip[:, 2], z[:, 0], z[:, 1], z[:, 2],
                  length=0.1 * reach, normalize=True, color=ARROW, lw=1.2,
                  arrow_length_ratio=0.3)
        seen.append(tip + 0.1 * reach * z)

    pts = np.vstack(seen) if seen else np.zeros((1, 3))
    if planar:
        ax.set_aspect("equal", adjustable="datalim")
        ax.set_xlabel("u")
        ax.set_ylabel("v")
        ax.grid(True, lw=0.3)
    else:
        _equal_3d(ax, pts)
        ax.set_xlabel("x")
        ax.set_ylabel("y")
        ax.set_zlabel("z")
        ax.view_init(elev=22, azim=-58 if result.scenario != "cart" else -115)
    handles = [Line2D([], [], color=FIRST, lw=2.6, label=f"first pose (step {first})"),
               Line2D([], [], color=LAST, lw=1.8, label=f"last pose (step {last})"),
               Line2D([], [], color=MIDDLE, lw=1.0, label="intermediate poses"),
               Line2D([], [], color=PATH, lw=1.4, ls="" if delta else "--",
                      marker="." if delta else None,
                      label="analytic platform positions" if delta else "target path")]
    if show_ee:
        handles.append(Line2D([], [], color=EE, lw=1.2, ls=":", label="end-effector path (FK)"))
    if len(failed):
        handles.append(Line2D([], [], color=PATH, marker="x", ls="", label="failed target"))
    if arrows:
        handles.append(Line2D([], [], color=ARROW, lw=1.2, label="end-effector z axis"))
    if obstacles:
        handles.append(Line2D([], [], color=OBSTACLE, lw=6, alpha=0.4, label="obstacles"))
    ax.legend(handles=handles, loc="upper left", fontsize=8, framealpha=0.85)
    sm = result.summary
    ttl = title or (f"{result.scenario}: {result.robot.get('name')}, {sm.get('succeeded', '?')}/"
                    f"{sm.get('steps', len(steps))} steps succeeded, {len(idx)} poses shown")
    ax.set_title(ttl, fontsize=10)
    fig.tight_layout()
    return fig


def write_plot(result: TrackResult, path: str | os.PathLike, poses: int = 16) -> Path:
    """Draw :func:`plot_result` into a PNG file, atomically."""
    if result.scenario == "planar":  # obstacles, half-planes and the constraint lines
        from catenary_pin.viz.planar import planar_figure

        fig = planar_figure(result, constraints_step=_busiest_step(result))
    else:
        fig = plot_result(result, poses=poses)
    buf = io.BytesIO()
    fig.savefig(buf, format="png")
    data = buf.getvalue()
    return atomic_write(path, lambda f: f.write(data), binary=True)


def _busiest_step(result: TrackResult) -> int | None:
    """The last step with the most plane constraints (the one Figure 19 shows)."""
    counts = [sum(c["kind"] == "plane" for c in s.get("active_constraints", []))
              for s in result.steps]
    if not counts or max(counts) == 0:
        return None
    return len(counts) - 1 - int(np.argmax(counts[::-1]))
