"""Reachability maps: every (voxel, orientation) pair solved, in chunks, in process or on Dask.

The work is cut into chunks of whole voxels (about ``chunk_poses`` poses each) in voxel order.
The cut depends only on the grid, the orientation count and ``chunk_poses``, never on the
engine or its worker count, and each chunk is a pure function of its inputs (a fresh solver per
chunk, one kernel thread), so the map is the same bit for bit in process, on one worker or on
many. Results are put in place by chunk index, in whatever order they come back.

On Dask each chunk is a task with ``retries``: the scheduler reruns the tasks of a worker that
dies, and reruns of a pure task give the same bits. Workers load the robot once each (a cache in
this module, per process and thread).
"""

from __future__ import annotations

import math
import os
import sys
import threading
import time
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pinocchio as pin

from catenary_pin import (
    CatenaryError,
    IKSolver,
    InvalidArgumentError,
    Robot,
    __version__,
    load_robot,
    solve_srs_batch,
)

from .grid import VoxelGrid
from .orientations import _count, as_axis, orientation_set

DEFAULT_CHUNK_POSES = 4000
"""Poses per chunk: about a second of kernel work with its scalar fallbacks, so that Dask's
per-task overhead (milliseconds) stays under 1 % and a lost worker costs little."""

NPZ_KEYS = ("centers", "orientations", "reachable", "q", "reachability", "robot", "resolution",
            "version")


# --- robots ----------------------------------------------------------------------------------
@dataclass(frozen=True)
class RobotSpec:
    """What a worker needs to load the robot itself: the ``load_robot`` arguments.

    Sent to every task instead of the Pinocchio model (a few bytes, and the same key for the
    per-worker cache on every task).
    """

    name_or_path: str
    ee_frame: str | None = None
    tolerance: float | None = None

    def load(self) -> Robot:
        return load_robot(self.name_or_path, ee_frame=self.ee_frame, tolerance=self.tolerance)


_ROBOTS: dict[tuple[RobotSpec, int], Robot] = {}
_ROBOTS_LOCK = threading.Lock()


def cached_robot(spec: RobotSpec) -> Robot:
    """The robot of ``spec``, loaded once per process and thread.

    Per thread, because a :class:`~catenary_pin.Robot` carries one Pinocchio ``Data`` buffer and
    solvers reuse buffers: a threaded Dask worker must not share them between its threads.
    """
    key = (spec, threading.get_ident())
    robot = _ROBOTS.get(key)
    if robot is None:
        robot = spec.load()
        with _ROBOTS_LOCK:
            _ROBOTS[key] = robot
    return robot


def shoulder(robot: Robot) -> np.ndarray:
    """The shoulder point S (world frame), where the first three joint axes meet.

    S is node 0 of an S-R-S structure and does not move with ``q``; it is read at the neutral
    configuration and cleaned of rounding noise below ``1e-12`` times the reach.
    """
    s = np.asarray(robot.nodes(robot.neutral())[0], dtype=float)
    return np.where(np.abs(s) < 1e-12 * max(1.0, robot.reach), 0.0, s)


@dataclass(frozen=True)
class WristScreen:
    r"""A certificate of unreachability that needs no solve: the shoulder-wrist distance.

    In an S-R-S arm :math:`|W - S|` depends on the elbow joint :math:`q_4` only, so it lies in
    :math:`[d_{min}, d_{max}]`, the range of :math:`d(q_4)` over joint 4's limits. The wrist of
    a full pose :math:`(R, p)` is :math:`W = p + R\,w_f` (:math:`w_f` the wrist point in the
    end-effector frame), and a position target's tip is at most the reach from S. Targets
    outside those ranges by more than ``margin`` (the sampling step of :math:`d`, plus the
    structure's residual for an approximate robot) have no configuration at all; the solver
    would class them ``infeasible`` or ``joint_limits`` after a scalar solve (hundreds of
    microseconds each), so they are marked unreachable without one. Targets within ``margin``
    of the boundary go to the solver, so the map is exactly the solver's.
    """

    shoulder: np.ndarray
    wrist_in_tip: np.ndarray  # w_f
    d_min: float
    d_max: float
    reach: float
    margin: float

    @classmethod
    def of(cls, robot: Robot, samples: int = 2049) -> WristScreen:
        q0 = robot.neutral()
        nodes = robot.nodes(q0)
        lo, hi = robot.chain_limits()
        a0 = robot.chain_angles(q0)
        d = np.empty(samples)
        for i, x in enumerate(np.linspace(max(lo[3], -np.pi), min(hi[3], np.pi), samples)):
            a = a0.copy()
            a[3] = x
            n = robot.nodes(robot.configuration(a))
            d[i] = np.linalg.norm(n[2] - n[0])
        s = robot.structure
        margin = (float(np.abs(np.diff(d)).max()) + 1e-6 * max(1.0, robot.reach)
                  + 8.0 * s.residual + s.tolerance)
        return cls(nodes[0], np.asarray(robot.ee_pose(q0).actInv(nodes[2])), float(d.min()),
                   float(d.max()), robot.reach, margin)

    def impossible(self, P: np.ndarray, R: np.ndarray | None) -> np.ndarray:
        """True for the targets certified unreachable (``R`` None: position targets)."""
        if R is None:
            return np.linalg.norm(P - self.shoulder, axis=1) > self.reach + self.margin
        d = np.linalg.norm(P + R @ self.wrist_in_tip - self.shoulder, axis=1)
        return (d > self.d_max + self.margin) | (d < self.d_min - self.margin)


