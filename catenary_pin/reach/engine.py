"""Reachability maps: every (voxel, orientation) pair solved, in chunks, in process or on Dask.

The work is cut into chunks of whole voxels (about ``chunk_poses`` poses each) in voxel order.
The cut depends only on the grid, the orientation count and ``chunk_poses``, never on the
engine or its worker count, and each chunk is a pure function of its inputs
(:func:`~catenary_pin.reach.chunks.solve_chunk`), so the map is the same bit for bit in process,
on one worker or on many. Results are put in place by chunk index, in whatever order they come
back; with a Zarr target (``out="map.zarr"``) each task writes its own chunk of the store and
only counts come back (:mod:`catenary_pin.reach.store`), so memory does not grow with the map.

On Dask each chunk is a task with ``retries``: the scheduler reruns the tasks of a worker that
dies, and reruns of a pure task give the same bits (:mod:`catenary_pin.reach.cluster`). Workers
load the robot once each (a cache per process and thread). Sizes are checked before any work
(:func:`check_size`).
"""

from __future__ import annotations

import os
import sys
import time
from dataclasses import dataclass

import numpy as np

from catenary_pin import InvalidArgumentError, Robot, __version__
from catenary_pin._interrupt import pending

from . import store as zstore
from .chunks import (
    ChunkResult,
    RobotSpec,
    base_point,
    cached_robot,
    map_kind,
    shoulder,
    solve_chunk,
    yoshikawa,
)
from .grid import VoxelGrid
from .maps import DEFAULT_CHUNK_POSES, NPZ_KEYS, ReachMap, RunStats
from .orientations import _count, as_axis, orientation_set
from .summary import projected_hours, summary_table

__all__ = ["DEFAULT_CHUNK_POSES", "NPZ_KEYS", "ChunkResult", "MapPlan", "ReachMap", "RobotSpec",
           "RunStats", "base_point", "cached_robot", "check_size", "compute_map", "map_kind",
           "plan_map", "projected_hours", "run_plan", "shoulder", "solve_chunk",
           "summary_table", "yoshikawa"]

MAX_ORIENTATIONS = 1_000_000  # attitudes per voxel
MAX_VOXELS = 50_000_000
MAX_POSES = 1 << 34  # about 1.7e10 (a Zarr store of about 500 GB)
MAX_MEMORY_POSES = 100_000_000  # a map held in memory (.npz, or no output): about 3 GB


def check_size(voxels: int, k: int, nq: int, in_memory: bool) -> None:
    """Refuse, before any work, a map too large to compute: more than :data:`MAX_VOXELS`
    voxels, :data:`MAX_POSES` poses, or, held in memory, :data:`MAX_MEMORY_POSES` poses
    (stream it to a Zarr store instead)."""
    poses = voxels * k
    if voxels > MAX_VOXELS:
        raise InvalidArgumentError("resolution", f"{voxels:,} voxels is more than the "
                                   f"{MAX_VOXELS:,} a map may have: choose a coarser resolution")
    if poses > MAX_POSES:
        raise InvalidArgumentError("orientations", f"{voxels:,} voxels x {k:,} orientations "
                                   f"is {poses:,} poses, more than {MAX_POSES:,}")
    if in_memory and poses > MAX_MEMORY_POSES:
        gb = poses * (4 * nq + 9) / 1e9
        raise InvalidArgumentError("out", f"{poses:,} poses (about {gb:.1f} GB) do not fit a map "
                                   f"held in memory: write it to a Zarr store (--out MAP.zarr)")


@dataclass(frozen=True)
class MapPlan:
    """Everything a run needs, computed once on the client: the grid, the attitudes, the chunks."""

    spec: RobotSpec
    grid: VoxelGrid
    orientations: np.ndarray
    position_only: bool
    manipulability: bool
    tool_axis: np.ndarray | None
    chunk_poses: int
    chunks: tuple[tuple[int, int], ...]  # voxel ranges [a, b)
    nq: int
    screen: bool = True  # kept for callers of earlier releases: the kernel decides every pose
    voxels_per_chunk: int = 1

    @property
    def poses_per_voxel(self) -> int:
        return 1 if self.position_only else len(self.orientations)

    @property
    def poses(self) -> int:
        return len(self.grid) * self.poses_per_voxel

    def chunk_args(self, i: int, threads: int | None = 1, writer=None) -> tuple:
        a, b = self.chunks[i]
        return (self.spec, i, self.grid.centers[a:b], self.orientations, self.position_only,
                self.manipulability, threads, writer)


