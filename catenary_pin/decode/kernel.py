"""Compiled full-pose S-R-S solve: closed-form elbow and the 8 decoding branches, by numba.

For a full pose the node problem has one free node, the elbow ``E``, and its optimum is closed
form (:func:`catenary_pin.ik.elbow_closed_form`): the minimiser of :math:`c^\\top E` over the circle
where :math:`|E - S| = r_1` and :math:`|W - E| = r_2` meet,

.. math:: E = S + h z - \\rho\\, c_\\perp / |c_\\perp|, \\quad z = (W - S)/d,\\;
          h = (r_1^2 - r_2^2 + d^2)/(2d),\\; \\rho = \\sqrt{r_1^2 - h^2}.

Decoding is closed form too (:mod:`catenary_pin.decode.srs`, product-of-exponentials about the
neutral axes): joint 4 from :math:`|W - S|` (two values), the shoulder rotation from the triangle
S, E, W and the wrist rotation from the attitude, each split into three Davenport angles (two
values): 8 branches. Each branch is shifted by :math:`2\\pi` multiples into the limits, nearest to
the reference; the in-limit branch nearest the reference wins. When none is in the limits the elbow
turns about S-W, nearest turns first (5 degree steps, then 1 degree), as the scalar search does.

The kernels are the arithmetic of the numpy code in :mod:`catenary_pin.decode.srs` and
:mod:`catenary_pin.ik.batch`, written for scalars so that a solve costs microseconds. They
settle only the regular case: singular geometry (S, E, W aligned, a gimbal lock, a field along
S-W) returns a code and the caller takes the general path, which has the previous-value rules.

A branch is tested on its middle joints (2 and 6) before its angles are split out: most branches
that fail, and nearly every turn of the elbow-circle scan, fail there. The kernels are cached on
disk by numba (:mod:`catenary_pin._numba_cache`); ``python -m catenary_pin._numba_warm`` fills
that cache. The batch's FK check reads the placement of the end effector's parent joint
straight from the Pinocchio Data that ``forwardKinematics`` wrote
(:meth:`PoseKernel.fk_joint_frames`).
"""

from __future__ import annotations

import ctypes
import math

import numpy as np
import pinocchio as pin

from catenary_pin._numba_cache import jit as _cached_jit
from catenary_pin.decode.atomics import fetch_add, load_acquire, store_release
from catenary_pin.geometry import perpendicular as orthogonal_unit

FOUND = 0  # a branch inside the limits; angles valid
UNREACHABLE = 1  # |W - S| outside [|r1 - r2|, r1 + r2]
SINGULAR = 2  # degenerate geometry: the general path decides
LIMITS = 3  # no branch inside the limits on the scanned circle
UNCHECKED = 4  # not finite, or not a rotation to 1e-12: the general path validates the input

_jit = _cached_jit(nogil=True, fastmath=False)
_EYE = np.eye(3)  # a placeholder attitude for position targets

# Vectors are 3-tuples and matrices row-major 9-tuples: numba keeps them in registers, where
# small arrays would cost an allocation each.


@_jit
def _v(a):
    return (a[0], a[1], a[2])


@_jit
def _m(A):
    return (A[0, 0], A[0, 1], A[0, 2], A[1, 0], A[1, 1], A[1, 2], A[2, 0], A[2, 1], A[2, 2])


@_jit
def _add(a, b):
    return (a[0] + b[0], a[1] + b[1], a[2] + b[2])


@_jit
def _sub(a, b):
    return (a[0] - b[0], a[1] - b[1], a[2] - b[2])


@_jit
def _scale(k, a):
    return (k * a[0], k * a[1], k * a[2])


@_jit
def _dot(a, b):
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


@_jit
def _cross(a, b):
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


@_jit
def _norm(a):
    return math.sqrt(a[0] * a[0] + a[1] * a[1] + a[2] * a[2])


@_jit
def _rot_cs(w, c, s):
    """Rotation about the unit ``w`` by the angle of cosine ``c`` and sine ``s`` (Rodrigues)."""
    t = 1.0 - c
    x, y, z = w[0], w[1], w[2]
    return (c + t * x * x, t * x * y - s * z, t * x * z + s * y,
            t * x * y + s * z, c + t * y * y, t * y * z - s * x,
            t * x * z - s * y, t * y * z + s * x, c + t * z * z)


@_jit
def _rodrigues(w, ang):
    return _rot_cs(w, math.cos(ang), math.sin(ang))


@_jit
def _mv(M, v):
    return (M[0] * v[0] + M[1] * v[1] + M[2] * v[2],
            M[3] * v[0] + M[4] * v[1] + M[5] * v[2],
            M[6] * v[0] + M[7] * v[1] + M[8] * v[2])


@_jit
def _mm(A, B):
    return (A[0] * B[0] + A[1] * B[3] + A[2] * B[6], A[0] * B[1] + A[1] * B[4] + A[2] * B[7],
            A[0] * B[2] + A[1] * B[5] + A[2] * B[8],
            A[3] * B[0] + A[4] * B[3] + A[5] * B[6], A[3] * B[1] + A[4] * B[4] + A[5] * B[7],
            A[3] * B[2] + A[4] * B[5] + A[5] * B[8],
            A[6] * B[0] + A[7] * B[3] + A[8] * B[6], A[6] * B[1] + A[7] * B[4] + A[8] * B[7],
            A[6] * B[2] + A[7] * B[5] + A[8] * B[8])