_SCREENS: dict[tuple[RobotSpec, int], WristScreen] = {}


def cached_screen(spec: RobotSpec) -> WristScreen:
    key = (spec, threading.get_ident())
    screen = _SCREENS.get(key)
    if screen is None:
        screen = _SCREENS[key] = WristScreen.of(cached_robot(spec))
    return screen


def check_srs(robot: Robot) -> None:
    if robot.kind != "srs":
        raise InvalidArgumentError("robot", f"reachability maps need a spherical-revolute-"
                                   f"spherical arm; {robot.name!r} is of kind {robot.kind!r}")


# --- the chunk kernel ------------------------------------------------------------------------
@dataclass
class ChunkResult:
    """What one task sends back: rows ``[start, stop)`` of the map."""

    index: int
    reachable: np.ndarray  # (n, K') bool
    q: np.ndarray  # (n, K', nq), NaN where unreachable
    manipulability: np.ndarray | None  # (n, K'), NaN where unreachable
    seconds: float  # compute time of the chunk in its worker


def yoshikawa(robot: Robot, q: np.ndarray, position_only: bool) -> np.ndarray:
    """Yoshikawa's manipulability :math:`w = \\sqrt{\\det(J J^\\top)}` of each row of ``q``.

    :math:`J` is Pinocchio's frame Jacobian of the end-effector frame, expressed in the world-
    aligned frame at the tip (``LOCAL_WORLD_ALIGNED``): 6 x nq for full poses, its 3 linear rows
    for position targets. :math:`w` is the volume of the velocity ellipsoid (zero at a
    singularity); a change of reference point or of axes multiplies :math:`J` by a matrix of
    determinant one, so the figure does not depend on those choices. Linear and angular rows mix
    metres and radians, as in Yoshikawa's definition.
    """
    rows = 3 if position_only else 6
    out = np.empty(len(q))
    J = np.empty((len(q), rows, robot.nq))
    rf = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
    for i, qi in enumerate(q):
        J[i] = pin.computeFrameJacobian(robot.model, robot.data, qi, robot.ee_frame_id, rf)[:rows]
    if len(q):
        out[:] = np.sqrt(np.maximum(np.linalg.det(J @ np.swapaxes(J, 1, 2)), 0.0))
    return out


def solve_chunk(spec: RobotSpec, index: int, centers: np.ndarray, orientations: np.ndarray,
                position_only: bool, manipulability: bool, screen: bool = True) -> ChunkResult:
    """Solve every (voxel, orientation) pair of ``centers`` x ``orientations`` (a Dask task).

    Full pose: one call of ``solve_srs_batch(robot, positions, rotations, threads=1)`` over the
    rows in voxel-major order. Position only: ``IKSolver(robot).solve(p)`` per voxel. With
    ``screen``, targets that :class:`WristScreen` certifies unreachable skip the solver (the
    result is the same). A fresh solver per chunk keeps the task pure (its result cannot depend
    on which chunks the worker ran before); building one costs milliseconds.
    """
    t0 = time.perf_counter()
    robot = cached_robot(spec)
    m, k = len(centers), max(len(orientations), 1)
    if position_only:
        P, R = np.asarray(centers, dtype=float), None
    else:
        P = np.repeat(centers, k, axis=0)
        R = np.tile(orientations, (m, 1, 1))
    todo = (~cached_screen(spec).impossible(P, R) if screen
            else np.ones(len(P), dtype=bool))
    rows = np.flatnonzero(todo)
    ok = np.zeros(len(P), dtype=bool)
    q = np.full((len(P), robot.nq), np.nan)
    if position_only:
        solver = IKSolver(robot)
        for i in rows:
            res = solver.solve(P[i])
            if res.success:
                ok[i], q[i] = True, res.q
    elif len(rows):
        res = solve_srs_batch(robot, P[rows], R[rows], threads=1)
        good = np.asarray(res.success, dtype=bool)
        ok[rows[good]], q[rows[good]] = True, res.q[good]
    ok, q = ok.reshape(m, k), q.reshape(m, k, robot.nq)
    w = None
    if manipulability:
        w = np.full(ok.shape, np.nan)
        w[ok] = yoshikawa(robot, q[ok], position_only)
    return ChunkResult(index, ok, q, w, time.perf_counter() - t0)


