"""Pictures of a reachability map: heat-map slices through the shoulder, and a meshcat page.

Part of the picture layer: it draws a :class:`~catenary_pin.reach.ReachMap` that
:mod:`catenary_pin.reach` computed (``python -m catenary_pin.reach ... --plot``, ``--html``), and
:mod:`catenary_pin.reach` never imports it.

The figures are built on :class:`matplotlib.figure.Figure` with the Agg canvas directly, so
drawing a map never changes the caller's matplotlib backend.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from catenary_pin import InvalidArgumentError
from catenary_pin.reach.maps import ReachMap

# (title, lattice axis held at 0, the two axes shown as image columns and rows)
_SLICES = (("z = shoulder (xy plane)", 2, 0, 1), ("y = shoulder (xz plane)", 1, 0, 2),
           ("x = shoulder (yz plane)", 0, 1, 2))
_AXES = "xyz"


def slice_image(m: ReachMap, held: int, u: int, v: int, values: np.ndarray) -> np.ndarray:
    """``values`` of the voxels with lattice coordinate ``held`` equal to 0 (the shoulder's
    plane), as a ``(2n+1, 2n+1)`` image indexed ``[v, u]``; NaN where the grid has no voxel."""
    idx = m.grid.index
    n = m.grid.half_width
    img = np.full((2 * n + 1, 2 * n + 1), np.nan)
    sel = idx[:, held] == 0
    img[idx[sel, v] + n, idx[sel, u] + n] = values[sel]
    return img


def plot_slices(m: ReachMap, path: str | os.PathLike | None = None,
                value: str = "reachability", dpi: int = 110):
    """Three heat maps of the map through the shoulder point: the xy, xz and yz planes.

    Parameters
    ----------
    m : ReachMap
    path : str or path, optional
        Write the figure there (PNG, or any format matplotlib knows from the suffix).
    value : ``"reachability"`` or ``"manipulability"``
        The reachability index :math:`D \\in [0, 1]`, or the voxels' mean manipulability.

    Returns
    -------
    matplotlib.figure.Figure
    """
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure
    from matplotlib.patches import Circle

    if value == "reachability":
        values, vmax, label = m.reachability, 1.0, "reachability index"
    elif value == "manipulability":
        if m.manipulability is None:
            raise InvalidArgumentError("value", "the map has no manipulability (compute it with "
                                       "manipulability=True)")
        values = m.manipulability
        vmax = float(np.nanmax(values)) if np.isfinite(values).any() else 1.0
        label = "mean manipulability"
    else:
        raise InvalidArgumentError("value", f"expected 'reachability' or 'manipulability', got "
                                   f"{value!r}")
    fig = Figure(figsize=(13.5, 4.6), layout="constrained")
    FigureCanvasAgg(fig)
    axes = fig.subplots(1, 3)
    h, n, c = m.resolution, m.grid.half_width, m.center
    im = None
    for ax, (title, held, u, v) in zip(axes, _SLICES, strict=True):
        img = slice_image(m, held, u, v, values)
        extent = (c[u] - (n + 0.5) * h, c[u] + (n + 0.5) * h,
                  c[v] - (n + 0.5) * h, c[v] + (n + 0.5) * h)
        im = ax.imshow(np.ma.masked_invalid(img), origin="lower", extent=extent,
                       cmap="viridis", vmin=0.0, vmax=vmax, interpolation="nearest")
        ax.add_patch(Circle((c[u], c[v]), m.radius, fill=False, ls="--", lw=0.8, color="0.4"))
        ax.plot([c[u]], [c[v]], "+", color="tab:red", ms=10, mew=1.5)
        ax.set_title(title, fontsize=10)
        ax.set_xlabel(f"{_AXES[u]} (m)")
        ax.set_ylabel(f"{_AXES[v]} (m)")
        ax.set_aspect("equal")
    kind = ("position only" if m.position_only else
            f"{len(m.orientations)} orientations" + (" about a tool axis"
                                                     if m.tool_axis is not None else ""))
    fig.suptitle(f"{m.robot}: {label}, {len(m.centers)} voxels of {m.resolution:g} m, {kind}; "
                 "+ shoulder, dashed: reach", fontsize=11)
    fig.colorbar(im, ax=list(axes), shrink=0.85, label=label)
    if path is not None:
        fig.savefig(os.fspath(path), dpi=dpi)
    return fig


def map_html(m: ReachMap, path: str | os.PathLike | None = None, min_index: float = 0.0,
             show_robot: bool = True, cutaway: bool = True) -> str:
    """A self-contained meshcat page of the voxels with index above ``min_index``, coloured by
    index (viridis), with the robot's node skeleton at its neutral configuration.

    The voxels are one point cloud (one draw call, however many voxels), points of a voxel's
    size. With ``cutaway`` the half :math:`y > y_S` is left out, so that the slice through the
    shoulder shows the inside instead of the low-index outer shell. Returns the HTML (and
    writes it to ``path`` when given).
    """
    import meshcat.geometry as g
    from matplotlib import colormaps

    from catenary_pin.viz.viewer import Viewer  # loads meshcat: only when a page is asked for

    sel = m.reachability > min_index
    if cutaway:
        sel &= m.grid.index[:, 1] <= 0
    pts = m.centers[sel]
    rgb = colormaps["viridis"](m.reachability[sel])[:, :3]
    v = Viewer(record=True)
    try:
        if show_robot:
            from catenary_pin.reach.chunks import RobotSpec, cached_robot

            robot = cached_robot(RobotSpec(m.robot))
            v.show(robot, robot.neutral(), urdf_visuals=False)
        else:
            v.frame(np.vstack([m.center - m.radius, m.center + m.radius]))
        if len(pts):
            cloud = g.PointCloud(position=pts.T.astype(np.float32),
                                 color=rgb.T.astype(np.float32), size=0.8 * m.resolution)
            v["reach/voxels"].set_object(cloud)
        html = v.static_html()
    finally:
        v.close()
    if path is not None:
        Path(path).write_text(html, encoding="utf-8")
    return html
