"""The paired-axes 6R search compiled: the twin of
:meth:`catenary_pin.decode.paired_6r.PairedSixRSolver.candidates_many` (whose module docstring
has the math), on the tuple algebra of :mod:`catenary_pin.decode.six_r_subproblems`.

One call takes every placement of a search (one per value of a searched joint), samples ``t_4``
on each of the four branches, refines every sign change of ``g`` by Illinois steps and writes the
roots' six angles, unverified (the caller checks them by FK). A branch that ends between two
samples (its subproblem's two roots merge there, and it turns into its partner) is followed to
its last exact point by bisection first, so a root between that point and the last sample is
found too. ``g`` is evaluated on vectors: subproblem 2's two rotations act on ``u = R_G w_6``
and ``R_3 R_4 w_5`` as turns of their components across the axes, linear in subproblem 2's
point over its distance from each axis (:func:`_gvals`), so the two branches of a pair share all
but one sign; subproblem 3 gives its roots as cosines and sines, from linear forms in ``cos
t_4, sin t_4`` fixed by the chain (:func:`_turns`), and the roots' angles come from the same
cosines and sines (:func:`_root`). With a joint's limits (the scan's), a root whose ``t_3``
cannot reach them between two samples is not refined (:func:`_t3_reach`). Baxter's 6R, per
placement on a 2-core VM, back to back: 35 us with plain vector rotations, 22 us so, 19 us with
the chain's forms, and 10.7 us against 13.1 us with e1's limits (rotation matrices took twice
the plain vector rotations). Nothing allocates but the two per-call sample buffers.
"""

from __future__ import annotations

import math

import numpy as np

from catenary_pin._numba_cache import jit
from catenary_pin.decode.six_r_layout import EXACT, TWO_PI
from catenary_pin.decode.six_r_subproblems import (
    _add,
    _d,
    _lc,
    _mv,
    _sp1,
    _sub,
    _x,
)

_jit = jit(nogil=True, fastmath=False)
#: Bisection steps to the end of a branch (2 pi / samples / 2^40: far below rounding's reach).
BISECT = 40


@_jit
def _rcs(k, c, s, p):
    """``rot(k, t) p`` from ``c = cos t, s = sin t``."""
    q, kp = _x(k, p), (1.0 - c) * _d(k, p)
    return (c * p[0] + s * q[0] + kp * k[0], c * p[1] + s * q[1] + kp * k[1],
            c * p[2] + s * q[2] + kp * k[2])


@_jit
def _cs1(k, p, q):
    """(cos, sin) of subproblem 1's angle (``_sp1``) without the angle: no atan2 and sincos."""
    pp, qq = _lc(1.0, p, -_d(k, p), k), _lc(1.0, q, -_d(k, q), k)
    y, x = _d(k, _x(pp, qq)), _d(pp, qq)
    r = math.sqrt(x * x + y * y)
    return (x / r, y / r) if r > 0.0 else (1.0, 0.0)


@_jit
def _turns(W, A, B, C):
    """The chain's constants of ``t_4``'s turn: ``R_4 (C - B)`` and ``R_4 w_5`` as ``V_0 +
    cos t_4 V_1 + sin t_4 V_2`` (Rodrigues), and subproblem 3's three projections of ``R_4 (C -
    B)`` (on ``w_3``, on ``(A - B)_perp``, on ``(A - B)_perp x w_3``) as the same forms, with
    ``|C - B|^2``, ``w_3 . (A - B)`` and ``|(A - B)_perp|``."""
    w3, w4, w5 = (W[2, 0], W[2, 1], W[2, 2]), (W[3, 0], W[3, 1], W[3, 2]), \
        (W[4, 0], W[4, 1], W[4, 2])
    cb = _sub(C, B)
    P0 = _lc(_d(w4, cb), w4, 0.0, w4)
    P1, P2 = _sub(cb, P0), _x(w4, cb)
    X0 = _lc(_d(w4, w5), w4, 0.0, w4)
    X1, X2 = _sub(w5, X0), _x(w4, w5)
    q = _sub(A, B)
    kq = _d(w3, q)
    qq = _lc(1.0, q, -kq, w3)
    m = _x(qq, w3)
    forms = ((_d(w3, P0), _d(w3, P1), _d(w3, P2)), (_d(qq, P0), _d(qq, P1), _d(qq, P2)),
             (_d(m, P0), _d(m, P1), _d(m, P2)))
    return (P0, P1, P2, X0, X1, X2), forms, (_d(cb, cb), kq, math.sqrt(_d(qq, qq)))


