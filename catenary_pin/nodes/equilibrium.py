"""The node problem of a free chain between two held points, solved through its dual: the catenary.

The problem (no workspace or obstacle constraints): nodes :math:`p_0` (the base) and :math:`p_n`
(the target) held, links relaxed to :math:`|p_i - p_{i-1}| \\le l_i`, and the linear cost
:math:`\\sum_k c_k^\\top p_k` over the free nodes :math:`k = 1 .. n-1`. With link tensions
:math:`\\tau_i = \\lambda_i u_i` (:math:`u_i` the unit link directions, :math:`\\lambda_i \\ge 0`
the multipliers), the KKT conditions are a hanging chain's equilibrium:

.. math:: \\tau_{k+1} = \\tau_k + c_k \\;\\Rightarrow\\; \\tau_i = \\tau + C_i,\\quad
          C_i = \\sum_{k < i} c_k, \\qquad \\sum_i l_i\\,u_i = p_n - p_0 .

These are the optimality conditions of the convex dual function

.. math:: \\Phi(\\tau) = \\sum_i l_i\\,|\\tau + C_i| - \\tau^\\top (p_n - p_0),

a function of one vector (2 or 3 numbers, whatever the number of links). A smooth minimiser
(every :math:`\\tau_i \\ne 0`) has every link taut,
:math:`p_k = p_0 + \\sum_{i \\le k} l_i u_i`: the primal optimum, certified by the KKT
conditions. A minimiser at the kink :math:`\\tau = -C_j` has link :math:`j` slack; it is optimal
when :math:`|p_n - p_0 - \\sum_{i \\ne j} l_i u_i| \\le l_j`. Kinks are checked in closed form;
then Newton's method with a backtracking line search minimises :math:`\\Phi`, first smoothed
(:math:`|x| \\to \\sqrt{|x|^2 + \\mu^2}`, :math:`\\mu \\to 0`: the kinks would otherwise trap
the steps). Whatever this does not certify -- no convergence, an unbounded dual (an unreachable
target), degenerate directions -- goes to the convex solver.

The module holds the package's three compiled chain solvers, each with its own section: this
dual, the structured interior-point method for a chain with workspace and obstacle constraints
(:func:`constrained_stage`), and the dual of a base sliding on a track
(:func:`track_equilibrium`). They stay in one file because the last two call the first from
compiled code, and numba's on-disk cache is invalidated per source file: a callee in another
file could change under a cached caller.
"""

from __future__ import annotations

import math
import time

import numpy as np

from catenary_pin._numba_cache import jit as _cached_jit
from catenary_pin.nodes.shape import NodeSolution

TAUT = 0  # every link stretched: the optimum, admissible
SLACK = 1  # the optimum has link ``index`` slack by ``slack``
UNCERTIFIED = 2  # not settled here: the convex solver decides

BACKEND = "equilibrium"
_jit = _cached_jit(nogil=True)  # numba, cached on disk (catenary_pin._numba_cache)
# helpers of the interior-point kernel, inlined where they are called (no per-call array
# reference counting in its inner loops)
_inline = _cached_jit(nogil=True, inline="always")


@_jit
def _directions(tau, Cc, skip, U):
    """Unit tensions ``(tau + C_i) / |tau + C_i|`` into ``U`` (link ``skip`` left out); the
    smallest norm."""
    n, d = Cc.shape
    smallest = math.inf
    for i in range(n):
        if i == skip:
            continue
        s = 0.0
        for a in range(d):
            U[i, a] = tau[a] + Cc[i, a]
            s += U[i, a] * U[i, a]
        r = math.sqrt(s)
        smallest = min(smallest, r)
        if r > 0.0:
            for a in range(d):
                U[i, a] /= r
    return smallest


@_jit
def _phi(tau, Cc, lengths, D, mu):
    """The dual function, smoothed by ``mu`` (``|x|`` replaced by ``sqrt(|x|^2 + mu^2)``)."""
    n, d = Cc.shape
    v = 0.0
    for i in range(n):
        s = mu * mu
        for a in range(d):
            x = tau[a] + Cc[i, a]
            s += x * x
        v += lengths[i] * math.sqrt(s)
    for a in range(d):
        v -= tau[a] * D[a]
    return v


@_inline
def _chol_solve(H, n, rhs, out, Lm, y):
    """Cholesky factor of ``H`` (n x n) into ``Lm`` and solve ``H out = rhs``; False if not SPD."""
    for i in range(n):
        for j in range(i + 1):
            s = H[i, j]
            for k in range(j):
                s -= Lm[i, k] * Lm[j, k]
            if i == j:
                if s <= 0.0:
                    return False
                Lm[i, i] = math.sqrt(s)
            else:
                Lm[i, j] = s / Lm[j, j]
    _chol_back(Lm, n, rhs, out, y)
    return True


@_inline
def _chol_back(Lm, n, rhs, out, y):
    for i in range(n):
        s = rhs[i]
        for k in range(i):
            s -= Lm[i, k] * y[k]
        y[i] = s / Lm[i, i]
    for i in range(n - 1, -1, -1):
        s = y[i]
        for k in range(i + 1, n):
            s -= Lm[k, i] * out[k]
        out[i] = s / Lm[i, i]


@_jit
def _solve_small(H, g, out):
    """``H out = g`` for a symmetric positive definite 2x2 or 3x3 ``H`` (Cholesky)."""
    return _chol_solve(H, H.shape[0], g, out, np.zeros((3, 3)), np.zeros(3))


@_jit
def equilibrium(field, base, target, lengths, nodes):
    """The chain's optimum for ``field`` (rows per node, (n + 1, d); only free rows count).

    Writes the nodes (n + 1, d). Returns ``(code, index, slack, iterations)``: ``TAUT``, or
    ``SLACK`` with the slack link's index and amount, or ``UNCERTIFIED``."""
    return equilibrium_tau(field, base, target, lengths, nodes, np.empty(base.shape[0]))


@_jit
def equilibrium_tau(field, base, target, lengths, nodes, tau_out):
    """:func:`equilibrium`, also writing the dual optimum ``tau`` (the first link's tension;
    link ``i`` carries ``tau + C_i``) into ``tau_out``."""
    n = lengths.shape[0]
    d = base.shape[0]
    D = target - base
    total = 0.0
    for i in range(n):
        total += lengths[i]
    Cc = np.zeros((n, d))
    for i in range(1, n):
        for a in range(d):
            Cc[i, a] = Cc[i - 1, a] + field[i, a]
    U = np.zeros((n, d))
    tau = np.zeros(d)
    scale = 0.0
    for i in range(n):
        for a in range(d):
            scale = max(scale, abs(Cc[i, a]))
    # Kinks: link j slack at tau = -C_j.
    for j in range(n):
        for a in range(d):
            tau[a] = -Cc[j, a]
        if n > 1 and _directions(tau, Cc, j, U) <= 1e-12 * max(scale, 1e-300):
            continue  # two slack links at once (a degenerate field): not settled here
        gap = np.zeros(d)
        for a in range(d):
            gap[a] = D[a]
        for i in range(n):
            if i != j:
                for a in range(d):
                    gap[a] -= lengths[i] * U[i, a]
        g = math.sqrt(np.sum(gap * gap))
        if g <= lengths[j]:
            tau_out[:] = tau
            # Nodes before the slack link from the base, after it from the target.
            nodes[0, :] = base
            for i in range(j):
                nodes[i + 1, :] = nodes[i, :] + lengths[i] * U[i, :]
            nodes[n, :] = target
            for i in range(n - 1, j, -1):
                nodes[i, :] = nodes[i + 1, :] - lengths[i] * U[i, :]
            return SLACK, j, lengths[j] - g, 0
    # Smooth minimiser: Newton on Phi smoothed by mu, mu driven to 0 (the kinks of Phi would
    # otherwise trap Newton's steps), from a tension along the chord.
    chord = math.sqrt(np.sum(D * D))
    for a in range(d):
        mean = 0.0
        for i in range(n):
            mean += Cc[i, a]
        tau[a] = -mean / n + (max(scale, 1.0) * D[a] / chord if chord > 0.0 else 0.0)
    mu = max(scale, 1.0)
    iterations = 0
    while True:
        code, it = _newton(tau, Cc, lengths, D, total, scale, mu, U, 60 if mu == 0.0 else 8)
        iterations += it
        if mu == 0.0:
            tau_out[:] = tau
            if code == TAUT:
                nodes[0, :] = base
                for i in range(n - 1):
                    nodes[i + 1, :] = nodes[i, :] + lengths[i] * U[i, :]
                nodes[n, :] = target
            return code, -1, 0.0, iterations
        if code == UNCERTIFIED:
            return code, -1, 0.0, iterations
        mu = mu * 0.05 if mu > 1e-10 * max(scale, 1.0) else 0.0