# --- the map ---------------------------------------------------------------------------------
@dataclass
class RunStats:
    """How a map was computed (not part of the map: these vary from run to run)."""

    engine: str  # "in-process", "local processes", "local threads" or the scheduler address
    workers: int  # Dask workers (0 in process)
    elapsed: float  # wall time of the solves, seconds (cluster start-up excluded)
    chunk_seconds: np.ndarray  # compute time of each chunk in its worker
    startup: float = 0.0  # cluster start or connection, seconds

    @property
    def cpu_seconds(self) -> float:
        return float(np.sum(self.chunk_seconds))


@dataclass
class ReachMap:
    """A reachability map: which of ``K`` attitudes the tool takes at each voxel.

    Attributes
    ----------
    robot : str
        The robot argument (anything :func:`catenary_pin.load_robot` accepts).
    resolution, center, radius
        The :class:`~catenary_pin.reach.grid.VoxelGrid`: voxel side, shoulder point, reach.
    centers : (M, 3) ndarray
        Voxel centres, world (robot base) frame.
    orientations : (K, 3, 3) ndarray
        The attitudes tried at every voxel; ``(0, 3, 3)`` for a position-only map.
    reachable : (M, K) bool ndarray
        Pose solved and confirmed by Pinocchio FK, inside the joint limits (``K = 1`` column for
        a position-only map).
    q : (M, K, nq) ndarray
        The configuration found, NaN where unreachable.
    reachability : (M,) ndarray
        The reachability index :math:`D(v) = |\\{k : (v, R_k)\\ \\text{reachable}\\}| / K`
        (Zacharias et al. 2007); 0 or 1 for a position-only map.
    manipulability : (M,) ndarray or None
        Mean Yoshikawa manipulability over the reachable poses of each voxel (NaN where none).
    """

    robot: str
    resolution: float
    center: np.ndarray
    radius: float
    centers: np.ndarray
    orientations: np.ndarray
    reachable: np.ndarray
    q: np.ndarray
    reachability: np.ndarray
    manipulability: np.ndarray | None = None
    position_only: bool = False
    tool_axis: np.ndarray | None = None
    version: str = __version__
    chunk_poses: int = DEFAULT_CHUNK_POSES
    stats: RunStats | None = field(default=None, compare=False)

    @property
    def grid(self) -> VoxelGrid:
        g = self.__dict__.get("_grid")
        if g is None:
            g = VoxelGrid.around(self.center, self.radius, self.resolution)
            if not np.array_equal(g.centers, self.centers):
                raise InvalidArgumentError("map", "its voxel centres are not those of its grid")
            self.__dict__["_grid"] = g
        return g

    @property
    def poses(self) -> int:
        return int(self.reachable.size)

    @property
    def reachable_fraction(self) -> float:
        return float(self.reachable.mean()) if self.reachable.size else 0.0

    def arrays(self) -> dict[str, np.ndarray]:
        """The ``.npz`` contents (see :meth:`save`)."""
        out = {
            "centers": self.centers, "orientations": self.orientations,
            "reachable": self.reachable, "q": self.q, "reachability": self.reachability,
            "robot": np.array(self.robot), "resolution": np.array(float(self.resolution)),
            "version": np.array(self.version), "center": self.center,
            "radius": np.array(float(self.radius)),
            "position_only": np.array(bool(self.position_only)),
            "tool_axis": (np.full(3, np.nan) if self.tool_axis is None
                          else np.asarray(self.tool_axis, dtype=float)),
            "chunk_poses": np.array(int(self.chunk_poses)),
        }
        if self.manipulability is not None:
            out["manipulability"] = self.manipulability
        if self.stats is not None:
            out["workers"] = np.array(int(self.stats.workers))
            out["elapsed"] = np.array(float(self.stats.elapsed))
            out["chunk_seconds"] = np.asarray(self.stats.chunk_seconds, dtype=float)
        return out

    def save(self, path: str | os.PathLike) -> Path:
        """Write the map as a compressed ``.npz`` (no pickles: strings are numpy unicode)."""
        path = Path(path)
        with open(path, "wb") as f:  # a file object: numpy would append ".npz" to a bare name
            np.savez_compressed(f, **self.arrays())
        return path

    @classmethod
    def load(cls, path: str | os.PathLike) -> ReachMap:
        """Read a map written by :meth:`save`."""
        try:
            with np.load(path, allow_pickle=False) as z:
                d = {k: z[k] for k in z.files}
        except (OSError, ValueError) as e:
            raise InvalidArgumentError("map", f"cannot read {os.fspath(path)!r}: {e}") from None
        missing = [k for k in NPZ_KEYS + ("center", "radius") if k not in d]
        if missing:
            raise InvalidArgumentError("map", f"{os.fspath(path)!r} is not a reachability map "
                                       f"(missing {', '.join(missing)})")
        axis = d.get("tool_axis")
        stats = None
        if "chunk_seconds" in d:
            stats = RunStats("file", int(d["workers"]), float(d["elapsed"]), d["chunk_seconds"])
        return cls(
            robot=str(d["robot"]), resolution=float(d["resolution"]), center=d["center"],
            radius=float(d["radius"]), centers=d["centers"], orientations=d["orientations"],
            reachable=d["reachable"], q=d["q"], reachability=d["reachability"],
            manipulability=d.get("manipulability"),
            position_only=bool(d.get("position_only", False)),
            tool_axis=None if axis is None or np.isnan(axis).all() else axis,
            version=str(d["version"]),
            chunk_poses=int(d.get("chunk_poses", DEFAULT_CHUNK_POSES)), stats=stats,
        )

    def same_map(self, other: ReachMap) -> bool:
        """True when every array of the map proper is equal bit for bit (NaN equal to NaN)."""
        a, b = self.arrays(), other.arrays()
        skip = {"workers", "elapsed", "chunk_seconds", "chunk_poses"}  # how, not what
        if set(a) - skip != set(b) - skip:
            return False
        return all(_same_bits(a[k], b[k]) for k in a if k not in skip)


