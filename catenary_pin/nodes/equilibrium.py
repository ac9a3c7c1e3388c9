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

Related kernels, one concept per module: the chain with workspace and obstacle rows
(:mod:`catenary_pin.nodes.chain_active`, :mod:`catenary_pin.nodes.chain_stage`), the base
sliding on a track (:mod:`catenary_pin.nodes.chain_track`) and the planar chain's angles
(:mod:`catenary_pin.nodes.chain_angles`). They call this module's kernels from compiled code;
:mod:`catenary_pin._numba_cache` stamps their cache entries with this file's hash too.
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


@_jit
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


@_jit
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
