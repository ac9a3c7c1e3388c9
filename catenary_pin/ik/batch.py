"""Many full-pose S-R-S targets in one call.

For a full pose the node problem has one free node, the elbow, and its solution is closed form
(:func:`catenary_pin.nodes.elbow.elbow_closed_form`): the minimiser of the linear field over
the circle where :math:`|E - S| = r_1` and :math:`|W - E| = r_2` meet. Decoding is closed form
too, so a whole batch is the compiled kernel of :mod:`catenary_pin.decode.kernel` over the rows
on threads that release the GIL and claim row chunks from an atomic counter
(:mod:`catenary_pin.decode.atomics`), so that they never wait for the GIL between chunks; no
convex solver runs.

Every configuration is then checked by Pinocchio FK, one ``pin.forwardKinematics`` call per
target, on the calling thread while the kernel threads solve the next chunks (Pinocchio's Python
calls hold the GIL; the kernel does not). The placement of the end effector's parent joint is
read straight from the Pinocchio Data that the call wrote
(:meth:`~catenary_pin.decode.kernel.PoseKernel.fk_joint_frames`) and the frame's fixed placement
applied in the compiled check, as Pinocchio's ``updateFramePlacement`` does, so that a target
costs one FK call and a 96-byte copy on that thread (the kernel writes the configurations
straight into the result). Targets the kernel does not settle
-- singular geometry (S, E, W aligned, a gimbal lock), no branch inside the limits on the elbow
circle, or not confirmed by FK -- go through :class:`catenary_pin.IKSolver` one by one
(previous-value rules, Gauss-Newton polish, failure reports), so the batch reports exactly what
the scalar solver would.
"""

from __future__ import annotations

import math
import numbers
import os
import threading
import time
import weakref
from dataclasses import dataclass

import numpy as np

from catenary_pin.decode.kernel import (
    BOUNDARY,
    FOUND,
    LIMITS,
    UNREACHABLE,
    chunk_done,
    confirm_rows,
    rotation_defects,
    solve_pose_chunks,
)
from catenary_pin.errors import InvalidArgumentError, UnsupportedStructureError
from catenary_pin.ik import result as st
from catenary_pin.ik.solver import IKSolver
from catenary_pin.robots.model import Robot
from catenary_pin.validate import as_vector, real_array

_STATUS_DTYPE = np.dtype(f"<U{max(map(len, st.STATUSES))}")
FLOAT32_TOL = 1e-5
"""FK tolerance of float32 configurations (metres per metre of reach, radians): rounding 7
angles of at most 2 pi to float32 moves the tip by at most about 7 * 3.7e-7 rad times the reach."""
CHUNKS_PER_THREAD = 16  # the kernel threads take chunks as they go: an even load
WAIT_S = 2e-5  # the FK thread's sleep while the next chunk is being solved


@dataclass
class BatchResult:
    """Arrays over the ``N`` targets (``q`` is ``(N, nq)``; failed rows hold the neutral q)."""

    q: np.ndarray
    success: np.ndarray
    status: np.ndarray
    position_error: np.ndarray
    orientation_error: np.ndarray
    fallback: np.ndarray  # rows settled by the scalar solver
    solve_time: float  # whole call, FK verification included
    threads: int = 1  # threads the kernel ran on

    @property
    def rate(self) -> float:
        """Targets per second of the whole call."""
        return len(self.q) / self.solve_time if self.solve_time > 0 else float("inf")