@_jit
def _t(A):
    return (A[0], A[3], A[6], A[1], A[4], A[7], A[2], A[5], A[8])


@_jit
def _sincos(A, B, C):
    """Both solutions ``x`` of ``A cos x + B sin x = C`` as ``(x, cos x, sin x)``, and whether
    they exist (the cosines and sines by the angle-sum formulas: no trigonometric calls)."""
    rho = math.sqrt(A * A + B * B)
    none = (0.0, 1.0, 0.0)
    if rho < 1e-12:
        return False, none, none
    ratio = C / rho
    if abs(ratio) > 1.0 + 1e-9:
        return False, none, none
    cd = min(1.0, max(-1.0, ratio))
    sd = math.sqrt(1.0 - cd * cd)
    ca, sa = A / rho, B / rho
    base, delta = math.atan2(B, A), math.acos(cd)
    return (True, (base + delta, ca * cd - sa * sd, sa * cd + ca * sd),
            (base - delta, ca * cd + sa * sd, sa * cd - ca * sd))


@_jit
def _angle_about(axis, v, t, tol2=1e-18):
    """Angle turning ``v`` onto ``t`` about the unit ``axis`` as ``(angle, cos, sin)``; NaN when
    either is along the axis (squared distance to it at most ``tol2``)."""
    vp = _sub(v, _scale(_dot(v, axis), axis))
    tp = _sub(t, _scale(_dot(t, axis), axis))
    if _dot(vp, vp) <= tol2 or _dot(tp, tp) <= tol2:
        return math.nan, 1.0, 0.0
    y, x = _dot(axis, _cross(vp, tp)), _dot(vp, tp)
    r = math.sqrt(x * x + y * y)
    return math.atan2(y, x), x / r, y / r


@_jit
def _split1(w1, w2, w3, x3, Rw3, Rx3, bcs, tol2):
    """``(a, b, c)`` with ``R = rot(w1, a) rot(w2, b) rot(w3, c)`` for a known ``b``, from
    ``R w3`` and ``R x3``: ``c`` turns ``x3`` onto ``rot(w2, b)^T rot(w1, a)^T R x3``."""
    R2 = _rot_cs(w2, bcs[1], bcs[2])
    a, ca, sa = _angle_about(w1, _mv(R2, w3), Rw3, tol2)
    if math.isnan(a):
        return False, (a, a, a)
    t = _mv(_t(R2), _mv(_t(_rot_cs(w1, ca, sa)), Rx3))
    c, _, _ = _angle_about(w3, x3, t, tol2)
    return not math.isnan(c), (a, bcs[0], c)


@_jit
def _middle(R, w1, w2, w3):
    """The two middle angles ``b`` of :func:`_split` (same arithmetic) and whether they exist."""
    p = _dot(w3, w2)
    return _sincos(_dot(w1, _sub(w3, _scale(p, w2))), _dot(w1, _cross(w2, w3)),
                   _dot(w1, _mv(R, w3)) - p * _dot(w1, w2))


@_jit
def _middle_in_limits(mid, j, L):
    """Whether one of the middle angles ``mid`` (:func:`_middle`) shifts into joint ``j``'s
    limits, as :func:`_in_limits` shifts and tests it."""
    ok, b1, b2 = mid
    if not ok:
        return False
    x1 = _shift(b1[0], L[2, j], L[0, j], L[1, j])
    x2 = _shift(b2[0], L[2, j], L[0, j], L[1, j])
    return (L[0, j] - 1e-9 <= x1 <= L[1, j] + 1e-9) or (L[0, j] - 1e-9 <= x2 <= L[1, j] + 1e-9)


@_jit
def _split(R, w1, w2, w3, x3, tol2):
    """Both ``(a, b, c)`` with ``R = rot(w1, a) rot(w2, b) rot(w3, c)`` (Davenport angles), and
    False at a gimbal lock or when ``R`` is out of the axes' reach. ``x3`` is a unit vector
    orthogonal to ``w3``."""
    return _split_mid(R, w1, w2, w3, x3, tol2, _middle(R, w1, w2, w3))


@_jit
def _split_mid(R, w1, w2, w3, x3, tol2, mid):
    """:func:`_split` with its middle angles ``mid`` already computed (:func:`_middle`)."""
    Rw3, Rx3 = _mv(R, w3), _mv(R, x3)
    ok, b1, b2 = mid
    ok1, s1 = _split1(w1, w2, w3, x3, Rw3, Rx3, b1, tol2)
    if (abs(w1[0] - w3[0]) + abs(w1[1] - w3[1]) + abs(w1[2] - w3[2]) <= 1e-12
            and abs(_dot(w1, w2)) <= 1e-12):
        # Proper Euler axes (w3 = w1, w2 orthogonal to it: the S-R-S arms' z-y-z): then
        # rot(w1, a + pi) rot(w2, -b) rot(w1, c + pi) = rot(w1, a) rot(w2, b) rot(w1, c), since
        # rot(w1, pi) rot(w2, -b) rot(w1, pi) = rot(-w2, -b). The middle angles are b and -b
        # (_middle's base angle is 0, up to the axes' rounding), so the second split needs no
        # trigonometry; it is singular exactly when the first is (both at sin b = 0).
        return ok and ok1, s1, (s1[0] + math.pi, b2[0], s1[2] + math.pi)
    ok2, s2 = _split1(w1, w2, w3, x3, Rw3, Rx3, b2, tol2)
    return ok and ok1 and ok2, s1, s2


