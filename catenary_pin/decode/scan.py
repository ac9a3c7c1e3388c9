"""The elbow-circle scan, compiled: when no branch at the field's elbow is in the limits, the
elbow turns about S-W, nearest turns first (5 degree steps, then 1 degree), as the scalar search
(:meth:`catenary_pin.ik.srs_search.SRSSearch._search`) does.

Turning the elbow by :math:`\\psi` turns the shoulder rotation,
:math:`R_{123}(\\psi) = \\mathrm{rot}(z, \\psi) R_{123}(0)`, so the values the middle joints 2 and
6 solve for are sinusoids in :math:`\\psi`; a turn whose values lie outside the images of those
joints' limits cannot give a branch (:func:`_turn_filter`, a necessary condition in closed form),
and is skipped without decoding. The same test over the whole circle at once
(:func:`any_turn_may_fit`: the turns that pass it form at most two arcs per joint) ends the scan
before its first turn when no turn can pass, which is the common case of a pose out of the
limits.
"""

from __future__ import annotations

import math

from catenary_pin.decode.branches import _best_branch, _joint4
from catenary_pin.decode.compiled import FOUND, LIMITS, SINGULAR, jit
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
    _scale,
    _sub,
    _t,
    _v,
)


@jit
def _decode(E, W, Rt, tip, full, d, z, G, L, n_steps, out):
    """Branches at elbow ``E``; when none is in the limits, the elbow turned about the unit S-W
    axis ``z``, nearest turns first: 5 degree steps, then (``n_steps`` 2) 1 degree steps."""
    ok, j4a, j4b = _joint4(d, G, L)
    if not ok:
        return SINGULAR, 0.0
    cost = _best_branch(E, W, Rt, tip, full, j4a, j4b, G, L, True, out)
    if cost < 0.0:
        return SINGULAR, 0.0
    if cost < math.inf:
        return FOUND, 0.0
    S = _v(G[0])
    Ez = _sub(E, S)
    fa = _turn_filter(E, W, Rt, tip, full, z, j4a, G, L)
    fb = _turn_filter(E, W, Rt, tip, full, z, j4b, G, L)
    if not (any_turn_may_fit(fa, 0.0) or any_turn_may_fit(fb, 0.0)):
        return LIMITS, 0.0  # no turn passes the filter (joint 4 out of its limits, say)
    for m in range(n_steps):
        step = math.radians(5.0 if m == 0 else 1.0)
        k = int(round(math.pi / step))
        for i in range(1, k + 1):
            for sgn in (1.0, -1.0):
                psi = sgn * i * step
                c, sn = math.cos(psi), math.sin(psi)
                if not (_turn_may_fit(fa, c, sn) or _turn_may_fit(fb, c, sn)):
                    continue
                Er = _add(S, _mv(_rodrigues(z, psi), Ez))
                if _best_branch(Er, W, Rt, tip, full, j4a, j4b, G, L, False, out) < math.inf:
                    return FOUND, psi
    return LIMITS, 0.0


@jit
def _image(A, B, lo, hi):
    r"""``[min, max]`` of :math:`A \cos b + B \sin b` over ``b`` in ``[lo, hi]`` (the whole
    circle when the range spans it)."""
    rho = math.sqrt(A * A + B * B)
    two_pi = 2.0 * math.pi
    if not (hi - lo < two_pi - 1e-9):  # a full turn, or an infinite limit
        return -rho, rho
    phi = math.atan2(B, A)
    ga, gb = rho * math.cos(lo - phi), rho * math.cos(hi - phi)
    top = phi + two_pi * math.ceil((lo - phi) / two_pi)  # the maximum's first angle from lo
    bottom = phi + math.pi + two_pi * math.ceil((lo - phi - math.pi) / two_pi)
    return (-rho if bottom <= hi else min(ga, gb)), (rho if top <= hi else max(ga, gb))


