"""Every closed-form IK solution of a 6R arm, compiled: the twin of
:class:`catenary_pin.decode.six_r.SixRSolver` (the reference, whose docstring has the math).

The same subproblems in the same order give the same candidates
(:func:`catenary_pin.decode.six_r_candidates.raw_candidates`, on the tuple algebra of
:mod:`catenary_pin.decode.six_r_subproblems`, arrays as :mod:`catenary_pin.decode.six_r_layout`
lays them out), wrapped to ``(-pi, pi]`` and
checked by the kernel's own product of exponentials, polished as the reference polishes (a
candidate within 1e-9 before a failed polish stays: at a singular wrist the steps can lose it)
with ``sigma_min >= 1 / |J^-1|_F`` for the Jacobian's smallest singular value (where that bound
cannot clear a candidate, it is polished). Vectors are 3-tuples, matrices row-major 9-tuples;
only the quartic's ``np.roots`` and the polish's ``lstsq`` (for an ill-conditioned Jacobian)
allocate. Each solution's node points
(as :meth:`catenary_pin.robots.model.Robot.nodes`) come from the same FK; :func:`choose` picks.
"""

from __future__ import annotations

import math

import numpy as np

from catenary_pin._numba_cache import jit
from catenary_pin.decode.six_r_candidates import raw_candidates
from catenary_pin.decode.six_r_layout import (
    ANGLE_TOL,
    C_SIZE,
    CAP,
    CASES,
    FK_TOL,
    MAX_NODES,
    O_CASE,
    O_DEFECT,
    O_F,
    O_H,
    O_HP,
    O_HQ,
    O_HU,
    O_HV,
    O_KIND,
    O_MINV,
    O_NN,
    O_NODES,
    O_R,
    O_RANK1,
    O_S,
    O_S3,
    O_S4,
    O_SV,
    O_TINV,
    O_TIP,
    O_U,
    O_V6,
    O_VT,
    O_W,
    O_WC,
    POLISH_TOL,
    RCOND,
    TWO_PI,
    W_SIZE,
)
from catenary_pin.decode.six_r_subproblems import _add, _d, _mm, _mv, _sub, _v, _x
from catenary_pin.errors import InvalidArgumentError

_jit = jit(nogil=True, fastmath=False)


@_jit
def _fk(C, q, R, p, Wk, N, row):
    """FK: pose, Jacobian into ``Wk[0:48]``, nodes into ``N[row]``; the error from (R, p)."""
    G, g = (1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0), (0.0, 0.0, 0.0)
    for i in range(6):
        w, r = _v(C, O_W + 3 * i), _v(C, O_R + 3 * i)
        ws, rs = _mv(G, w), _add(_mv(G, r), g)
        for j in range(3):
            Wk[48 + 6 * i + j], Wk[51 + 6 * i + j] = ws[j], rs[j]
        c, s = math.cos(q[i]), math.sin(q[i])
        v = 1.0 - c
        E = (c + v * w[0] * w[0], v * w[0] * w[1] - s * w[2], v * w[0] * w[2] + s * w[1],
             v * w[1] * w[0] + s * w[2], c + v * w[1] * w[1], v * w[1] * w[2] - s * w[0],
             v * w[2] * w[0] - s * w[1], v * w[2] * w[1] + s * w[0], c + v * w[2] * w[2])
        g, G = _add(_mv(G, _sub(r, _mv(E, r))), g), _mm(G, E)
        for k in range(int(C[O_NN])):
            if C[O_NODES + 4 * k] == i + 1:
                x = _add(_mv(G, _v(C, O_NODES + 4 * k + 1)), g)
                N[row, k, 0], N[row, k, 1], N[row, k, 2] = x[0], x[1], x[2]
    pe, Re, err = _add(_mv(G, _v(C, O_TIP + 9)), g), _mm(G, C[O_TIP:O_TIP + 9]), 0.0
    for i in range(6):
        ws = _v(Wk, 48 + 6 * i)
        lin = _x(ws, _sub(pe, _v(Wk, 51 + 6 * i)))
        for j in range(3):
            Wk[12 + 6 * j + i], Wk[30 + 6 * j + i] = lin[j], ws[j]
    for i in range(3):
        Wk[9 + i] = pe[i]
        err = max(err, abs(pe[i] - p[i]))
        for j in range(3):
            Wk[3 * i + j] = Re[3 * i + j]
            err = max(err, abs(Re[3 * i + j] - R[i, j]))
    return err