@_jit
def _newton(tau, Cc, lengths, D, total, scale, mu, U, max_iter):
    """Newton with backtracking on the dual smoothed by ``mu``, from ``tau`` (updated in place).

    With ``mu`` > 0, stops at a gradient under ``mu`` times the chain length (the next stage
    starts close); with ``mu`` = 0, returns TAUT once the residual certifies the optimum."""
    n, d = Cc.shape
    tol = 1e-13 * max(total, 1e-300)
    # Near a fully stretched chain the dual is flat along the chord and round-off stalls the
    # gradient around 1e-10: a residual under ``loose`` (the last link off by that much) still
    # certifies the optimum to far better than the convex solver's tolerance.
    loose = 1e-9 * max(total, 1e-300)
    grad = np.zeros(d)
    H = np.zeros((d, d))
    step = np.zeros(d)
    trial = np.zeros(d)
    f = _phi(tau, Cc, lengths, D, mu)
    best_g = math.inf
    stalled = 0
    for it in range(max_iter):
        for a in range(d):
            grad[a] = -D[a]
            for b in range(d):
                H[a, b] = 0.0
        for i in range(n):
            s = mu * mu
            for a in range(d):
                s += (tau[a] + Cc[i, a]) ** 2
            r = math.sqrt(s)
            if r <= 1e-300:
                return UNCERTIFIED, it
            for a in range(d):
                U[i, a] = (tau[a] + Cc[i, a]) / r
                grad[a] += lengths[i] * U[i, a]
            w = lengths[i] / r
            for a in range(d):
                for b in range(d):
                    H[a, b] += w * ((1.0 if a == b else 0.0) - U[i, a] * U[i, b])
        gnorm = math.sqrt(np.sum(grad * grad))
        if mu > 0.0:
            if gnorm <= mu * max(total, 1e-300):
                return TAUT, it
        else:
            stalled = stalled + 1 if gnorm > 0.5 * best_g else 0
            best_g = min(best_g, gnorm)
            if gnorm <= tol or (stalled >= 3 and gnorm <= loose):
                return TAUT, it
        trace = 0.0
        for a in range(d):
            trace += H[a, a]
        for a in range(d):
            H[a, a] += 1e-14 * trace
        if not _solve_small(H, grad, step):
            return UNCERTIFIED, it
        t = 1.0
        slope = np.sum(grad * step)
        while True:
            for a in range(d):
                trial[a] = tau[a] - t * step[a]
            ft = _phi(trial, Cc, lengths, D, mu)
            # Armijo, with room for the round-off of Phi itself.
            if ft <= f - 1e-4 * t * slope + 1e-15 * (abs(f) + total * math.sqrt(
                    np.sum(trial * trial))) or t < 1e-12:
                break
            t *= 0.5
        if t < 1e-12:
            return UNCERTIFIED, it
        tau[:] = trial
        f = ft
        if not math.isfinite(f) or math.sqrt(np.sum(tau * tau)) > 1e12 * max(scale, 1.0):
            return UNCERTIFIED, it  # an unbounded dual: the target is out of reach
    # A smoothing stage may end unconverged: the next one carries on.
    return (TAUT if mu > 0.0 else UNCERTIFIED), max_iter


@_jit
def admissible(common, aux, base, target, lengths, alpha, beta_step, beta_max, eps, nodes,
               slack):
    """The admissibility loop on the chain: the field ``alpha * common`` on the free nodes, then
    ``alpha * (common + beta * aux)`` with ``beta`` from ``beta_step`` doubling to ``beta_max``,
    until every link is taut within ``eps``. Writes the nodes and the slack of the last solve.

    Returns ``(code, beta, solves)``: TAUT when admissible (a taut optimum, or one slack by at most
    ``eps``), SLACK when no ``beta`` made it so, UNCERTIFIED when a solve was not certified."""
    n = lengths.shape[0]
    d = base.shape[0]
    field = np.zeros((n + 1, d))
    beta = 0.0
    solves = 0
    while True:
        for k in range(1, n):
            for a in range(d):
                field[k, a] = alpha * (common[a] + beta * aux[k, a])
        code, _, _, _ = equilibrium(field, base, target, lengths, nodes)
        solves += 1
        if code == UNCERTIFIED:
            return UNCERTIFIED, beta, solves
        slack_and_objective(field, nodes, lengths, slack)
        worst = -math.inf
        for i in range(n):
            worst = max(worst, slack[i])
        if worst <= eps:
            return TAUT, beta, solves
        beta = beta_step if beta == 0.0 else 2.0 * beta
        if beta > beta_max + 1e-12:
            return SLACK, beta, solves


def solve_chain(field, base, target, lengths) -> NodeSolution | None:
    """The node problem's optimum by :func:`equilibrium`, or None when it is not certified."""
    t0 = time.perf_counter()
    field = np.ascontiguousarray(field, dtype=float)
    base = np.ascontiguousarray(base, dtype=float)
    target = np.ascontiguousarray(target, dtype=float)
    lengths = np.ascontiguousarray(lengths, dtype=float)
    nodes = np.empty((len(lengths) + 1, len(base)))
    slack = np.empty(len(lengths))
    code, _, _, _ = equilibrium(field, base, target, lengths, nodes)
    if code == UNCERTIFIED:
        return None
    objective = slack_and_objective(field, nodes, lengths, slack)
    return NodeSolution("optimal", nodes, slack, 0.0, objective, time.perf_counter() - t0,
                        BACKEND)


@_jit
def slack_and_objective(field, nodes, lengths, slack):
    """Link slack ``l_i - |p_i - p_{i-1}|`` into ``slack``; returns the field's cost."""
    n, d = lengths.shape[0], nodes.shape[1]
    for i in range(n):
        s = 0.0
        for a in range(d):
            s += (nodes[i + 1, a] - nodes[i, a]) ** 2
        slack[i] = lengths[i] - math.sqrt(s)
    v = 0.0
    for k in range(1, n):
        for a in range(d):
            v += field[k, a] * nodes[k, a]
    return v