@_jit
def _frame(u, v):
    """Columns: ``u``'s direction, ``v``'s part orthogonal to it, their cross product (as a
    row-major 9-tuple), and whether ``u, v`` span a plane."""
    e1 = _scale(1.0 / _norm(u), u)
    v2 = _sub(v, _scale(_dot(v, e1), e1))
    n = _norm(v2)
    ok = n > 1e-9 * max(1.0, _norm(v))
    e2 = _scale(1.0 / n, v2) if ok else (0.0, 0.0, 0.0)
    e3 = _cross(e1, e2)
    return ok, (e1[0], e2[0], e3[0], e1[1], e2[1], e3[1], e1[2], e2[2], e3[2])


@_jit
def _shift(x, r, lo, hi):
    """``x`` shifted by 2 pi multiples: inside ``[lo, hi]`` if possible, nearest to ``r``."""
    two_pi = 2.0 * math.pi
    k0 = np.rint((r - x) / two_pi)
    pick, key = x, math.inf
    for s in (-1.0, 0.0, 1.0):
        c = x + (k0 + s) * two_pi
        kk = abs(c - r) + (0.0 if lo - 1e-9 <= c <= hi + 1e-9 else 1e9)
        if kk < key:
            pick, key = c, kk
    return pick


@_jit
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


@_jit
def _elbow_joint(q4cs, a0, b0, w4, L):
    """One value of joint 4 (``(angle, cos, sin)``): shifted into the limits, whether it is
    inside, its rotation, and whether the neutral arm frame ``F0`` exists, with ``F0^T``."""
    x4 = _shift(q4cs[0], L[2, 3], L[0, 3], L[1, 3])
    inside = L[0, 3] - 1e-9 <= x4 <= L[1, 3] + 1e-9
    R4 = _rot_cs(w4, q4cs[1], q4cs[2])
    ok, F0 = _frame(a0, _add(a0, _mv(R4, b0)))
    return x4, inside, R4, ok, _t(F0)


@_jit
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


@_jit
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


@_jit
def _in_limits(angles, j0, L):
    """Three angles (joints ``j0 .. j0 + 2``) shifted into the limits: whether they all are, the
    shifted angles, and their distances to the reference."""
    x0 = _shift(angles[0], L[2, j0], L[0, j0], L[1, j0])
    x1 = _shift(angles[1], L[2, j0 + 1], L[0, j0 + 1], L[1, j0 + 1])
    x2 = _shift(angles[2], L[2, j0 + 2], L[0, j0 + 2], L[1, j0 + 2])
    inside = (L[0, j0] - 1e-9 <= x0 <= L[1, j0] + 1e-9
              and L[0, j0 + 1] - 1e-9 <= x1 <= L[1, j0 + 1] + 1e-9
              and L[0, j0 + 2] - 1e-9 <= x2 <= L[1, j0 + 2] + 1e-9)
    d0, d1, d2 = abs(x0 - L[2, j0]), abs(x1 - L[2, j0 + 1]), abs(x2 - L[2, j0 + 2])
    return inside, (x0, x1, x2), (d0, d1, d2)


@_jit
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


@_jit
def solve_pose(p, R, G, L, out):
    """One full-pose target. ``G`` holds the robot's constants (:class:`PoseKernel`), ``L`` the
    lower limits, upper limits and reference (3, 7). Writes the joint angles into ``out[:7]``,
    the field's elbow point (the node problem's optimum) into ``out[7:10]`` and the wrist point
    into ``out[10:13]``; returns ``(code, psi)`` with ``psi`` the turn about S-W that brought the
    elbow into the limits."""
    Rt = _m(R)
    # Orthonormality: the algebra below assumes an exact rotation.
    dev = 0.0
    for i in range(3):
        for j in range(3):
            g = Rt[i] * Rt[j] + Rt[3 + i] * Rt[3 + j] + Rt[6 + i] * Rt[6 + j]
            dev = max(dev, abs(g - (1.0 if i == j else 0.0)))
    det = _dot((Rt[0], Rt[1], Rt[2]), _cross((Rt[3], Rt[4], Rt[5]), (Rt[6], Rt[7], Rt[8])))
    if not (dev <= 1e-12 and det > 0.0 and math.isfinite(p[0] + p[1] + p[2])):
        return UNCHECKED, 0.0
    W = _add(_v(p), _mv(Rt, _v(G[16])))
    code, E, d, z = _field_elbow(W, G)
    if code != FOUND:
        return code, 0.0
    out[7], out[8], out[9] = E[0], E[1], E[2]
    out[10], out[11], out[12] = W[0], W[1], W[2]
    return _decode(E, W, Rt, W, True, d, z, G, L, 2, out)


# The work array of the single-target path (:func:`solve_pose_w`, :func:`check_pose_w`): one
# kernel argument instead of five, since each array argument costs numba's dispatcher about
# 0.1 us. Offsets: the robot's constants ``G`` (18, 3), the limits and reference ``L`` (3, 7), the
# configuration slots (as floats), the end-effector frame's placement in its parent joint
# (Pinocchio's storage), the target (position, then the rotation row by row; written by the
# solve), and ``out`` (27 values, then the configuration).
W_G, W_L, W_SLOTS, W_FRAME, W_TARGET, W_OUT = 0, 54, 75, 89, 101, 113


