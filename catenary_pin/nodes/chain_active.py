"""The chain's node problem with linear rows: a certified active-set solve of its dual.

When the free chain's optimum (:mod:`catenary_pin.nodes.equilibrium`) violates some linear rows
``a_r . p_{k_r} <= o_r`` (workspace half-spaces, the separating planes of the local obstacle
constraints), the rows that bind at the constrained optimum are usually among those. With
multipliers ``lam_r >= 0`` the link tensions become
``T_i = tau + C_i + sum_{k_r <= i} lam_r a_r`` and the dual is the smooth convex function of
``(tau, lam)``

.. math:: \\psi = \\sum_i l_i |T_i| - \\tau^\\top (p_n - p_0)
          - \\sum_r \\lambda_r (a_r^\\top p_n - o_r)

whose gradient is the closure ``sum_i l_i u_i - (p_n - p_0)`` and, per row, ``o_r - a_r .
p_{k_r}`` (with the closure). Newton's method on it for a guessed active set (the most violated
row first, rows with a negative multiplier dropped and violated rows added, a few rounds).

An answer is taken only with a KKT certificate at tolerances tighter than Clarabel's
(:data:`KKT_TOL`: the primal residual -- closure, active rows, every violation of a row or a
ball --, the dual residual -- each free node's balance of field, tensions and multipliers --,
and the duality gap, relative); anything else goes to Clarabel
(:mod:`catenary_pin.nodes.clarabel_problem`), which certifies its own answer.
"""

from __future__ import annotations

import math

import numpy as np

from catenary_pin._numba_cache import jit as _cached_jit
from catenary_pin.nodes.equilibrium import _chol_solve

_jit = _cached_jit(nogil=True)

KKT_TOL = 1e-9  # relative primal and dual residuals and gap of a certified solve (Clarabel: 1e-8)
AS_ROUNDS = 8
AS_NEWTON = 40
AS_CERTIFIED, AS_SINGULAR, AS_STALLED, AS_UNCERTIFIED, AS_ROUNDS_OUT = 0, 1, 2, 3, 4


@_jit
def _as_tensions(tau, lam, act, Cc, lin_node, lin_a, T):
    """Link tensions ``T_i`` for ``tau`` and the active rows' multipliers; the smallest norm."""
    n, d = Cc.shape
    for i in range(n):
        for a in range(d):
            T[i, a] = tau[a] + Cc[i, a]
    for r in range(lin_node.shape[0]):
        if act[r]:
            for i in range(lin_node[r], n):
                for a in range(d):
                    T[i, a] += lam[r] * lin_a[r, a]
    small = math.inf
    for i in range(n):
        s = 0.0
        for a in range(d):
            s += T[i, a] * T[i, a]
        small = min(small, math.sqrt(s))
    return small


@_jit
def _as_psi(T, tau, lam, act, lengths, D, target, lin_a, lin_o):
    """The dual function :math:`\\psi` at the tensions ``T``."""
    n, d = T.shape
    v = 0.0
    for i in range(n):
        s = 0.0
        for a in range(d):
            s += T[i, a] * T[i, a]
        v += lengths[i] * math.sqrt(s)
    for a in range(d):
        v -= tau[a] * D[a]
    for r in range(lin_a.shape[0]):
        if act[r]:
            at = -lin_o[r]
            for a in range(d):
                at += lin_a[r, a] * target[a]
            v -= lam[r] * at
    return v


@_jit
def _as_point(T, lengths, base, X, Q):
    """The nodes of the tensions ``T`` (every link taut) into ``X`` and the prefix sums
    ``Q[k] = sum_{i<k} J_i`` of the link Hessians ``J_i = l_i / |T_i| (I - u_i u_i^T)``."""
    n, d = T.shape
    for a in range(d):
        X[0, a] = base[a]
    for i in range(n):
        s = 0.0
        for a in range(d):
            s += T[i, a] * T[i, a]
        rt = math.sqrt(s)
        w = lengths[i] / rt
        for a in range(d):
            X[i + 1, a] = X[i, a] + lengths[i] * T[i, a] / rt
        for a in range(d):
            for b in range(d):
                Q[i + 1, a, b] = Q[i, a, b] + w * ((1.0 if a == b else 0.0) - T[i, a] * T[i, b] / s)


@_jit
def _as_hessian(Q, n, idx, na, lin_node, lin_a, H):
    """The Newton matrix of :math:`\\psi` in ``(tau, lam_active)``:
    ``[Q_n, (Q_n - Q_k) a; ., a^T (Q_n - Q_max(k, k')) a']``, regularised by its trace."""
    d = Q.shape[1]
    for a in range(d):
        for b in range(d):
            H[a, b] = Q[n, a, b]
    for j in range(na):
        r = idx[j]
        k = lin_node[r]
        for a in range(d):
            v = 0.0
            for b in range(d):
                v += (Q[n, a, b] - Q[k, a, b]) * lin_a[r, b]
            H[a, d + j] = v
            H[d + j, a] = v
        for jj in range(j + 1):
            s2 = idx[jj]
            kk = max(k, lin_node[s2])
            v = 0.0
            for a in range(d):
                for b in range(d):
                    v += lin_a[r, a] * (Q[n, a, b] - Q[kk, a, b]) * lin_a[s2, b]
            H[d + j, d + jj] = v
            H[d + jj, d + j] = v
    N = d + na
    tr = 0.0
    for a in range(N):
        tr += H[a, a]
    for a in range(N):
        H[a, a] += 1e-14 * tr + 1e-300