def solve_held_chain(field, held: dict, lengths) -> NodeSolution | None:
    """The node problem with several nodes held (the base, the target and intermediate nodes,
    ``held``: index -> point) by :func:`equilibrium` on each stretch between consecutive held
    nodes: with no constraint, the stretches are independent free chains. None when one of them
    is not certified."""
    t0 = time.perf_counter()
    field = np.ascontiguousarray(field, dtype=float)
    lengths = np.ascontiguousarray(lengths, dtype=float)
    keys = sorted(held)
    nodes = np.empty((len(lengths) + 1, field.shape[1]))
    for k in keys:
        nodes[k] = held[k]
    for a, b in zip(keys[:-1], keys[1:], strict=True):
        if b - a < 2:
            continue
        seg = np.empty((b - a + 1, field.shape[1]))
        code, _, _, _ = equilibrium(np.ascontiguousarray(field[a:b + 1]),
                                    np.ascontiguousarray(nodes[a]), np.ascontiguousarray(nodes[b]),
                                    np.ascontiguousarray(lengths[a:b]), seg)
        if code == UNCERTIFIED:
            return None
        nodes[a + 1:b] = seg[1:-1]
    slack = np.empty(len(lengths))
    objective = slack_and_objective(field, nodes, lengths, slack)
    return NodeSolution("optimal", nodes, slack, 0.0, objective, time.perf_counter() - t0,
                        BACKEND)


# --- the chain with workspace and obstacle constraints: a structured interior-point solve -----
#
# With half-spaces, local obstacle constraints (balls and planes on the free nodes) or held
# intermediate nodes, the dual above no longer settles the optimum. The node problem is then the
# small second-order cone program
#
#     min c^T x   s.t.   h - G x in R_+^{n_l} x Q^{d+1} x ... x Q^{d+1}
#
# over the free nodes x (links and balls are the cones, planes and half-spaces the linear rows),
# solved by a primal-dual interior-point method (Nesterov-Todd scaling, Mehrotra's predictor-
# corrector, infeasible start) that exploits the chain: every cone touches at most two nodes, so
# the Newton matrix G^T W^-2 G is assembled cone by cone in O(cones d^2) and factored densely
# (at most a few dozen unknowns). A solve is certified only when the primal and dual residuals and
# the duality gap are below tolerances tighter than Clarabel's; anything else (an infeasible or
# unbounded problem, a stall, a singular system) goes to the convex solver.

IPM_TOL = 1e-9  # relative primal and dual residuals and gap of a certified solve
IPM_MAX_ITER = 60
IPM_BACKEND = "chain_ipm"


@_inline
def _soc_scaling(s, z, k, d1, Winv, eta_out, wv):
    """NT scaling of cone ``k`` (rows of ``s``, ``z`` of size ``d1``): writes ``W^-1`` without the
    factor (``Winv[k]``, ``d1 x d1``) and returns ``eta`` (``W = eta * Wbar``); False when a point
    left the cone interior."""
    ds = s[k, 0] * s[k, 0]
    dz = z[k, 0] * z[k, 0]
    for a in range(1, d1):
        ds -= s[k, a] * s[k, a]
        dz -= z[k, a] * z[k, a]
    if ds <= 0.0 or dz <= 0.0 or s[k, 0] <= 0.0 or z[k, 0] <= 0.0:
        return False
    rs, rz = math.sqrt(ds), math.sqrt(dz)
    eta_out[k] = math.sqrt(rs / rz)
    sz = 0.0
    for a in range(d1):
        sz += (s[k, a] / rs) * (z[k, a] / rz)
    g = math.sqrt(max((1.0 + sz) * 0.5, 1e-300))
    w0 = (s[k, 0] / rs + z[k, 0] / rz) / (2.0 * g)
    for a in range(1, d1):
        wv[a] = (s[k, a] / rs - z[k, a] / rz) / (2.0 * g)
    # Wbar^-1 = J Wbar J = [[w0, -w1^T], [-w1, I + w1 w1^T / (1 + w0)]]
    Winv[k, 0, 0] = w0
    for a in range(1, d1):
        Winv[k, 0, a] = -wv[a]
        Winv[k, a, 0] = -wv[a]
        for b in range(1, d1):
            Winv[k, a, b] = (1.0 if a == b else 0.0) + wv[a] * wv[b] / (1.0 + w0)
    return True


@_inline
def _max_step(v, dv, j, d1):
    """Largest ``t <= 1e30`` with ``v[j] + t dv[j]`` in the second-order cone (``v[j]``
    interior)."""
    a = dv[j, 0] * dv[j, 0]
    b = v[j, 0] * dv[j, 0]
    c = v[j, 0] * v[j, 0]
    for i in range(1, d1):
        a -= dv[j, i] * dv[j, i]
        b -= v[j, i] * dv[j, i]
        c -= v[j, i] * v[j, i]
    b *= 2.0
    t = 1e30
    if dv[j, 0] < 0.0:
        t = min(t, -v[j, 0] / dv[j, 0])
    # roots of a t^2 + b t + c (c > 0)
    if abs(a) < 1e-300:
        if b < 0.0:
            t = min(t, -c / b)
    else:
        disc = b * b - 4.0 * a * c
        if disc >= 0.0:
            sq = math.sqrt(disc)
            q = -0.5 * (b + (sq if b >= 0.0 else -sq))
            r1 = q / a
            r2 = c / q if q != 0.0 else -1.0
            if r1 > 0.0:
                t = min(t, r1)
            if r2 > 0.0:
                t = min(t, r2)
    return t


