"""The compiled twin of :meth:`catenary_pin.decode.offset_srs.OffsetSRSDecoder.full_pose` with the
field's choice: one call scans samples of q7, solves each in closed form (up to 8 branches:
subproblems 3, 4, 2 and 1, as the module :mod:`~catenary_pin.decode.offset_srs` derives them),
shifts each solution into the joint limits and keeps the best one inside them.

The numpy decoder stays the reference (the tests hold the two to the same solutions); this one
exists because the search evaluates some 600 branches per full pose, where numpy's per-call cost
made a solve 10-20 ms.
"""

from __future__ import annotations

import math

import numpy as np

from catenary_pin.decode.compiled import jit
from catenary_pin.decode.euler import _shift  # whole turns into the limits, nearest the reference
from catenary_pin.decode.vec import (
    _add,
    _cross,
    _dot,
    _frame,
    _m,
    _mm,
    _mv,
    _norm,
    _rodrigues,
    _rot_cs,
    _scale,
    _sub,
    _t,
    _v,
)


@jit
def _sincos(A, B, C):
    """Both roots of ``A cos t + B sin t = C``, whether they exist (tangency kept) and the
    margin ``1 - |C| / rho`` (negative where they do not)."""
    rho = math.hypot(A, B)
    if rho < 1e-12:
        return 0.0, 0.0, False, -1.0
    r = C / rho
    if abs(r) > 1.0 + 1e-9:
        return 0.0, 0.0, False, 1.0 - abs(r)
    r = min(1.0, max(-1.0, r))
    base, delta = math.atan2(B, A), math.acos(r)
    return base + delta, base - delta, True, 1.0 - abs(r)


@jit
def _sincos2(A, B, C):
    """:func:`_sincos` with the cosine and sine of each root, found without evaluating them:
    ``(t1, c1, s1, t2, c2, s2, exists, margin)``."""
    rho = math.hypot(A, B)
    if rho < 1e-12:
        return 0.0, 1.0, 0.0, 0.0, 1.0, 0.0, False, -1.0
    r = C / rho
    if abs(r) > 1.0 + 1e-9:
        return 0.0, 1.0, 0.0, 0.0, 1.0, 0.0, False, 1.0 - abs(r)
    r = min(1.0, max(-1.0, r))
    base, delta = math.atan2(B, A), math.acos(r)
    cb, sb, sd = A / rho, B / rho, math.sqrt(max(0.0, 1.0 - r * r))
    return (base + delta, cb * r - sb * sd, sb * r + cb * sd, base - delta, cb * r + sb * sd,
            sb * r - cb * sd, True, 1.0 - abs(r))


@jit
def _sp1cs(k, p, q):
    """:func:`_sp1` with the cosine and sine of its angle: ``(t, c, s)``."""
    pp = _sub(p, _scale(_dot(k, p), k))
    qq = _sub(q, _scale(_dot(k, q), k))
    y, x = _dot(k, _cross(pp, qq)), _dot(pp, qq)
    h = math.hypot(x, y)
    if h == 0.0:
        return math.atan2(y, x), 1.0, 0.0
    return math.atan2(y, x), x / h, y / h


@jit
def _sp1(k, p, q):
    pp = _sub(p, _scale(_dot(k, p), k))
    qq = _sub(q, _scale(_dot(k, q), k))
    return math.atan2(_dot(k, _cross(pp, qq)), _dot(pp, qq))


@jit
def _min_rot(a, b):
    """The rotation about ``a x b`` taking unit ``a`` onto unit ``b``."""
    n = _cross(a, b)
    s = _norm(n)
    if s < 1e-12:
        return (1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0), s
    return _rot_cs(_scale(1.0 / s, n), _dot(a, b), s), s


