"""The cart's track stage: a chain whose base slides on a track, solved through its dual.

The problem: node 0 at ``b + s v`` (``lo <= s <= hi``), the cost
``sum_k c_k . p_k + gamma |s|`` (``c_0`` on the cart node too), the target held. With ``V(s)``
the fixed-base optimum at ``b + s v``, ``V'(s) = v . (c_0 - tau(s))`` (the envelope theorem:
the first link pulls the cart with ``tau``), and the problem is the 1-D convex minimisation of
``V(s) + gamma |s|``. From ``s = clip(0, lo, hi)`` (the kink of ``|s|``) its one-sided slopes
say where the optimum is: there (certified by the slopes), at a bound (likewise), or inside
a segment where ``|s|`` is linear. There ``v . tau = v . c_0 + gamma sign(s)``, and the dual
is the chain's ``Phi`` minimised on that plane of tensions, a smooth function of the 2 (or 1)
coordinates ``y`` of ``tau`` across ``v`` (``|tau + C_i|^2 = |y + g_i|^2 + e_i^2``, ``e_i``
the fixed component along ``v``): Newton's method. Its optimum has every link taut and puts
the cart at ``s = v . (D - sum_i l_i u_i)``; certified when ``s`` falls inside the segment.
"""

from __future__ import annotations

import math
import time

import numpy as np

from catenary_pin._numba_cache import jit as _cached_jit
from catenary_pin.nodes.equilibrium import (
    BACKEND,
    TAUT,
    UNCERTIFIED,
    _solve_small,
    equilibrium_tau,
    slack_and_objective,
)
from catenary_pin.nodes.shape import NodeSolution

_jit = _cached_jit(nogil=True)


@_jit
def _plane_newton(y, g, e, lengths, Dn, total):
    """Minimise ``sum_i l_i sqrt(|y + g_i|^2 + e_i^2) - y . Dn`` from ``y`` (updated in place).
    True when the gradient vanishes to round-off."""
    n, k = g.shape
    grad = np.empty(k)
    H = np.empty((k, k))
    step = np.empty(k)
    trial = np.empty(k)
    tol = 1e-13 * max(total, 1e-300)
    loose = 1e-9 * max(total, 1e-300)

    def value(yy):
        v = 0.0
        for i in range(n):
            s2 = e[i] * e[i]
            for a in range(k):
                s2 += (yy[a] + g[i, a]) ** 2
            v += lengths[i] * math.sqrt(s2)
        for a in range(k):
            v -= yy[a] * Dn[a]
        return v

    f = value(y)
    best = math.inf
    stalled = 0
    for _ in range(80):
        for a in range(k):
            grad[a] = -Dn[a]
            for b in range(k):
                H[a, b] = 0.0
        for i in range(n):
            s2 = e[i] * e[i]
            for a in range(k):
                s2 += (y[a] + g[i, a]) ** 2
            r = math.sqrt(s2)
            if r <= 1e-300:
                return False
            for a in range(k):
                ua = (y[a] + g[i, a]) / r
                grad[a] += lengths[i] * ua
                for b in range(k):
                    ub = (y[b] + g[i, b]) / r
                    H[a, b] += lengths[i] / r * ((1.0 if a == b else 0.0) - ua * ub)
        gn = math.sqrt(np.sum(grad * grad))
        stalled = stalled + 1 if gn > 0.5 * best else 0
        best = min(best, gn)
        if gn <= tol or (stalled >= 3 and gn <= loose):
            return True
        if k == 1:
            if H[0, 0] <= 0.0:
                return False
            step[0] = grad[0] / H[0, 0]
        elif not _solve_small(H, grad, step):
            return False
        t = 1.0
        slope = np.sum(grad * step)
        while True:
            for a in range(k):
                trial[a] = y[a] - t * step[a]
            ft = value(trial)
            if ft <= f - 1e-4 * t * slope + 1e-15 * (abs(f) + total) or t < 1e-12:
                break
            t *= 0.5
        if t < 1e-12:
            return gn <= loose
        y[:] = trial
        f = ft
        if not math.isfinite(f):
            return False
    return False