@_jit
def chain_socp(cost, col, P, lengths, lin_node, lin_a, lin_o, ball_node, ball_c, ball_r,
               guess, nodes):
    """The chain's node problem with linear rows and balls on the free nodes (see above).

    ``cost`` (m, d): the field per node (free rows count); ``col`` (m): the free node's index
    among the free nodes, -1 for a held node, whose point is the row of ``P``; ``lin_*``: rows
    ``a . p_node <= o``; ``ball_*``: ``|p_node - c| <= r``; ``guess`` (m, d): a starting point
    (any). Writes the nodes (m, d). Returns ``(code, iterations)``: TAUT when certified (a
    solution, whatever its slack), UNCERTIFIED otherwise."""
    m, d = cost.shape
    d1 = d + 1
    nv = 0
    for i in range(m):
        if col[i] >= 0:
            nv += 1
    n = nv * d
    nl = lin_node.shape[0]
    nb = ball_node.shape[0]
    # Second-order cones: links with a free end, then the balls. Each: head h0, tail h1 and up
    # to two (column block, sign) terms: s_tail = h1 - sum sign * p.
    nlk = 0
    for i in range(1, m):
        if col[i] >= 0 or col[i - 1] >= 0:
            nlk += 1
    nq = nlk + nb
    h0 = np.empty(nq)
    h1 = np.zeros((nq, d))
    va = np.full(nq, -1)
    vb = np.full(nq, -1)
    ca = np.zeros(nq)
    cb = np.zeros(nq)
    k = 0
    for i in range(1, m):
        if col[i] < 0 and col[i - 1] < 0:
            continue
        h0[k] = lengths[i - 1]
        # s_tail = p_{i-1} - p_i
        if col[i] >= 0:
            va[k], ca[k] = col[i], 1.0
        else:
            for a in range(d):
                h1[k, a] -= P[i, a]
        if col[i - 1] >= 0:
            vb[k], cb[k] = col[i - 1], -1.0
        else:
            for a in range(d):
                h1[k, a] += P[i - 1, a]
        k += 1
    for j in range(nb):
        h0[k] = ball_r[j]
        for a in range(d):
            h1[k, a] = ball_c[j, a]
        va[k], ca[k] = col[ball_node[j]], 1.0
        k += 1
    lv = np.empty(nl, dtype=np.int64)
    for j in range(nl):
        lv[j] = col[lin_node[j]]
    c = np.zeros(n)
    for i in range(m):
        if col[i] >= 0:
            for a in range(d):
                c[col[i] * d + a] = cost[i, a]
    x = np.zeros(n)
    for i in range(m):
        if col[i] >= 0:
            for a in range(d):
                x[col[i] * d + a] = guess[i, a]
    cn = math.sqrt(np.sum(c * c))
    hn = 0.0
    for j in range(nl):
        hn = max(hn, abs(lin_o[j]))
    for j in range(nq):
        hn = max(hn, abs(h0[j]))
        for a in range(d):
            hn = max(hn, abs(h1[j, a]))

    sl = np.empty(nl)
    zl = np.ones(nl)
    sq = np.empty((nq, d1))
    zq = np.zeros((nq, d1))
    for j in range(nq):
        zq[j, 0] = 1.0

    def_scale = max(1.0, hn)
    # s = h - G x, moved inside the cones
    _residual_s(x, lv, lin_a, lin_o, h0, h1, va, ca, vb, cb, sl, sq, d)
    worst = -math.inf
    for j in range(nl):
        worst = max(worst, -sl[j])
    for j in range(nq):
        r = 0.0
        for a in range(1, d1):
            r += sq[j, a] * sq[j, a]
        worst = max(worst, math.sqrt(r) - sq[j, 0])
    shift = max(0.0, worst) + 1e-2 * def_scale
    for j in range(nl):
        sl[j] += shift
    for j in range(nq):
        sq[j, 0] += shift
    zs = max(1.0, cn)
    for j in range(nl):
        zl[j] = zs
    for j in range(nq):
        zq[j, 0] = zs

    nu = nl + nq
    H = np.zeros((n, n))
    Lm = np.zeros((n, n))
    Winv = np.zeros((nq, d1, d1))
    eta = np.empty(nq)
    wl = np.empty(nl)  # sqrt(s / z) of the linear rows
    rd = np.empty(n)
    rpl = np.empty(nl)
    rpq = np.empty((nq, d1))
    lam_l = np.empty(nl)
    lam_q = np.empty((nq, d1))
    dx = np.empty(n)
    dxa = np.empty(n)
    dsl = np.empty(nl)
    dzl = np.empty(nl)
    dsq = np.empty((nq, d1))
    dzq = np.empty((nq, d1))
    rcl = np.empty(nl)
    rcq = np.empty((nq, d1))
    corr_l = np.zeros(nl)
    corr_q = np.zeros((nq, d1))
    tmp = np.empty(d1)
    tmp2 = np.empty(d1)
    rhs = np.empty(n)
    res = np.empty(n)
    yv = np.empty(n)
    for it in range(IPM_MAX_ITER):
        # residuals: rd = c + G^T z, rp = G x + s - h
        for a in range(n):
            rd[a] = c[a]
        for j in range(nl):
            if lv[j] >= 0:
                for a in range(d):
                    rd[lv[j] * d + a] += lin_a[j, a] * zl[j]
        for j in range(nq):
            for a in range(d):
                if va[j] >= 0:
                    rd[va[j] * d + a] += ca[j] * zq[j, a + 1]
                if vb[j] >= 0:
                    rd[vb[j] * d + a] += cb[j] * zq[j, a + 1]
        _residual_s(x, lv, lin_a, lin_o, h0, h1, va, ca, vb, cb, rpl, rpq, d)
        # rpl, rpq now hold h - G x: rp = s - (h - G x)
        for j in range(nl):
            rpl[j] = sl[j] - rpl[j]
        for j in range(nq):
            for a in range(d1):
                rpq[j, a] = sq[j, a] - rpq[j, a]
        gap = 0.0
        for j in range(nl):
            gap += sl[j] * zl[j]
        for j in range(nq):
            for a in range(d1):
                gap += sq[j, a] * zq[j, a]
        pres = 0.0
        for j in range(nl):
            pres += rpl[j] * rpl[j]
        for j in range(nq):
            for a in range(d1):
                pres += rpq[j, a] * rpq[j, a]
        pres = math.sqrt(pres) / max(1.0, hn)
        gz = 0.0  # |G^T z| (Clarabel's normalisation of the dual residual)
        for a in range(n):
            gz += (rd[a] - c[a]) ** 2
        rr = 0.0
        pobj = 0.0
        for a in range(n):
            rr += rd[a] * rd[a]
            pobj += c[a] * x[a]
        dres = math.sqrt(rr) / max(1.0, cn, math.sqrt(gz))
        if (pres <= IPM_TOL and dres <= IPM_TOL
                and gap <= IPM_TOL * max(1.0, abs(pobj))):
            _write_nodes(x, col, P, nodes, d)
            return TAUT, it
        mu = gap / nu
        # scalings and lambda = W z
        for j in range(nl):
            if sl[j] <= 0.0 or zl[j] <= 0.0:
                return UNCERTIFIED, it
            wl[j] = math.sqrt(sl[j] / zl[j])
            lam_l[j] = math.sqrt(sl[j] * zl[j])
        for j in range(nq):
            if not _soc_scaling(sq, zq, j, d1, Winv, eta, tmp):
                return UNCERTIFIED, it
            # lambda = W^-1 s = (1/eta) Wbar^-1 s
            for a in range(d1):
                v = 0.0
                for b in range(d1):
                    v += Winv[j, a, b] * sq[j, b]
                lam_q[j, a] = v / eta[j]
        # H = G^T W^-2 G
        for a in range(n):
            for b in range(n):
                H[a, b] = 0.0
        for j in range(nl):
            if lv[j] < 0:
                continue
            w2 = 1.0 / (wl[j] * wl[j])
            o = lv[j] * d
            for a in range(d):
                for b in range(d):
                    H[o + a, o + b] += w2 * lin_a[j, a] * lin_a[j, b]
        for j in range(nq):
            e2 = 1.0 / (eta[j] * eta[j])
            for a in range(d):
                for b in range(d):
                    v = 0.0
                    for t in range(d1):
                        v += Winv[j, a + 1, t] * Winv[j, t, b + 1]
                    v *= e2
                    if va[j] >= 0:
                        H[va[j] * d + a, va[j] * d + b] += v
                    if vb[j] >= 0:
                        H[vb[j] * d + a, vb[j] * d + b] += v
                    if va[j] >= 0 and vb[j] >= 0:
                        H[va[j] * d + a, vb[j] * d + b] += ca[j] * cb[j] * v
                        H[vb[j] * d + a, va[j] * d + b] += ca[j] * cb[j] * v
        tr = 0.0
        for a in range(n):
            tr += H[a, a]
        for a in range(n):
            H[a, a] += 1e-14 * tr + 1e-300
        # factor once: solve with the first right-hand side below
        factored = False
        sigma = 0.0
        alpha = 0.0
        for phase in range(2):
            # complementarity right-hand side rc
            for j in range(nl):
                rcl[j] = -lam_l[j] * lam_l[j]
                if phase == 1:
                    rcl[j] += sigma * mu - corr_l[j]
            for j in range(nq):
                ll = 0.0
                for a in range(d1):
                    ll += lam_q[j, a] * lam_q[j, a]
                rcq[j, 0] = -ll
                for a in range(1, d1):
                    rcq[j, a] = -2.0 * lam_q[j, 0] * lam_q[j, a]
                if phase == 1:
                    rcq[j, 0] += sigma * mu
                    for a in range(d1):
                        rcq[j, a] -= corr_q[j, a]
            # v = lambda \ rc (stored back in rc)
            for j in range(nl):
                rcl[j] /= lam_l[j]
            for j in range(nq):
                det = lam_q[j, 0] * lam_q[j, 0]
                dot = 0.0
                for a in range(1, d1):
                    det -= lam_q[j, a] * lam_q[j, a]
                    dot += lam_q[j, a] * rcq[j, a]
                if det <= 0.0:
                    return UNCERTIFIED, it
                x0 = (lam_q[j, 0] * rcq[j, 0] - dot) / det
                for a in range(1, d1):
                    rcq[j, a] = (rcq[j, a] - x0 * lam_q[j, a]) / lam_q[j, 0]
                rcq[j, 0] = x0
            # u = W^-1 (W^-1 rp + v) per cone; rhs = -rd - G^T u
            for a in range(n):
                rhs[a] = -rd[a]
            for j in range(nl):
                u = (rpl[j] / wl[j] + rcl[j]) / wl[j]
                dzl[j] = u  # the part of dz independent of dx
                if lv[j] >= 0:
                    for a in range(d):
                        rhs[lv[j] * d + a] -= lin_a[j, a] * u
            for j in range(nq):
                for a in range(d1):
                    v = 0.0
                    for b in range(d1):
                        v += Winv[j, a, b] * rpq[j, b]
                    tmp[a] = v / eta[j] + rcq[j, a]
                for a in range(d1):
                    v = 0.0
                    for b in range(d1):
                        v += Winv[j, a, b] * tmp[b]
                    dzq[j, a] = v / eta[j]
                for a in range(d):
                    if va[j] >= 0:
                        rhs[va[j] * d + a] -= ca[j] * dzq[j, a + 1]
                    if vb[j] >= 0:
                        rhs[vb[j] * d + a] -= cb[j] * dzq[j, a + 1]
            if not factored:
                if not _chol_solve(H, n, rhs, dx, Lm, yv):
                    return UNCERTIFIED, it
                factored = True
            else:
                _chol_back(Lm, n, rhs, dx, yv)
            # dz = W^-2 G dx + u;  ds = W v - W^2 dz  (= -rp - G dx)
            for j in range(nl):
                gd = 0.0
                if lv[j] >= 0:
                    for a in range(d):
                        gd += lin_a[j, a] * dx[lv[j] * d + a]
                dzl[j] += gd / (wl[j] * wl[j])
                dsl[j] = -rpl[j] - gd
            for j in range(nq):
                tmp[0] = 0.0
                for a in range(d):
                    v = 0.0
                    if va[j] >= 0:
                        v += ca[j] * dx[va[j] * d + a]
                    if vb[j] >= 0:
                        v += cb[j] * dx[vb[j] * d + a]
                    tmp[a + 1] = v
                for a in range(d1):
                    dsq[j, a] = -rpq[j, a] - tmp[a]
                # W^-2 tmp = (1/eta^2) Wbar^-1 Wbar^-1 tmp
                for a in range(d1):
                    v = 0.0
                    for b in range(d1):
                        v += Winv[j, a, b] * tmp[b]
                    tmp2[a] = v
                for a in range(d1):
                    v = 0.0
                    for b in range(d1):
                        v += Winv[j, a, b] * tmp2[b]
                    dzq[j, a] += v / (eta[j] * eta[j])
            # refinement of the full system: make G^T dz = -rd hold to round-off
            for _ in range(2):
                for a in range(n):
                    res[a] = -rd[a]
                for j in range(nl):
                    if lv[j] >= 0:
                        for a in range(d):
                            res[lv[j] * d + a] -= lin_a[j, a] * dzl[j]
                for j in range(nq):
                    for a in range(d):
                        if va[j] >= 0:
                            res[va[j] * d + a] -= ca[j] * dzq[j, a + 1]
                        if vb[j] >= 0:
                            res[vb[j] * d + a] -= cb[j] * dzq[j, a + 1]
                _chol_back(Lm, n, res, dxa, yv)
                for a in range(n):
                    dx[a] += dxa[a]
                for j in range(nl):
                    gd = 0.0
                    if lv[j] >= 0:
                        for a in range(d):
                            gd += lin_a[j, a] * dxa[lv[j] * d + a]
                    dzl[j] += gd / (wl[j] * wl[j])
                    dsl[j] -= gd
                for j in range(nq):
                    tmp[0] = 0.0
                    for a in range(d):
                        v = 0.0
                        if va[j] >= 0:
                            v += ca[j] * dxa[va[j] * d + a]
                        if vb[j] >= 0:
                            v += cb[j] * dxa[vb[j] * d + a]
                        tmp[a + 1] = v
                    for a in range(d1):
                        dsq[j, a] -= tmp[a]
                    for a in range(d1):
                        v = 0.0
                        for b in range(d1):
                            v += Winv[j, a, b] * tmp[b]
                        tmp2[a] = v
                    for a in range(d1):
                        v = 0.0
                        for b in range(d1):
                            v += Winv[j, a, b] * tmp2[b]
                        dzq[j, a] += v / (eta[j] * eta[j])
            # step length
            t = 1e30
            for j in range(nl):
                if dsl[j] < 0.0:
                    t = min(t, -sl[j] / dsl[j])
                if dzl[j] < 0.0:
                    t = min(t, -zl[j] / dzl[j])
            for j in range(nq):
                t = min(t, _max_step(sq, dsq, j, d1))
                t = min(t, _max_step(zq, dzq, j, d1))
            if phase == 0:
                alpha = min(1.0, t)
                ng = 0.0
                for j in range(nl):
                    ng += (sl[j] + alpha * dsl[j]) * (zl[j] + alpha * dzl[j])
                for j in range(nq):
                    for a in range(d1):
                        ng += (sq[j, a] + alpha * dsq[j, a]) * (zq[j, a] + alpha * dzq[j, a])
                sigma = min(1.0, max(0.0, ng / max(gap, 1e-300))) ** 3
                # Mehrotra's corrector: (W^-1 ds_a) o (W dz_a)
                for j in range(nl):
                    corr_l[j] = (dsl[j] / wl[j]) * (dzl[j] * wl[j])
                for j in range(nq):
                    # W^-1 ds = (1/eta) Wbar^-1 ds ; W dz = eta Wbar dz = eta J Wbar^-1 J dz
                    for a in range(d1):
                        v = 0.0
                        for b in range(d1):
                            v += Winv[j, a, b] * dsq[j, b]
                        tmp[a] = v / eta[j]
                    for a in range(d1):
                        v = 0.0
                        for b in range(d1):
                            sgn = (1.0 if a == 0 else -1.0) * (1.0 if b == 0 else -1.0)
                            v += sgn * Winv[j, a, b] * dzq[j, b]
                        tmp2[a] = v * eta[j]
                    dot = 0.0
                    for a in range(d1):
                        dot += tmp[a] * tmp2[a]
                    corr_q[j, 0] = dot
                    for a in range(1, d1):
                        corr_q[j, a] = tmp[0] * tmp2[a] + tmp2[0] * tmp[a]
            else:
                alpha = min(1.0, 0.99 * t)
        for a in range(n):
            x[a] += alpha * dx[a]
        for j in range(nl):
            sl[j] += alpha * dsl[j]
            zl[j] += alpha * dzl[j]
        for j in range(nq):
            for a in range(d1):
                sq[j, a] += alpha * dsq[j, a]
                zq[j, a] += alpha * dzq[j, a]
        xx = 0.0  # no temporary arrays in the iterations
        for a in range(n):
            xx += x[a] * x[a]
        if not math.isfinite(xx) or math.sqrt(xx) > 1e12 * max(1.0, hn):
            return UNCERTIFIED, it
    return UNCERTIFIED, IPM_MAX_ITER