@_jit
def _as_newton(tau, lam, act, idx, na, Cc, lin_node, lin_a, lin_o, lengths, D, base, target,
               total, scale, cn, T, X, Q, F0):
    """Newton's method with backtracking on :math:`\\psi` for the active rows ``idx[:na]``,
    from ``(tau, lam)`` (updated in place, with the tensions ``T``, the nodes ``X`` and the
    closure ``F0``). Returns AS_CERTIFIED at a vanishing gradient, AS_SINGULAR or AS_STALLED."""
    n, d = Cc.shape
    nl = lin_node.shape[0]
    N = d + na
    H = np.zeros((N, N))
    Lm = np.zeros((N, N))
    g = np.empty(N)
    step = np.empty(N)
    yv = np.empty(N)
    tau_t = np.empty(d)
    lam_t = np.empty(nl)
    Tt = np.empty((n, d))
    tol = 1e-13 * scale
    f = _as_psi(T, tau, lam, act, lengths, D, target, lin_a, lin_o)
    best = math.inf
    stalled = 0
    for _it in range(AS_NEWTON):
        _as_point(T, lengths, base, X, Q)
        gn = 0.0
        for a in range(d):
            F0[a] = X[n, a] - target[a]
            g[a] = F0[a]
            gn = max(gn, abs(F0[a]))
        for j in range(na):
            r = idx[j]
            v = lin_o[r]
            for a in range(d):
                v += lin_a[r, a] * (F0[a] - X[lin_node[r], a])
            g[d + j] = v
            gn = max(gn, abs(v))
        stalled = stalled + 1 if gn > 0.5 * best else 0
        best = min(best, gn)
        if gn <= tol or (stalled >= 3 and gn <= 1e-10 * scale):
            return AS_CERTIFIED
        if stalled >= 4:
            return AS_STALLED  # no minimum for this active set (a link going slack)
        _as_hessian(Q, n, idx, na, lin_node, lin_a, H)
        if not _chol_solve(H, N, g, step, Lm, yv):
            return AS_SINGULAR
        slope = 0.0
        for a in range(N):
            slope += g[a] * step[a]
        t = 1.0
        ft = f
        while True:
            for a in range(d):
                tau_t[a] = tau[a] - t * step[a]
            for r in range(nl):
                lam_t[r] = lam[r]
            for j in range(na):
                lam_t[idx[j]] = lam[idx[j]] - t * step[d + j]
            if _as_tensions(tau_t, lam_t, act, Cc, lin_node, lin_a, Tt) > 1e-12 * max(cn, 1e-300):
                ft = _as_psi(Tt, tau_t, lam_t, act, lengths, D, target, lin_a, lin_o)
                if ft <= f - 1e-4 * t * slope + 1e-15 * (abs(f) + total * scale):
                    break
            t *= 0.5
            if t < 1e-10:
                return AS_STALLED
        tau[:] = tau_t
        lam[:] = lam_t
        T[:, :] = Tt
        f = ft
    return AS_STALLED


@_jit
def _as_certified(field, X, T, F0, act, lam, lin_node, lin_a, lin_o, b_node, b_c, b_r, lengths,
                  scale, cn):
    """The KKT certificate of the nodes ``X`` (target last) and the tensions ``T``: primal
    residual (closure ``F0``, active rows, violated rows and balls), dual residual (each free
    node's balance), gap; each under :data:`KKT_TOL`, relative."""
    n, d = T.shape
    pres = 0.0
    for a in range(d):
        pres += F0[a] * F0[a]
    gap = 0.0
    for r in range(lin_node.shape[0]):
        v = -lin_o[r]
        for a in range(d):
            v += lin_a[r, a] * X[lin_node[r], a]
        if act[r]:
            pres += v * v
            gap -= lam[r] * v
        elif v > 0.0:
            pres += v * v
    for j in range(b_node.shape[0]):
        s = 0.0
        for a in range(d):
            s += (X[b_node[j], a] - b_c[j, a]) ** 2
        v = math.sqrt(s) - b_r[j]
        if v > 0.0:
            pres += v * v
    pres = math.sqrt(pres) / scale
    for i in range(n):
        s = 0.0
        dt = 0.0
        for a in range(d):
            s += T[i, a] * T[i, a]
            dt += T[i, a] * (X[i + 1, a] - X[i, a])
        gap += lengths[i] * math.sqrt(s) - dt
    rr = 0.0
    gz = 0.0
    pobj = 0.0
    for k in range(1, n):
        for a in range(d):
            v = T[k - 1, a] - T[k, a]
            gz += v * v
            for r in range(lin_node.shape[0]):
                if act[r] and lin_node[r] == k:
                    v += lam[r] * lin_a[r, a]
            v += field[k, a]
            rr += v * v
            pobj += field[k, a] * X[k, a]
    dres = math.sqrt(rr) / max(1.0, cn, math.sqrt(gz))
    return pres <= KKT_TOL and dres <= KKT_TOL and abs(gap) <= KKT_TOL * max(1.0, abs(pobj))


