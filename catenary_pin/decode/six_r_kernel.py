"""Every closed-form IK solution of a 6R arm, compiled: the twin of
:class:`catenary_pin.decode.six_r.SixRSolver` (the reference, whose docstring has the math).

The same subproblems in the same order give the same candidates, wrapped to ``(-pi, pi]`` and
checked by the kernel's own product of exponentials, polished as the reference polishes (a
candidate within 1e-9 before a failed polish stays: at a singular wrist the steps can lose it)
with ``sigma_min >= 1 / |J^-1|_F`` for the Jacobian's smallest singular value (where that bound
cannot clear a candidate, it is polished). Vectors are 3-tuples, matrices row-major 9-tuples;
only the quartic's ``np.roots`` and the polish's ``lstsq`` allocate. Each solution's node points
(as :meth:`catenary_pin.robots.model.Robot.nodes`) come from the same FK; :func:`choose` picks.
"""

from __future__ import annotations

import math

import numpy as np

from catenary_pin._numba_cache import jit
from catenary_pin.errors import InvalidArgumentError

_jit = jit(nogil=True, fastmath=False)
TWO_PI, EXACT, RCOND = 2.0 * math.pi, 1e-9, 6 * 2.220446049250313e-16  # EXACT: subproblems'
FK_TOL, POLISH_TOL, ANGLE_TOL = 1e-9, 1e-12, 1e-9  # six_r's
CAP, MAX_NODES, W_SIZE = 16, 8, 133  # candidate rows (at most 10: 4 roots, t1 = pi; x2); work
# C: axes, points, tip, its inverse, SixRSolver's constants, nodes (joints followed, point)
O_W, O_R, O_TIP, O_TINV, O_WC, O_S, O_V6 = 0, 18, 36, 48, 60, 63, 66
O_H, O_HP, O_HQ, O_HV, O_HU = 69, 72, 75, 78, 81
O_KIND, O_CASE, O_RANK1, O_S3, O_S4, O_DEFECT = 84, 85, 86, 87, 88, 89
O_F, O_U, O_SV, O_VT, O_MINV, O_NN, O_NODES = 90, 92, 96, 98, 102, 106, 107
C_SIZE, CASES = O_NODES + 4 * MAX_NODES, ("23parallel", "12meet", "23meet")


@_jit
def _v(C, o):
    return (C[o], C[o + 1], C[o + 2])


@_jit
def _d(a, b):
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


@_jit
def _x(a, b):
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


@_jit
def _add(a, b):
    return (a[0] + b[0], a[1] + b[1], a[2] + b[2])


@_jit
def _sub(a, b):
    return (a[0] - b[0], a[1] - b[1], a[2] - b[2])


@_jit
def _lc(x, a, y, b):
    return (x * a[0] + y * b[0], x * a[1] + y * b[1], x * a[2] + y * b[2])


@_jit
def _rot(k, t, p):
    """``rot(k, t) p`` (Rodrigues, as subproblems.rotate)."""
    c, s = math.cos(t), math.sin(t)
    q, kp = _x(k, p), (1.0 - c) * _d(k, p)
    return (c * p[0] + s * q[0] + kp * k[0], c * p[1] + s * q[1] + kp * k[1],
            c * p[2] + s * q[2] + kp * k[2])


@_jit
def _mv(A, v):
    return (A[0] * v[0] + A[1] * v[1] + A[2] * v[2], A[3] * v[0] + A[4] * v[1] + A[5] * v[2],
            A[6] * v[0] + A[7] * v[1] + A[8] * v[2])


@_jit
def _mm(A, B):
    c0, c1, c2 = _mv(A, (B[0], B[3], B[6])), _mv(A, (B[1], B[4], B[7])), _mv(A, (B[2], B[5],
                                                                               B[8]))
    return (c0[0], c1[0], c2[0], c0[1], c1[1], c2[1], c0[2], c1[2], c2[2])


@_jit
def _trig(a, b, c):
    """subproblems.trig: ``a cos t + b sin t = c``; (first, second, least squares)."""
    rho, phi = math.hypot(a, b), math.atan2(b, a)
    scale = max(rho, abs(c))
    ratio = c / rho if rho > 0 else (2.0 if c > 0 else (-2.0 if c < 0 else 0.0))
    ls = abs(ratio) > 1.0 + EXACT or rho <= EXACT * max(scale, 1e-300)
    ls = ls and not (rho == 0 and c == 0)
    delta = math.acos(min(1.0, max(-1.0, ratio)))
    if ls and abs(ratio) <= 1.0:
        delta = 0.0
    return phi + delta, (phi + delta if ls else phi - delta), ls


@_jit
def _sp1(k, p, q):
    pp, qq = _lc(1.0, p, -_d(k, p), k), _lc(1.0, q, -_d(k, q), k)
    return math.atan2(_d(k, _x(pp, qq)), _d(pp, qq))


@_jit
def _sp2(k1, k2, p, q):
    """subproblems.sp2: (t1+, t2+, t1-, t2-, one solution only)."""
    n = _x(k1, k2)
    nn, u, k1q, k2p = _d(n, n), _d(k1, k2), _d(k1, q), _d(k2, p)
    a, b = (k1q - u * k2p) / nn, (k2p - u * k1q) / nn
    g = math.sqrt(max((_d(p, p) - a * a - b * b - 2 * a * b * u) / nn, 0.0))
    base = _lc(a, k1, b, k2)
    cp, cm = _lc(1.0, base, g, n), _lc(1.0, base, -g, n)
    return -_sp1(k1, q, cp), _sp1(k2, p, cp), -_sp1(k1, q, cm), _sp1(k2, p, cm), g == 0.0