def plan_map(robot, resolution: float, orientations: int = 50, *, position_only: bool = False,
             tool_axis=None, manipulability: bool = False,
             chunk_poses: int = DEFAULT_CHUNK_POSES, ee_frame: str | None = None,
             tolerance: float | None = None, screen: bool = True,
             in_memory: bool = True) -> MapPlan:
    """Validate the arguments, check the size and cut the map into chunks (see
    :func:`compute_map`)."""
    if isinstance(robot, Robot):
        raise InvalidArgumentError("robot", "pass the name or URDF path (what load_robot "
                                   "accepts): workers load the robot themselves")
    if not isinstance(robot, (str, os.PathLike)):
        raise InvalidArgumentError("robot", f"expected a robot name or a URDF path, got "
                                   f"{type(robot).__name__}")
    k = _count(orientations, "orientations")
    chunk_poses = _count(chunk_poses, "chunk_poses")
    if not position_only and k > MAX_ORIENTATIONS:
        raise InvalidArgumentError("orientations", f"{k:,} attitudes per voxel is more than "
                                   f"{MAX_ORIENTATIONS:,}")
    spec = RobotSpec(os.fspath(robot), ee_frame, tolerance)
    r = cached_robot(spec)
    map_kind(r, position_only)  # a kind that cannot be mapped fails here
    axis = None if tool_axis is None else as_axis(tool_axis, "tool_axis")
    center = base_point(r)
    per_voxel = 1 if position_only else k
    check_size(VoxelGrid.estimate(r.reach, resolution), per_voxel, r.nq, in_memory)
    grid = VoxelGrid.around(center, r.reach, resolution)
    check_size(len(grid), per_voxel, r.nq, in_memory)
    R = np.zeros((0, 3, 3)) if position_only else orientation_set(k, axis)
    step = max(1, chunk_poses // per_voxel)
    chunks = tuple((a, min(a + step, len(grid))) for a in range(0, len(grid), step))
    return MapPlan(spec, grid, R, bool(position_only), bool(manipulability), axis, chunk_poses,
                   chunks, r.nq, bool(screen), step)


def compute_map(robot, resolution: float, orientations: int = 50, *,
                position_only: bool = False, tool_axis=None, manipulability: bool = False,
                workers: int | None = None, scheduler: str | None = None,
                processes: bool = True, chunk_poses: int = DEFAULT_CHUNK_POSES,
                retries: int = 3, progress: bool = False, ee_frame: str | None = None,
                tolerance: float | None = None, screen: bool = True, out=None,
                timeout: float = 10.0, worker_timeout: float = 60.0) -> ReachMap:
    """Compute a reachability map.

    Parameters
    ----------
    robot : str or path
        Anything :func:`catenary_pin.load_robot` accepts (with ``ee_frame``, ``tolerance``). An
        S-R-S arm is solved by the batch kernel; offset and 6-DOF arms pose by pose through
        :class:`~catenary_pin.IKSolver`; planar chains position by position
        (``position_only``); other kinds raise :class:`~catenary_pin.UnsupportedStructureError`.
    resolution : float
        Voxel side (model units, metres for most URDFs).
    orientations : int
        ``K``, attitudes per voxel (:func:`~catenary_pin.reach.orientations.orientation_set`);
        ignored for a position-only map.
    position_only : bool
        Solve the voxel centres as position targets (one per voxel) instead of full poses.
    tool_axis : 3 floats, optional
        Only attitudes whose tool z axis points along this direction, spun about it.
    manipulability : bool
        Also the mean Yoshikawa manipulability of each voxel's reachable poses.
    workers : int, optional
        Worker processes of the embedded Dask cluster (default: the CPU count); ``0`` solves in
        this process without Dask (the batch kernel on threads). Ignored with ``scheduler``.
    scheduler : str, optional
        Address of a running Dask scheduler (``tcp://HOST:PORT``) to send the chunks to; it
        must answer within ``timeout`` seconds.
    processes : bool
        Embedded cluster of worker processes (default) or of threads in this process.
    chunk_poses : int
        About how many poses each task solves (whole voxels). The map does not depend on the
        engine or the worker count; it depends on nothing but the grid, the attitudes and the
        robot.
    retries : int
        Dask retries of a failed task (a killed worker's tasks are rescheduled by Dask anyway).
    progress : bool
        A tqdm progress bar on stderr.
    screen : bool
        Accepted for compatibility; every pose is decided by the solver.
    out : path, optional
        A ``.zarr`` path: stream the map there (written by the workers, renamed into place when
        complete) and return it with ``q`` on disk. Else the map is assembled in memory.
    timeout, worker_timeout : float
        Seconds for the scheduler to answer; seconds a run may have no worker before it fails.

    Returns
    -------
    ReachMap
        With :attr:`ReachMap.stats` describing the run.
    """
    zarr_out = out is not None and zstore.is_zarr_path(out)
    plan = plan_map(robot, resolution, orientations, position_only=position_only,
                    tool_axis=tool_axis, manipulability=manipulability, chunk_poses=chunk_poses,
                    ee_frame=ee_frame, tolerance=tolerance, screen=screen,
                    in_memory=not zarr_out)
    if isinstance(retries, bool) or not isinstance(retries, int) or retries < 0:
        raise InvalidArgumentError("retries", f"must be a non-negative integer, got {retries!r}")
    if workers is not None and (isinstance(workers, bool) or not isinstance(workers, int)
                                or workers < 0):
        raise InvalidArgumentError("workers", f"must be a non-negative integer, got {workers!r}")
    opts = {"retries": retries, "progress": progress, "out": out if zarr_out else None,
            "timeout": timeout, "worker_timeout": worker_timeout}
    if scheduler is not None:
        m = run_plan(plan, scheduler=scheduler, **opts)
    elif workers == 0:
        m = run_plan(plan, **opts)
    else:
        m = run_plan(plan, workers=workers or os.cpu_count() or 1, processes=processes, **opts)
    if out is not None and not zarr_out:
        m.save(out)
    return m


def run_plan(plan: MapPlan, *, workers: int = 0, scheduler: str | None = None,
             processes: bool = True, retries: int = 3, progress: bool = False,
             client=None, out=None, timeout: float = 10.0,
             worker_timeout: float = 60.0) -> ReachMap:
    """Run the chunks of ``plan``: in process (``workers=0``, no scheduler), on an embedded
    ``LocalCluster`` of ``workers``, on the cluster at ``scheduler``, or on a given ``client``;
    into memory, or streamed to the Zarr store ``out``."""
    t_start = time.perf_counter()
    writer = None
    try:
        if out is not None:
            writer = zstore.create(out, plan.grid.centers, plan.orientations,
                                   plan.poses_per_voxel, plan.nq, plan.voxels_per_chunk,
                                   plan.manipulability, _attrs(plan))
        if client is None and scheduler is None and workers == 0:
            t0 = time.perf_counter()
            # In process: the batch kernel on its own threads (the default count).
            got = _assemble(plan, _in_process(plan, writer), progress, writer is None)
            stats = RunStats("in-process", 0, time.perf_counter() - t0, got[-1])
        else:
            got, stats = _run_dask(plan, client, scheduler, workers, processes, retries,
                                   progress, writer, timeout, worker_timeout)
        stats.startup = max(0.0, time.perf_counter() - t_start - stats.elapsed)
        if writer is not None:
            zstore.finish(writer, out, _stats_attrs(stats))
            writer = None
            m = ReachMap.from_store(out)
            m.stats = stats
            return m
    finally:
        zstore.remove_partial(writer)  # an interrupted or failed run leaves no store
    reachable, q, w, _ = got
    K = plan.poses_per_voxel
    reach_index = reachable.sum(axis=1) / K
    manip = None
    if w is not None:
        count = reachable.sum(axis=1)
        total = np.where(reachable, w, 0.0).sum(axis=1)
        manip = np.full(len(count), np.nan)
        np.divide(total, count, out=manip, where=count > 0)
    return ReachMap(plan.spec.name_or_path, plan.grid.resolution, plan.grid.center,
                    plan.grid.radius, plan.grid.centers, plan.orientations, reachable, q,
                    reach_index, manip, plan.position_only, plan.tool_axis, __version__,
                    plan.chunk_poses, stats)


IN_PROCESS_POSES = 65536
"""Poses per batch call in process: consecutive chunks solved together (each pose is solved on
its own, so the map is the same), so that the batch's per-call work is spread thin."""


def _in_process(plan: MapPlan, writer):
    """The chunks' results, in order, from one ``solve_chunk`` call per run of consecutive
    chunks of about :data:`IN_PROCESS_POSES` poses, split back into chunks. With ``writer``
    the run is written into the store in one write (its Zarr chunks are the plan's chunks, so
    the run covers whole Zarr chunks: the same bytes as chunk by chunk, without opening the
    store for each)."""
    K, n = plan.poses_per_voxel, len(plan.chunks)
    i = 0
    while i < n:
        if pending():  # a command's Ctrl-C that Python dropped on its way (_interrupt)
            raise KeyboardInterrupt
        j, poses = i + 1, (plan.chunks[i][1] - plan.chunks[i][0]) * K
        while j < n and poses + (plan.chunks[j][1] - plan.chunks[j][0]) * K <= IN_PROCESS_POSES:
            poses += (plan.chunks[j][1] - plan.chunks[j][0]) * K
            j += 1
        a, b = plan.chunks[i][0], plan.chunks[j - 1][1]
        res = solve_chunk(plan.spec, i, plan.grid.centers[a:b], plan.orientations,
                          plan.position_only, plan.manipulability, None, None)
        if writer is not None:
            writer.write(i, res.reachable, res.q, res.manipulability)
        for c in range(i, j):
            x, y = plan.chunks[c][0] - a, plan.chunks[c][1] - a
            ok, q = res.reachable[x:y], res.q[x:y]
            w = None if res.manipulability is None else res.manipulability[x:y]
            sec = res.seconds * (y - x) / (b - a)
            if writer is not None:
                yield ChunkResult(c, None, None, None, sec, int(ok.sum()))
            else:
                yield ChunkResult(c, ok, q, w, sec, int(ok.sum()))
        i = j


def _attrs(plan: MapPlan) -> dict:
    from catenary_pin.ik.batch import FLOAT32_TOL

    g = plan.grid
    return {"robot": plan.spec.name_or_path, "ee_frame": plan.spec.ee_frame,
            "resolution": float(g.resolution), "center": [float(x) for x in g.center],
            "radius": float(g.radius), "position_only": plan.position_only,
            "tool_axis": None if plan.tool_axis is None else [float(x) for x in plan.tool_axis],
            "version": __version__, "chunk_poses": plan.chunk_poses,
            "voxels_per_chunk": plan.voxels_per_chunk, "q_dtype": "float32",
            "q_fk_tolerance": FLOAT32_TOL}


def _stats_attrs(stats: RunStats) -> dict:
    return {"engine": stats.engine, "workers": int(stats.workers),
            "elapsed": float(stats.elapsed),
            "chunk_seconds": [float(x) for x in stats.chunk_seconds]}


def _assemble(plan: MapPlan, results, progress: bool, keep: bool) -> tuple:
    """Put chunk results in place by index (``keep``; a streamed run keeps only the counts);
    returns (reachable, q, w, chunk_seconds).

    The progress bar starts here, once the engine is up (a failed connection prints only its
    error), and is cleared on an interruption."""
    from tqdm import tqdm

    M, K = len(plan.grid), plan.poses_per_voxel
    reachable = q = w = None
    if keep:
        reachable = np.zeros((M, K), dtype=bool)
        q = np.full((M, K, plan.nq), np.nan, dtype=np.float32)
        w = np.full((M, K), np.nan) if plan.manipulability else None
    seconds = np.zeros(len(plan.chunks))
    bar = tqdm(total=M * K, unit="pose", unit_scale=True, file=sys.stderr,
               disable=not progress, smoothing=0.1, desc="reach")
    try:
        for res in results:
            a, b = plan.chunks[res.index]
            if keep:
                reachable[a:b], q[a:b] = res.reachable, res.q
                if w is not None:
                    w[a:b] = res.manipulability
            seconds[res.index] = res.seconds
            bar.update((b - a) * K)
    except BaseException:
        bar.leave = False
        raise
    finally:
        bar.close()
    return reachable, q, w, seconds


def _run_dask(plan, client, scheduler, workers, processes, retries, progress, writer, timeout,
              worker_timeout):
    from dask.base import tokenize

    from .cluster import connect, gather

    own, cluster = client is None, None
    futures = []
    try:
        if own:
            client, cluster, engine = connect(scheduler, workers, processes, timeout)
        else:
            engine = str(getattr(client, "scheduler", None) and client.scheduler.address)
        n_workers = len(client.scheduler_info().get("workers", {}))
        t0 = time.perf_counter()
        token = tokenize(plan.spec, plan.grid.center, plan.grid.resolution, plan.grid.radius,
                         plan.orientations, plan.position_only, plan.manipulability,
                         plan.chunks, writer)
        futures = [client.submit(solve_chunk, *plan.chunk_args(i, 1, writer), retries=retries,
                                 key=f"catenary-reach-{token}-{i}", pure=False)
                   for i in range(len(plan.chunks))]
        out = _assemble(plan, gather(client, futures, worker_timeout), progress,
                        writer is None)
        with _quiet():
            n_workers = max(n_workers, len(client.scheduler_info().get("workers", {})))
        return out, RunStats(engine, n_workers, time.perf_counter() - t0, out[-1])
    finally:
        with _quiet():
            if futures and client is not None and client.status == "running":
                client.cancel(futures)
        if own and client is not None:
            with _quiet():
                client.close(timeout=5)
        if cluster is not None:
            with _quiet():
                cluster.close(timeout=10)


class _quiet:
    """Ignore the errors of cleaning up after a lost cluster (the run's error is the news)."""

    def __enter__(self):
        return self

    def __exit__(self, kind, exc, tb):
        return kind is not None and issubclass(kind, Exception)