def solve_srs_batch(robot: Robot, positions, rotations, field=(0.0, 0.0, -1.0),
                    solver: IKSolver | None = None, threads: int | None = None, *,
                    float32: bool = False) -> BatchResult:
    """Full-pose IK for ``N`` targets at once (``positions`` (N, 3), ``rotations`` (N, 3, 3)).

    The elbow is the field's choice on its circle, as in :class:`~catenary_pin.IKSolver` with
    ``backend="closed_form"``; the compiled kernel (:mod:`catenary_pin.decode.kernel`) runs on
    ``threads`` threads (default: the CPU count, at most 8), and every success is confirmed by
    Pinocchio FK.

    Unreachable targets are decided in the compiled path too: no elbow circle (``infeasible``,
    the relaxation's certificate), or no configuration inside the limits on the elbow circle, in
    the 8 branches and on the joint-limit boundary (``joint_limits``): the searches the scalar
    solver runs (:mod:`catenary_pin.decode.boundary`; without the boundary search when
    ``solver`` was built with ``limit_boundary=False``). Only singular geometry, input the
    kernel does not take, and configurations that FK does not confirm go through the scalar
    solver, one by one.

    With ``float32``, every configuration is rounded to float32 before the FK check, so that
    what is confirmed is what a float32 store keeps; a rounded row that FK does not confirm is
    reported ``fk_mismatch``.
    """
    t0 = time.perf_counter()
    if not isinstance(robot, Robot) or robot.kind != "srs":
        raise UnsupportedStructureError("solve_srs_batch needs a spherical-revolute-spherical arm")
    P = _array(positions, "positions")
    Rt = _array(rotations, "rotations")
    if P.ndim != 2 or P.shape[1] != 3:
        raise InvalidArgumentError("positions", f"expected shape (N, 3), got {P.shape}")
    if Rt.shape != (len(P), 3, 3):
        raise InvalidArgumentError("rotations", f"expected shape ({len(P)}, 3, 3), got {Rt.shape}")
    if not np.isfinite(P).all():
        raise InvalidArgumentError("positions", "contain NaN or infinite values")
    if len(P):
        dev, det, total = rotation_defects(Rt)  # one pass, the finite test included
        if not math.isfinite(total) and not np.isfinite(Rt).all():
            raise InvalidArgumentError("rotations", "contain NaN or infinite values")
        if not dev <= 1e-6 or not det >= 0:
            raise InvalidArgumentError("rotations", "not all proper rotation matrices")
    if threads is not None and (isinstance(threads, bool)
                                or not isinstance(threads, numbers.Integral) or threads < 1):
        raise InvalidArgumentError("threads", f"must be a positive integer, got {threads!r}")
    field = as_vector(field, "field", 3)
    if solver is not None and not isinstance(solver, IKSolver):
        raise InvalidArgumentError("solver", f"expected an IKSolver, got {type(solver).__name__}")
    if solver is not None and solver.robot is not robot:
        raise InvalidArgumentError("solver", "belongs to another robot")
    fallback_solver = _Lazy(robot, field, solver)
    n = len(P)
    q_out = np.tile(robot.neutral(), (n, 1))
    pos_err = np.full(n, np.inf)
    rot_err = np.full(n, np.nan)
    success = np.zeros(n, dtype=bool)
    codes = np.full(n, -1, dtype=np.int64)  # -1: not solved by the kernel
    kernel, boundary, tol = _kernel_of(robot, solver)
    if float32:
        tol = (max(tol[0], FLOAT32_TOL * max(1.0, robot.reach)), max(tol[1], FLOAT32_TOL))
    used = 1
    if kernel is not None and n:
        used = _thread_count(n, None if threads is None else int(threads))
        M = kernel.frame_in_joint
        for a, b in _solved_chunks(P, Rt, kernel.with_field(field), kernel.L, kernel.slots,
                                   q_out, codes, used, boundary):
            # Pinocchio FK of the rows of the chunk [a, b) that the kernel settled, one target
            # after another, while the kernel threads solve the next chunks.
            c = codes[a:b]
            rows = a + np.flatnonzero((c == FOUND) | (c == BOUNDARY))
            if float32:
                q_out[rows] = q_out[rows].astype(np.float32)
            J = kernel.fk_joint_frames(q_out[rows])
            confirm_rows(J, M, rows, P, Rt, tol[0], tol[1], pos_err, rot_err, success)
    # Fixed-width strings (every status fits): an object array would cost a reference per row.
    status = np.full(n, st.SOLVER_ERROR, dtype=_STATUS_DTYPE)
    status[success] = st.SUCCESS
    status[codes == UNREACHABLE] = st.INFEASIBLE
    status[codes == LIMITS] = st.JOINT_LIMITS
    # Everything else, one by one through the scalar solver (singular cases, input the kernel
    # does not take, FK not confirmed: the scalar's polish and reports decide).
    fallback = ~success & (codes != UNREACHABLE) & (codes != LIMITS)
    for i in np.flatnonzero(fallback):
        res = fallback_solver.get().solve(P[i], Rt[i], field=field)
        q_out[i], pos_err[i], rot_err[i] = res.q, res.position_error, res.orientation_error
        status[i], success[i] = res.status, res.success
        if float32 and res.success:
            q_out[i] = q_out[i].astype(np.float32)
            pos_err[i], rot_err[i] = fallback_solver.get().ctx.fk_errors(q_out[i], P[i], Rt[i])
            if not (pos_err[i] <= tol[0] and rot_err[i] <= tol[1]):
                status[i], success[i] = st.FK_MISMATCH, False
    return BatchResult(q_out, success, status, pos_err, rot_err, fallback,
                       time.perf_counter() - t0, used)