@_inline
def _residual_s(x, lv, lin_a, lin_o, h0, h1, va, ca, vb, cb, sl, sq, d):
    """``h - G x`` of every cone into ``sl`` (linear rows) and ``sq`` (second-order cones)."""
    for j in range(lv.shape[0]):
        v = lin_o[j]
        if lv[j] >= 0:
            for a in range(d):
                v -= lin_a[j, a] * x[lv[j] * d + a]
        sl[j] = v
    for j in range(h0.shape[0]):
        sq[j, 0] = h0[j]
        for a in range(d):
            v = h1[j, a]
            if va[j] >= 0:
                v -= ca[j] * x[va[j] * d + a]
            if vb[j] >= 0:
                v -= cb[j] * x[vb[j] * d + a]
            sq[j, a + 1] = v


@_inline
def _write_nodes(x, col, P, nodes, d):
    for i in range(col.shape[0]):
        for a in range(d):
            nodes[i, a] = x[col[i] * d + a] if col[i] >= 0 else P[i, a]


# --- the certified active-set solve: the chain's dual with multipliers on binding rows --------
#
# When the chain's optimum violates some linear rows, the rows that bind at the constrained
# optimum are usually those: with multipliers ``lam_r >= 0`` on rows ``a_r . p_{k_r} <= o_r``, the
# link tensions become ``T_i = tau + C_i + sum_{k_r <= i} lam_r a_r`` and the dual is the smooth
# convex function of ``(tau, lam)``
#
# .. math:: \psi = \sum_i l_i |T_i| - \tau^\top (p_n - p_0) - \sum_r \lambda_r (a_r^\top p_n - o_r)
#
# whose gradient is the closure ``sum_i l_i u_i - (p_n - p_0)`` and, per row, ``a_r . (p_n -
# p_{k_r}) - a_r . p_n + o_r`` (with the closure: ``o_r - a_r . p_{k_r}``). Newton's method on it
# for a guessed active set, rows with a negative multiplier dropped and violated rows added, a
# few rounds. An answer is taken only when the KKT conditions hold to the interior-point method's
# own tolerances (IPM_TOL: primal residual, dual residual, gap; the multipliers nonnegative, every
# ball met); anything else runs :func:`chain_socp` as before.