@_jit
def solve_pose_w(p, R, W):
    """One full-pose target (:func:`solve_pose`), its constants and results in the work array ``W``
    (offsets ``W_*``). On ``FOUND``, also: the link slacks :math:`r_1 - |E - S|`,
    :math:`r_2 - |W - E|` into ``out[13:15]``, the node points S, E, W and the tip into
    ``out[15:27]``, the Pinocchio configuration into ``out[27:]`` (:func:`_write_q`; the other
    entries are left as they are) and the target into ``W`` for :func:`check_pose_w`. One call
    does what the scalar path's Python would in several."""
    if p.shape[0] != 3 or R.shape[0] != 3 or R.shape[1] != 3:
        return UNCHECKED, 0.0  # the caller checks the layout only: the general path names it
    G = W[W_G:W_L].reshape((18, 3))
    out = W[W_OUT:]
    code, psi = solve_pose(p, R, G, W[W_L:W_SLOTS].reshape((3, 7)), out)
    if code == FOUND:
        _write_found(p, G, W[W_SLOTS:W_FRAME], out)
        Rt = _m(R)
        for i in range(3):
            W[W_TARGET + i] = p[i]
        for i in range(9):
            W[W_TARGET + 3 + i] = Rt[i]
    return code, psi


@_jit
def check_pose_w(J, W):
    """Position and orientation error of the end effector at ``J * M`` against the target that
    :func:`solve_pose_w` copied into ``W``; ``J``: the placement of the frame's parent joint that
    Pinocchio's ``forwardKinematics`` wrote, ``M`` the frame's fixed placement in it (both
    Pinocchio's storage; ``J * M`` is what ``updateFramePlacement`` computes)."""
    t = W[W_TARGET:W_OUT]
    return _joint_frame_error(J, W[W_FRAME:W_TARGET], (t[0], t[1], t[2]),
                              (t[3], t[4], t[5], t[6], t[7], t[8], t[9], t[10], t[11]))


@_jit
def _joint_frame_error(f, M, p, Rt):
    """Errors of the placement ``f * M`` (both 12 values in Pinocchio's storage: the rotation
    column by column, then the translation) against the position ``p`` and the rotation ``Rt``
    (a row-major 9-tuple)."""
    Rm = (M[0], M[3], M[6], M[1], M[4], M[7], M[2], M[5], M[8])
    Rj = (f[0], f[3], f[6], f[1], f[4], f[7], f[2], f[5], f[8])
    return _pose_error(_add(_mv(Rj, (M[9], M[10], M[11])), (f[9], f[10], f[11])), _mm(Rj, Rm),
                       p, Rt)


@_jit
def _write_found(p, G, slots, out):
    """After a branch is found (angles in ``out[:7]``, elbow and wrist in ``out[7:13]``): the
    link slacks into ``out[13:15]``, the node points S, E, W and the tip ``p`` into
    ``out[15:27]``, the configuration into ``out[27:]`` (:func:`_write_q`)."""
    S, E, W = _v(G[0]), (out[7], out[8], out[9]), (out[10], out[11], out[12])
    out[13] = _norm(_v(G[1])) - _norm(_sub(E, S))
    out[14] = _norm(_v(G[2])) - _norm(_sub(W, E))
    for i in range(3):  # the node points S, E, W, tip
        out[15 + i], out[18 + i], out[21 + i], out[24 + i] = S[i], E[i], W[i], p[i]
    _write_q(slots, out)


@_jit
def _write_q(slots, out):
    """The configuration of the angles ``out[:7]`` into ``out[27:]`` (:func:`_put_q`)."""
    _put_q(slots, out, out, 27)


@_jit
def _put_q(slots, angles, q, start):
    """The chain angles ``angles[:7]`` into the configuration ``q[start:]``: chain joint ``i``
    at ``slots[i]``, or ``(cos, sin)`` from there for a continuous joint (``slots[7 + i]`` is
    1); the other entries are left as they are."""
    for i in range(7):
        j = start + int(slots[i])  # the slots may be stored as floats (solve_pose_w)
        if slots[7 + i]:
            q[j], q[j + 1] = math.cos(angles[i]), math.sin(angles[i])
        else:
            q[j] = angles[i]


@_jit
def joint_frame_error(J, M, p, R):
    """Position and orientation error of the end effector at ``J * M`` (:func:`check_pose_w`)
    against the target ``p``, ``R``."""
    return _joint_frame_error(J, M, _v(p), _m(R))


@_jit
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


@_jit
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


@_jit
def _sinusoid_about(z, u, v):
    r""":math:`u \cdot \mathrm{rot}(z, \psi)\, v = k_0 + k_1 \cos\psi + k_2 \sin\psi` as
    ``(k0, k1, k2)`` (``z`` a unit axis)."""
    k0 = _dot(u, z) * _dot(z, v)
    return k0, _dot(u, v) - k0, _dot(u, _cross(z, v))