def _same_bits(x: np.ndarray, y: np.ndarray) -> bool:
    x, y = np.asarray(x), np.asarray(y)
    if x.shape != y.shape or x.dtype != y.dtype:
        return False
    if x.dtype.kind in "fc":
        return x.tobytes() == y.tobytes()
    return bool(np.array_equal(x, y))


# --- planning and running --------------------------------------------------------------------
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
    screen: bool = True

    @property
    def poses_per_voxel(self) -> int:
        return 1 if self.position_only else len(self.orientations)

    def chunk_args(self, i: int) -> tuple:
        a, b = self.chunks[i]
        return (self.spec, i, self.grid.centers[a:b], self.orientations, self.position_only,
                self.manipulability, self.screen)


def plan_map(robot, resolution: float, orientations: int = 50, *, position_only: bool = False,
             tool_axis=None, manipulability: bool = False,
             chunk_poses: int = DEFAULT_CHUNK_POSES, ee_frame: str | None = None,
             tolerance: float | None = None, screen: bool = True) -> MapPlan:
    """Validate the arguments and cut the map into chunks (see :func:`compute_map`)."""
    if isinstance(robot, Robot):
        raise InvalidArgumentError("robot", "pass the name or URDF path (what load_robot "
                                   "accepts): workers load the robot themselves")
    if not isinstance(robot, (str, os.PathLike)):
        raise InvalidArgumentError("robot", f"expected a robot name or a URDF path, got "
                                   f"{type(robot).__name__}")
    spec = RobotSpec(os.fspath(robot), ee_frame, tolerance)
    r = cached_robot(spec)
    check_srs(r)
    k = _count(orientations, "orientations")
    chunk_poses = _count(chunk_poses, "chunk_poses")
    axis = None if tool_axis is None else as_axis(tool_axis, "tool_axis")
    grid = VoxelGrid.around(shoulder(r), r.reach, resolution)
    R = np.zeros((0, 3, 3)) if position_only else orientation_set(k, axis)
    per_voxel = 1 if position_only else k
    step = max(1, chunk_poses // per_voxel)
    chunks = tuple((a, min(a + step, len(grid))) for a in range(0, len(grid), step))
    return MapPlan(spec, grid, R, bool(position_only), bool(manipulability), axis, chunk_poses,
                   chunks, r.nq, bool(screen))


def compute_map(robot, resolution: float, orientations: int = 50, *,
                position_only: bool = False, tool_axis=None, manipulability: bool = False,
                workers: int | None = None, scheduler: str | None = None,
                processes: bool = True, chunk_poses: int = DEFAULT_CHUNK_POSES,
                retries: int = 3, progress: bool = False, ee_frame: str | None = None,
                tolerance: float | None = None, screen: bool = True) -> ReachMap:
    """Compute a reachability map.

    Parameters
    ----------
    robot : str or path
        Anything :func:`catenary_pin.load_robot` accepts (with ``ee_frame``, ``tolerance``); an
        S-R-S arm.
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
        this process without Dask. Ignored with ``scheduler``.
    scheduler : str, optional
        Address of a running Dask scheduler (``tcp://HOST:PORT``) to send the chunks to.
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
        Skip the solver for targets certified unreachable by :class:`WristScreen` (the map is
        the same either way; ``False`` solves every pair).

    Returns
    -------
    ReachMap
        With :attr:`ReachMap.stats` describing the run.
    """
    plan = plan_map(robot, resolution, orientations, position_only=position_only,
                    tool_axis=tool_axis, manipulability=manipulability, chunk_poses=chunk_poses,
                    ee_frame=ee_frame, tolerance=tolerance, screen=screen)
    if isinstance(retries, bool) or not isinstance(retries, int) or retries < 0:
        raise InvalidArgumentError("retries", f"must be a non-negative integer, got {retries!r}")
    if workers is not None and (isinstance(workers, bool) or not isinstance(workers, int)
                                or workers < 0):
        raise InvalidArgumentError("workers", f"must be a non-negative integer, got {workers!r}")
    if scheduler is not None:
        return run_plan(plan, scheduler=scheduler, retries=retries, progress=progress)
    if workers == 0:
        return run_plan(plan, progress=progress)
    return run_plan(plan, workers=workers or os.cpu_count() or 1, processes=processes,
                    retries=retries, progress=progress)


def run_plan(plan: MapPlan, *, workers: int = 0, scheduler: str | None = None,
             processes: bool = True, retries: int = 3, progress: bool = False,
             client=None) -> ReachMap:
    """Run the chunks of ``plan``: in process (``workers=0``, no scheduler), on an embedded
    ``LocalCluster`` of ``workers``, on the cluster at ``scheduler``, or on a given ``client``."""
    t_start = time.perf_counter()
    if client is None and scheduler is None and workers == 0:
        t0 = time.perf_counter()
        results = (solve_chunk(*plan.chunk_args(i)) for i in range(len(plan.chunks)))
        out = _assemble(plan, results, progress)
        stats = RunStats("in-process", 0, time.perf_counter() - t0, out[-1])
    else:
        out, stats = _run_dask(plan, client, scheduler, workers, processes, retries, progress)
    stats.startup = max(0.0, time.perf_counter() - t_start - stats.elapsed)
    reachable, q, w, _ = out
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


def _assemble(plan: MapPlan, results, progress: bool) -> tuple:
    """Put chunk results in place by index; returns (reachable, q, w, chunk_seconds).

    The progress bar starts here, once the engine is up (a failed connection prints only its
    error)."""
    from tqdm import tqdm

    M, K = len(plan.grid), plan.poses_per_voxel
    reachable = np.zeros((M, K), dtype=bool)
    q = np.full((M, K, plan.nq), np.nan)
    w = np.full((M, K), np.nan) if plan.manipulability else None
    seconds = np.zeros(len(plan.chunks))
    with tqdm(total=M * K, unit="pose", unit_scale=True, file=sys.stderr,
              disable=not progress, smoothing=0.1, desc="reach") as bar:
        for res in results:
            a, b = plan.chunks[res.index]
            reachable[a:b], q[a:b] = res.reachable, res.q
            if w is not None:
                w[a:b] = res.manipulability
            seconds[res.index] = res.seconds
            bar.update((b - a) * K)
    return reachable, q, w, seconds


def _run_dask(plan, client, scheduler, workers, processes, retries, progress):
    try:
        from distributed import Client, LocalCluster, as_completed
    except ImportError as e:  # pragma: no cover - a dependency of the package
        raise CatenaryError(f"the Dask engine needs dask[distributed]: {e}") from None
    from dask.base import tokenize

    own_client, cluster = False, None
    try:
        if client is None:
            if scheduler is not None:
                if not isinstance(scheduler, str) or not scheduler:
                    raise InvalidArgumentError("scheduler", f"expected an address such as "
                                               f"tcp://127.0.0.1:8786, got {scheduler!r}")
                try:
                    client = Client(scheduler, timeout="10s")
                except (OSError, TimeoutError, ValueError) as e:
                    raise InvalidArgumentError("scheduler", f"cannot connect to {scheduler}: "
                                               f"{e}") from None
                engine = scheduler
            else:
                # Loopback only: the embedded cluster serves no one else.
                where = {"host": "127.0.0.1"} if processes else {}  # threads: inproc://
                cluster = LocalCluster(n_workers=workers, threads_per_worker=1,
                                       processes=processes, dashboard_address=None,
                                       silence_logs=40, **where)
                client = Client(cluster)
                engine = "local processes" if processes else "local threads"
            own_client = True
        else:
            engine = str(getattr(client, "scheduler", None) and client.scheduler.address)
        n_workers = len(client.scheduler_info().get("workers", {}))
        t0 = time.perf_counter()
        token = tokenize(plan.spec, plan.grid.center, plan.grid.resolution, plan.grid.radius,
                         plan.orientations, plan.position_only, plan.manipulability,
                         plan.chunks, plan.screen)
        futures = [client.submit(solve_chunk, *plan.chunk_args(i), retries=retries,
                                 key=f"catenary-reach-{token}-{i}")
                   for i in range(len(plan.chunks))]

        def gathered() -> Iterator[ChunkResult]:
            for fut in as_completed(futures):
                res = fut.result()
                fut.release()
                yield res

        out = _assemble(plan, gathered(), progress)
        n_workers = max(n_workers, len(client.scheduler_info().get("workers", {})))
        return out, RunStats(engine, n_workers, time.perf_counter() - t0, out[-1])
    finally:
        if own_client and client is not None:
            client.close()
        if cluster is not None:
            cluster.close()


def projected_hours(stats: RunStats, poses: int, target: float = 1e8) -> float:
    """Hours one worker process would spend on ``target`` poses at this run's per-chunk cost.

    :math:`T = \\text{target} \\cdot \\sum_c t_c / N`, with :math:`t_c` the compute time of chunk
    :math:`c` in its worker and :math:`N` the poses of the run: the mean cost per pose over the
    whole ball, boundary and interior in their proportions. Divide by the worker count for a
    cluster (chunks are independent).
    """
    return target * stats.cpu_seconds / max(poses, 1) / 3600.0


def summary_table(m: ReachMap) -> str:
    """The CLI's summary: poses, rate, workers, reachable fraction, projection."""
    s = m.stats
    rows = [("robot", m.robot), ("voxels", f"{len(m.centers)} at {m.resolution:g}"),
            ("orientations", "position only" if m.position_only else str(len(m.orientations))),
            ("poses", f"{m.poses}")]
    if s is not None:
        rate = m.poses / s.elapsed if s.elapsed > 0 else math.inf
        per = s.cpu_seconds / max(len(s.chunk_seconds), 1)
        rows += [("engine", s.engine), ("workers", str(s.workers)),
                 ("start-up", f"{s.startup:.2f} s"), ("solve time", f"{s.elapsed:.2f} s"),
                 ("poses/s", f"{rate:,.0f}"),
                 ("poses/s per worker", f"{m.poses / s.cpu_seconds:,.0f}"
                  if s.cpu_seconds > 0 else "-"),
                 ("chunks", f"{len(s.chunk_seconds)} of ~{m.chunk_poses} poses, "
                  f"{per:.3f} s each"),
                 ("1e8 poses, one worker", f"{projected_hours(s, m.poses):.2f} h")]
    rows += [("reachable poses", f"{100 * m.reachable_fraction:.2f} %"),
             ("voxels reachable", f"{100 * float(np.mean(m.reachability > 0)):.2f} %")]
    if m.manipulability is not None and np.isfinite(m.manipulability).any():
        rows.append(("mean manipulability", f"{np.nanmean(m.manipulability):.4g}"))
    width = max(len(a) for a, _ in rows)
    return "\n".join(f"{a:<{width}}  {b}" for a, b in rows)
