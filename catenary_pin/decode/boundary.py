r"""The joint-limit boundary search of a full pose, compiled: the batch's certificate that no
configuration inside the limits reaches a target the elbow-circle scan rejected.

Several joints at their limits can leave a single elbow angle :math:`\psi` (or an interval
narrower than the scan's 1 degree step), which the scan misses. As the scalar solver does
(:meth:`catenary_pin.ik.srs_search.SRSSearch._on_the_boundary`), the largest limit violation of
the best branch,

.. math:: v(\psi) = \min_{\text{8 branches}} \max_j \max(l_j - q_j(\psi),\ q_j(\psi) - u_j),

is minimised over the elbow circle: a 10 degree grid, its three best points (within 0.1 rad) on
a 1 degree grid, and a bounded Brent minimisation (scipy's ``fminbound``, ported; at most
``BRENT_EVALS`` evaluations, stopped at the first point within ``ACCEPT``) from the
``BRENT_MINIMA`` best local minima within 0.02 rad; a point with :math:`v \le 10^{-6}` gives
the configuration, clipped into the limits (code ``BOUNDARY``: the FK check decides). The
scalar search minimises up to 12 minima with 80 evaluations each: the compiled budget is
smaller, because a Brent run costs about 30 decodings of the 8 branches and nearly all of them
end above ``ACCEPT``; ``scripts/benchmark_reach.py`` measures what the smaller budget misses
(the poses it calls unreachable that ``IKSolver.solve`` solves).

Most targets the scan rejected are far from the limits. Before any grid, the bound below is
taken over the whole circle in closed form (:func:`_may_accept`): where it exceeds ``ACCEPT`` at
every turn, no point can be accepted and the answer is ``LIMITS`` at once; on the poses of a
pa10 map this settles nearly every row the scan rejected. A closed-form lower bound of
:math:`v(\psi)` skips their decoding: joint 4 does not depend on :math:`\psi`, and joints 2 and
6 solve sinusoids in :math:`\psi` whose distance to the image of the limits bounds the angle
violation (:func:`~catenary_pin.decode.scan.turn_bound`). A grid point whose bound exceeds the
threshold it is compared with would be rejected by its exact value too, so the search decides
exactly what it would decide without the bound.
"""

from __future__ import annotations

import math

import numpy as np

from catenary_pin.decode.branches import _joint4
from catenary_pin.decode.compiled import BOUNDARY, LIMITS, jit
from catenary_pin.decode.euler import _shift, _split
from catenary_pin.decode.scan import _turn_terms, any_turn_may_fit, turn_bound
from catenary_pin.decode.vec import (
    _add,
    _frame,
    _m,
    _mm,
    _mv,
    _norm,
    _rodrigues,
    _scale,
    _sub,
    _t,
    _v,
)

COARSE_TOL = 0.1  # rad: coarse grid points kept for the fine grid
FINE_TOL = 0.02  # rad: fine-grid minima worth a 1-D minimisation
ACCEPT = 1e-6  # rad: a minimum this close to the limits is taken (clipped)
BRENT_EVALS = 32  # a V-shaped minimum (joints at their limits) reaches ACCEPT in about 25
BRENT_MINIMA = 2  # fine-grid minima minimised, best first (the scalar search tries up to 12)


@jit
def _violations(a, j0, L):
    """Largest signed limit violation of three angles (joints ``j0 .. j0 + 2``), each shifted
    into the limits nearest the reference first; and the shifted angles."""
    x0 = _shift(a[0], L[2, j0], L[0, j0], L[1, j0])
    x1 = _shift(a[1], L[2, j0 + 1], L[0, j0 + 1], L[1, j0 + 1])
    x2 = _shift(a[2], L[2, j0 + 2], L[0, j0 + 2], L[1, j0 + 2])
    v = max(L[0, j0] - x0, x0 - L[1, j0], L[0, j0 + 1] - x1, x1 - L[1, j0 + 1],
            L[0, j0 + 2] - x2, x2 - L[1, j0 + 2])
    return v, (x0, x1, x2)


