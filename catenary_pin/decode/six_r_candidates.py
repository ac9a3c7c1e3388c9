"""The candidates of the compiled 6R solve: the subproblems of
:class:`catenary_pin.decode.six_r.SixRSolver` in the same order, for a spherical wrist (its
three cases) or three parallel axes (the quartic in ``tan(t1 / 2)``), written into ``Q``
unchecked and unwrapped (:func:`catenary_pin.decode.six_r_kernel.solve_6r` checks, polishes
and wraps them). Only the quartic's ``np.roots`` allocates.
"""

from __future__ import annotations

import math

import numpy as np

from catenary_pin._numba_cache import jit
from catenary_pin.decode.six_r_layout import (
    CAP,
    O_CASE,
    O_F,
    O_H,
    O_HP,
    O_HQ,
    O_HU,
    O_HV,
    O_KIND,
    O_MINV,
    O_RANK1,
    O_S,
    O_S3,
    O_S4,
    O_SV,
    O_TINV,
    O_U,
    O_VT,
    O_WC,
    TWO_PI,
)
from catenary_pin.decode.six_r_subproblems import (
    _add,
    _d,
    _lc,
    _mm,
    _mv,
    _rot,
    _sp1,
    _sp2,
    _sp3,
    _sp3_gap,
    _sub,
    _trig,
    _v,
    _x,
)

_jit = jit(nogil=True, fastmath=False)


@_jit
def _put(Q, k, t1, t2, t3, t4, t5, t6):
    Q[k, 0], Q[k, 1], Q[k, 2], Q[k, 3], Q[k, 4], Q[k, 5] = t1, t2, t3, t4, t5, t6
    return k + 1


@_jit
def _fits(a, lo, hi):
    """Whether a 2 pi shift of angle ``a`` lies in ``[lo, hi]`` (with 1e-6 to spare: the
    polish moves a solution by far less, and choose decides exactly)."""
    if not (math.isfinite(lo) and math.isfinite(hi)):
        return True
    return a + math.ceil((lo - 1e-6 - a) / TWO_PI) * TWO_PI <= hi + 1e-6


@_jit
def _far(g, gap):
    return gap > 0.0 and g > gap