@_jit
def _newton(C, q, R, p, Wk, N, row):
    """six_r._newton: two Gauss-Newton steps; whether the pose is then within FK_TOL."""
    for _ in range(2):
        _fk(C, q, R, p, Wk, N, row)
        re = _mm((R[0, 0], R[0, 1], R[0, 2], R[1, 0], R[1, 1], R[1, 2], R[2, 0], R[2, 1],
                  R[2, 2]), (Wk[0], Wk[3], Wk[6], Wk[1], Wk[4], Wk[7], Wk[2], Wk[5], Wk[8]))
        ang = math.acos(min(1.0, max(-1.0, (re[0] + re[4] + re[8] - 1) / 2)))
        if ang > 0.5:  # a least-squares branch, far off: no solution nearby
            return False
        s = 2.0 * (math.sin(ang) / ang if ang != 0.0 else 1.0)
        e = np.array([p[0] - Wk[9], p[1] - Wk[10], p[2] - Wk[11], (re[7] - re[5]) / s,
                      (re[2] - re[6]) / s, (re[3] - re[1]) / s])
        if _gauss6(Wk, e):
            q += e
        else:
            q += np.linalg.lstsq(Wk[12:48].copy().reshape((6, 6)), e, RCOND)[0]
    return _fk(C, q, R, p, Wk, N, row) <= FK_TOL


@_jit
def _gauss6(Wk, e):
    """``J^-1 e`` into ``e`` (``J``: the Jacobian in Wk[12:48], rows; Wk[48:84] scratch) by
    Gaussian elimination with partial pivoting: lstsq's step for a well-conditioned J, without
    its allocations and LAPACK call (two steps on a Tiago candidate: 15 -> 1.2 us). False,
    ``e`` unusable, when a pivot falls below 1e-12 of J's largest entry: lstsq decides."""
    scale = 0.0
    for i in range(36):
        Wk[48 + i] = Wk[12 + i]
        scale = max(scale, abs(Wk[12 + i]))
    for c in range(6):
        piv = c
        for r in range(c + 1, 6):
            piv = r if abs(Wk[48 + 6 * r + c]) > abs(Wk[48 + 6 * piv + c]) else piv
        a = Wk[48 + 6 * piv + c]
        if not abs(a) > 1e-12 * scale:
            return False
        if piv != c:
            for j in range(6):
                t = Wk[48 + 6 * piv + j]
                Wk[48 + 6 * piv + j], Wk[48 + 6 * c + j] = Wk[48 + 6 * c + j], t
            e[piv], e[c] = e[c], e[piv]
        for r in range(c + 1, 6):
            f = Wk[48 + 6 * r + c] / a
            for j in range(c, 6):
                Wk[48 + 6 * r + j] -= f * Wk[48 + 6 * c + j]
            e[r] -= f * e[c]
    for c in range(5, -1, -1):
        x = e[c]
        for j in range(c + 1, 6):
            x -= Wk[48 + 6 * c + j] * e[j]
        e[c] = x / Wk[48 + 6 * c + c]
    return True


