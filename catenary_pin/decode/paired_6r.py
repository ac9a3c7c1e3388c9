"""6R chains whose axes meet in consecutive pairs: a 1-D search, exact at every root.

Baxter's last six joints (s1-e0, e1-w0, w1-w2) have no three axes meeting and none parallel, so
no Pieper closed form applies; but their axes meet two by two, at points ``A`` (axes 1, 2),
``B`` (axes 3, 4) and ``C`` (axes 5, 6), all read off the axis lines. With the product of
exponentials ``G = T M^-1 = E_1 ... E_6`` (:mod:`catenary_pin.decode.screw`):

* ``E_5 E_6`` fix ``C``, so ``E_1 E_2 E_3 E_4 C = C' = G C``;
* ``E_1 E_2`` fix ``A`` and keep distances to it, so ``|E_3 E_4 C - A| = |C' - A|``.

Each value of ``t_4`` therefore gives ``t_3`` in closed form (subproblem 3, two roots), then
``t_1, t_2`` (subproblem 2, two roots): four branches. What is left is the attitude,
``R' = (R_1 R_2 R_3 R_4)^T R_G = R_5 R_6``, which rotations about axes 5 and 6 reach only if

    g(t_4) = w_5 . (R' w_6) - w_5 . w_6 = 0

(``R_5 R_6 w_6 = R_5 w_6`` keeps its angle to ``w_5``). So the whole 6R problem is a scalar
equation in one angle on four branches: ``t_4`` is sampled over the circle, every sign change of
``g`` on a branch (a branch that ends between samples followed to its end) is refined by regula
falsi, and ``t_5, t_6`` follow by subproblem 1 (:mod:`catenary_pin.decode.paired_kernel`).
Every root is exact to rounding and confirmed by FK here; a root that ``g`` only touches (a
double root, a singular configuration) can be missed, so a miss is "not found", never "out of
reach".
"""

from __future__ import annotations

import numpy as np

from catenary_pin.decode.screw import ScrewChain
from catenary_pin.decode.six_r import FK_TOL, _meet, _newton, _unique, wrap
from catenary_pin.errors import UnsupportedStructureError

#: Samples of ``t_4`` over the circle, and regula falsi steps per root.
SAMPLES, STEPS = 32, 40
#: Pairs of axes (0-based) that meet.
PAIRS = ((0, 1), (2, 3), (4, 5))


def paired_defect(chain: ScrewChain) -> float:
    """Largest miss distance of the pairs (1, 2), (3, 4), (5, 6) (inf if a pair is parallel)."""
    if chain.n != 6 or not np.all(chain.revolute):
        return np.inf
    return max(_meet(chain.axes, chain.points, i, j)[1] for i, j in PAIRS)


class PairedSixRSolver:
    """All IK solutions of a 6R chain with axes meeting in pairs that a 1-D search finds.

    ``solve_many(targets)`` takes (m, 4, 4) placements and returns ``m`` arrays (k_i, 6) of
    chain angles, each reproducing its target by ``fk`` to ``FK_TOL``.
    """

    kind = "paired"

    def __init__(self, chain: ScrewChain, tol: float = 1e-9, samples: int = SAMPLES):
        defect = paired_defect(chain)
        if not defect <= tol:
            raise UnsupportedStructureError(
                f"6R chain whose axes do not meet in pairs (1, 2), (3, 4), (5, 6): miss "
                f"{defect:.3g} (tolerance {tol:.3g})")
        self.chain, self.defect, self.samples = chain, defect, int(samples)
        w, r = chain.axes, chain.points
        self.w = np.ascontiguousarray(w)
        A, B, C = (_meet(w, r, i, j)[0] for i, j in PAIRS)
        v = np.cross(w[5], np.eye(3)[np.argmin(np.abs(w[5]))])
        self._points = np.array([A, B, C, v / np.linalg.norm(v)])
        self._tip_inv = np.linalg.inv(chain.tip)

    def candidates_many(self, targets: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Unverified roots: angles (k, 6) and the index (k,) of the target of each."""
        from catenary_pin.decode.paired_kernel import paired_roots  # compiled on first use

        G = np.ascontiguousarray(np.asarray(targets, dtype=float) @ self._tip_inv)
        cap = 16 * len(G) + 64  # a 6R pose has at most 16 solutions
        Q, idx = np.empty((cap, 6)), np.empty(cap, dtype=np.int64)
        n = paired_roots(self.w, self._points, G, self.samples, STEPS, Q, idx, -np.inf, np.inf)
        return wrap(Q[:n]), idx[:n]

    def solve_many(self, targets: np.ndarray, unique: bool = True) -> list[np.ndarray]:
        """All solutions found, one array (k_i, 6) per target (m, 4, 4); ``unique=False``
        leaves a root found twice (from both ends of a branch) twice."""
        targets = np.asarray(targets, dtype=float)
        q, idx = self.candidates_many(targets)
        out = [np.empty((0, 6)) for _ in range(len(targets))]
        if not len(q):
            return out
        ts = self.chain.fk_many(q)
        err = np.max(np.abs(ts[:, :3, :] - targets[idx, :3, :]).reshape(len(q), -1), axis=1)
        good = err <= FK_TOL
        for i in np.flatnonzero(~good):  # a root the search left a little off: polish it
            q[i], good[i] = _newton(self.chain, q[i], targets[idx[i]])
        q, idx = wrap(q[good]), idx[good]
        starts = np.searchsorted(idx, np.arange(len(targets) + 1))  # idx is sorted
        for k in range(len(targets)):
            if starts[k + 1] > starts[k]:
                out[k] = q[starts[k]:starts[k + 1]]
                out[k] = _unique(out[k]) if unique else out[k]
        return out

    def solve(self, target: np.ndarray) -> np.ndarray:
        """All solutions found (k, 6) of one target (4, 4)."""
        return self.solve_many(np.asarray(target, dtype=float)[None])[0]
