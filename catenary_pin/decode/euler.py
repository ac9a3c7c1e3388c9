"""Davenport angles and joint limits, compiled: the angle algebra of the S-R-S decoding.

A rotation :math:`R = \\mathrm{rot}(w_1, a)\\,\\mathrm{rot}(w_2, b)\\,\\mathrm{rot}(w_3, c)` has two
middle angles :math:`b`, the solutions of
:math:`w_1 \\cdot R w_3 = w_1 \\cdot \\mathrm{rot}(w_2, b) w_3`, a sinusoid
:math:`A \\cos b + B \\sin b = C` (:func:`_sincos`); then :math:`a` and :math:`c` are the angles
about :math:`w_1` and :math:`w_3` that turn the known vectors onto their images
(:func:`_split1`). Angles are shifted by :math:`2\\pi` multiples into the limits, nearest the
reference (:func:`_shift`), as :func:`catenary_pin.decode.angles.nearest_equivalent` does.
"""

from __future__ import annotations

import math

import numpy as np

from catenary_pin.decode.compiled import jit
from catenary_pin.decode.vec import _cross, _dot, _mv, _rot_cs, _scale, _sub, _t


@jit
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


@jit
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


@jit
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


@jit
def _middle(R, w1, w2, w3):
    """The two middle angles ``b`` of :func:`_split` (same arithmetic) and whether they exist."""
    p = _dot(w3, w2)
    return _sincos(_dot(w1, _sub(w3, _scale(p, w2))), _dot(w1, _cross(w2, w3)),
                   _dot(w1, _mv(R, w3)) - p * _dot(w1, w2))


@jit
def _middle_in_limits(mid, j, L):
    """Whether one of the middle angles ``mid`` (:func:`_middle`) shifts into joint ``j``'s
    limits, as :func:`_in_limits` shifts and tests it."""
    ok, b1, b2 = mid
    if not ok:
        return False
    x1 = _shift(b1[0], L[2, j], L[0, j], L[1, j])
    x2 = _shift(b2[0], L[2, j], L[0, j], L[1, j])
    return (L[0, j] - 1e-9 <= x1 <= L[1, j] + 1e-9) or (L[0, j] - 1e-9 <= x2 <= L[1, j] + 1e-9)


@jit
def _split(R, w1, w2, w3, x3, tol2):
    """Both ``(a, b, c)`` with ``R = rot(w1, a) rot(w2, b) rot(w3, c)`` (Davenport angles), and
    False at a gimbal lock or when ``R`` is out of the axes' reach. ``x3`` is a unit vector
    orthogonal to ``w3``."""
    return _split_mid(R, w1, w2, w3, x3, tol2, _middle(R, w1, w2, w3))


@jit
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


@jit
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


@jit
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