@_jit
def _turn_filter(E, W, Rt, tip, full, z, j4, G, L):
    r"""A necessary condition, in closed form, for a turn ``psi`` of the elbow about S-W to give
    a branch inside the limits with joint 4 at ``j4``: the middle joints 2 (and 6, a full pose)
    must reach their values (joint 6: the attitude's, or pointing the last link at ``tip``
    with joint 7 at its reference, as :func:`_wrist_for_tip` does). Turning the elbow turns
    the shoulder rotation,
    :math:`R_{123}(\psi) = \mathrm{rot}(z, \psi) R_{123}(0)` (S-W is the axis), so the value
    that :func:`_middle` solves for, :math:`w_1 \cdot R_{123} w_3`, is a sinusoid in ``psi``; it
    must lie in the image of joint 2's limits (:func:`_image`). Likewise joint 6 with
    :math:`R_{567}(\psi) = R_4^\top R_{123}(0)^\top \mathrm{rot}(z, -\psi)\, R_t R_{ee0}^\top`.
    Returns ``(state, joint-2 terms, joint-6 terms)``: state 0 rejects every turn (joint 4 out
    of its limits, no arm frame), 1 tests the terms, 2 accepts every turn (a degenerate case:
    :func:`_best_branch` decides)."""
    none = (0.0, 0.0, 0.0, 0.0, 0.0)
    x4, inside, R4, ok, F0t = j4
    if not (inside and ok):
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
    t2 = (k0 - p * _dot(w1, w2), k1, k2, lo - m, hi + m)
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
    return 1, t2, (j0 - p6 * _dot(w5, w6), j1, -j2, lo6 - m6, hi6 + m6)


@_jit
def _turn_may_fit(f, c, s):
    """Whether the turn with cosine ``c`` and sine ``s`` passes :func:`_turn_filter`'s test."""
    state, t2, t6 = f
    if state != 1:
        return state == 2
    v2 = t2[0] + t2[1] * c + t2[2] * s
    v6 = t6[0] + t6[1] * c + t6[2] * s
    return t2[3] <= v2 <= t2[4] and t6[3] <= v6 <= t6[4]


@_jit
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


@_jit
def _perpendicular(v, hint, use_hint):
    """:func:`catenary_pin.geometry.perpendicular` of a non-zero 3-vector ``v`` (along
    ``hint``'s part orthogonal to it when ``use_hint`` and that part is not negligible)."""
    if use_hint:
        u = _scale(1.0 / _norm(v), v)
        h = _sub(hint, _scale(_dot(hint, u), u))
        nh = _norm(h)
        if nh > 1e-9:
            return _scale(1.0 / nh, h)
    x = _cross(v, (1.0, 0.0, 0.0))
    if _norm(x) < 0.5 * _norm(v):
        x = _cross(v, (0.0, 1.0, 0.0))
    n = _norm(x)
    return _scale(1.0 / n, x) if n > 0.0 else (1.0, 0.0, 0.0)


@_jit
def wrist_candidates(tip, W0, field_wrist, S, r3, dmin, dmax, turns):
    """The held wrists that a position target tries when the field's wrist ``W0`` has no branch
    inside the limits, in order (rows of a (K, 3) array, each ``r3`` from ``tip``):

    1. the wrist nearest ``W0`` whose distance to the shoulder ``S`` lies in ``[dmin, dmax]``
       (the elbow angles joint 4 allows), when the spheres meet;
    2. ``W0`` itself (when ``field_wrist``: the field's choice);
    3. towards the shoulder, and away from it;
    4. the first of these turned by the angles ``turns`` (cosine, sine rows) about an axis
       across it (horizontal where it can be).
    """
    T = _v(tip)
    out = np.empty((4 + turns.shape[0], 3))
    k = 0
    if not (math.isfinite(T[0] + T[1] + T[2]) and math.isfinite(W0[0] + W0[1] + W0[2])
            and math.isfinite(_norm(_sub(T, _v(S))))):
        return out[:0]  # nothing to hold a wrist at
    # 1. |W - S| = clip(|W0 - S|, dmin, dmax) and |W - tip| = r3: a circle; W0's point on it.
    dist = min(max(_norm(_sub(_v(W0), _v(S))), dmin), dmax)
    z = _sub(T, _v(S))
    d = _norm(z)
    if not (d < 1e-12 or d > dist + r3 or d < abs(dist - r3)):
        z = _scale(1.0 / d, z)
        h = (dist * dist - r3 * r3 + d * d) / (2.0 * d)
        rho = math.sqrt(max(dist * dist - h * h, 0.0))
        centre = _add(_v(S), _scale(h, z))
        t = _sub(_v(W0), _v(S))
        radial = _sub(t, _scale(_dot(t, z), z))
        nr = _norm(radial)
        e = _scale(1.0 / nr, radial) if nr >= 1e-12 else _perpendicular(z, z, False)
        W1 = _add(centre, _scale(rho, e))
        out[k, 0], out[k, 1], out[k, 2] = W1[0], W1[1], W1[2]
        k += 1
    dirs = np.empty((3 + turns.shape[0], 3))
    m = 0
    if field_wrist:
        f = _sub(_v(W0), T)
        dirs[m, 0], dirs[m, 1], dirs[m, 2] = f[0], f[1], f[2]
        m += 1
    u = _sub(_v(S), T)
    nu = _norm(u)
    if nu > 0.0:
        u = _scale(1.0 / nu, u)
        dirs[m, 0], dirs[m, 1], dirs[m, 2] = u[0], u[1], u[2]
        dirs[m + 1, 0], dirs[m + 1, 1], dirs[m + 1, 2] = -u[0], -u[1], -u[2]
        m += 2
        mu = _scale(-1.0, u)
        ax = _perpendicular(mu, _cross(mu, (0.0, 0.0, 1.0)), True)
        axu, au = _cross(ax, u), _dot(ax, u)
        for i in range(turns.shape[0]):
            c, sn = turns[i, 0], turns[i, 1]
            for a in range(3):
                dirs[m, a] = u[a] * c + axu[a] * sn + ax[a] * au * (1.0 - c)
            m += 1
    for i in range(m):
        n = math.sqrt(dirs[i, 0] ** 2 + dirs[i, 1] ** 2 + dirs[i, 2] ** 2)
        if n > 0.0:  # a zero direction (a wrist on the tip) is no candidate
            for a in range(3):
                out[k, a] = T[a] + r3 * dirs[i, a] / n
            k += 1
    return out[:k]


