"""The exact box-constrained least-squares step of the limit-bounded polish
(:func:`catenary_pin.ik.refine.refine_bounded`), compiled: a repair takes tens of these steps,
each a handful of least-squares solves of a dozen rows, and in numpy their call overhead was
most of a searched arm's position target (Centauro: 0.48 of 0.65 s over 100 targets)."""

from __future__ import annotations

import numpy as np

from catenary_pin._numba_cache import jit

_EPS = 2.220446049250313e-16


@jit(nogil=True, fastmath=False)
def box_lstsq(A, b, lo, hi, max_iter=60):
    """:math:`\\min_x \\|Ax - b\\|` s.t. ``lo <= x <= hi`` (with ``lo <= 0 <= hi``), exactly.

    A primal active-set method from ``x = 0``: each free subproblem is an ordinary
    least-squares solve on the free columns of ``A`` (SVD, not the normal equations), so a
    nearly singular direction is solved to rounding error instead of the tolerance of an
    iterative QP; a bound is released when its multiplier has the wrong sign. For the few
    variables of an arm this terminates in a handful of solves."""
    m, n = A.shape
    x = np.zeros(n)
    at = np.zeros(n, dtype=np.int64)  # -1 at the lower bound, +1 at the upper, 0 free
    scale = 1.0 + np.max(np.abs(A.T @ b))
    optimal = False  # x is the optimum of the current free subproblem
    for _ in range(max_iter):
        if optimal or not np.any(at == 0):
            if not np.any(at != 0):
                break  # no bound active: the unconstrained optimum
            grad = A.T @ (A @ x - b)
            i, worst = -1, 1e-13 * scale
            for j in range(n):
                w = -grad[j] if at[j] < 0 else (grad[j] if at[j] > 0 else 0.0)
                if w > worst:
                    i, worst = j, w
            if i < 0:
                break
            at[i] = 0  # its multiplier says the optimum lies inside: release it
        free = np.nonzero(at == 0)[0]
        r = b.copy()
        for j in range(n):
            if at[j] != 0:
                r -= A[:, j] * x[j]
        z = x.copy()
        Af = np.ascontiguousarray(A[:, free])
        z[free] = np.linalg.lstsq(Af, r, _EPS * max(m, len(free)))[0]
        p = z - x
        i, least = -1, np.inf
        for j in free:
            room = np.inf
            if p[j] < 0:
                room = max((lo[j] - x[j]) / p[j], 0.0)
            elif p[j] > 0:
                room = max((hi[j] - x[j]) / p[j], 0.0)
            if room < least:
                i, least = j, room
        if least >= 1.0:
            x, optimal = z, True
            continue
        x = x + least * p
        x[i] = lo[i] if p[i] < 0 else hi[i]
        at[i] = -1 if p[i] < 0 else 1
        optimal = False
    return np.minimum(np.maximum(x, lo), hi)