@jit
def _worst(Er, W, Rt, j4a, j4b, G, L, ang):
    """:math:`v(\\psi)` at the turned elbow ``Er``: the smallest over the branches of the largest
    signed limit violation; that branch's angles into ``ang[:7]``. inf when nothing decodes."""
    S = _v(G[0])
    w1, w2, w3 = _v(G[3]), _v(G[4]), _v(G[5])
    w5, w6, w7 = _v(G[7]), _v(G[8]), _v(G[9])
    x3, x7 = _v(G[10]), _v(G[11])
    Ree0 = (G[12, 0], G[12, 1], G[12, 2], G[13, 0], G[13, 1], G[13, 2],
            G[14, 0], G[14, 1], G[14, 2])
    ok, F1 = _frame(_sub(Er, S), _sub(W, S))
    if not ok:
        return math.inf
    best = math.inf
    for i4 in range(2):
        x4, _, R4, okf, F0t = j4a if i4 == 0 else j4b
        if not okf:
            continue
        v4 = max(L[0, 3] - x4, x4 - L[1, 3])
        if v4 >= best:
            continue
        R123 = _mm(F1, F0t)
        R14 = _mm(R123, R4)
        R567 = _mm(_mm(_t(R14), Rt), _t(Ree0))
        oks, s1, s2 = _split(R123, w1, w2, w3, x3, 1e-18)
        okw, u1, u2 = _split(R567, w5, w6, w7, x7, 1e-18)
        if not (oks and okw):
            continue
        vs1, h1 = _violations(s1, 0, L)
        vs2, h2 = _violations(s2, 0, L)
        vw1, g1 = _violations(u1, 4, L)
        vw2, g2 = _violations(u2, 4, L)
        sh, vs = (h1, vs1) if vs1 <= vs2 else (h2, vs2)
        wr, vw = (g1, vw1) if vw1 <= vw2 else (g2, vw2)
        v = max(v4, vs, vw)
        if v < best:
            best = v
            ang[0], ang[1], ang[2], ang[3] = sh[0], sh[1], sh[2], x4
            ang[4], ang[5], ang[6] = wr[0], wr[1], wr[2]
    return best


@jit
def _score(psi, E, W, Rt, z, j4a, j4b, fa, fb, G, L, ang, tol):
    """:func:`_worst` at the turn ``psi``, or its lower bound when that already exceeds
    ``tol`` (the bound: joint 4's violation and :func:`turn_bound`, per joint-4 value)."""
    c, s = math.cos(psi), math.sin(psi)
    lb = math.inf
    for i4 in range(2):
        x4 = j4a[0] if i4 == 0 else j4b[0]
        f = fa if i4 == 0 else fb
        v4 = max(L[0, 3] - x4, x4 - L[1, 3])
        lb = min(lb, max(v4, turn_bound(f, c, s)))
    if lb > tol:
        return lb
    S = _v(G[0])
    Er = _add(S, _mv(_rodrigues(z, psi), _sub(E, S)))
    return _worst(Er, W, Rt, j4a, j4b, G, L, ang)


@jit
def _brent(a, b, E, W, Rt, z, j4a, j4b, fa, fb, G, L, ang, xatol, maxfun):
    """Bounded minimisation of :func:`_worst` over ``[a, b]`` by Brent's method, as scipy's
    ``minimize_scalar(method="bounded")`` runs it; returns the minimiser. It stops at the first
    point within ``ACCEPT`` of the limits: the search takes it (the scalar search, which runs on
    to convergence, ends at a point at least as good, and takes it too)."""
    sqrt_eps = math.sqrt(2.2e-16)
    golden = 0.5 * (3.0 - math.sqrt(5.0))
    fulc = a + golden * (b - a)
    nfc, xf = fulc, fulc
    rat = e = 0.0
    fx = _score(xf, E, W, Rt, z, j4a, j4b, fa, fb, G, L, ang, math.inf)
    num = 1
    ffulc = fnfc = fx
    xm = 0.5 * (a + b)
    tol1 = sqrt_eps * abs(xf) + xatol / 3.0
    tol2 = 2.0 * tol1
    while abs(xf - xm) > (tol2 - 0.5 * (b - a)) and fx > ACCEPT:
        use_golden = True
        if abs(e) > tol1:
            use_golden = False
            r = (xf - nfc) * (fx - ffulc)
            q = (xf - fulc) * (fx - fnfc)
            p = (xf - fulc) * q - (xf - nfc) * r
            q = 2.0 * (q - r)
            if q > 0.0:
                p = -p
            q = abs(q)
            r = e
            e = rat
            if abs(p) < abs(0.5 * q * r) and q * (a - xf) < p < q * (b - xf):
                rat = p / q
                x = xf + rat
                if (x - a) < tol2 or (b - x) < tol2:
                    rat = tol1 * (1.0 if xm - xf >= 0.0 else -1.0)
            else:
                use_golden = True
        if use_golden:
            e = (a - xf) if xf >= xm else (b - xf)
            rat = golden * e
        x = xf + (1.0 if rat >= 0.0 else -1.0) * max(abs(rat), tol1)
        fu = _score(x, E, W, Rt, z, j4a, j4b, fa, fb, G, L, ang, math.inf)
        num += 1
        if fu <= fx:
            if x >= xf:
                a = xf
            else:
                b = xf
            fulc, ffulc, nfc, fnfc, xf, fx = nfc, fnfc, xf, fx, x, fu
        else:
            if x < xf:
                a = x
            else:
                b = x
            if fu <= fnfc or nfc == xf:
                fulc, ffulc, nfc, fnfc = nfc, fnfc, x, fu
            elif fu <= ffulc or fulc == xf or fulc == nfc:
                fulc, ffulc = x, fu
        xm = 0.5 * (a + b)
        tol1 = sqrt_eps * abs(xf) + xatol / 3.0
        tol2 = 2.0 * tol1
        if num >= maxfun:
            break
    return xf