@jit
def offset_scan(C, p, Rt, grid, lo, hi, ref, fe, fw, use_prev, out, margin, viol):
    """Scan ``grid`` (q7 samples) for the full pose ``(p, Rt)``; write the best solution inside
    the limits to ``out[:7]`` and return ``(code, score)``: code 0 found, 1 no branch exists at
    any sample (out of reach), 2 branches exist but none inside the limits.

    ``C`` rows: h1..h7 (0-6), S (7), E0 (8), W0 (9), tip0 (10), P7 (11), y3 (12), y6 (13),
    M_R (14-16, rows). The score is ``fe . E + fw . W`` (the field's potential), or with
    ``use_prev`` the largest joint motion from ``ref``. ``margin[i]`` receives how far sample
    ``i`` is from having a solution (its subproblems' margin: negative where none exists), so
    that a pose reachable only between samples can be zoomed into; ``viol[i]`` the smallest
    limit violation of its branches (0 inside), so that a pose whose solutions touch a limit
    only between samples can be zoomed into likewise."""
    n = len(grid)
    return _scan(C, p, Rt, grid, lo, hi, ref, fe, fw, use_prev, out, margin, viol,
                 np.arange(n), np.full(n, -np.inf))


@jit
def _scan(C, p, Rt, grid, lo, hi, ref, fe, fw, use_prev, out, margin, viol, order, bounds):
    """:func:`offset_scan` over the samples in ``order``, stopping at the first whose lower
    bound ``bounds[n]`` on the score is no better than the best found (``bounds`` ascending
    along ``order``: every later sample is then no better either)."""
    h = [_v(C[i]) for i in range(7)]
    S, E0, W0, T0, P7, y3, y6 = _v(C[7]), _v(C[8]), _v(C[9]), _v(C[10]), _v(C[11]), \
        _v(C[12]), _v(C[13])
    MR = (C[14, 0], C[14, 1], C[14, 2], C[15, 0], C[15, 1], C[15, 2], C[16, 0], C[16, 1], C[16, 2])
    c56 = _dot(h[4], h[5])
    GR = _mm(_m(Rt), _t(MR))
    Gp = _sub(_v(p), _mv(GR, T0))
    a = np.empty(7)
    any_branch, best_score = False, np.inf
    # q4: |S - E0 - R4 (W0 - E0)| = d (subproblem 3 about axis 4 through E0): its constants
    k4, pw, cs = h[3], _sub(W0, E0), _sub(S, E0)
    pk, ck = _dot(k4, pw), _dot(k4, cs)
    pp, cp = _sub(pw, _scale(pk, k4)), _sub(cs, _scale(ck, k4))
    rhs0, A4, B4 = 0.5 * ((ck - pk) ** 2 + _dot(cp, cp) + _dot(pp, pp)), _dot(cp, pp), \
        _dot(cp, _cross(k4, pp))
    eS = _sub(E0, S)
    for n in range(len(grid)):
        margin[n], viol[n] = -2.0, np.inf
    for t in range(len(order)):
        n = order[t]
        if bounds[n] >= best_score:
            break
        q7 = grid[n]
        R7 = _rodrigues(h[6], -q7)
        W = _add(_mv(GR, _add(P7, _mv(R7, _sub(W0, P7)))), Gp)
        R16 = _mm(GR, R7)
        u, u6 = _mv(R16, h[5]), _mv(R16, y6)
        v = _sub(W, S)
        d = _norm(v)
        if d < 1e-12:
            continue
        vh = _scale(1.0 / d, v)
        t4a, c4a, s4a, t4b, c4b, s4b, ok4, m4 = _sincos2(A4, B4, rhs0 - 0.5 * d * d)
        margin[n] = m4
        if not ok4:
            continue
        margin[n] = -2.0
        for j4 in range(2):
            q4, c4, s4 = (t4a, c4a, s4a) if j4 == 0 else (t4b, c4b, s4b)
            q4 = _shift(q4, ref[3], lo[3], hi[3])
            v4 = max(lo[3] - q4, q4 - hi[3], 0.0)
            if v4 > 1e-9:
                any_branch = True  # a solution exists, outside the limits
                viol[n] = min(viol[n], v4)
                continue
            R4 = _rot_cs(k4, c4, s4)
            v0 = _add(eS, _mv(R4, pw))
            n0 = _norm(v0)
            Rmin, _ = _min_rot(_scale(1.0 / n0, v0), vh)
            x = _mv(Rmin, _mv(R4, h[4]))
            # R5 R6 = X = (R123 R4)^T R16 with R123 = rot(vh, psi) Rmin: only X h6 and X y6
            # are needed (matrix-vector products), and R123 itself for a winning branch
            RT, eR = _mm(_t(R4), _t(Rmin)), _mv(Rmin, eS)
            # psi: u . rot(vh, psi) x = c56 (subproblem 4)
            xk = _dot(vh, x)
            xp = _sub(x, _scale(xk, vh))
            _, cpa, spa, _, cpb, spb, okp, mp = _sincos2(_dot(u, xp), _dot(u, _cross(vh, xp)),
                                                        c56 - _dot(u, vh) * xk)
            margin[n] = max(margin[n], min(m4, mp))
            if not okp:
                continue
            for jp in range(2):
                Rpsi = _rot_cs(vh, cpa, spa) if jp == 0 else _rot_cs(vh, cpb, spb)
                Rpt = _t(Rpsi)
                q5, c5, s5 = _sp1cs(h[4], h[5], _mv(RT, _mv(Rpt, u)))
                R5 = _rot_cs(h[4], c5, s5)
                q6 = _sp1(h[5], y6, _mv(_t(R5), _mv(RT, _mv(Rpt, u6))))
                q5 = _shift(q5, ref[4], lo[4], hi[4])
                q6 = _shift(q6, ref[5], lo[5], hi[5])
                v56 = max(lo[4] - q5, q5 - hi[4], lo[5] - q6, q6 - hi[5], 0.0)
                if v56 > 1e-9:
                    any_branch = True
                    viol[n] = min(viol[n], v56)
                    continue
                E = _add(S, _mv(Rpsi, eR))
                # A branch that cannot beat the best so far is not split into q1, q2, q3: its
                # potential is known here, and its joint motion is at least that of q4..q7
                # (the limit violations skipped so matter only where nothing is found).
                if use_prev:
                    bound = max(abs(q4 - ref[3]), abs(q5 - ref[4]), abs(q6 - ref[5]),
                                abs(_shift(q7, ref[6], lo[6], hi[6]) - ref[6]))
                else:
                    bound = _dot(fe, E) + _dot(fw, W)
                if bound >= best_score:
                    any_branch = True
                    continue
                R123 = _mm(Rpsi, Rmin)
                # (q1, q2): rot(h1, q1) rot(h2, q2) h3 = R123 h3 (subproblem 2)
                k1, k2, pv, qv = h[0], h[1], h[2], _mv(R123, h[2])
                c12 = _dot(k1, k2)
                den = 1.0 - c12 * c12
                a1, a2 = _dot(k1, qv), _dot(k2, pv)
                al, be = (a1 - c12 * a2) / den, (a2 - c12 * a1) / den
                g2 = (_dot(pv, pv) - al * al - be * be - 2 * al * be * c12) / den
                if g2 < -1e-9:
                    continue
                n12 = _cross(k1, k2)
                for sg in (1.0, -1.0):
                    any_branch = True
                    z = _add(_add(_scale(al, k1), _scale(be, k2)),
                             _scale(sg * math.sqrt(max(g2, 0.0)), n12))
                    q2 = _sp1(k2, pv, z)
                    q1 = _sp1(k1, z, qv)
                    R12 = _mm(_rodrigues(k1, q1), _rodrigues(k2, q2))
                    q3 = _sp1(h[2], y3, _mv(_mm(_t(R12), R123), y3))
                    a[0], a[1], a[2], a[3], a[4], a[5], a[6] = q1, q2, q3, q4, q5, q6, q7
                    worst = 0.0
                    for i in range(7):
                        a[i] = _shift(a[i], ref[i], lo[i], hi[i])
                        worst = max(worst, lo[i] - a[i], a[i] - hi[i])
                    viol[n] = min(viol[n], worst)
                    if worst > 1e-9:
                        continue
                    if use_prev:
                        score = 0.0
                        for i in range(7):
                            score = max(score, abs(a[i] - ref[i]))
                    else:
                        score = _dot(fe, E) + _dot(fw, W)
                    if score < best_score:
                        best_score = score
                        out[:7] = a
    if best_score < np.inf:
        return 0, best_score
    return (2 if any_branch else 1), best_score


