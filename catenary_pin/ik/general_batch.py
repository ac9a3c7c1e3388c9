"""Many targets of any arm in one call: :func:`solve_batch`.

S-R-S full poses go to :func:`catenary_pin.solve_srs_batch` (the compiled batch). Every other
case -- offset, 6-DOF and searched arms, position targets, planar chains, the cart -- is solved
target by target by :class:`~catenary_pin.IKSolver`, one solver per thread, threads claiming the
next target as they go. The kernels of the offset, 6-DOF and searched paths release the GIL, so
threads overlap their compiled parts; the Python around them does not. Each row is what the
scalar solver returns for it, confirmed by Pinocchio FK on the robot's frame.
"""

from __future__ import annotations

import itertools
import numbers
import os
import threading
import time

import numpy as np

from catenary_pin.errors import InvalidArgumentError
from catenary_pin.ik.batch import _STATUS_DTYPE, BatchResult, solve_srs_batch
from catenary_pin.ik.solver import IKSolver
from catenary_pin.robots.model import Robot
from catenary_pin.validate import real_array

#: Kinds whose solves are mostly compiled code (the searched arms' kernels), threaded by
#: default: Baxter 247 -> 313 full poses/s on 2 threads; the Panda's 15,000/s fell to 13,000
#: (its solve is mostly Python, which holds the GIL), so other kinds default to one thread.
THREADED = ("searched_six_r",)


def _targets(positions, rotations, dim: int):
    P = real_array(positions, "positions")
    if P.ndim != 2 or P.shape[1] != dim:
        raise InvalidArgumentError("positions", f"expected shape (N, {dim}), got {P.shape}")
    if not np.isfinite(P).all():
        raise InvalidArgumentError("positions", "contain NaN or infinite values")
    if rotations is None:
        return P, None
    R = real_array(rotations, "rotations")
    if R.shape != (len(P), 3, 3):
        raise InvalidArgumentError("rotations", f"expected shape ({len(P)}, 3, 3), got "
                                   f"{R.shape}")
    return P, R


def solve_batch(robot: Robot, positions, rotations=None, threads: int | None = None,
                **options) -> BatchResult:
    """IK for ``N`` targets of any robot: ``positions`` (N, 3) (a planar chain's (N, 2) plane
    coordinates too), ``rotations`` (N, 3, 3) or None for position targets.

    ``options`` are :class:`~catenary_pin.IKOptions` fields, as for :class:`~catenary_pin.
    IKSolver`; ``threads`` defaults to the CPU count (at most 8) for the kinds of
    :data:`THREADED`, else 1. Rows that fail keep the
    solver's failed configuration and say why in ``status``; ``fallback`` is all True here
    (every row went through the scalar solver) except where the S-R-S batch settled it.
    """
    if not isinstance(robot, Robot):
        raise InvalidArgumentError("robot", f"expected a catenary_pin Robot, got {type(robot)!r}")
    if threads is not None and (isinstance(threads, bool)
                                or not isinstance(threads, numbers.Integral) or threads < 1):
        raise InvalidArgumentError("threads", f"must be a positive integer, got {threads!r}")
    dim = 2 if robot.kind == "planar" and np.shape(positions)[-1:] == (2,) else 3
    P, R = _targets(positions, rotations, dim)
    if robot.kind == "srs" and R is not None and not options:
        return solve_srs_batch(robot, P, R, threads=threads)
    t0 = time.perf_counter()
    n = len(P)
    default = min(os.cpu_count() or 1, 8) if robot.kind in THREADED else 1
    used = max(1, min(n, int(threads) if threads else default))
    solvers = [IKSolver(robot, **options) for _ in range(used)]  # options checked here
    q = np.tile(robot.neutral(), (n, 1))
    success = np.zeros(n, dtype=bool)
    status = np.empty(n, dtype=_STATUS_DTYPE)
    pos_err = np.full(n, np.inf)
    rot_err = np.full(n, np.nan)
    rows = itertools.count()  # next() on a count is atomic under the GIL
    errors: list[BaseException] = []

    def work(solver):
        try:
            for i in iter(rows.__next__, None):
                if i >= n or errors:
                    return
                res = solver.solve(P[i], None if R is None else R[i])
                q[i], success[i], status[i] = res.q, res.success, res.status
                pos_err[i], rot_err[i] = res.position_error, res.orientation_error
        except BaseException as e:  # surfaced on the calling thread
            errors.append(e)

    if used == 1:
        work(solvers[0])
    else:
        pool = [threading.Thread(target=work, args=(s,), daemon=True) for s in solvers]
        for t in pool:
            t.start()
        try:
            for t in pool:
                t.join()
        except KeyboardInterrupt:  # the workers stop at their next row
            errors.append(KeyboardInterrupt())
            raise
    if errors:
        raise errors[0]
    return BatchResult(q=q, success=success, status=status, position_error=pos_err,
                       orientation_error=rot_err, fallback=np.ones(n, dtype=bool),
                       solve_time=time.perf_counter() - t0, threads=used)