AS_ROUNDS = 8
AS_NEWTON = 40
AS_CERTIFIED, AS_SINGULAR, AS_STALLED, AS_UNCERTIFIED, AS_ROUNDS_OUT = 0, 1, 2, 3, 4


@_inline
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


@_inline
def _as_psi(T, tau, lam, act, lengths, D, target, lin_a, lin_o):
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
    nb = b_node.shape[0]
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
    for j in range(nb):
        hn = max(hn, abs(b_r[j]))
        for a in range(d):
            hn = max(hn, abs(b_c[j, a]))
    scale = max(1.0, hn)
    act = np.zeros(nl, dtype=np.bool_)
    lam = np.zeros(nl)
    worst = 0.0
    radd = -1
    for r in range(nl):  # the most violated row first (a dual active-set method)
        v = -lin_o[r]
        for a in range(d):
            v += lin_a[r, a] * start[lin_node[r], a]
        if v > worst:
            worst = v
            radd = r
    if radd < 0:
        return AS_UNCERTIFIED
    act[radd] = True
    tau = np.empty(d)
    for a in range(d):
        tau[a] = tau0[a]
    T = np.empty((n, d))
    X = np.empty((m, d))
    Q = np.zeros((n + 1, d, d))
    idx = np.empty(nl, dtype=np.int64)
    H = np.zeros((d + nl, d + nl))
    Lm = np.zeros((d + nl, d + nl))
    g = np.empty(d + nl)
    step = np.empty(d + nl)
    yv = np.empty(d + nl)
    tau_t = np.empty(d)
    lam_t = np.empty(nl)
    Tt = np.empty((n, d))
    F0 = np.empty(d)
    tol = 1e-13 * scale
    for _rnd in range(AS_ROUNDS):
        na = 0
        for r in range(nl):
            if act[r]:
                idx[na] = r
                na += 1
        N = d + na
        if _as_tensions(tau, lam, act, Cc, lin_node, lin_a, T) <= 1e-12 * max(cn, 1e-300):
            return AS_SINGULAR
        f = _as_psi(T, tau, lam, act, lengths, D, target, lin_a, lin_o)
        done = False
        best = math.inf
        stalled = 0
        for _it in range(AS_NEWTON):
            # nodes, the closure and the Hessian's prefix sums Q[k] = sum_{i<k} J_i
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
                        Q[i + 1, a, b] = Q[i, a, b] + w * ((1.0 if a == b else 0.0)
                                                           - T[i, a] * T[i, b] / s)
            gn = 0.0
            for a in range(d):
                F0[a] = X[n, a] - target[a]
                g[a] = F0[a]
                gn = max(gn, abs(F0[a]))
            for j in range(na):
                r = idx[j]
                k = lin_node[r]
                v = lin_o[r]
                for a in range(d):
                    v += lin_a[r, a] * (F0[a] - X[k, a])
                g[d + j] = v
                gn = max(gn, abs(v))
            stalled = stalled + 1 if gn > 0.5 * best else 0
            best = min(best, gn)
            if gn <= tol or (stalled >= 3 and gn <= 1e-10 * scale):
                done = True
                break
            if stalled >= 4:
                break  # no minimum for this active set (a link going slack): the IPM decides
            # Hessian: [Q_n, (Q_n - Q_k) a; ., a^T (Q_n - Q_max(k, k')) a']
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
            tr = 0.0
            for a in range(N):
                tr += H[a, a]
            for a in range(N):
                H[a, a] += 1e-14 * tr + 1e-300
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
                sm = _as_tensions(tau_t, lam_t, act, Cc, lin_node, lin_a, Tt)
                if sm > 1e-12 * max(cn, 1e-300):
                    ft = _as_psi(Tt, tau_t, lam_t, act, lengths, D, target, lin_a, lin_o)
                    if ft <= f - 1e-4 * t * slope + 1e-15 * (abs(f) + total * scale):
                        break
                t *= 0.5
                if t < 1e-10:
                    break
            if t < 1e-10:
                break
            for a in range(d):
                tau[a] = tau_t[a]
            for r in range(nl):
                lam[r] = lam_t[r]
            for i in range(n):
                for a in range(d):
                    T[i, a] = Tt[i, a]
            f = ft
        if not done:
            return AS_STALLED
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
        radd = -1
        worst = tol
        for r in range(nl):
            if act[r]:
                continue
            v = -lin_o[r]
            for a in range(d):
                v += lin_a[r, a] * X[lin_node[r], a]
            if v > worst:
                worst = v
                radd = r
        if radd >= 0:
            act[radd] = True
            lam[radd] = 0.0
            continue
        # certificate, with the interior-point method's measures: primal residual (closure,
        # active rows, violations), dual residual (each free node's balance), gap
        for a in range(d):
            X[n, a] = target[a]
        pres = 0.0
        for a in range(d):
            pres += F0[a] * F0[a]
        gap = 0.0
        for r in range(nl):
            v = -lin_o[r]
            for a in range(d):
                v += lin_a[r, a] * X[lin_node[r], a]
            if act[r]:
                pres += v * v
                gap -= lam[r] * v
            elif v > 0.0:
                pres += v * v
        for j in range(nb):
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
                for r in range(nl):
                    if act[r] and lin_node[r] == k:
                        v += lam[r] * lin_a[r, a]
                v += field[k, a]
                rr += v * v
                pobj += field[k, a] * X[k, a]
        dres = math.sqrt(rr) / max(1.0, cn, math.sqrt(gz))
        if not (pres <= IPM_TOL and dres <= IPM_TOL
                and abs(gap) <= IPM_TOL * max(1.0, abs(pobj))):
            return AS_UNCERTIFIED
        for i in range(m):
            for a in range(d):
                nodes[i, a] = X[i, a]
        return AS_CERTIFIED
    return AS_ROUNDS_OUT


_NO_ROWS = (np.zeros(0, dtype=np.int64), None, np.zeros(0))