@jit
def _sp2(k1, k2, p, q):
    """Both ``(t1, t2)`` with ``rot(k1, t1) rot(k2, t2) p = q`` (subproblem 2), and whether
    they exist."""
    c12 = _dot(k1, k2)
    den = 1.0 - c12 * c12
    a1, a2 = _dot(k1, q), _dot(k2, p)
    al, be = (a1 - c12 * a2) / den, (a2 - c12 * a1) / den
    g2 = (_dot(p, p) - al * al - be * be - 2 * al * be * c12) / den
    if g2 < -1e-9 * max(_dot(p, p), 1e-30):
        return 0.0, 0.0, 0.0, 0.0, False
    g = math.sqrt(max(g2, 0.0))
    base = _add(_scale(al, k1), _scale(be, k2))
    n12 = _cross(k1, k2)
    za, zb = _add(base, _scale(g, n12)), _sub(base, _scale(g, n12))
    return _sp1(k1, za, q), _sp1(k2, p, za), _sp1(k1, zb, q), _sp1(k2, p, zb), True


@jit
def offset_chains(C, Es, Ws, T, q7, lo, hi, ref, out):
    """Decode the node chains ``S, Es[b], Ws[b], T`` in order (8 branches each, ``q7`` free)
    and write, for the first chain with a branch inside the limits, its branch nearest ``ref``
    to ``out[:7]``. Returns ``(b, code)``: code 0 found (chain ``b``), 1 no chain decodes,
    2 chains decode but none inside the limits. ``C`` as for :func:`offset_scan`."""
    h = [_v(C[i]) for i in range(7)]
    S, E0, W0, T0, y3 = _v(C[7]), _v(C[8]), _v(C[9]), _v(C[10]), _v(C[12])
    Tv = _v(T)
    a = np.empty(7)
    decodes = False
    for b in range(Es.shape[0]):
        E, W = _v(Es[b]), _v(Ws[b])
        v = _sub(W, S)
        d = _norm(v)
        k4, pw, cs = h[3], _sub(W0, E0), _sub(S, E0)
        pk, ck = _dot(k4, pw), _dot(k4, cs)
        pp, cp = _sub(pw, _scale(pk, k4)), _sub(cs, _scale(ck, k4))
        rhs = 0.5 * ((ck - pk) ** 2 + _dot(cp, cp) + _dot(pp, pp) - d * d)
        t4a, t4b, ok4, _ = _sincos(_dot(cp, pp), _dot(cp, _cross(k4, pp)), rhs)
        okF, F = _frame(_sub(E, S), v)
        if not ok4 or not okF:
            continue
        best = np.inf
        for q4 in (t4a, t4b):
            R4 = _rodrigues(k4, q4)
            v0 = _add(_sub(E0, S), _mv(R4, pw))
            ok0, F0 = _frame(_sub(E0, S), v0)
            if not ok0:
                continue
            R123 = _mm(F, _t(F0))
            y = _mv(_t(_mm(R123, R4)), _sub(Tv, W))
            s1a, s2a, s1b, s2b, ok12 = _sp2(h[0], h[1], h[2], _mv(R123, h[2]))
            w5a, w6a, w5b, w6b, ok56 = _sp2(h[4], h[5], _sub(T0, W0), y)
            if not (ok12 and ok56):
                continue
            for q1, q2 in ((s1a, s2a), (s1b, s2b)):
                R12 = _mm(_rodrigues(h[0], q1), _rodrigues(h[1], q2))
                q3 = _sp1(h[2], y3, _mv(_mm(_t(R12), R123), y3))
                for q5, q6 in ((w5a, w6a), (w5b, w6b)):
                    decodes = True
                    a[0], a[1], a[2], a[3], a[4], a[5], a[6] = q1, q2, q3, q4, q5, q6, q7
                    inside, dist = True, 0.0
                    for i in range(7):
                        a[i] = _shift(a[i], ref[i], lo[i], hi[i])
                        if a[i] < lo[i] - 1e-9 or a[i] > hi[i] + 1e-9:
                            inside = False
                        dist = max(dist, abs(a[i] - ref[i]))
                    if inside and dist < best:
                        best = dist
                        out[:7] = a
        if best < np.inf:
            return b, 0
    return -1, (2 if decodes else 1)