@_jit
def decode_position_q(E, W, tip, G, L, slots, held_first, S, r3, dmin, dmax, turns, out):
    """A position target's nodes ``E``, ``W`` (a chain solve) decoded towards ``tip`` with a
    coarse elbow-circle scan (:func:`decode_nodes`), unless ``held_first``; when no branch is
    inside the limits (or ``held_first``), the held wrists of :func:`wrist_candidates` about
    ``W`` (joint 4's shoulder distances ``[dmin, dmax]``), the first that decodes
    (:func:`first_wrist`). Returns ``(code, psi, held)``; on ``FOUND`` the angles are in
    ``out[:7]`` and the configuration in ``out[27:]``, and with ``held`` (a held wrist) the
    elbow, wrist, slacks and node points as :func:`solve_pose_w` writes them."""
    code, psi = LIMITS, 0.0
    if not held_first:
        code, psi = decode_nodes(E, W, tip, _EYE, False, G, L, 1, out)
        if code == FOUND:
            _write_q(slots, out)
            return code, psi, False
        if code != LIMITS:
            return code, psi, False
    Ws = wrist_candidates(tip, W, True, S, r3, dmin, dmax, turns)
    _, code, psi = first_wrist(Ws, tip, G, L, 1, slots, out)
    return code, psi, code == FOUND


@_jit
def first_wrist(Ws, tip, G, L, n_steps, slots, out):
    """A position target's wrist candidates ``Ws`` (K, 3), in order: each with the field's elbow
    (``G[15]``) in closed form, as :func:`solve_pose` places it, decoded towards ``tip`` with
    ``n_steps`` of elbow-circle scan (:func:`decode_nodes`). Returns ``(i, code, psi)`` for the
    first candidate whose code is not ``LIMITS`` (a branch found, its angles in ``out[:7]`` and
    the field's elbow and the wrist in ``out[7:13]``; or a singular case for the caller's rules),
    or ``(-1, LIMITS, 0)``. A candidate off the elbow's reach is skipped, as the closed form
    reports it infeasible. On ``FOUND`` the slacks, node points and configuration follow
    (:func:`solve_pose_w`'s ``out[13:]``)."""
    T = _v(tip)
    eye = (1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0)
    for i in range(Ws.shape[0]):
        W = _v(Ws[i])
        code, E, d, z = _field_elbow(W, G)
        if code == UNREACHABLE and d >= 1e-12 and math.isfinite(d):
            continue  # off the elbow's reach: the closed form reports it infeasible
        if code != FOUND:
            return i, SINGULAR, 0.0  # W on S, or the field along S-W: the caller's rules
        code, psi = _decode(E, W, eye, T, False, d, z, G, L, n_steps, out)
        if code != LIMITS:
            out[7], out[8], out[9] = E[0], E[1], E[2]
            out[10], out[11], out[12] = W[0], W[1], W[2]
            if code == FOUND:
                _write_found(T, G, slots, out)
            return i, code, psi
    return -1, LIMITS, 0.0


@_jit
def solve_pose_chunks(P, Rs, G, L, slots, Q, codes, bounds, state):
    """:func:`solve_pose` over ``N`` targets in the row chunks ``[bounds[c], bounds[c + 1])``,
    each found branch written as its Pinocchio configuration into the row of ``Q`` (N, nq), as
    :func:`solve_pose_w` places it (``Q``'s other entries are left as they are: the neutral
    configuration, say), and each row's code into ``codes``.

    Any number of threads may run it at once on the same arrays: each claims the next chunk from
    the counter ``state[0]`` (an atomic increment) until none is left, and once a chunk's rows
    are written sets its flag ``state[1 + c]`` to 1 with release ordering (:func:`chunk_done`
    reads it), so that a thread never needs the GIL between two chunks."""
    out = np.empty(13)
    n_chunks = bounds.shape[0] - 1
    while True:
        c = fetch_add(state, 0, 1)
        if c >= n_chunks:
            return
        for n in range(bounds[c], bounds[c + 1]):
            code, _ = solve_pose(P[n], Rs[n], G, L, out)
            codes[n] = code
            if code == FOUND:
                _put_q(slots, out, Q[n], 0)
        store_release(state, 1 + c, 1)


@_jit
def chunk_done(state, c):
    """Whether chunk ``c`` of :func:`solve_pose_chunks` is written (acquire ordering: its rows
    are then visible to the caller)."""
    return load_acquire(state, 1 + c) == 1


@_jit
def _pose_error(t, R, p, Rt):
    M = _mm(_t(R), Rt)
    return (_norm(_sub(t, p)), math.atan2(0.5 * _norm((M[7] - M[5], M[2] - M[6], M[3] - M[1])),
                                          0.5 * (M[0] + M[4] + M[8] - 1.0)))


@_jit
def pose_error(t, R, p, Rt):
    """Position error ``|t - p|`` and the angle of ``R^T Rt``."""
    return _pose_error(_v(t), _m(R), _v(p), _m(Rt))