@jit
def _fine_grid(coarse, cs):
    """The 1 degree grid, 10 degrees either side of the three best coarse points within
    ``COARSE_TOL`` (sorted, duplicates dropped); empty when there are none."""
    order = np.argsort(cs, kind="mergesort")
    pts = np.empty(63)
    n = 0
    for i in order[:3]:
        if cs[i] > COARSE_TOL:
            break
        for k in range(21):
            pts[n] = coarse[i] + math.radians(-10.0 + k)
            n += 1
    g = np.sort(pts[:n])
    keep = np.ones(n, dtype=np.bool_)
    for i in range(1, n):
        keep[i] = g[i] != g[i - 1]
    return g[keep]


@jit
def _may_accept(f, x4, L):
    """Whether some turn's lower bound of :math:`v(\\psi)` with joint 4 at ``x4`` (joint 4's
    violation and :func:`turn_bound`, as :func:`_score` takes it) is at most ``ACCEPT``. False
    certifies that no turn of this joint-4 value is accepted: the search's answer without the
    search (:func:`~catenary_pin.decode.scan.any_turn_may_fit`)."""
    return max(L[0, 3] - x4, x4 - L[1, 3]) <= ACCEPT and any_turn_may_fit(f, ACCEPT)


@jit
def limit_boundary(E, W, Rt, z, j4a, j4b, tip, G, L, out):
    """The boundary search (module docstring) at the field's elbow ``E`` on the circle about the
    unit S-W axis ``z``, for the attitude ``Rt``; ``j4a``, ``j4b``: joint 4's two values
    (:func:`~catenary_pin.decode.branches._joint4`). Returns ``(BOUNDARY, psi)`` with the
    clipped angles in ``out[:7]``, or ``(LIMITS, 0)``."""
    fa = _turn_terms(E, W, Rt, tip, True, z, j4a, G, L)
    fb = _turn_terms(E, W, Rt, tip, True, z, j4b, G, L)
    if not (_may_accept(fa, j4a[0], L) or _may_accept(fb, j4b[0], L)):
        return LIMITS, 0.0  # the bound exceeds ACCEPT on the whole circle
    ang = np.empty(7)
    coarse = np.empty(36)
    cs = np.empty(36)
    for i in range(36):
        coarse[i] = math.radians(-180.0 + 10.0 * i)
        cs[i] = _score(coarse[i], E, W, Rt, z, j4a, j4b, fa, fb, G, L, ang, COARSE_TOL)
    grid = _fine_grid(coarse, cs)
    n = grid.shape[0]
    if n == 0:
        return LIMITS, 0.0
    scores = np.empty(n)
    for i in range(n):
        scores[i] = _score(grid[i], E, W, Rt, z, j4a, j4b, fa, fb, G, L, ang, FINE_TOL)
    minima = np.empty(n, dtype=np.int64)
    m = 0
    for i in range(n):
        left = scores[i - 1] if i > 0 else math.inf
        right = scores[i + 1] if i + 1 < n else math.inf
        if scores[i] <= left and scores[i] <= right and math.isfinite(scores[i]):
            minima[m] = i
            m += 1
    minima = minima[:m][np.argsort(scores[minima[:m]], kind="mergesort")][:BRENT_MINIMA]
    h = math.radians(1.0)
    for j in minima:
        if scores[j] > FINE_TOL:
            break
        x = _brent(grid[j] - h, grid[j] + h, E, W, Rt, z, j4a, j4b, fa, fb, G, L, ang, 1e-10,
                   BRENT_EVALS)
        if _score(x, E, W, Rt, z, j4a, j4b, fa, fb, G, L, ang, math.inf) <= ACCEPT:
            for k in range(7):
                out[k] = min(max(ang[k], L[0, k]), L[1, k])
            return BOUNDARY, x
    return LIMITS, 0.0


@jit
def boundary_pose(R, G, L, out):
    """:func:`limit_boundary` for a full pose that :func:`~catenary_pin.decode.pose.solve_pose`
    left at ``LIMITS`` (its field's elbow and wrist in ``out[7:13]``) with the attitude ``R``."""
    S = _v(G[0])
    E, W = (out[7], out[8], out[9]), (out[10], out[11], out[12])
    sw = _sub(W, S)
    d = _norm(sw)
    ok, j4a, j4b = _joint4(d, G, L)
    if not ok:
        return LIMITS, 0.0
    return limit_boundary(E, W, _m(R), _scale(1.0 / d, sw), j4a, j4b, W, G, L, out)