@_jit
def _spherical(Rg, pg, C, Q, Wk):
    """A spherical wrist's candidates into ``Q`` (shoulder rows ``i``, then ``2i, 2i + 1``).
    ``Wk[133] > 0``: a position subproblem whose target distance (or component) lies more than
    that outside what it reaches writes nothing, since any configuration's wrist centre misses
    its target by at least that much. ``Wk[134] != 0``: a shoulder row whose three angles do
    not fit the limits in ``Wk[135:141]`` (lower) and ``Wk[141:147]`` (upper) gets no wrist."""
    gap = Wk[133]
    w1, w2, w3, w4, w5, w6 = _v(C, 0), _v(C, 3), _v(C, 6), _v(C, 9), _v(C, 12), _v(C, 15)
    r1, r2, r3, wc, s, v6 = _v(C, 18), _v(C, 21), _v(C, 24), _v(C, O_WC), _v(C, O_S), _v(C, 66)
    pw, case, n = _add(_mv(Rg, wc), pg), C[O_CASE], 0
    if case == 0:  # axes 2, 3 parallel: SP4 in t1, SP3 in t3, SP1 in t2
        z = _sub(pw, r1)
        zp = _lc(1.0, z, -_d(w1, z), w1)
        ta, tb, tc = _d(w2, zp), _d(w2, _x(w1, zp)), _d(w2, _sub(wc, r1)) - _d(w1, z) * _d(w2, w1)
        a, b, ls = _trig(ta, tb, tc)
        for i in range(0 if _far(abs(tc) - math.hypot(ta, tb), gap) else (1 if ls else 2)):
            t1 = -(a if i == 0 else b)
            e = _sub(_add(_rot(w1, -t1, z), r1), r2)
            de = math.sqrt(_d(e, e))
            if _far(_sp3_gap(w3, _sub(wc, r3), _sub(r2, r3), de), gap):
                continue
            c3, d3, ls3 = _sp3(w3, _sub(wc, r3), _sub(r2, r3), de)
            for j in range(1 if ls3 else 2):
                t3 = c3 if j == 0 else d3
                x3 = _sub(_add(_rot(w3, t3, _sub(wc, r3)), r3), r2)
                n = _put(Q, n, t1, _sp1(w2, x3, e), t3, 0.0, 0.0, 0.0)
    elif case == 1:  # axes 1, 2 meet at s: SP3 in t3, SP2 in (t1, t2)
        e = _sub(pw, s)
        de = math.sqrt(_d(e, e))
        c3, d3, ls3 = _sp3(w3, _sub(wc, r3), _sub(s, r3), de)
        far = _far(_sp3_gap(w3, _sub(wc, r3), _sub(s, r3), de), gap)
        for j in range(0 if far else (1 if ls3 else 2)):
            t3 = c3 if j == 0 else d3
            a1, a2, b1, b2, one = _sp2(w1, w2, _add(_rot(w3, t3, _sub(wc, r3)), _sub(r3, s)), e)
            n = _put(Q, n, a1, a2, t3, 0.0, 0.0, 0.0)
            n = n if one else _put(Q, n, b1, b2, t3, 0.0, 0.0, 0.0)
    else:  # axes 2, 3 meet at s: SP3 in t1, SP2 in (t2, t3)
        z, e = _sub(pw, r1), _sub(wc, s)
        de = math.sqrt(_d(e, e))
        a, b, ls = _sp3(w1, z, _sub(s, r1), de)
        for i in range(0 if _far(_sp3_gap(w1, z, _sub(s, r1), de), gap) else (1 if ls else 2)):
            t1 = -(a if i == 0 else b)
            a2, a3, b2, b3, one = _sp2(w2, w3, e, _add(_rot(w1, -t1, z), _sub(r1, s)))
            n = _put(Q, n, t1, a2, a3, 0.0, 0.0, 0.0)
            n = n if one else _put(Q, n, t1, b2, b3, 0.0, 0.0, 0.0)
    if Wk[134] != 0.0:  # rows that could never be chosen: no wrist
        k = 0
        for i in range(n):
            if (_fits(Q[i, 0], Wk[135], Wk[141]) and _fits(Q[i, 1], Wk[136], Wk[142])
                    and _fits(Q[i, 2], Wk[137], Wk[143])):
                Q[k, 0], Q[k, 1], Q[k, 2], k = Q[i, 0], Q[i, 1], Q[i, 2], k + 1
        n = k
    gw6, gv6 = _mv(Rg, w6), _mv(Rg, v6)
    for i in range(n - 1, -1, -1):  # R3^T R2^T R1^T Rg, then SP2 in (t4, t5), SP1 in t6
        t1, t2, t3 = Q[i, 0], Q[i, 1], Q[i, 2]
        yv = _rot(w3, -t3, _rot(w2, -t2, _rot(w1, -t1, gv6)))
        a4, a5, b4, b5, _ = _sp2(w4, w5, w6, _rot(w3, -t3, _rot(w2, -t2, _rot(w1, -t1, gw6))))
        _put(Q, 2 * i, t1, t2, t3, a4, a5, _sp1(w6, v6, _rot(w5, -a5, _rot(w4, -a4, yv))))
        _put(Q, 2 * i + 1, t1, t2, t3, b4, b5, _sp1(w6, v6, _rot(w5, -b5, _rot(w4, -b4, yv))))
    return 2 * n