class _Lazy:
    """The scalar solver of the rows the kernel does not settle, built on first use (building
    one costs milliseconds; most batches need none)."""

    def __init__(self, robot, field, solver):
        self.robot, self.field, self.solver = robot, field, solver

    def get(self) -> IKSolver:
        if self.solver is None:
            self.solver = IKSolver(self.robot, backend="closed_form", field=tuple(self.field))
        return self.solver


_KERNELS: dict[int, tuple[weakref.ref, IKSolver]] = {}  # id(robot): (robot, its solver)
_KERNELS_LOCK = threading.Lock()


def _kernel_of(robot: Robot, solver: IKSolver | None):
    """The compiled kernel, whether to search the limit boundary, and the FK tolerances
    ``(position, orientation)``: the given solver's, or those of a default closed-form solver
    kept per robot (only its kernel's read-only constants are used, so threads may share it).
    The kernel knows neither workspace half-spaces nor unlimited joints: such a solver has none,
    and its rows go one by one."""
    if solver is None:
        with _KERNELS_LOCK:
            ref, solver = _KERNELS.get(id(robot), (None, None))
            if ref is None or ref() is not robot:
                solver = IKSolver(robot, backend="closed_form")
                while len(_KERNELS) >= 8:  # the solver keeps its robot alive: a few at most
                    _KERNELS.pop(next(iter(_KERNELS)))
                _KERNELS[id(robot)] = (weakref.ref(robot), solver)
    # a batch is a long run: the kernel now, not after the compile policy's rent
    kernel = solver.compile_kernel() if not solver.options.halfspaces else None
    return (kernel, bool(solver.options.limit_boundary),
            (solver.pos_tol, solver.options.orientation_tolerance))


def _array(value, name: str) -> np.ndarray:
    """A float array, refusing strings, bools and complex numbers as the scalar solver does."""
    if type(value) is np.ndarray and value.dtype.kind == "f":
        return np.ascontiguousarray(value, dtype=float)
    return np.ascontiguousarray(real_array(value, name, "array"))


def _thread_count(n: int, threads: int | None) -> int:
    """The requested threads (default: the CPU count, at most 8), one per 2000 rows at most."""
    return min(threads or min(os.cpu_count() or 1, 8), max(1, n // 2000))


def _solved_chunks(P, Rt, G, L, slots, Q, codes, k, boundary):
    """Solve the rows with the kernel (:func:`~catenary_pin.decode.kernel.solve_pose_chunks`) on
    ``k`` threads, the configurations into ``Q``, yielding each chunk's bounds, in order, once
    its rows are written. The threads claim chunks from a shared counter and publish them by a
    flag per chunk (release/acquire), so they hold the GIL only to start and to end; the
    calling thread, which confirms the chunks by FK, sleeps while the next one is not ready."""
    n = len(P)
    if k <= 1:
        bounds = np.array([0, n], dtype=np.int64)
        solve_pose_chunks(P, Rt, G, L, slots, Q, codes, bounds, np.zeros(2, dtype=np.int64),
                          boundary)
        yield 0, n
        return
    bounds = np.linspace(0, n, CHUNKS_PER_THREAD * k + 1).astype(np.int64)
    n_chunks = len(bounds) - 1
    state = np.zeros(n_chunks + 1, dtype=np.int64)
    errors: list[BaseException] = []

    def work():
        try:
            solve_pose_chunks(P, Rt, G, L, slots, Q, codes, bounds, state, boundary)
        except BaseException as e:  # pragma: no cover - reported by the calling thread
            errors.append(e)

    pool = [threading.Thread(target=work, name=f"catenary-batch-{i}", daemon=True)
            for i in range(k)]
    for t in pool:
        t.start()
    try:
        for c in range(n_chunks):
            while not chunk_done(state, c):
                if errors or not any(t.is_alive() for t in pool):
                    if chunk_done(state, c):
                        break
                    raise errors[0] if errors else RuntimeError(
                        "the batch's kernel threads ended before solving every chunk")
                time.sleep(WAIT_S)
            yield int(bounds[c]), int(bounds[c + 1])
    finally:
        state[0] = n_chunks  # nothing left to claim: the threads end after their chunk
        for t in pool:
            t.join()