def solve_constrained_chain(field, held: dict, lengths, lin=None, balls=None, guess=None
                            ) -> NodeSolution | None:
    """The node problem of a chain with ``held`` nodes (index -> point: the base, an equality
    target, held intermediate nodes), linear rows ``lin = (node, normal, offset)`` (``normal .
    p_node <= offset``) and balls ``balls = (node, centre, radius)`` on free nodes, by
    :func:`chain_socp`; None when the interior-point solve is not certified (the convex solver
    decides). ``guess``: a starting point for the nodes (the straight line otherwise)."""
    t0 = time.perf_counter()
    field = np.ascontiguousarray(field, dtype=float)
    lengths = np.ascontiguousarray(lengths, dtype=float)
    m, d = field.shape
    col = np.full(m, -1, dtype=np.int64)
    P = np.zeros((m, d))
    j = 0
    for i in range(m):
        if i in held:
            P[i] = held[i]
        else:
            col[i] = j
            j += 1
    if guess is None:
        keys = sorted(held)
        guess = np.empty((m, d))
        for a, b in zip(keys[:-1], keys[1:], strict=True):
            t = np.linspace(0.0, 1.0, b - a + 1)[:, None]
            guess[a:b + 1] = P[a] + t * (P[b] - P[a])
        guess[: keys[0]] = P[keys[0]]
        guess[keys[-1]:] = P[keys[-1]]
    lin_node, lin_a, lin_o = lin if lin is not None else _NO_ROWS
    if lin_a is None:
        lin_a = np.zeros((0, d))
    b_node, b_c, b_r = balls if balls is not None else (np.zeros(0, dtype=np.int64),
                                                        np.zeros((0, d)), np.zeros(0))
    nodes = np.empty((m, d))
    code, _ = chain_socp(field, col, P, lengths, np.ascontiguousarray(lin_node, dtype=np.int64),
                         np.ascontiguousarray(lin_a, dtype=float),
                         np.ascontiguousarray(lin_o, dtype=float),
                         np.ascontiguousarray(b_node, dtype=np.int64),
                         np.ascontiguousarray(b_c, dtype=float),
                         np.ascontiguousarray(b_r, dtype=float),
                         np.ascontiguousarray(guess, dtype=float), nodes)
    if code != TAUT:
        return None
    slack = np.empty(len(lengths))
    objective = slack_and_objective(field, nodes, lengths, slack)
    return NodeSolution("optimal", nodes, slack, 0.0, objective, time.perf_counter() - t0,
                        IPM_BACKEND)



DECLINED = 3  # a constraint slot violated by construction: the convex solver reports it
INACTIVE_BALL = 1e6  # catenary_pin.nodes.constraints.INACTIVE_RADIUS


_E_I = np.zeros(0, dtype=np.int64)
_E_A = np.zeros((0, 1))
_E_O = np.zeros(0)


@_jit
def stage_rows(held, P, lengths, hs_n, hs_o, T, origin, lc, lr, ln, lo, d):
    """The rows of :func:`constrained_stage` in problem coordinates (dimension ``d``): returns
    ``(ok, cum, lin_node, lin_a, lin_o, b_node, b_c, b_r)``, ``cum`` the lengths' prefix sums;
    ``ok`` False when a slot is violated by construction (DECLINED)."""
    m = held.shape[0]
    cum = np.zeros(m)
    for i in range(1, m):
        cum[i] = cum[i - 1] + lengths[i - 1]
    total = cum[m - 1]
    tol = 1e-9 * max(1.0, total)
    nv = 0
    for i in range(m):
        if not held[i]:
            nv += 1
    k = hs_o.shape[0]
    ha = np.zeros((k, d))
    ho = np.empty(k)
    hz = np.zeros(k, dtype=np.bool_)  # rows with a normal in the problem's coordinates
    for r in range(k):
        v = hs_o[r]
        for b in range(3):
            v -= hs_n[r, b] * origin[b]
        ho[r] = v
        nz = False
        for a in range(d):
            c = 0.0
            for b in range(3):
                c += hs_n[r, b] * T[b, a]
            ha[r, a] = c
            nz = nz or c != 0.0
        if not nz and v < 0.0:
            return False, cum, _E_I, _E_A, _E_O, _E_I, _E_A, _E_O
        hz[r] = nz
    nloc = lc.shape[0]
    w = lc.shape[1]
    lin_node = np.empty(k * nv + 2 * nv, dtype=np.int64)
    lin_a = np.empty((k * nv + 2 * nv, d))
    lin_o = np.empty(k * nv + 2 * nv)
    b_node = np.empty(nv, dtype=np.int64)
    b_c = np.empty((nv, d))
    b_r = np.empty(nv)
    cnt = 0
    nb = 0
    ta = np.empty(d)
    for i in range(m):
        if held[i]:
            continue
        for r in range(k):
            if hz[r] and _keep_row(ha, r, ho[r], i, d, P, cum, total, m, tol):
                lin_node[cnt] = i
                for a in range(d):
                    lin_a[cnt, a] = ha[r, a]
                lin_o[cnt] = ho[r]
                cnt += 1
        if nloc == 0:
            continue
        for sl in range(2):
            nz = False
            to = lo[i, sl]
            for b in range(w):
                to -= ln[i, sl, b] * origin[b]
            for a in range(d):
                c = 0.0
                for b in range(w):
                    c += ln[i, sl, b] * T[b, a]
                ta[a] = c
            for b in range(w):
                nz = nz or ln[i, sl, b] != 0.0
            if not nz:
                if lo[i, sl] < 0.0:
                    return False, cum, _E_I, _E_A, _E_O, _E_I, _E_A, _E_O
                continue
            lin_node[cnt] = i
            for a in range(d):
                lin_a[cnt, a] = ta[a]
            lin_o[cnt] = to
            cnt += 1
        if lr[i] < INACTIVE_BALL:
            b_node[nb] = i
            for a in range(d):
                c = 0.0
                for b in range(w):
                    c += (lc[i, b] - origin[b]) * T[b, a]
                if w < 3:
                    for b in range(w, 3):
                        c -= origin[b] * T[b, a]
                b_c[nb, a] = c
            b_r[nb] = lr[i]
            nb += 1
    return (True, cum, lin_node[:cnt], lin_a[:cnt], lin_o[:cnt], b_node[:nb], b_c[:nb],
            b_r[:nb])


