"""Figures of the planar scenario: the stroboscopic view (Figure 18) and its plane constraints
(Figure 19). Built on a bare :class:`matplotlib.figure.Figure`: no pyplot, no global backend."""

from __future__ import annotations

from pathlib import Path

import numpy as np


def plot_planar(result, path, constraints_step: int | None = None, every: int = 6) -> Path:
    """Write :func:`planar_figure` to ``path`` (PNG)."""
    fig = planar_figure(result, constraints_step, every)
    path = Path(path)
    fig.savefig(path, dpi=100)
    return path


def planar_figure(result, constraints_step: int | None = None, every: int = 6):
    """Stroboscopic view (Figure 18); with ``constraints_step`` also its plane constraints
    (Figure 19, magenta) drawn on that step's starting configuration."""
    from matplotlib.figure import Figure
    from matplotlib.patches import Polygon

    if not isinstance(result, dict):
        result = result.to_dict()
    steps = result["steps"]
    poses = [np.asarray(result["start"]["nodes"])] + [np.asarray(s["nodes"]) for s in steps]
    allp = np.concatenate(poses)[:, :2]
    for o in result["obstacles"]:
        c, h = np.array(o["center"][:2]), np.abs(np.array(o["rotation"])[:2, :2]) @ np.array(
            o["half_extents"][:2])
        allp = np.vstack([allp, c - h, c + h])
    lo, hi = allp.min(axis=0) - 6, allp.max(axis=0) + 6
    fig = Figure(figsize=(7, 7))
    ax = fig.subplots()
    for o in result["obstacles"]:
        c, h, R = np.array(o["center"]), np.array(o["half_extents"]), np.array(o["rotation"])
        corners = [c + R @ np.array([sx * h[0], sy * h[1], 0.0])
                   for sx, sy in ((-1, -1), (1, -1), (1, 1), (-1, 1))]
        ax.add_patch(Polygon(np.array(corners)[:, :2], closed=True, color="0.6", zorder=1))
    t = np.linspace(-1, 1, 2) * 1e3
    for h in result["halfspaces"]:
        n, off = np.array(h["normal"][:2]), h["offset"]
        p0 = n * off / (n @ n)
        d = np.array([-n[1], n[0]])
        line = p0[None, :] + t[:, None] * d[None, :]
        ax.plot(line[:, 0], line[:, 1], "r-", lw=1.5, zorder=2)
    for k, P in enumerate(poses[1:-1], start=1):
        if k % every == 0:
            ax.plot(P[:, 0], P[:, 1], "-", color="0.7", lw=1, zorder=3)
    ee = np.array([P[-1, :2] for P in poses])
    ax.plot(ee[:, 0], ee[:, 1], "g-", lw=1, zorder=4)
    for P, colr in ((poses[0], "k"), (poses[-1], "b")):
        ax.plot(P[:, 0], P[:, 1], "o-", color=colr, lw=2, ms=3, zorder=5)
    if constraints_step is not None:
        P = poses[constraints_step]  # the configuration the constraints were built from
        ax.plot(P[:, 0], P[:, 1], "o-", color="c", lw=2, ms=3, zorder=5,
                label=f"step {constraints_step} and its plane constraints")
        for rec in steps[constraints_step]["active_constraints"]:
            if rec["kind"] != "plane":
                continue
            n, off = np.array(rec["normal"][:2]), rec["offset"]
            w = np.array(rec["point_on_link"][:2])  # drawn around the witness on the link
            p0 = w - n * (n @ w - off) / (n @ n)
            d = np.array([-n[1], n[0]]) / np.linalg.norm(n)
            line = p0[None, :] + np.array([-8.0, 8.0])[:, None] * d[None, :]
            ax.plot(line[:, 0], line[:, 1], "m-", lw=1.5, zorder=6)
    ax.set_xlim(lo[0], hi[0])
    ax.set_ylim(lo[1], hi[1])
    ax.set_aspect("equal")
    s = result["summary"]
    ax.legend(loc="lower left", fontsize=8) if constraints_step is not None else None
    ax.set_title(f"planar7: {s['steps']} steps, {s['partial']} partial, "
                 f"min distance {s['min_obstacle_distance']:.3f}")
    return fig
