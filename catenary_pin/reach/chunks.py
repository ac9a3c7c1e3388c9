"""One chunk of a reachability map: the robot a worker loads itself, and the solve of every
(voxel, attitude) pair of a run of voxels.

S-R-S arms go through the batch kernel (:func:`catenary_pin.solve_srs_batch`), which decides
reachable and unreachable poses in compiled code; every other kind the solver supports goes
through :class:`catenary_pin.IKSolver` pose by pose (the generic path). Either way every stored
configuration is confirmed by Pinocchio FK, and a chunk is a pure function of its inputs, so the
map is the same bit for bit on any engine and worker count.
"""

from __future__ import annotations

import threading
import time
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from catenary_pin import IKSolver, Robot, UnsupportedStructureError, load_robot, solve_srs_batch

#: Kinds mapped pose by pose through IKSolver (full poses where the kind takes an attitude).
#: A cart's base slides on its track, so no ball about a fixed point bounds its reach: not mapped.
GENERIC_KINDS = {"planar": False, "offset_srs": True, "six_r": True}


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


def map_kind(robot: Robot, position_only: bool) -> str:
    """How a map of ``robot`` is solved: ``"srs"`` (the batch kernel, full poses), ``"pose"``
    (IKSolver per full pose) or ``"position"`` (IKSolver per position target).

    Raises
    ------
    UnsupportedStructureError
        A kind the solver cannot map (or full poses for a kind that takes positions only).
    """
    if robot.kind == "srs" and not position_only:
        return "srs"
    if robot.kind == "srs" or (robot.kind in GENERIC_KINDS and position_only):
        return "position"
    if GENERIC_KINDS.get(robot.kind):
        return "pose"
    if robot.kind in GENERIC_KINDS:
        raise UnsupportedStructureError(
            f"a {robot.kind} robot ({robot.name!r}) takes position targets only: map it with "
            f"position_only=True (--position-only)")
    raise UnsupportedStructureError(f"reachability maps do not support robots of kind "
                                    f"{robot.kind!r} ({robot.name!r})")


def base_point(robot: Robot) -> np.ndarray:
    """The centre of the map's ball: node 0 (the shoulder S of an S-R-S arm, where the first
    three joint axes meet, which does not move with ``q``), at the neutral configuration,
    cleaned of rounding noise below ``1e-12`` times the reach."""
    s = np.asarray(robot.nodes(robot.neutral())[0], dtype=float).reshape(3)
    return np.where(np.abs(s) < 1e-12 * max(1.0, robot.reach), 0.0, s)


shoulder = base_point  # the name of earlier releases


@dataclass
class ChunkResult:
    """What one task sends back: rows ``[start, stop)`` of the map (the arrays are None when the
    task wrote them into the store itself)."""

    index: int
    reachable: np.ndarray | None  # (n, K') bool
    q: np.ndarray | None  # (n, K', nq) float32, NaN where unreachable
    manipulability: np.ndarray | None  # (n, K'), NaN where unreachable
    seconds: float  # compute time of the chunk in its worker
    reached: int = 0  # reachable poses of the chunk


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
        J[i] = pin.computeFrameJacobian(robot.model, robot.data, np.asarray(qi, dtype=float),
                                        robot.ee_frame_id, rf)[:rows]
    if len(q):
        out[:] = np.sqrt(np.maximum(np.linalg.det(J @ np.swapaxes(J, 1, 2)), 0.0))
    return out


def solve_chunk(spec: RobotSpec, index: int, centers: np.ndarray, orientations: np.ndarray,
                position_only: bool, manipulability: bool, threads: int | None = 1,
                store=None) -> ChunkResult:
    """Solve every (voxel, orientation) pair of ``centers`` x ``orientations`` (a Dask task).

    S-R-S full poses: one ``solve_srs_batch(robot, positions, rotations, threads=threads,
    float32=True)`` over the rows in voxel-major order (configurations rounded to float32 and
    then confirmed by FK). Other kinds: ``IKSolver(robot).solve`` per pose or per position. With
    ``store`` (a :class:`~catenary_pin.reach.store.StoreWriter`), the rows are written into the
    store's chunk ``index`` here and only the counts go back.
    """
    t0 = time.perf_counter()
    robot = cached_robot(spec)
    kind = map_kind(robot, position_only)
    m, k = len(centers), max(len(orientations), 1)
    if position_only:
        P, R = np.asarray(centers, dtype=float), None
    else:
        P = np.repeat(centers, k, axis=0)
        R = np.tile(orientations, (m, 1, 1))
    if kind == "srs":
        res = solve_srs_batch(robot, P, R, threads=threads, float32=True)
        ok = np.asarray(res.success, dtype=bool)
        q = res.q.astype(np.float32)
        q[~ok] = np.nan
    else:
        ok, q = _solve_generic(robot, P, R)
    ok, q = ok.reshape(m, k), q.reshape(m, k, robot.nq)
    w = None
    if manipulability:
        w = np.full(ok.shape, np.nan)
        w[ok] = yoshikawa(robot, q[ok], position_only)
    reached = int(ok.sum())
    if store is not None:
        store.write(index, ok, q, w)
        return ChunkResult(index, None, None, None, time.perf_counter() - t0, reached)
    return ChunkResult(index, ok, q, w, time.perf_counter() - t0, reached)


def _solve_generic(robot: Robot, P: np.ndarray, R: np.ndarray | None):
    """Pose by pose through a fresh IKSolver (pure: nothing carried between chunks); each
    success is FK-confirmed by the solver, and its float32 rounding again here."""
    solver = IKSolver(robot, compile="eager")  # a map is a long run: its kernels at once
    ok = np.zeros(len(P), dtype=bool)
    q = np.full((len(P), robot.nq), np.nan, dtype=np.float32)
    tol = (max(solver.pos_tol, 1e-5 * max(1.0, robot.reach)), 1e-5)
    # Beyond the reach from node 0 (the chain's length, plus the structure's defect) no
    # configuration exists: the solver's certificate, without its search.
    st = robot.structure
    margin = 1e-6 * max(1.0, robot.reach) + 8.0 * st.residual + st.tolerance
    far = np.linalg.norm(P - base_point(robot), axis=1) > robot.reach + margin
    for i in np.flatnonzero(~far):
        res = solver.solve(P[i]) if R is None else solver.solve(P[i], R[i])
        if not res.success:
            continue
        q32 = np.asarray(res.q, dtype=np.float32)
        pe, oe = solver.ctx.fk_errors(q32.astype(float), P[i], None if R is None else R[i])
        if pe <= tol[0] and (R is None or oe <= tol[1]):
            ok[i], q[i] = True, q32
    return ok, q