@_jit
def constrained_stage(field, held, P, lengths, hs_n, hs_o, T, origin, lc, lr, ln, lo,
                      try_chain, nodes, slack):
    """One solve of the admissibility loop with workspace and local constraints, in one call:
    the constraints as rows in problem coordinates, the chain's dual first (``try_chain``: only
    the base and the target held) when its optimum meets them, else :func:`chain_socp`.

    ``held`` (m,) marks the held nodes (points in ``P``); ``hs_n`` (k, 3), ``hs_o``: world
    half-spaces ``n . x <= o`` on every free node; ``T`` (3, d), ``origin`` (3,): world ->
    problem coordinates ``(x - origin) @ T`` (the identity for a 3-D problem); ``lc`` (m, w)
    centres, ``lr`` radii, ``ln`` (m, 2, w) plane normals, ``lo`` (m, 2) offsets: the local
    constraints in world coordinates of dimension ``w`` (2-D ones read as z = 0; zero rows:
    none), as :meth:`~catenary_pin.ik.context.SolveContext.set_constraints` installs them. A
    linear row that no point within reach of its node can violate is left out (the feasible set
    is the same). Writes the nodes and the link slack; returns TAUT (solved: optimal, whatever
    its slack), UNCERTIFIED or DECLINED."""
    m, d = field.shape
    ok, cum, lin_node, lin_a, lin_o, b_node, b_c, b_r = stage_rows(
        held, P, lengths, hs_n, hs_o, T, origin, lc, lr, ln, lo, d)
    if not ok:
        return DECLINED
    col = np.full(m, -1, dtype=np.int64)
    nv = 0
    for i in range(m):
        if not held[i]:
            col[i] = nv
            nv += 1
    cnt = lin_node.shape[0]
    nb = b_node.shape[0]
    guess = np.empty((m, d))
    if try_chain:
        tau = np.empty(d)
        code, _, _, _ = equilibrium_tau(field, P[0], P[m - 1], lengths, nodes, tau)
        if code != UNCERTIFIED:
            worst = -math.inf
            for r in range(cnt):
                v = -lin_o[r]
                for a in range(d):
                    v += lin_a[r, a] * nodes[lin_node[r], a]
                worst = max(worst, v)
            for r in range(nb):
                s2 = 0.0
                for a in range(d):
                    s2 += (nodes[b_node[r], a] - b_c[r, a]) ** 2
                worst = max(worst, math.sqrt(s2) - b_r[r])
            if worst <= 0.0:
                slack_and_objective(field, nodes, lengths, slack)
                return TAUT
            guess[:, :] = nodes
            if code == TAUT and active_set_chain(field, P, lengths, lin_node, lin_a, lin_o,
                                                 b_node, b_c, b_r, tau, guess,
                                                 nodes) == AS_CERTIFIED:
                slack_and_objective(field, nodes, lengths, slack)
                return TAUT
        else:
            try_chain = False
    if not try_chain:  # the straight lines between held nodes
        last = 0
        for i in range(1, m):
            if held[i]:
                for j in range(last, i + 1):
                    t = (cum[j] - cum[last]) / max(cum[i] - cum[last], 1e-300)
                    for a in range(d):
                        guess[j, a] = P[last, a] + t * (P[i, a] - P[last, a])
                last = i
    code, _ = chain_socp(field, col, P, lengths, lin_node, lin_a, lin_o, b_node, b_c, b_r,
                         guess, nodes)
    if code != TAUT:
        return UNCERTIFIED
    slack_and_objective(field, nodes, lengths, slack)
    return TAUT


@_inline
def _keep_row(ha, r, o, i, d, P, cum, total, m, tol):
    """True when row ``ha[r] . p_i <= o`` can bind within the reach of node ``i`` from both
    ends of the chain."""
    na = 0.0
    ab = 0.0
    at = 0.0
    for a in range(d):
        na += ha[r, a] * ha[r, a]
        ab += ha[r, a] * P[0, a]
        at += ha[r, a] * P[m - 1, a]
    na = math.sqrt(na)
    reach = min(ab + na * cum[i], at + na * (total - cum[i]))
    return reach > o - tol


@_jit
def nearest_angles(angles, ref, lo, hi, revolute, slack):
    """:func:`catenary_pin.decode.angles.nearest_equivalent` (revolute joints shifted by 2 pi:
    inside the limits if possible, nearest to ``ref``) followed by
    :meth:`~catenary_pin.ik.context.SolveContext.finish`'s snap of a prismatic joint that a
    track bound left a rounding error (under ``slack``) outside its limit."""
    two_pi = 2.0 * math.pi
    out = np.empty_like(angles)
    for i in range(angles.shape[0]):
        a = angles[i]
        if not revolute[i]:
            if hi[i] < a < hi[i] + slack:
                a = hi[i]
            elif lo[i] - slack < a < lo[i]:
                a = lo[i]
            out[i] = a
            continue
        x = (ref[i] - a) / two_pi
        k0 = math.floor(x)
        f = x - k0
        if f > 0.5 or (f == 0.5 and k0 % 2 != 0):
            k0 += 1.0  # numpy's round: half to even
        best, key = a, math.inf
        for sh in (-1.0, 0.0, 1.0):
            c = a + (k0 + sh) * two_pi
            kk = (0.0 if lo[i] - 1e-9 <= c <= hi[i] + 1e-9 else 1e9) + abs(c - ref[i])
            if kk < key:
                best, key = c, kk
        out[i] = best
    return out



# --- the cart: a chain whose base slides on a track -------------------------------------------
#
# The track stage's problem: node 0 at ``b + s v`` (``lo <= s <= hi``), the cost
# ``sum_k c_k . p_k + gamma |s|`` (``c_0`` on the cart node too), the target held. With ``V(s)``
# the fixed-base optimum at ``b + s v``, ``V'(s) = v . (c_0 - tau(s))`` (the envelope theorem:
# the first link pulls the cart with ``tau``), and the problem is the 1-D convex minimisation of
# ``V(s) + gamma |s|``. From ``s = clip(0, lo, hi)`` (the kink of ``|s|``) its one-sided slopes
# say where the optimum is: there (certified by the slopes), at a bound (likewise), or inside
# a segment where ``|s|`` is linear. There ``v . tau = v . c_0 + gamma sign(s)``, and the dual
# is the chain's ``Phi`` minimised on that plane of tensions, a smooth function of the 2 (or 1)
# coordinates ``y`` of ``tau`` across ``v`` (``|tau + C_i|^2 = |y + g_i|^2 + e_i^2``, ``e_i``
# the fixed component along ``v``): Newton's method. Its optimum has every link taut and puts
# the cart at ``s = v . (D - sum_i l_i u_i)``; certified when ``s`` falls inside the segment.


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


@_inline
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


_WARM: set = set()


def warm_kernels(track: bool = False) -> None:
    """Load (or compile) the kernels of the compiled constrained paths once per process, with a
    small problem, so that a solver's first solve does not pay for it (called when a planar or
    cart strategy is built)."""
    key = "track" if track else "planar"
    if key in _WARM:
        return
    _WARM.add(key)
    L = np.ones(3)
    field = np.tile([0.0, 1.0], (4, 1))
    held = np.array([True, False, False, True])
    P = np.zeros((4, 2))
    P[3] = (1.5, 0.0)
    T = np.eye(3)[:, :2].copy()
    hs_n = np.array([[0.0, 1.0, 0.0]])
    hs_o = np.array([-0.1])  # binds: the interior-point solve runs
    for w in (2, 3):
        constrained_stage(field, held, P, L, hs_n, hs_o, T, np.zeros(3), np.zeros((0, w)),
                          np.zeros(0), np.zeros((0, 2, w)), np.zeros((0, 2)), True,
                          np.empty((4, 2)), np.empty(3))
    nearest_angles(np.zeros(2), np.zeros(2), -np.ones(2), np.ones(2),
                   np.array([True, False]), 1e-7)
    planar_arm_angles(P, np.zeros(3), np.ones(3))
    if track:
        v = np.array([1.0, 0.0, 0.0])
        N = np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]])
        track_equilibrium(np.tile([0.0, 0.0, -1.0], (4, 1)), np.zeros(3), v, N,
                          np.array([1.0, 0.5, 1.0]), L, 0.1, -1.0, 1.0, np.empty((4, 3)))



@_jit
def planar_arm_angles(nodes, phi0, signs):
    """:func:`catenary_pin.decode.planar.planar_angles` compiled: the relative joint angles of a
    planar chain from its node coordinates (m, 2), wrapped into ``[-pi, pi)``."""
    n = nodes.shape[0] - 1
    two_pi = 2.0 * math.pi
    out = np.empty(n)
    prev = 0.0
    for i in range(n):
        phi = math.atan2(nodes[i + 1, 1] - nodes[i, 1], nodes[i + 1, 0] - nodes[i, 0]) - phi0[i]
        out[i] = ((phi - prev) * signs[i] + math.pi) % two_pi - math.pi
        prev = phi
    return out