@_jit
def _parallel(Rg, pg, C, Q):
    """Three parallel axes' candidates into ``Q`` (``(t_1, t_5)`` pairs from row CAP / 2)."""
    w1, w5, w6, r1, r2, r3 = _v(C, 0), _v(C, 12), _v(C, 15), _v(C, 18), _v(C, 21), _v(C, 24)
    r4, r5, r6 = _v(C, 27), _v(C, 30), _v(C, 33)
    h, hp, hq, hv, hu = _v(C, O_H), _v(C, O_HP), _v(C, O_HQ), _v(C, O_HV), _v(C, O_HU)
    y1, y2 = _sub(_add(_mv(Rg, r6), pg), r1), _mv(Rg, w6)
    a0, b0, a1, b1, kh = _d(hp, y1), _d(hq, y1), _d(hp, y2), _d(hq, y2), _d(w1, h)
    c0, c1 = kh * _d(w1, y1) - C[O_F], kh * _d(w1, y2) - C[O_F + 1]
    base, n, U = CAP // 2, 0, C[O_U:O_U + 4]
    if C[O_RANK1] != 0.0:  # (D, E) of rank 1: n0 = u[:, 1] leaves an equation in t1 alone
        a, b, _ = _trig(U[1] * a0 + U[3] * a1, U[1] * b0 + U[3] * b1, -(U[1] * c0 + U[3] * c1))
        for i in range(2 if abs(a - b) > 0 else 1):
            t1 = a if i == 0 else b
            lhs = ((U[0] * a0 + U[2] * a1) * math.cos(t1) + (U[0] * b0 + U[2] * b1)
                   * math.sin(t1) + U[0] * c0 + U[2] * c1)
            e, f, ls = _trig(C[O_SV] * C[O_VT], C[O_SV] * C[O_VT + 1], lhs)
            n = _put(Q, base + n, t1, 0.0, 0.0, 0.0, e, 0.0) - base
            n = n if ls else _put(Q, base + n, t1, 0.0, 0.0, 0.0, f, 0.0) - base
    else:  # (cos t5, sin t5) = alpha cos t1 + beta sin t1 + gamma
        M = C[O_MINV:O_MINV + 4]
        al, be = (M[0] * a0 + M[1] * a1, M[2] * a0 + M[3] * a1, 0.0), (M[0] * b0 + M[1] * b1,
                                                                       M[2] * b0 + M[3] * b1, 0.0)
        ga = (M[0] * c0 + M[1] * c1, M[2] * c0 + M[3] * c1, 0.0)
        aa, bb, gg = _d(al, al), _d(be, be), _d(ga, ga) - 1.0
        ab, ag, bg = _d(al, be), _d(al, ga), _d(be, ga)
        poly = np.array([aa - 2 * ag + gg, -4 * ab + 4 * bg, -2 * aa + 4 * bb + 2 * gg,
                         4 * ab + 4 * bg, aa + 2 * ag + gg])
        roots, n = np.roots(poly.astype(np.complex128)), 0  # numba: real input, real roots
        for i in range(len(roots) + 1):
            if i < len(roots):
                if abs(roots[i].imag) > 1e-6 * (1 + abs(roots[i].real)):
                    continue
                t1 = 2 * math.atan(roots[i].real)
            elif abs(poly[0]) <= 1e-9 * np.max(np.abs(poly)):
                t1 = math.pi  # a root at infinity
            else:
                break
            for _ in range(3):  # Newton on |alpha c + beta s + gamma|^2 - 1
                x = _lc(math.cos(t1), al, math.sin(t1), be)
                x, dx = _add(x, ga), _lc(-math.sin(t1), al, math.cos(t1), be)
                df = 2 * _d(x, dx)
                t1 -= (_d(x, x) - 1.0) / df if abs(df) > 1e-12 else 0.0
            x = _add(_lc(math.cos(t1), al, math.sin(t1), be), ga)
            n = _put(Q, base + n, t1, 0.0, 0.0, 0.0, math.atan2(x[1], x[0]), 0.0) - base
    k, RgT = 0, (Rg[0], Rg[3], Rg[6], Rg[1], Rg[4], Rg[7], Rg[2], Rg[5], Rg[8])
    for i in range(n):
        t1, t5 = Q[base + i, 0], Q[base + i, 4]
        t6 = _sp1(w6, _mv(RgT, _rot(w1, t1, h)), _rot(w5, -t5, h))
        xv = _rot(w1, -t1, _mv(Rg, _rot(w6, -t6, _rot(w5, -t5, hv))))
        sigma = math.atan2(_d(xv, hu), _d(xv, hv))  # t2 + t3 + t4
        y = _add(_rot(w6, -t6, _sub(_add(_rot(w5, -t5, _sub(r4, r5)), r5), r6)), r6)
        e = _sub(_add(_rot(w1, -t1, _sub(_add(_mv(Rg, y), pg), r1)), r1), r2)
        c3, d3, ls = _sp3(h, _sub(r4, r3), _sub(r2, r3), math.sqrt(_d(e, e)))
        for j in range(1 if ls else 2):
            t3 = c3 if j == 0 else d3
            t2 = _sp1(h, _add(_rot(h, t3, _sub(r4, r3)), _sub(r3, r2)), e)
            k = _put(Q, k, t1, t2, C[O_S3] * t3, C[O_S4] * (sigma - t2 - t3), t5, t6)
    return k



@_jit
def raw_candidates(p, R, C, Q, Wk):
    """The subproblems' candidates of ``(p, R)`` into ``Q``, unchecked: how many (-1: not
    finite, or not a rotation to ``Wk[132]``; a spherical wrist's beyond the gap ``Wk[133]``,
    or outside the limits from ``Wk[134]``, are not written: :func:`_spherical`)."""
    Rt, dev = (R[0, 0], R[0, 1], R[0, 2], R[1, 0], R[1, 1], R[1, 2], R[2, 0], R[2, 1],
               R[2, 2]), 0.0
    for i in range(9):
        a, b = i // 3, i % 3
        dev = max(dev, abs(Rt[a] * Rt[b] + Rt[3 + a] * Rt[3 + b] + Rt[6 + a] * Rt[6 + b]
                           - (1.0 if a == b else 0.0)))
    det = _d((Rt[0], Rt[1], Rt[2]), _x((Rt[3], Rt[4], Rt[5]), (Rt[6], Rt[7], Rt[8])))
    if not (dev <= Wk[132] and det >= 0.0 and math.isfinite(p[0] + p[1] + p[2])):
        return -1
    Rg = _mm(Rt, C[O_TINV:O_TINV + 9])
    pg = _add(_mv(Rt, _v(C, O_TINV + 9)), (p[0], p[1], p[2]))
    return _spherical(Rg, pg, C, Q, Wk) if C[O_KIND] == 0.0 else _parallel(Rg, pg, C, Q)