@_jit
def _smin_above(Wk, x):
    """Whether ``1 / |J^-1|_F`` exceeds ``x`` (Gauss-Jordan on ``[J | I]`` in Wk[48:120])."""
    for i in range(72):
        r, j = i // 12, i % 12
        Wk[48 + i] = Wk[12 + 6 * r + j] if j < 6 else (1.0 if j == r + 6 else 0.0)
    for c in range(6):
        piv = c
        for r in range(c + 1, 6):
            piv = r if abs(Wk[48 + 12 * r + c]) > abs(Wk[48 + 12 * piv + c]) else piv
        a = Wk[48 + 12 * piv + c]
        if a == 0.0:
            return False
        for j in range(12):
            t = Wk[48 + 12 * piv + j]
            Wk[48 + 12 * piv + j], Wk[48 + 12 * c + j] = Wk[48 + 12 * c + j], t / a
        for r in range(6):
            f = Wk[48 + 12 * r + c] if r != c else 0.0
            for j in range(c, 12):
                Wk[48 + 12 * r + j] -= f * Wk[48 + 12 * c + j]
    inv2 = 0.0
    for i in range(36):
        inv2 += Wk[54 + 12 * (i // 6) + i % 6] ** 2
    return x * x * inv2 < 1.0



@_jit
def solve_6r(p, R, C, Q, N, Wk):
    """Solutions of ``(p, R)`` into ``Q[:m]``, nodes into ``N[:m]``: ``m`` (-1: bad input)."""
    k = raw_candidates(p, R, C, Q, Wk)
    if k < 0:
        return -1
    m, q, tol = 0, Wk[120:126], max(POLISH_TOL, 20.0 * C[O_DEFECT])
    for i in range(k):
        for j in range(6):
            q[j] = math.pi - ((math.pi - Q[i, j]) % TWO_PI)
        err = _fk(C, q, R, p, Wk, N, m)
        if err > tol or (err > 0.0 and not _smin_above(Wk, err / ANGLE_TOL)):
            Wk[126:132] = q
            if _newton(C, q, R, p, Wk, N, m):
                for j in range(6):
                    q[j] = math.pi - ((math.pi - q[j]) % TWO_PI)
            elif err <= FK_TOL:  # at a singularity the steps can lose what was within FK_TOL
                q[:] = Wk[126:132]
                _fk(C, q, R, p, Wk, N, m)
            else:
                continue
        dup = False
        for r in range(m):
            d = 0.0
            for j in range(6):
                d = max(d, abs(math.pi - ((math.pi - (Q[r, j] - q[j])) % TWO_PI)))
            dup = dup or d < 1e-8
        if not dup:
            Q[m], m = q, m + 1
    return m


@_jit
def choose(Q, N, m, L, F, by_ref):
    """The field's choice among ``Q[:m]``, shifted in place as angles.nearest_equivalent does
    (``L``: lower and upper limits, reference): of those inside the limits, the least
    :math:`\\sum_k F_k \\cdot p_k` (``by_ref``: joint motion). (index or -1, inside, key)."""
    best, key, inside = -1, math.inf, 0
    for i in range(m):
        ok = True
        for j in range(6):
            a, lo, hi, ref = Q[i, j], L[0, j] - 1e-9, L[1, j] + 1e-9, L[2, j]
            k0, bc, bk = float(round((ref - a) / TWO_PI)), a, math.inf
            for s in range(-1, 2):
                c = a + (k0 + s) * TWO_PI
                kk = (0.0 if lo <= c <= hi else 1e9) + abs(c - ref)
                bc, bk = (c, kk) if kk < bk else (bc, bk)
            Q[i, j], ok = bc, ok and lo <= bc <= hi
        k = 0.0
        for j in range(6 if by_ref else N.shape[1]):
            k = max(k, abs(Q[i, j] - L[2, j])) if by_ref else k + _d(_v(N[i, j], 0), _v(F[j], 0))
        if ok and k < key:
            best, key = i, k
        inside += ok
    return best, inside, key


class SixRKernel:
    """The compiled solve of one 6R chain; ``nodes``: per node the number of joints it follows
    and its point at angles 0; rotations off by more than ``rotation_tol`` are declined."""

    def __init__(self, chain_or_solver, nodes=None, rotation_tol: float = 1e-6):
        from catenary_pin.decode.six_r import SPHERICAL_WRIST, SixRSolver

        s = (chain_or_solver if isinstance(chain_or_solver, SixRSolver)
             else SixRSolver(chain_or_solver))
        counts, points = nodes if nodes is not None else ((), np.zeros((0, 3)))
        if len(counts) != len(points) or len(points) > MAX_NODES:
            raise InvalidArgumentError("nodes", f"up to {MAX_NODES} (count, point) pairs")
        self.solver, ch, C = s, s.chain, np.zeros(C_SIZE)
        C[O_W:O_W + 18], C[O_R:O_R + 18] = ch.axes.ravel(), ch.points.ravel()
        for o, T in ((O_TIP, ch.tip), (O_TINV, s._tip_inv)):
            C[o:o + 9], C[o + 9:o + 12] = T[:3, :3].ravel(), T[:3, 3]
        C[O_V6:O_V6 + 3], C[O_DEFECT], C[O_NN] = s._v6, s.defect, len(points)
        if s.kind == SPHERICAL_WRIST:
            C[O_CASE], C[O_WC:O_WC + 3], C[O_S:O_S + 3] = CASES.index(s.case), s._wc, s._s
        else:
            for o, v in ((O_H, s._h), (O_HP, s._hp), (O_HQ, s._hq), (O_HV, s._hv),
                         (O_HU, s._hu), (O_F, s._f), (O_U, s._msvd[0]), (O_SV, s._msvd[1]),
                         (O_VT, s._msvd[2]), (O_MINV, getattr(s, "_minv", np.zeros(4)))):
                C[o:o + np.size(v)] = np.ravel(v)
            C[O_KIND], C[O_RANK1], C[O_S3], C[O_S4] = 1.0, float(s._rank1), s._s3, s._s4
        for k, (c, x) in enumerate(zip(counts, points, strict=True)):
            C[O_NODES + 4 * k], C[O_NODES + 4 * k + 1:O_NODES + 4 * k + 4] = c, x
        self.C, self.work = C, np.zeros(W_SIZE)
        self.work[132] = min(rotation_tol, 1e-6)
        self.q, self.nodes = np.zeros((CAP, 6)), np.zeros((CAP, max(1, len(points)), 3))

    def solve_into(self, position, rotation) -> int:
        """Solutions into ``self.q[:m]`` (nodes into ``self.nodes[:m]``); returns ``m`` (-1: a
        rotation off by more than ``rotation_tol``, within 1e-6)."""
        p = np.ascontiguousarray(position, dtype=float)
        R = np.ascontiguousarray(rotation, dtype=float)
        if p.shape != (3,) or R.shape != (3, 3):
            raise InvalidArgumentError("target", f"expected a position (3,) and a rotation "
                                       f"(3, 3), got shapes {p.shape} and {R.shape}")
        m = solve_6r(p, R, self.C, self.q, self.nodes, self.work)
        if m < 0:  # the reference's check names what is wrong (the kernel's is the same)
            from catenary_pin.decode.six_r import _check_target
            T = np.eye(4)
            T[:3, :3], T[:3, 3] = R, p
            _check_target(T)
            if self.work[132] < 1e-6:
                return -1
            raise InvalidArgumentError("target", "not finite, or not a rotation to 1e-6")
        return m

    def solve(self, position, rotation) -> np.ndarray:
        """Every solution (m, 6), angles in ``(-pi, pi]``, each FK-verified to ``1e-9``."""
        return self.q[:max(0, self.solve_into(position, rotation))].copy()
