"""One solve of the planar and cart chains' admissibility loop with workspace and obstacle rows.

:func:`constrained_stage` turns the workspace half-spaces and the local obstacle constraints
(balls and separating planes, Section 3.2) into rows in the problem's coordinates
(:func:`stage_rows`) and settles the node problem without a convex solver when it can: the free
chain's optimum (:mod:`catenary_pin.nodes.equilibrium`) when it meets every row, else the
certified active-set dual (:mod:`catenary_pin.nodes.chain_active`). Everything else -- held
intermediate nodes, a binding ball, a certificate that fails -- returns UNCERTIFIED, and the
caller's admissibility loop runs Clarabel, which certifies its own answer.

A hand-written interior-point solver used to take those cases; on the measured cases (the planar
obstacle tracker, the cart, ``scripts/admissibility.py``) it saved about 13 ms over a 120-step
planar run against the active set and Clarabel, for about 130 s of compilation on a 2-core
machine: it was dropped (issue 27).
"""

from __future__ import annotations

import math

import numpy as np

from catenary_pin._numba_cache import jit as _cached_jit
from catenary_pin.nodes.chain_active import AS_CERTIFIED, active_set_chain
from catenary_pin.nodes.equilibrium import (
    TAUT,
    UNCERTIFIED,
    equilibrium_tau,
    slack_and_objective,
)

_jit = _cached_jit(nogil=True)

STAGE_BACKEND = "chain_dual"  # the backend name of a solution settled here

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
    the constraints as rows in problem coordinates, then (``try_chain``: only the base and the
    target held) the free chain's dual (:func:`~catenary_pin.nodes.equilibrium.equilibrium_tau`)
    when its optimum meets them, else the certified active-set dual
    (:func:`~catenary_pin.nodes.chain_active.active_set_chain`).

    ``held`` (m,) marks the held nodes (points in ``P``); ``hs_n`` (k, 3), ``hs_o``: world
    half-spaces ``n . x <= o`` on every free node; ``T`` (3, d), ``origin`` (3,): world ->
    problem coordinates ``(x - origin) @ T`` (the identity for a 3-D problem); ``lc`` (m, w)
    centres, ``lr`` radii, ``ln`` (m, 2, w) plane normals, ``lo`` (m, 2) offsets: the local
    constraints in world coordinates of dimension ``w`` (2-D ones read as z = 0; zero rows:
    none), as :meth:`~catenary_pin.ik.context.SolveContext.set_constraints` installs them. A
    linear row that no point within reach of its node can violate is left out (the feasible set
    is the same). Writes the nodes and the link slack; returns TAUT (solved: optimal, whatever
    its slack), UNCERTIFIED (held intermediate nodes, or nothing certified: Clarabel decides) or
    DECLINED."""
    m, d = field.shape
    ok, cum, lin_node, lin_a, lin_o, b_node, b_c, b_r = stage_rows(
        held, P, lengths, hs_n, hs_o, T, origin, lc, lr, ln, lo, d)
    if not ok:
        return DECLINED
    if not try_chain:
        return UNCERTIFIED
    tau = np.empty(d)
    code, _, _, _ = equilibrium_tau(field, P[0], P[m - 1], lengths, nodes, tau)
    if code == UNCERTIFIED:
        return UNCERTIFIED
    worst = -math.inf
    for r in range(lin_node.shape[0]):
        v = -lin_o[r]
        for a in range(d):
            v += lin_a[r, a] * nodes[lin_node[r], a]
        worst = max(worst, v)
    for r in range(b_node.shape[0]):
        s2 = 0.0
        for a in range(d):
            s2 += (nodes[b_node[r], a] - b_c[r, a]) ** 2
        worst = max(worst, math.sqrt(s2) - b_r[r])
    if worst <= 0.0:
        slack_and_objective(field, nodes, lengths, slack)
        return TAUT
    if code != TAUT:
        return UNCERTIFIED
    guess = nodes.copy()
    if active_set_chain(field, P, lengths, lin_node, lin_a, lin_o, b_node, b_c, b_r, tau, guess,
                        nodes) != AS_CERTIFIED:
        return UNCERTIFIED
    slack_and_objective(field, nodes, lengths, slack)
    return TAUT


@_jit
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


_WARM: set = set()


def warm_kernels(width: int = 2) -> None:
    """Load (or compile) :func:`constrained_stage` for local constraints of dimension ``width``
    (2: a planar problem's; 3: the cart's) once per process, with a small problem whose row
    binds (the active-set path runs)."""
    if width in _WARM:
        return
    _WARM.add(width)
    L = np.ones(3)
    field = np.tile([0.0, 1.0], (4, 1))
    held = np.array([True, False, False, True])
    P = np.zeros((4, 2))
    P[3] = (1.5, 0.0)
    T = np.eye(3)[:, :2].copy()
    hs_n = np.array([[0.0, 1.0, 0.0]])
    hs_o = np.array([-0.1])
    w = width
    constrained_stage(field, held, P, L, hs_n, hs_o, T, np.zeros(3), np.zeros((0, w)),
                      np.zeros(0), np.zeros((0, 2, w)), np.zeros((0, 2)), True,
                      np.empty((4, 2)), np.empty(3))