@_jit
def _fixed_slope(field, base0, v, s, target, lengths, nodes, tau):
    """The fixed-base equilibrium with the cart at ``s``: ``(code, V'(s) = v . (c_0 - tau))``."""
    d = base0.shape[0]
    p0 = np.empty(d)
    for a in range(d):
        p0[a] = base0[a] + s * v[a]
    code, _, _, _ = equilibrium_tau(field, p0, target, lengths, nodes, tau)
    w = 0.0
    for a in range(d):
        w += v[a] * (field[0, a] - tau[a])
    return code, w


@_jit
def _on_plane(field, base0, v, kappa, target, lengths, N, nodes):
    """The dual minimised on ``v . tau = kappa``; writes the nodes. Returns ``(ok, s)``."""
    n = lengths.shape[0]
    d = base0.shape[0]
    k = N.shape[1]
    total = 0.0
    for i in range(n):
        total += lengths[i]
    Cc = np.zeros((n, d))
    for i in range(1, n):
        for a in range(d):
            Cc[i, a] = Cc[i - 1, a] + field[i, a]
    g = np.zeros((n, k))
    e = np.zeros(n)
    scale = 1.0
    for i in range(n):
        ev = kappa
        for a in range(d):
            ev += v[a] * Cc[i, a]
            scale = max(scale, abs(Cc[i, a]))
        e[i] = ev
        for b in range(k):
            c = 0.0
            for a in range(d):
                c += N[a, b] * Cc[i, a]
            g[i, b] = c
    for i in range(n):
        if abs(e[i]) <= 1e-9 * scale:
            return False, 0.0  # a tension may vanish on the plane: a kink, not settled here
    D = target - base0
    Dn = np.zeros(k)
    for b in range(k):
        for a in range(d):
            Dn[b] += N[a, b] * D[a]
    y = np.zeros(k)
    for b in range(k):  # start: the mean tension across v, plus a pull along the chord
        mean = 0.0
        for i in range(n):
            mean += g[i, b]
        y[b] = -mean / n + Dn[b] / max(math.sqrt(np.sum(D * D)), 1e-300) * scale
    if not _plane_newton(y, g, e, lengths, Dn, total):
        return False, 0.0
    U = np.empty((n, d))
    acc = np.zeros(d)
    for i in range(n):
        r = 0.0
        for a in range(d):
            t = kappa * v[a] + Cc[i, a]
            for b in range(k):
                t += N[a, b] * y[b]
            U[i, a] = t
            r += t * t
        r = math.sqrt(r)
        for a in range(d):
            U[i, a] /= r
            acc[a] += lengths[i] * U[i, a]
    s = 0.0
    for a in range(d):
        s += v[a] * (D[a] - acc[a])
    res = 0.0
    for a in range(d):
        res += (D[a] - acc[a] - s * v[a]) ** 2
    if math.sqrt(res) > 1e-9 * max(total, 1.0):
        return False, 0.0
    for a in range(d):
        nodes[0, a] = base0[a] + s * v[a]
    for i in range(n - 1):
        for a in range(d):
            nodes[i + 1, a] = nodes[i, a] + lengths[i] * U[i, a]
    for a in range(d):
        nodes[n, a] = target[a]
    return True, s


