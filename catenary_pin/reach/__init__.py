"""Reachability maps of S-R-S arms, computed in chunks on Dask, and base placement from them.

A voxel grid covers the ball the tip can reach about the shoulder; every voxel is tried with the
same ``K`` attitudes (a super-Fibonacci set over SO(3), or spins about a tool axis), each
(voxel, attitude) pair solved as a full pose by the batch kernel and confirmed by Pinocchio FK.
The reachability index of a voxel is the fraction reached (Zacharias et al. 2007).

Example::

    from catenary_pin.reach import base_placement, compute_map

    m = compute_map("pa10", resolution=0.1, orientations=50)   # local Dask cluster
    m.save("pa10.npz")
    ranked = base_placement(m, task_poses, floor_grid)          # best base first

Command line: ``python -m catenary_pin.reach pa10 --resolution 0.1 --orientations 50
--out pa10.npz --plot pa10.png``.
"""

from .engine import (
    DEFAULT_CHUNK_POSES,
    ChunkResult,
    MapPlan,
    ReachMap,
    RobotSpec,
    RunStats,
    compute_map,
    plan_map,
    projected_hours,
    run_plan,
    solve_chunk,
    summary_table,
    yoshikawa,
)
from .grid import VoxelGrid
from .orientations import (
    geodesic_distances,
    nearest_orientation,
    orientation_set,
    super_fibonacci,
    tool_axis_rotation,
)
from .placement import Placement, base_placement
from .plot import map_html, plot_slices

__all__ = [
    "DEFAULT_CHUNK_POSES",
    "ChunkResult",
    "MapPlan",
    "Placement",
    "ReachMap",
    "RobotSpec",
    "RunStats",
    "VoxelGrid",
    "base_placement",
    "compute_map",
    "geodesic_distances",
    "map_html",
    "nearest_orientation",
    "orientation_set",
    "plan_map",
    "plot_slices",
    "projected_hours",
    "run_plan",
    "solve_chunk",
    "summary_table",
    "super_fibonacci",
    "tool_axis_rotation",
    "yoshikawa",
]