@_jit
def _sp3t(F, S, c4, s4, d):
    """Subproblem 3 ``|(A - B) - R_3 R_4 (C - B)| = d`` from :func:`_turns`' forms: ``_sp3``'s
    roots ``t_0 -+ delta`` as (cos, sin) pairs (by the angle sum from ``t_0``'s atan2 arguments
    and ``cos delta``: no atan2, acos or sincos) and its least-squares flag."""
    (a0, a1, a2), (b0, b1, b2), (e0, e1, e2) = F
    cb2, kq, nqq = S
    kp = a0 + a1 * c4 + a2 * s4
    x, y = b0 + b1 * c4 + b2 * s4, e0 + e1 * c4 + e2 * s4
    r = math.sqrt(x * x + y * y)
    c0, s0 = (x / r, y / r) if r > 0.0 else (1.0, 0.0)
    npp = math.sqrt(max(cb2 - kp * kp, 0.0))
    den, num = 2.0 * npp * nqq, npp * npp + nqq * nqq - (d * d - (kp - kq) ** 2)
    scale = max(max(npp, nqq) ** 2, 1.0)
    ratio = num / den if den > 0 else (2.0 if num > 0 else (-2.0 if num < 0 else 0.0))
    ls = ((abs(ratio) > 1.0 and abs(abs(num) - den) > EXACT * scale)
          or (den <= EXACT * scale and abs(num) > EXACT * scale))
    cd = min(1.0, max(-1.0, ratio))
    sd = math.sqrt(1.0 - cd * cd)
    return c0 * cd + s0 * sd, s0 * cd - c0 * sd, c0 * cd - s0 * sd, s0 * cd + c0 * sd, ls


@_jit
def _srange(a0, a1, a2, lo, hi):
    """Least and greatest of ``a0 + a1 cos t + a2 sin t`` over ``[lo, hi]``."""
    fl, fh = a0 + a1 * math.cos(lo) + a2 * math.sin(lo), a0 + a1 * math.cos(hi) + a2 * math.sin(hi)
    mn, mx = min(fl, fh), max(fl, fh)
    peak = math.atan2(a2, a1)  # the greatest at peak, the least at peak + pi
    amp = math.sqrt(a1 * a1 + a2 * a2)
    for t, v in ((peak, a0 + amp), (peak + math.pi, a0 - amp)):
        k = math.ceil((lo - t) / TWO_PI)
        if t + k * TWO_PI <= hi:
            mn, mx = min(mn, v), max(mx, v)
    return mn, mx


@_jit
def _meets(u, v, lo, hi):
    """Whether some 2 pi shift of ``[u, v]`` meets ``[lo, hi]``."""
    return v - u >= TWO_PI or math.floor((hi - u) / TWO_PI) >= math.ceil((lo - v) / TWO_PI)