@_jit
def track_equilibrium(field, base0, v, N, target, lengths, gamma, lo, hi, nodes):
    """The track stage's optimum (see above): writes the nodes (n + 1, d), the cart's node first.
    ``field`` (n + 1, d): rows 0 .. n - 1 count (the cart's too); ``v``: the unit track
    direction, ``N`` (d, d - 1): an orthonormal basis across it; ``gamma``: the centring weight.
    Returns ``(code, s)``: TAUT (every link taut), SLACK (optimal with a slack link) or
    UNCERTIFIED."""
    tol = 1e-9 * max(1.0, abs(gamma))
    for i in range(field.shape[0] - 1):
        for a in range(field.shape[1]):
            tol = max(tol, 1e-9 * abs(field[i, a]))
    d = base0.shape[0]
    tau = np.empty(d)
    sc = min(max(0.0, lo), hi)
    code, w = _fixed_slope(field, base0, v, sc, target, lengths, nodes, tau)
    if code == UNCERTIFIED:
        return UNCERTIFIED, 0.0
    right = w + (gamma if sc >= 0.0 else -gamma)
    left = w + (gamma if sc > 0.0 else -gamma)
    if (right >= -tol or sc >= hi) and (left <= tol or sc <= lo):
        return code, sc
    # The optimum is to the right of sc (``right < 0``) or to its left (``left > 0``), where
    # |s| is linear (sc is 0 or a bound); s stays on that side up to the bound ``end``.
    sign = 1.0 if right < -tol else -1.0
    end = hi if sign > 0.0 else lo
    ok, s = _on_plane(field, base0, v, _dot(v, field[0]) + gamma * sign, target, lengths, N,
                      nodes)
    if ok and min(sc, end) < s < max(sc, end):
        return TAUT, s
    # At the bound when the slope of V + gamma |s| there, from inside, still points past it
    # (convex in s: certified). The one-sided slope of |s| at ``end`` from inside the segment:
    if sign > 0.0:
        g_abs = 1.0 if end > 0.0 else -1.0  # left derivative at hi
    else:
        g_abs = 1.0 if end >= 0.0 else -1.0  # right derivative at lo
    code, w = _fixed_slope(field, base0, v, end, target, lengths, nodes, tau)
    if code != UNCERTIFIED and sign * (w + gamma * g_abs) <= tol:
        return code, end
    return UNCERTIFIED, 0.0


@_jit
def _dot(a, b):
    v = 0.0
    for i in range(a.shape[0]):
        v += a[i] * b[i]
    return v


def solve_track_chain(field, base0, v, target, lengths, centring, bounds) -> NodeSolution | None:
    """The track stage's node problem by :func:`track_equilibrium` (no workspace constraint), or
    None when it is not certified. ``track`` of the solution: the cart's displacement ``s``."""
    t0 = time.perf_counter()
    field = np.ascontiguousarray(field, dtype=float)
    v = np.ascontiguousarray(v, dtype=float)
    d = len(v)
    # an orthonormal basis across v
    q, _ = np.linalg.qr(np.column_stack([v, np.eye(d)]))
    N = np.ascontiguousarray(q[:, 1:d])
    lengths = np.ascontiguousarray(lengths, dtype=float)
    nodes = np.empty((len(lengths) + 1, d))
    lo, hi = (float(np.clip(b, -1e6, 1e6)) for b in bounds)
    code, s = track_equilibrium(field, np.ascontiguousarray(base0, dtype=float), v, N,
                                np.ascontiguousarray(target, dtype=float), lengths,
                                float(centring), lo, hi, nodes)
    if code == UNCERTIFIED:
        return None
    slack = np.empty(len(lengths))
    slack_and_objective(field, nodes, lengths, slack)
    objective = float(np.sum(field[:-1] * nodes[:-1])) + float(centring) * abs(s)
    return NodeSolution("optimal", nodes, slack, float(s), objective, time.perf_counter() - t0,
                        BACKEND)


_WARM: list = []


def warm_kernels() -> None:
    """Load (or compile) :func:`track_equilibrium` once per process, with a small problem (called
    when a cart strategy is built)."""
    if _WARM:
        return
    _WARM.append(True)
    v = np.array([1.0, 0.0, 0.0])
    N = np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]])
    track_equilibrium(np.tile([0.0, 0.0, -1.0], (4, 1)), np.zeros(3), v, N,
                      np.array([1.0, 0.5, 1.0]), np.ones(3), 0.1, -1.0, 1.0, np.empty((4, 3)))