@_jit
def _most_violated(X, act, lin_node, lin_a, lin_o, floor):
    """The inactive row that ``X`` violates most, by more than ``floor``; -1 when none."""
    radd = -1
    worst = floor
    for r in range(lin_node.shape[0]):
        if act[r]:
            continue
        v = -lin_o[r]
        for a in range(lin_a.shape[1]):
            v += lin_a[r, a] * X[lin_node[r], a]
        if v > worst:
            worst = v
            radd = r
    return radd


@_jit
def active_set_chain(field, P, lengths, lin_node, lin_a, lin_o, b_node, b_c, b_r, tau0, start,
                     nodes):
    """The chain's node problem (base ``P[0]`` and target ``P[-1]`` held, every other node free)
    with linear rows ``lin_a[r] . p_{lin_node[r]} <= lin_o[r]`` and balls, by the active-set
    dual above, from the tension ``tau0``: the row that ``start`` (m, d) violates most first,
    then the most violated row of each answer, a row with a negative multiplier dropped.
    Writes the nodes when certified (every link taut) and returns AS_CERTIFIED; else why not
    (AS_SINGULAR: a vanishing tension or a singular Newton matrix; AS_STALLED: no minimum for
    the active set, e.g. a link that goes slack; AS_UNCERTIFIED: nothing violated in ``start``,
    or the KKT residuals above the tolerances; AS_ROUNDS_OUT)."""
    m, d = field.shape
    n = m - 1
    nl = lin_node.shape[0]
    base = P[0]
    target = P[n]
    D = np.empty(d)
    for a in range(d):
        D[a] = target[a] - base[a]
    Cc = np.zeros((n, d))
    cn = 0.0
    for i in range(1, n):
        for a in range(d):
            Cc[i, a] = Cc[i - 1, a] + field[i, a]
            cn += field[i, a] * field[i, a]
    cn = math.sqrt(cn)
    hn = 0.0
    total = 0.0
    for i in range(n):
        hn = max(hn, lengths[i])
        total += lengths[i]
    for a in range(d):
        hn = max(hn, abs(base[a]), abs(target[a]))
    for r in range(nl):
        hn = max(hn, abs(lin_o[r]))
    for j in range(b_node.shape[0]):
        hn = max(hn, abs(b_r[j]))
        for a in range(d):
            hn = max(hn, abs(b_c[j, a]))
    scale = max(1.0, hn)
    act = np.zeros(nl, dtype=np.bool_)
    lam = np.zeros(nl)
    radd = _most_violated(start, act, lin_node, lin_a, lin_o, 0.0)  # a dual active-set method
    if radd < 0:
        return AS_UNCERTIFIED
    act[radd] = True
    tau = tau0.copy()
    T = np.empty((n, d))
    X = np.empty((m, d))
    Q = np.zeros((n + 1, d, d))
    idx = np.empty(nl, dtype=np.int64)
    F0 = np.empty(d)
    for _rnd in range(AS_ROUNDS):
        na = 0
        for r in range(nl):
            if act[r]:
                idx[na] = r
                na += 1
        if _as_tensions(tau, lam, act, Cc, lin_node, lin_a, T) <= 1e-12 * max(cn, 1e-300):
            return AS_SINGULAR
        code = _as_newton(tau, lam, act, idx, na, Cc, lin_node, lin_a, lin_o, lengths, D, base,
                          target, total, scale, cn, T, X, Q, F0)
        if code != AS_CERTIFIED:
            return code
        # the active set: drop the most negative multiplier, else add the most violated row
        jneg = -1
        low = 0.0
        for j in range(na):
            if lam[idx[j]] < low:
                low = lam[idx[j]]
                jneg = idx[j]
        if jneg >= 0:
            act[jneg] = False
            lam[jneg] = 0.0
            continue
        radd = _most_violated(X, act, lin_node, lin_a, lin_o, 1e-13 * scale)
        if radd >= 0:
            act[radd] = True
            lam[radd] = 0.0
            continue
        for a in range(d):
            X[n, a] = target[a]
        if not _as_certified(field, X, T, F0, act, lam, lin_node, lin_a, lin_o, b_node, b_c, b_r,
                             lengths, scale, cn):
            return AS_UNCERTIFIED
        nodes[:, :] = X
        return AS_CERTIFIED
    return AS_ROUNDS_OUT
