"""Reachability maps of serial arms, computed in chunks in process or on Dask, streamed to Zarr,
and base placement from them.

A voxel grid covers the ball the tip can reach about the shoulder; every voxel is tried with the
same ``K`` attitudes (a super-Fibonacci set over SO(3), or spins about a tool axis), each
(voxel, attitude) pair solved as a full pose (by the batch kernel for S-R-S arms) and confirmed
by Pinocchio FK. The reachability index of a voxel is the fraction reached (Zacharias et al.
2007).

Example::

    from catenary_pin.reach import base_placement, compute_map

    m = compute_map("pa10", resolution=0.1, orientations=50)   # local Dask cluster
    m.save("pa10.npz")
    big = compute_map("pa10", 0.04, 50, workers=0, out="pa10.zarr")  # streamed to disk
    ranked = base_placement(m, task_poses, floor_grid)          # best base first

Command line: ``python -m catenary_pin.reach pa10 --resolution 0.1 --orientations 50
--out pa10.npz --plot pa10.png`` (:mod:`catenary_pin.cli.reach`). The pictures of a map,
:func:`~catenary_pin.viz.plot_slices` and :func:`~catenary_pin.viz.map_html`, are in the layer
above, :mod:`catenary_pin.viz`; nothing here imports it.

The names below are loaded on first use, so that ``python -m catenary_pin.reach`` can answer
Ctrl-C with one line even while it imports.
"""

from __future__ import annotations

import importlib

_WHERE = {
    "DEFAULT_CHUNK_POSES": "maps", "ReachMap": "maps", "RunStats": "maps",
    "ChunkResult": "chunks", "RobotSpec": "chunks", "solve_chunk": "chunks",
    "yoshikawa": "chunks",
    "MapPlan": "engine", "compute_map": "engine", "plan_map": "engine",
    "projected_hours": "engine", "run_plan": "engine", "summary_table": "engine",
    "VoxelGrid": "grid",
    "geodesic_distances": "orientations", "nearest_orientation": "orientations",
    "orientation_set": "orientations", "super_fibonacci": "orientations",
    "tool_axis_rotation": "orientations",
    "Placement": "placement", "base_placement": "placement",
    "ClusterLostError": "cluster", "SchedulerError": "cluster",
}

__all__ = sorted(_WHERE)


def __getattr__(name: str):
    mod = _WHERE.get(name)
    if mod is None:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    value = getattr(importlib.import_module(f"{__name__}.{mod}"), name)
    globals()[name] = value
    return value


def __dir__():
    return __all__