@_jit
def confirm_joint_frames(J, M, start, codes, P, Rs, pos_tol, rot_tol, pos_err, rot_err,
                         success):
    """Position and orientation errors of the end effector at ``J[m] * M`` against the target
    of row ``n = start + m`` of ``P`` (N, 3) and ``Rs`` (N, 3, 3), into ``pos_err[n]``,
    ``rot_err[n]`` and ``success[n]`` (both within tolerance), for the rows whose code is
    ``FOUND`` (the others are left as they are). ``J`` (K, 12): the placements of the frame's
    parent joint that Pinocchio's ``forwardKinematics`` wrote; ``M`` (12): the frame's fixed
    placement in that joint (``model.frames[id].placement``); both in Pinocchio's storage (the
    rotation column by column, then the translation). ``J[m] * M`` is what Pinocchio's
    ``updateFramePlacement`` computes."""
    for m in range(J.shape[0]):
        n = start + m
        if codes[n] != FOUND:
            continue
        e = _joint_frame_error(J[m], M, _v(P[n]), _m(Rs[n]))
        pos_err[n], rot_err[n] = e[0], e[1]
        success[n] = e[0] <= pos_tol and e[1] <= rot_tol


@_jit
def rotation_defects(Rs):
    """``max |R^T R - I|`` (entrywise) and the smallest determinant over ``Rs`` (N, 3, 3), and
    the sum of all entries (not finite when an entry is not: the caller's finite test)."""
    dev, det, total = 0.0, math.inf, 0.0
    for n in range(Rs.shape[0]):
        R = _m(Rs[n])
        for i in range(3):
            for j in range(3):
                g = R[i] * R[j] + R[3 + i] * R[3 + j] + R[6 + i] * R[6 + j]
                dev = max(dev, abs(g - (1.0 if i == j else 0.0)))
        for i in range(9):
            total += R[i]
        det = min(det, _dot((R[0], R[1], R[2]), _cross((R[3], R[4], R[5]), (R[6], R[7], R[8]))))
    return dev, det, total


def _placement_memory(M):
    """The 12 doubles of a placement that lives in a Pinocchio Data (``data.oMf[i]``,
    ``data.oMi[j]``) as a byte view of that storage; None when the binding does not expose it
    that way."""
    R, t = M.rotation, M.translation
    try:
        ra, ta = R.__array_interface__["data"][0], t.__array_interface__["data"][0]
    except (AttributeError, KeyError, TypeError):
        return None
    if R.dtype != np.float64 or t.dtype != np.float64 or not R.flags.f_contiguous \
            or ta - ra != 9 * 8 or R.flags.owndata or t.flags.owndata:
        return None
    return memoryview((ctypes.c_double * 12).from_address(ra)).cast("B")