@_jit
def _t3_reach(F, S, d, lo, hi, lo3, hi3):
    """Whether either root of subproblem 3, ``t_3 = t_0 -+ delta``, can lie in ``[lo3, hi3]``
    for some ``t_4`` in ``[lo, hi]``: (first, second). ``t_0``'s atan2 arguments and ``w_3 .
    R_4 (C - B)`` are sinusoids in ``t_4`` (:func:`_turns`), so their ranges are exact; ``cos
    delta`` is a function of the last alone with one turning point. Conservative: True
    wherever a range cannot be bounded (the box of ``t_0``'s arguments holds 0)."""
    (a0, a1, a2), (b0, b1, b2), (e0, e1, e2) = F
    cb2, kq, nqq = S
    xl, xh = _srange(b0, b1, b2, lo, hi)
    yl, yh = _srange(e0, e1, e2, lo, hi)
    kl, kh = _srange(a0, a1, a2, lo, hi)
    if (xl <= 0.0 <= xh and yl <= 0.0 <= yh) or max(kl * kl, kh * kh) >= cb2 or nqq <= 0.0:
        return True, True
    c = math.atan2(0.5 * (yl + yh), 0.5 * (xl + xh))
    rl, rh = math.inf, -math.inf
    for x in (xl, xh):
        for y in (yl, yh):
            r = math.pi - ((math.pi - (math.atan2(y, x) - c)) % TWO_PI)
            rl, rh = min(rl, r), max(rh, r)
    k0 = cb2 + nqq * nqq - d * d + kq * kq  # cos delta = (k0 - 2 kq kp) / (2 nqq |pp|)
    ql, qh = math.inf, -math.inf
    kps = (kl, kh, 2.0 * kq * cb2 / k0 if k0 != 0.0 else kl)
    for kp in kps:
        if kl <= kp <= kh:
            q = (k0 - 2.0 * kq * kp) / (2.0 * nqq * math.sqrt(cb2 - kp * kp))
            ql, qh = min(ql, q), max(qh, q)
    dl, dh = math.acos(min(1.0, max(-1.0, qh))), math.acos(min(1.0, max(-1.0, ql)))
    t0l, t0h, m = c + rl, c + rh, 1e-9
    return (_meets(t0l - dh - m, t0h - dl + m, lo3, hi3),
            _meets(t0l + dl - m, t0h + dh + m, lo3, hi3))


@_jit
def _sp2(k1q, k2p, pp, nn, uu):
    """Subproblem 2's point ``c = a w_1 + b w_2 + g n`` from ``w_1 . c = k1q``, ``w_2 . c =
    k2p``, ``|c|^2 = pp`` (``nn = |n|^2``, ``uu = w_1 . w_2``): (a, b, g^2, exact), with
    subproblems.sp2's least-squares flag."""
    a, b = (k1q - uu * k2p) / nn, (k2p - uu * k1q) / nn
    g2 = (pp - a * a - b * b - 2 * a * b * uu) / nn
    return a, b, g2, not g2 < -EXACT * max(pp, 1.0)


@_jit
def _frame1(W, q, u):
    """A placement's constants of ``g`` (:func:`_gvals`): ``R_1^T u`` is linear in the
    intersection point ``c = a w_1 + b w_2 + g n`` of subproblem 2 over ``|c_perp|``."""
    w1, w2 = (W[0, 0], W[0, 1], W[0, 2]), (W[1, 0], W[1, 1], W[1, 2])
    n = _x(w1, w2)
    nn, uu = _d(n, n), _d(w1, w2)
    sn = math.sqrt(nn)
    m1, m2, w1n, w2n = _lc(1.0, w2, -uu, w1), _lc(1.0, w1, -uu, w2), _x(w1, n), _x(w2, n)
    qp = _lc(1.0, q, -_d(w1, q), w1)
    nq = math.sqrt(_d(qp, qp))
    if nq > 0.0:
        qh = _lc(1.0 / nq, qp, 0.0, qp)
        al, be = _d(u, qh), _d(u, _x(w1, qh))
        P1, P2 = _lc(al / sn, m1, be / sn, n), _lc(al / sn, n, be / sn, w1n)
    else:  # q on axis 1: _cs1's angle 0, R_1 = I
        P1, P2 = (0.0, 0.0, 0.0), (0.0, 0.0, 0.0)
    U0 = _lc(_d(u, w1), w1, 0.0, w1) if nq > 0.0 else u
    return (n, m2, w2n, U0, P1, P2), (nn, uu, sn, _d(w1, q), nq)