@jit
def _sinusoid_about(z, u, v):
    r""":math:`u \cdot \mathrm{rot}(z, \psi)\, v = k_0 + k_1 \cos\psi + k_2 \sin\psi` as
    ``(k0, k1, k2)`` (``z`` a unit axis)."""
    k0 = _dot(u, z) * _dot(z, v)
    return k0, _dot(u, v) - k0, _dot(u, _cross(z, v))


@jit
def _turn_filter(E, W, Rt, tip, full, z, j4, G, L):
    r"""A necessary condition, in closed form, for a turn ``psi`` of the elbow about S-W to give
    a branch inside the limits with joint 4 at ``j4``: :func:`_turn_terms`, rejecting every turn
    (state 0) when joint 4 is out of its limits."""
    if not j4[1]:
        none = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0)
        return 0, none, none
    return _turn_terms(E, W, Rt, tip, full, z, j4, G, L)


@jit
def _turn_terms(E, W, Rt, tip, full, z, j4, G, L):
    r"""A necessary condition, in closed form, for a turn ``psi`` of the elbow about S-W to give
    a branch inside the limits with joint 4 at ``j4``: the middle joints 2 (and 6, a full pose)
    must reach their values (joint 6: the attitude's, or pointing the last link at ``tip``
    with joint 7 at its reference, as :func:`_wrist_for_tip` does). Turning the elbow turns
    the shoulder rotation,
    :math:`R_{123}(\psi) = \mathrm{rot}(z, \psi) R_{123}(0)` (S-W is the axis), so the value
    that :func:`_middle` solves for, :math:`w_1 \cdot R_{123} w_3`, is a sinusoid in ``psi``; it
    must lie in the image of joint 2's limits (:func:`_image`). Likewise joint 6 with
    :math:`R_{567}(\psi) = R_4^\top R_{123}(0)^\top \mathrm{rot}(z, -\psi)\, R_t R_{ee0}^\top`.
    Joint 4's own limits are not tested here (:func:`_turn_filter` does).
    Returns ``(state, joint-2 terms, joint-6 terms)``: state 0 rejects every turn (no arm
    frame), 1 tests the terms, 2 accepts every turn (a degenerate case: :func:`_best_branch`
    decides). The terms are ``(k0, k1, k2, lo, hi, margin, rho)``: the value
    :math:`k_0 + k_1 \\cos\\psi + k_2 \\sin\\psi` must lie in ``[lo, hi]``, the image of the
    joint's limits, to ``margin``; ``rho`` is the amplitude of the joint's own sinusoid
    :math:`A \\cos b + B \\sin b`, so that a value ``delta`` outside the image is at least
    ``delta / rho`` radians out of the limits (:func:`turn_bound`)."""
    none = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0)
    x4, inside, R4, ok, F0t = j4
    if not ok:
        return 0, none, none
    S = _v(G[0])
    okf, F1 = _frame(_sub(E, S), _sub(W, S))
    if not okf:
        return 2, none, none
    w1, w2, w3 = _v(G[3]), _v(G[4]), _v(G[5])
    R123 = _mm(F1, F0t)
    p = _dot(w3, w2)
    A, B = _dot(w1, _sub(w3, _scale(p, w2))), _dot(w1, _cross(w2, w3))
    if A * A + B * B < 1e-20:
        return 2, none, none
    lo, hi = _image(A, B, L[0, 1], L[1, 1])
    k0, k1, k2 = _sinusoid_about(z, w1, _mv(R123, w3))
    m = 1e-6 * (abs(lo) + abs(hi) + abs(k0) + abs(k1) + abs(k2)) + 1e-12
    t2 = (k0 - p * _dot(w1, w2), k1, k2, lo, hi, m, math.sqrt(A * A + B * B))
    w5, w6, w7 = _v(G[7]), _v(G[8]), _v(G[9])
    if full:  # _middle(R567, w5, w6, w7): w5 . R567 w7 with R567 = R14^T Rt Ree0^T
        Ree0 = (G[12, 0], G[12, 1], G[12, 2], G[13, 0], G[13, 1], G[13, 2],
                G[14, 0], G[14, 1], G[14, 2])
        t0, v = w7, _mv(_mm(Rt, _t(Ree0)), w7)
    else:  # _wrist_for_tip: w5 . R14^T (tip - W), joint 7 at its reference
        t0, v = _mv(_rodrigues(w7, L[2, 6]), _v(G[17])), _sub(tip, W)
    p6 = _dot(t0, w6)
    A6, B6 = _dot(w5, _sub(t0, _scale(p6, w6))), _dot(w5, _cross(w6, t0))
    if A6 * A6 + B6 * B6 < 1e-20:
        return 2, none, none
    lo6, hi6 = _image(A6, B6, L[0, 5], L[1, 5])
    # w5 . R4^T R123^T rot(z, -psi) v  =  u . rot(z, -psi) v with u = R123 R4 w5
    u = _mv(R123, _mv(R4, w5))
    j0, j1, j2 = _sinusoid_about(z, u, v)
    m6 = 1e-6 * (abs(lo6) + abs(hi6) + abs(j0) + abs(j1) + abs(j2)) + 1e-12
    return 1, t2, (j0 - p6 * _dot(w5, w6), j1, -j2, lo6, hi6, m6,
                   math.sqrt(A6 * A6 + B6 * B6))