@_jit
def _sp3(k, p, q, d):
    """subproblems.sp3: ``|q - rot(k, t) p| = d``; (first, second, least squares)."""
    kp, kq = _d(k, p), _d(k, q)
    pp, qq = _lc(1.0, p, -kp, k), _lc(1.0, q, -kq, k)
    t0 = math.atan2(_d(k, _x(pp, qq)), _d(pp, qq))
    npp, nqq = math.sqrt(_d(pp, pp)), math.sqrt(_d(qq, qq))
    den, num = 2.0 * npp * nqq, npp * npp + nqq * nqq - (d * d - (kp - kq) ** 2)
    scale = max(max(npp, nqq) ** 2, 1.0)
    ratio = num / den if den > 0 else (2.0 if num > 0 else (-2.0 if num < 0 else 0.0))
    ls = ((abs(ratio) > 1.0 and abs(abs(num) - den) > EXACT * scale)
          or (den <= EXACT * scale and abs(num) > EXACT * scale))
    delta = math.acos(min(1.0, max(-1.0, ratio)))
    return t0 - delta, (t0 - delta if ls else t0 + delta), ls


@_jit
def _put(Q, k, t1, t2, t3, t4, t5, t6):
    Q[k, 0], Q[k, 1], Q[k, 2], Q[k, 3], Q[k, 4], Q[k, 5] = t1, t2, t3, t4, t5, t6
    return k + 1


@_jit
def _spherical(Rg, pg, C, Q):
    """A spherical wrist's candidates into ``Q`` (shoulder rows ``i``, then ``2i, 2i + 1``)."""
    w1, w2, w3, w4, w5, w6 = _v(C, 0), _v(C, 3), _v(C, 6), _v(C, 9), _v(C, 12), _v(C, 15)
    r1, r2, r3, wc, s, v6 = _v(C, 18), _v(C, 21), _v(C, 24), _v(C, O_WC), _v(C, O_S), _v(C, 66)
    pw, case, n = _add(_mv(Rg, wc), pg), C[O_CASE], 0
    if case == 0:  # axes 2, 3 parallel: SP4 in t1, SP3 in t3, SP1 in t2
        z = _sub(pw, r1)
        zp = _lc(1.0, z, -_d(w1, z), w1)
        a, b, ls = _trig(_d(w2, zp), _d(w2, _x(w1, zp)),
                         _d(w2, _sub(wc, r1)) - _d(w1, z) * _d(w2, w1))
        for i in range(1 if ls else 2):
            t1 = -(a if i == 0 else b)
            e = _sub(_add(_rot(w1, -t1, z), r1), r2)
            c3, d3, ls3 = _sp3(w3, _sub(wc, r3), _sub(r2, r3), math.sqrt(_d(e, e)))
            for j in range(1 if ls3 else 2):
                t3 = c3 if j == 0 else d3
                x3 = _sub(_add(_rot(w3, t3, _sub(wc, r3)), r3), r2)
                n = _put(Q, n, t1, _sp1(w2, x3, e), t3, 0.0, 0.0, 0.0)
    elif case == 1:  # axes 1, 2 meet at s: SP3 in t3, SP2 in (t1, t2)
        e = _sub(pw, s)
        c3, d3, ls3 = _sp3(w3, _sub(wc, r3), _sub(s, r3), math.sqrt(_d(e, e)))
        for j in range(1 if ls3 else 2):
            t3 = c3 if j == 0 else d3
            a1, a2, b1, b2, one = _sp2(w1, w2, _add(_rot(w3, t3, _sub(wc, r3)), _sub(r3, s)), e)
            n = _put(Q, n, a1, a2, t3, 0.0, 0.0, 0.0)
            n = n if one else _put(Q, n, b1, b2, t3, 0.0, 0.0, 0.0)
    else:  # axes 2, 3 meet at s: SP3 in t1, SP2 in (t2, t3)
        z, e = _sub(pw, r1), _sub(wc, s)
        a, b, ls = _sp3(w1, z, _sub(s, r1), math.sqrt(_d(e, e)))
        for i in range(1 if ls else 2):
            t1 = -(a if i == 0 else b)
            a2, a3, b2, b3, one = _sp2(w2, w3, e, _add(_rot(w1, -t1, z), _sub(r1, s)))
            n = _put(Q, n, t1, a2, a3, 0.0, 0.0, 0.0)
            n = n if one else _put(Q, n, t1, b2, b3, 0.0, 0.0, 0.0)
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
        roots, n = np.roots(poly), 0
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
        q += np.linalg.lstsq(Wk[12:48].copy().reshape((6, 6)), e, RCOND)[0]
    return _fk(C, q, R, p, Wk, N, row) <= FK_TOL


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
def raw_candidates(p, R, C, Q, Wk):
    """The subproblems' candidates of ``(p, R)`` into ``Q``, unchecked: how many (-1: not
    finite, or not a rotation to ``Wk[132]``)."""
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
    return _spherical(Rg, pg, C, Q) if C[O_KIND] == 0.0 else _parallel(Rg, pg, C, Q)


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