@_jit
def _gvals(W, A, B, T, K, Ks, d, c56, c4, s4, b0, b1, gv, ok, row, check):
    """``g`` and exactness of branches ``b0 <= b < b1`` at ``t4`` (its cosine and sine) into
    ``gv[row, b]``, ``ok[row, b]``: the attitude condition ``g`` as ``(R_2 x_3) . (R_1^T u) - c56``
    (``x_3 = R_3 R_4 w_5``, ``u = R_G w_6``, ``c56 = w_5 . w_6``: ``R' w_6 . w_5 = R_G w_6 .
    R w_5``). Subproblem 2's ``R_2`` takes ``p`` to ``c``, ``R_1^T`` takes ``q`` to ``c``, so
    each turns its vector's component across its axis to the direction of ``c``'s: with
    ``c = a w_1 + b w_2 +- g n``, ``|c_perp,1| = |n| sqrt(b^2 + g^2)`` and ``R_1^T u =
    U_0 + (b P_1 +- g P_2) / sqrt(b^2 + g^2)`` (``K``, ``Ks``, per placement, :func:`_frame1`), and
    ``R_2 x_3`` alike; both branches of a pair then differ in one sign. A branch that is not
    exact gets no ``g`` (no caller reads it); ``check`` writes the exactness alone (the
    bisection to a branch's end)."""
    w2, w3 = (W[1, 0], W[1, 1], W[1, 2]), (W[2, 0], W[2, 1], W[2, 2])
    n, m2, w2n, U0, P1, P2 = K
    nn, uu, sn, k1q, nq = Ks
    V, F, S = T
    c3a, s3a, c3b, s3b, ls3 = _sp3t(F, S, c4, s4, d)
    if ls3:
        for b in range(b0, b1):
            ok[row, b] = False
        return
    P0, P1v, P2v, X0, X1, X2 = V
    p4 = _add(P0, _lc(c4, P1v, s4, P2v))
    x4 = _add(X0, _lc(c4, X1, s4, X2))
    for i in range(b0 // 2, (b1 + 1) // 2):
        c3, s3 = (c3a, s3a) if i == 0 else (c3b, s3b)
        p = _sub(_lc(1.0, B, 1.0, _rcs(w3, c3, s3, p4)), A)
        k2p = _d(w2, p)
        a, bb, g2, exact = _sp2(k1q, k2p, _d(p, p), nn, uu)
        lo, hi = max(b0, 2 * i), min(b1, 2 * i + 2)
        for b in range(lo, hi):
            ok[row, b] = exact
        if check or not exact:
            continue
        x3 = _rcs(w3, c3, s3, x4)
        gs = math.sqrt(max(g2, 0.0))
        r1, r2 = math.sqrt(bb * bb + gs * gs), math.sqrt(a * a + gs * gs)
        if nq > 0.0 and r1 > 0.0:
            A1, A2 = _lc(1.0, U0, bb / r1, P1), _lc(gs / r1, P2, 0.0, P2)
        else:  # c on axis 1 (or q): R_1 = I
            A1, A2 = U0, (0.0, 0.0, 0.0)
        pv = _lc(1.0, p, -k2p, w2)
        npv = math.sqrt(_d(pv, pv))
        if npv > 0.0 and r2 > 0.0:
            ph = _lc(1.0 / npv, pv, 0.0, pv)
            al, be = _d(x3, ph), _d(x3, _x(w2, ph))
            e, f1, f2 = _d(x3, w2), a / (sn * r2), gs / (sn * r2)
            B1 = _lc(e, w2, f1, _lc(al, m2, -be, n))
            B2 = _lc(f2, _lc(al, n, be, w2n), 0.0, n)
        else:  # p or c on axis 2: R_2 = I
            B1, B2 = x3, (0.0, 0.0, 0.0)
        s, t = _d(B1, A1) + _d(B2, A2) - c56, _d(B1, A2) + _d(B2, A1)
        for b in range(lo, hi):
            gv[row, b] = s + t if b % 2 == 0 else s - t


@_jit
def _root(W, A, B, T, K, Ks, Rg, Cp, d, v6, t4, b):
    """Branch ``b`` at a root ``t4``: (g, exact, t_1, t_2, t_3, t_5, t_6), on the subproblems of
    :func:`_gvals` with their cosines and sines, the attitude ``R' = R^T R_G`` applied to
    vectors (``R = R_1 R_2 R_3 R_4``): ``t_5`` turns ``w_6`` to ``R' w_6`` about ``w_5``, and
    ``t_6`` the normal ``v_6`` to ``R_5^T R' v_6`` about ``w_6``."""
    w1, w2, w3, w4 = (W[0, 0], W[0, 1], W[0, 2]), (W[1, 0], W[1, 1], W[1, 2]), \
        (W[2, 0], W[2, 1], W[2, 2]), (W[3, 0], W[3, 1], W[3, 2])
    w5, w6 = (W[4, 0], W[4, 1], W[4, 2]), (W[5, 0], W[5, 1], W[5, 2])
    V, F, S = T
    c4, s4 = math.cos(t4), math.sin(t4)
    c3a, s3a, c3b, s3b, ls3 = _sp3t(F, S, c4, s4, d)
    c3, s3 = (c3a, s3a) if b < 2 else (c3b, s3b)
    p4 = _add(V[0], _lc(c4, V[1], s4, V[2]))
    p = _sub(_lc(1.0, B, 1.0, _rcs(w3, c3, s3, p4)), A)
    q, n = _sub(Cp, A), K[0]
    nn, uu, k1q = Ks[0], Ks[1], Ks[3]
    a, bb, g2, exact = _sp2(k1q, _d(w2, p), _d(p, p), nn, uu)
    exact = exact and not ls3
    c = _lc(1.0, _lc(a, w1, bb, w2), math.sqrt(max(g2, 0.0)) * (1.0 if b % 2 == 0 else -1.0), n)
    c1, s1 = _cs1(w1, q, c)  # R_1^T turns q to c: t_1 = -angle
    c2, s2 = _cs1(w2, p, c)
    x6 = _rcs(w4, c4, -s4, _rcs(w3, c3, -s3, _rcs(w2, c2, -s2, _rcs(w1, c1, s1, _mv(Rg, w6)))))
    xv = _rcs(w4, c4, -s4, _rcs(w3, c3, -s3, _rcs(w2, c2, -s2, _rcs(w1, c1, s1, _mv(Rg, v6)))))
    c5, s5 = _cs1(w5, w6, x6)
    t6 = _sp1(w6, v6, _rcs(w5, c5, -s5, xv))
    return (_d(w5, x6) - _d(w5, w6), exact, -math.atan2(s1, c1), math.atan2(s2, c2),
            math.atan2(s3, c3), math.atan2(s5, c5), t6)


@_jit
def paired_roots(W, P, Gs, samples, steps, Q, idx, lo3, hi3):
    """Roots of every placement ``Gs[i]`` (= T M^-1, (m, 4, 4)) of the chain with axes ``W``
    (6, 3) and points ``P`` (4, 3: A, B, C, a unit vector normal to axis 6): angles into ``Q``
    (cap, 6), the placement's index into ``idx``; returns the count (at most ``cap``). Roots
    whose ``t_3`` cannot lie in ``[lo3, hi3]`` between two samples (:func:`_t3_reach`) are not
    refined: the scan's limits (``-inf, inf`` for every root)."""
    A, B, C = (P[0, 0], P[0, 1], P[0, 2]), (P[1, 0], P[1, 1], P[1, 2]), \
        (P[2, 0], P[2, 1], P[2, 2])
    v6 = (P[3, 0], P[3, 1], P[3, 2])
    w5, w6 = (W[4, 0], W[4, 1], W[4, 2]), (W[5, 0], W[5, 1], W[5, 2])
    gv = np.empty((samples + 1, 4))  # the last row: the refinement's evaluations
    ok = np.empty((samples + 1, 4), dtype=np.bool_)
    step = 2.0 * math.pi / samples
    count, cap = 0, Q.shape[0]
    TC = _turns(W, A, B, C)
    for i in range(Gs.shape[0]):
        G = Gs[i]
        Rg = (G[0, 0], G[0, 1], G[0, 2], G[1, 0], G[1, 1], G[1, 2], G[2, 0], G[2, 1], G[2, 2])
        Cp = _lc(1.0, _mv(Rg, C), 1.0, (G[0, 3], G[1, 3], G[2, 3]))
        dv = _sub(Cp, A)
        d = math.sqrt(_d(dv, dv))
        u, c56 = _mv(Rg, w6), _d(w5, w6)
        K, Ks = _frame1(W, _sub(Cp, A), u)
        for k in range(samples):
            t4 = -math.pi + k * step
            _gvals(W, A, B, TC, K, Ks, d, c56, math.cos(t4), math.sin(t4), 0, 4, gv, ok, k,
                   False)
        limited = lo3 > -math.inf or hi3 < math.inf
        for k in range(samples):
            k2 = (k + 1) % samples
            t_lo, t_hi = -math.pi + k * step, -math.pi + (k + 1) * step
            reach, known = (True, True), not limited
            for b in range(4):
                ga, gb, lo, hi = gv[k, b], gv[k2, b], t_lo, t_hi
                if ok[k, b] == ok[k2, b] and (not ok[k, b] or (ga < 0.0) == (gb < 0.0)):
                    continue  # no root here
                if not known:  # only where a root may be: the bound costs ~0.25 us
                    reach, known = _t3_reach(TC[1], TC[2], d, t_lo, t_hi, lo3, hi3), True
                if not reach[b // 2]:
                    continue
                if ok[k, b] != ok[k2, b]:
                    # The branch ends between the samples, where it meets its partner (the two
                    # roots of a subproblem merge): the segment up to its last exact point.
                    f, x = (lo, hi) if ok[k, b] else (hi, lo)
                    for _ in range(BISECT):
                        m = 0.5 * (f + x)
                        _gvals(W, A, B, TC, K, Ks, d, c56, math.cos(m), math.sin(m), b, b + 1,
                               gv, ok, samples, True)
                        if ok[samples, b]:
                            f = m
                        else:
                            x = m
                    _gvals(W, A, B, TC, K, Ks, d, c56, math.cos(f), math.sin(f), b, b + 1, gv, ok,
                           samples, False)
                    gf = gv[samples, b]
                    if ok[k, b]:
                        hi, gb = f, gf
                    else:
                        lo, ga = f, gf
                elif not ok[k, b]:
                    continue
                if (ga < 0.0) == (gb < 0.0):
                    continue
                t, side = lo, 0
                for _ in range(steps):  # Illinois regula falsi
                    t = (lo * gb - hi * ga) / (gb - ga) if gb != ga else 0.5 * (lo + hi)
                    t = min(max(t, lo), hi)
                    _gvals(W, A, B, TC, K, Ks, d, c56, math.cos(t), math.sin(t), b, b + 1, gv, ok,
                           samples, False)
                    gm = gv[samples, b]
                    if (gm < 0.0) == (ga < 0.0):
                        lo, ga = t, gm
                        if side > 0:
                            gb *= 0.5
                        side = 1
                    else:
                        hi, gb = t, gm
                        if side < 0:
                            ga *= 0.5
                        side = -1
                    if hi - lo < 1e-14 or abs(gm) < 1e-15:
                        break
                g, exact, t1, t2, t3, t5, t6 = _root(W, A, B, TC, K, Ks, Rg, Cp, d, v6, t, b)
                if not exact or count >= cap:
                    continue
                Q[count, 0], Q[count, 1], Q[count, 2] = t1, t2, t3
                Q[count, 3], Q[count, 4], Q[count, 5] = t, t5, t6
                idx[count] = i
                count += 1
    return count
