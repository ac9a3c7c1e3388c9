"""The 8 decoding branches of an S-R-S arm at one elbow point, compiled.

Joint 4 from :math:`|W - S|` (two values, :func:`_joint4`), the shoulder rotation from the
triangle S, E, W and the wrist rotation from the attitude, each split into three Davenport angles
(two values): 8 branches; the in-limit branch nearest the reference wins (:func:`_best_branch`).
The field's elbow, the node problem's closed-form optimum, is :func:`_field_elbow`:

.. math:: E = S + h z - \\rho\\, c_\\perp / |c_\\perp|, \\quad z = (W - S)/d,\\;
          h = (r_1^2 - r_2^2 + d^2)/(2d),\\; \\rho = \\sqrt{r_1^2 - h^2}.
"""

from __future__ import annotations

import math

from catenary_pin.decode.compiled import FOUND, SINGULAR, UNREACHABLE, jit
from catenary_pin.decode.euler import (
    _angle_about,
    _in_limits,
    _middle,
    _middle_in_limits,
    _shift,
    _sincos,
    _split_mid,
)
from catenary_pin.decode.vec import (
    _add,
    _cross,
    _dot,
    _frame,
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
def _wrist_for_tip(R14, W, tip, q7, w5, w6, w7, t0, tol2):
    """Joints 5 and 6 pointing the last link at ``tip``, joint 7 held at ``q7``: both
    ``(q5, q6, q7)`` with ``rot(w5, q5) rot(w6, q6) rot(w7, q7) t0 = R14^T (tip - W)``."""
    t0 = _mv(_rodrigues(w7, q7), t0)
    t = _mv(_t(R14), _sub(tip, W))
    p = _dot(t0, w6)
    par = _scale(p, w6)
    ok, b1, b2 = _sincos(_dot(w5, _sub(t0, par)), _dot(w5, _cross(w6, t0)),
                         _dot(w5, t) - _dot(w5, par))
    a1, _, _ = _angle_about(w5, _mv(_rot_cs(w6, b1[1], b1[2]), t0), t, tol2)
    a2, _, _ = _angle_about(w5, _mv(_rot_cs(w6, b2[1], b2[2]), t0), t, tol2)
    ok = ok and not (math.isnan(a1) or math.isnan(a2))
    return ok, (a1, b1[0], q7), (a2, b2[0], q7)


@jit
def _elbow_joint(q4cs, a0, b0, w4, L):
    """One value of joint 4 (``(angle, cos, sin)``): shifted into the limits, whether it is
    inside, its rotation, and whether the neutral arm frame ``F0`` exists, with ``F0^T``."""
    x4 = _shift(q4cs[0], L[2, 3], L[0, 3], L[1, 3])
    inside = L[0, 3] - 1e-9 <= x4 <= L[1, 3] + 1e-9
    R4 = _rot_cs(w4, q4cs[1], q4cs[2])
    ok, F0 = _frame(a0, _add(a0, _mv(R4, b0)))
    return x4, inside, R4, ok, _t(F0)


@jit
def _joint4(d, G, L):
    """Both values of joint 4 for the shoulder-wrist distance ``d`` (:func:`_elbow_joint`), and
    whether they exist. They do not depend on where the elbow is on its circle: computed once
    per target, not once per turn of the scan."""
    a0, b0, w4 = _v(G[1]), _v(G[2]), _v(G[6])
    bpar = _dot(b0, w4)
    ok, q4a, q4b = _sincos(2.0 * (_dot(a0, b0) - bpar * _dot(a0, w4)),
                           2.0 * _dot(a0, _cross(w4, b0)),
                           d * d - _dot(a0, a0) - _dot(b0, b0) - 2.0 * bpar * _dot(a0, w4))
    return ok, _elbow_joint(q4a, a0, b0, w4, L), _elbow_joint(q4b, a0, b0, w4, L)


@jit
def _best_branch(E, W, Rt, tip, full, j4a, j4b, G, L, strict, out):
    """The in-limit branch nearest the reference for elbow ``E`` into ``out[:7]``; its cost, inf
    when none is in the limits. ``j4a``, ``j4b``: joint 4's two values (:func:`_joint4`). A
    branch that does not decode (singular geometry) makes it -1 when ``strict``, else is
    skipped. With ``full`` the wrist meets the attitude ``Rt``, else it points the last link at
    ``tip``."""
    S = _v(G[0])
    w1, w2, w3 = _v(G[3]), _v(G[4]), _v(G[5])
    w5, w6, w7 = _v(G[7]), _v(G[8]), _v(G[9])
    x3, x7 = _v(G[10]), _v(G[11])
    Ree0 = (G[12, 0], G[12, 1], G[12, 2], G[13, 0], G[13, 1], G[13, 2],
            G[14, 0], G[14, 1], G[14, 2])
    ok, F1 = _frame(_sub(E, S), _sub(W, S))
    # Near-singular geometry (S, E, W within 1e-6 rad of a line, a gimbal lock within 1e-6)
    # goes to the general path when ``strict``: its previous-value rules decide there.
    tol2 = 1e-12 if strict else 1e-18
    if ok and strict:
        e = _sub(E, S)
        v = _sub(W, S)
        ok = _norm(_cross(e, v)) > 1e-6 * _norm(e) * _norm(v)
    if not ok:
        return -1.0 if strict else math.inf
    best = math.inf
    for i4 in range(2):
        x4, inside, R4, ok, F0t = j4a if i4 == 0 else j4b
        if not inside:
            continue  # joint 4 out of its limits: no branch of this elbow sign can do
        if not ok:
            if strict:
                return -1.0
            continue
        R123 = _mm(F1, F0t)
        R14 = _mm(R123, R4)
        # Most branches that fail, fail on a middle joint (2 or 6; the iiwa's are limited to
        # +-120 degrees), and in the elbow-circle scan nearly all turns do: those two values come
        # first, as _split computes them, and the splits only when both can be in the limits.
        # The branch would be rejected all the same; only a gimbal lock on a branch outside the
        # limits is not reported as singular (it could not be chosen: no previous-value rule
        # applies to it).
        mid_s = _middle(R123, w1, w2, w3)
        if not _middle_in_limits(mid_s, 1, L):
            continue
        R567, mid_w = R14, mid_s  # position targets: the wrist is _wrist_for_tip's
        if full:
            R567 = _mm(_mm(_t(R14), Rt), _t(Ree0))
            mid_w = _middle(R567, w5, w6, w7)
            if not _middle_in_limits(mid_w, 5, L):
                continue
        ok, s1, s2 = _split_mid(R123, w1, w2, w3, x3, tol2, mid_s)
        if not ok:
            if strict:
                return -1.0
            continue
        in1, h1, c1 = _in_limits(s1, 0, L)
        in2, h2, c2 = _in_limits(s2, 0, L)
        if not (in1 or in2):
            continue  # the shoulder is out of its limits: skip the wrist
        if full:
            ok, u1, u2 = _split_mid(R567, w5, w6, w7, x7, tol2, mid_w)
        else:
            ok, u1, u2 = _wrist_for_tip(R14, W, tip, L[2, 6], w5, w6, w7, _v(G[17]), tol2)
        if not ok:
            if strict:
                return -1.0
            continue
        iw1, g1, e1 = _in_limits(u1, 4, L)
        iw2, g2, e2 = _in_limits(u2, 4, L)
        for i_s in range(2):
            if not (in1 if i_s == 0 else in2):
                continue
            sh, ds = (h1, c1) if i_s == 0 else (h2, c2)
            cs = ds[0] + ds[1] + ds[2]
            for i_w in range(2):
                if not (iw1 if i_w == 0 else iw2):
                    continue
                wr, cw = (g1, e1) if i_w == 0 else (g2, e2)
                # Summed joint by joint, in order: ties break as in the numpy decoders.
                cost = cs + abs(x4 - L[2, 3]) + cw[0] + cw[1] + cw[2]
                if cost < best:
                    best = cost
                    out[0], out[1], out[2], out[3] = sh[0], sh[1], sh[2], x4
                    out[4], out[5], out[6] = wr[0], wr[1], wr[2]
    return best


@jit
def _field_elbow(W, G):
    """The field's elbow (``G[15]``) on the circle where ``|E - S| = r1`` and ``|W - E| = r2``
    meet (:func:`catenary_pin.nodes.elbow.elbow_closed_form`'s formula). Returns
    ``(code, E, d, z)``: ``FOUND``, ``UNREACHABLE`` (no circle, W on S or not finite: a
    distance a few ulps beyond a stretched or folded elbow still counts as on the circle) or
    ``SINGULAR`` (the field along S-W), with ``d = |W - S|`` and the unit ``z`` along S-W."""
    S, c = _v(G[0]), _v(G[15])
    r1, r2 = _norm(_v(G[1])), _norm(_v(G[2]))
    z = _sub(W, S)
    d = _norm(z)
    slack = 1e-12 * (r1 + r2)
    none = (0.0, 0.0, 0.0)
    if not (d >= 1e-12 and d <= r1 + r2 + slack and d >= abs(r1 - r2) - slack):
        return UNREACHABLE, none, d, none
    z = _scale(1.0 / d, z)
    h = (r1 * r1 - r2 * r2 + d * d) / (2.0 * d)
    rho = math.sqrt(max(r1 * r1 - h * h, 0.0))
    cp = _sub(c, _scale(_dot(c, z), z))
    ncp = _norm(cp)
    if ncp <= 1e-9:
        return SINGULAR, none, d, z
    return FOUND, _sub(_add(S, _scale(h, z)), _scale(rho / ncp, cp)), d, z