class PoseKernel:
    """The compiled full-pose path of one solver: the robot's constants packed once, the kernel
    call and the Pinocchio FK check.

    ``G`` (18, 3): S, a, b (shoulder to elbow and elbow to wrist at the neutral configuration), the
    7 axes, the two helper vectors, the neutral end-effector rotation (3 rows), the field, the
    wrist point in the end-effector frame and the wrist-to-tip vector at the neutral
    configuration. ``L`` (3, 7): lower limits, upper limits, reference.
    """

    def __init__(self, robot, dec, lo, hi, field, ref):
        w = np.asarray(dec.w, dtype=float)
        G = np.vstack([dec.S, dec.a, dec.b, w, orthogonal_unit(w[2]), orthogonal_unit(w[6]),
                       dec.R_ee0, field, dec.w_ee, dec.t0])
        L = np.vstack([lo, hi, ref])
        self.robot = robot
        # one kernel per solver, with its own Pinocchio data (a Robot may be shared by threads)
        self.model, self.data, self.fid = robot.model, robot.model.createData(), robot.ee_frame_id
        idx, two, q0 = robot._chain_slots()
        self.slots = np.concatenate([idx, two]).astype(np.int64)
        # The frame's placement in its parent joint (the FK checks apply it, as Pinocchio's
        # updateFramePlacement does).
        self.jid = self.model.frames[self.fid].parentJoint
        Mf = self.model.frames[self.fid].placement
        self.frame_in_joint = np.concatenate([Mf.rotation.ravel(order="F"), Mf.translation])
        # The work array of the single-target path (solve_pose_w; offsets W_*); G, L and out
        # are views of it, for the other kernels. ``out`` ends with the configuration (the
        # neutral one outside the chain), which :attr:`q` views.
        self.W = np.concatenate([G.ravel(), L.ravel(), self.slots, self.frame_in_joint,
                                 np.zeros(12), np.zeros(27), q0]).astype(float)
        self.G = self.W[W_G:W_L].reshape(18, 3)
        self.L = self.W[W_L:W_SLOTS].reshape(3, 7)
        self.out = self.W[W_OUT:]
        self.q = self.out[27:]
        self._slack, self._nodes = self.out[13:15], self.out[15:27].reshape(4, 3)
        # A Pinocchio Data of the kernel's own, whose placement of the frame's parent joint is
        # read in place after each forwardKinematics call (None when the binding does not
        # expose Pinocchio's storage: then the SE3 objects are read).
        self.fk_data = self.model.createData()
        self.joint = None
        view = _placement_memory(self.fk_data.oMi[self.jid])
        if view is not None:
            F = np.frombuffer(view, dtype=np.float64)
            pin.forwardKinematics(self.model, self.fk_data, q0)
            M = self.fk_data.oMi[self.jid]
            if np.array_equal(F, np.concatenate([M.rotation.ravel(order="F"), M.translation])):
                self.joint = F

    def work(self, G=None, L=None) -> np.ndarray:
        """A copy of the work array :attr:`W` with another ``G`` (a field) or ``L`` (a
        reference)."""
        W = self.W.copy()
        if G is not None:
            W[W_G:W_L] = G.ravel()
        if L is not None:
            W[W_L:W_SLOTS] = L.ravel()
        return W

    def results(self, W) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The configuration, the link slacks and the node points (4, 3) that
        :func:`solve_pose_w` wrote into ``W``, as arrays of the caller's own (copies when ``W``
        is :attr:`W`, which the next solve overwrites; views of a copy made by :meth:`work`)."""
        if W is self.W:
            return self.q.copy(), self._slack.copy(), self._nodes.copy()
        out = W[W_OUT:]
        return out[27:], out[13:15], out[15:27].reshape(4, 3)

    def check(self, W) -> tuple[float, float]:
        """Pinocchio FK of the configuration that :func:`solve_pose_w` wrote into ``W``: one
        ``forwardKinematics`` call on the kernel's own Data, the placement read where Pinocchio
        wrote it and the errors against ``W``'s target (:func:`check_pose_w`)."""
        q = self.q if W is self.W else W[W_OUT + 27:]
        if self.joint is None:
            t = W[W_TARGET:W_OUT]
            return self.fk_error(q, t[:3], t[3:].reshape(3, 3))
        pin.forwardKinematics(self.model, self.fk_data, q)
        return check_pose_w(self.joint, W)

    def with_reference(self, ref) -> np.ndarray:
        L = self.L.copy()
        L[2] = ref
        return L

    def with_field(self, field) -> np.ndarray:
        G = self.G.copy()
        G[15] = field
        return G

    def decode(self, E, W, tip, R, L=None, n_steps=2) -> tuple[int, float]:
        """Kernel decoding of node points (:func:`decode_nodes`); the angles are in
        :attr:`out`."""
        full = R is not None
        return decode_nodes(np.asarray(E, dtype=float), np.asarray(W, dtype=float),
                            np.asarray(tip, dtype=float), R if full else _EYE, full, self.G,
                            self.L if L is None else L, n_steps, self.out)

    def first_wrist(self, Ws, tip, G=None, L=None, n_steps=1) -> tuple[int, int, float]:
        """:func:`first_wrist` over the wrist candidates ``Ws`` (K, 3)."""
        return first_wrist(np.ascontiguousarray(Ws, dtype=float), np.asarray(tip, dtype=float),
                           self.G if G is None else G, self.L if L is None else L, n_steps,
                           self.slots, self.out)

    def decode_position(self, E, W, tip, G, L, held_first, wrists) -> tuple[int, float, bool]:
        """:func:`decode_position_q`; ``wrists``: ``(S, r3, dmin, dmax, turns)`` of the held
        wrist candidates. The configuration is in :attr:`q` on ``FOUND``."""
        return decode_position_q(E, W, tip, G, L, self.slots, held_first, *wrists, self.out)

    def solve(self, p, R, G=None, L=None) -> tuple[int, float]:
        """Kernel solve of one target; the angles, elbow and wrist are in :attr:`out`."""
        return solve_pose(p, R, self.G if G is None else G, self.L if L is None else L, self.out)

    def fk_check(self, q, p, R) -> tuple[float, float]:
        """:meth:`fk_error` through the kernel's own Data: one ``forwardKinematics`` call and
        the placement of the frame's parent joint read where Pinocchio wrote it."""
        if self.joint is None:
            return self.fk_error(q, p, R)
        pin.forwardKinematics(self.model, self.fk_data, q)
        return joint_frame_error(self.joint, self.frame_in_joint, p, R)

    def fk_error(self, q, p, R) -> tuple[float, float]:
        """Position and orientation error of ``q``'s end effector, by Pinocchio FK."""
        pin.forwardKinematics(self.model, self.data, q)
        M = pin.updateFramePlacement(self.model, self.data, self.fid)
        return pose_error(M.translation, M.rotation, p, R)

    def fk_joint_frames(self, Q) -> np.ndarray:
        """Placements (K, 12) of the end-effector frame's parent joint at configurations ``Q``
        (K, nq) by Pinocchio FK, one ``pin.forwardKinematics`` call per row (no frame update:
        :func:`confirm_joint_frames` applies the frame's fixed placement), read from the Data
        it wrote; rows of Pinocchio's storage (the rotation column by column, then the
        translation)."""
        m, jid = self.model, self.jid
        d = m.createData()  # one per call (thread safety), kept alive while its storage is read
        fk = pin.forwardKinematics
        n = len(Q)
        view = _placement_memory(d.oMi[jid])
        if view is not None and n:
            buf = bytearray()
            put = buf.extend
            for q in Q:
                fk(m, d, q)
                put(view)
            F = np.frombuffer(buf, dtype=np.float64).reshape(n, 12)
            # The view must be the placement Pinocchio wrote: the last row against the SE3
            # accessor (exactly: the same doubles).
            M = d.oMi[jid]
            if np.array_equal(F[-1], np.concatenate([M.rotation.ravel(order="F"),
                                                      M.translation])):
                return F
        F = np.empty((n, 12))
        for i, q in enumerate(Q):
            fk(m, d, q)
            M = d.oMi[jid]
            F[i, :9] = M.rotation.ravel(order="F")
            F[i, 9:] = M.translation
        return F