@jit
def _turn_may_fit(f, c, s):
    """Whether the turn with cosine ``c`` and sine ``s`` passes :func:`_turn_filter`'s test."""
    state, t2, t6 = f
    if state != 1:
        return state == 2
    v2 = t2[0] + t2[1] * c + t2[2] * s
    v6 = t6[0] + t6[1] * c + t6[2] * s
    return t2[3] - t2[5] <= v2 <= t2[4] + t2[5] and t6[3] - t6[5] <= v6 <= t6[4] + t6[5]


ARC_SLACK = 1e-6  # rad: each arc of :func:`_arcs` widened by this on both sides


@jit
def _arcs(t, A):
    r"""The turns :math:`\psi` whose value :math:`k_0 + k_1 \cos\psi + k_2 \sin\psi` (one
    joint's terms ``t`` of :func:`_turn_terms`) lies in ``[lo - m - A rho, hi + m + A rho]``,
    the turns where :func:`turn_bound`'s term of that joint is at most ``A`` (``A = 0``: where
    :func:`_turn_may_fit` accepts it). With :math:`a = \sqrt{k_1^2 + k_2^2}` and
    :math:`\phi = \mathrm{atan2}(k_2, k_1)` the value is :math:`k_0 + a \cos(\psi - \phi)`,
    so the set is :math:`\psi - \phi \in \pm[\arccos \beta, \arccos \alpha]`, two arcs.
    Returns ``(n, s1, l1, s2, l2)``: ``n`` 0 (no turn), 1 (every turn) or 2 (the arcs from
    ``s`` of length ``l``). The interval is widened by ``1e-9`` of the terms' size and each
    arc by :data:`ARC_SLACK`, far beyond the rounding of the per-turn test, so that a turn
    that test accepts always lies in an arc."""
    k0, k1, k2, lo, hi, m, rho = t
    amp = math.sqrt(k1 * k1 + k2 * k2)
    slack = m + A * rho + 1e-9 * (abs(k0) + amp + abs(lo) + abs(hi)) + 1e-12
    a, b = lo - slack - k0, hi + slack - k0  # amp cos(psi - phi) must lie in [a, b]
    if not math.isfinite(a + b + amp):
        return 1, 0.0, 0.0, 0.0, 0.0
    if a <= -amp and b >= amp:
        return 1, 0.0, 0.0, 0.0, 0.0
    if a > amp or b < -amp:
        return 0, 0.0, 0.0, 0.0, 0.0
    phi = math.atan2(k2, k1)
    far, near = math.acos(max(a / amp, -1.0)), math.acos(min(b / amp, 1.0))  # near <= far
    length = far - near + 2.0 * ARC_SLACK
    return 2, phi + near - ARC_SLACK, length, phi - far - ARC_SLACK, length


@jit
def _arcs_meet(s1, l1, s2, l2):
    """Whether the arcs ``[s1, s1 + l1]`` and ``[s2, s2 + l2]`` of the circle meet."""
    two_pi = 2.0 * math.pi
    d = s2 - s1
    d -= two_pi * math.floor(d / two_pi)  # s2's place on arc 1's turn, in [0, 2 pi)
    return d <= l1 or d + l2 >= two_pi


@jit
def any_turn_may_fit(f, A):
    """Whether some turn of the elbow may bring both middle joints (2 and 6) within ``A`` of
    the images of their limits (:func:`_turn_terms`' ``f``; ``A = 0``: whether some turn passes
    :func:`_turn_may_fit`). False is a certificate: each joint's turns are at most two arcs
    (:func:`_arcs`), and the two joints' arcs do not meet."""
    state, t2, t6 = f
    if state != 1:
        return state == 2
    a = _arcs(t2, A)
    b = _arcs(t6, A)
    if a[0] == 0 or b[0] == 0:
        return False
    if a[0] == 1 or b[0] == 1:
        return True
    return (_arcs_meet(a[1], a[2], b[1], b[2]) or _arcs_meet(a[1], a[2], b[3], b[4])
            or _arcs_meet(a[3], a[4], b[1], b[2]) or _arcs_meet(a[3], a[4], b[3], b[4]))


@jit
def turn_bound(f, c, s):
    """A lower bound of the largest limit violation (radians) of joints 2 and 6 at the turn with
    cosine ``c`` and sine ``s`` (:func:`_turn_terms`' ``f``): a value ``delta`` outside the image
    of a joint's limits needs the angle ``delta / rho`` at least beyond them, since the joint's
    sinusoid moves by at most ``rho`` per radian. 0 when nothing is known; inf with no frame."""
    state, t2, t6 = f
    if state != 1:
        return 0.0 if state == 2 else math.inf
    v2 = t2[0] + t2[1] * c + t2[2] * s
    v6 = t6[0] + t6[1] * c + t6[2] * s
    b2 = max(t2[3] - t2[5] - v2, v2 - t2[4] - t2[5], 0.0) / t2[6]
    b6 = max(t6[3] - t6[5] - v6, v6 - t6[4] - t6[5], 0.0) / t6[6]
    return max(b2, b6)


@jit
def decode_nodes(E, W, tip, R, full, G, L, n_steps, out):
    """Joint angles (``out[:7]``) of node points from a node solve: the elbow ``E`` projected on
    its circle, the wrist ``W``, and the attitude ``R`` (``full``) or the ``tip`` point (joint 7
    held at the reference). ``n_steps``: 0 keeps the elbow where it is, 1 scans the circle in 5
    degree steps, 2 then in 1 degree steps. Returns ``(code, psi)`` as :func:`solve_pose`."""
    S, a0, b0 = _v(G[0]), _v(G[1]), _v(G[2])
    Wv, Ev = _v(W), _v(E)
    r1, r2 = _norm(a0), _norm(b0)
    z = _sub(Wv, S)
    d = _norm(z)
    if not (d >= 1e-12 and math.isfinite(d)):
        return SINGULAR, 0.0
    z = _scale(1.0 / d, z)
    if abs(r1 - r2) - 1e-12 * (r1 + r2) <= d <= (r1 + r2) * (1.0 + 1e-12):
        # Exactly on the circle, so that every turn decodes exactly.
        h = (r1 * r1 - r2 * r2 + d * d) / (2.0 * d)
        rho = math.sqrt(max(r1 * r1 - h * h, 0.0))
        e = _sub(Ev, S)
        radial = _sub(e, _scale(_dot(e, z), z))
        nr = _norm(radial)
        if nr >= 1e-12:
            Ev = _add(_add(S, _scale(h, z)), _scale(rho / nr, radial))
    return _decode(Ev, Wv, _m(R), _v(tip), full, d, z, G, L, n_steps, out)

