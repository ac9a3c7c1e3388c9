"""The compiled 6R solve's algebra: 3-vectors as tuples, 3x3 matrices as row-major 9-tuples,
and the Paden-Kahan subproblems on them, the twins of :mod:`catenary_pin.decode.subproblems`
(``rotate``, ``trig``, ``sp1``, ``sp2``, ``sp3``; their docstrings have the math) with the same
branches and the same least-squares flags (to ``EXACT``). Nothing here allocates.
"""

from __future__ import annotations

import math

from catenary_pin._numba_cache import jit
from catenary_pin.decode.six_r_layout import EXACT

_jit = jit(nogil=True, fastmath=False)


@_jit
def _v(C, o):
    return (C[o], C[o + 1], C[o + 2])


@_jit
def _d(a, b):
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


@_jit
def _x(a, b):
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


@_jit
def _add(a, b):
    return (a[0] + b[0], a[1] + b[1], a[2] + b[2])


@_jit
def _sub(a, b):
    return (a[0] - b[0], a[1] - b[1], a[2] - b[2])


@_jit
def _lc(x, a, y, b):
    return (x * a[0] + y * b[0], x * a[1] + y * b[1], x * a[2] + y * b[2])


@_jit
def _rot(k, t, p):
    """``rot(k, t) p`` (Rodrigues, as subproblems.rotate)."""
    c, s = math.cos(t), math.sin(t)
    q, kp = _x(k, p), (1.0 - c) * _d(k, p)
    return (c * p[0] + s * q[0] + kp * k[0], c * p[1] + s * q[1] + kp * k[1],
            c * p[2] + s * q[2] + kp * k[2])


@_jit
def _mv(A, v):
    return (A[0] * v[0] + A[1] * v[1] + A[2] * v[2], A[3] * v[0] + A[4] * v[1] + A[5] * v[2],
            A[6] * v[0] + A[7] * v[1] + A[8] * v[2])


@_jit
def _mm(A, B):
    c0, c1, c2 = _mv(A, (B[0], B[3], B[6])), _mv(A, (B[1], B[4], B[7])), _mv(A, (B[2], B[5],
                                                                               B[8]))
    return (c0[0], c1[0], c2[0], c0[1], c1[1], c2[1], c0[2], c1[2], c2[2])



@_jit
def _trig(a, b, c):
    """subproblems.trig: ``a cos t + b sin t = c``; (first, second, least squares)."""
    rho, phi = math.hypot(a, b), math.atan2(b, a)
    scale = max(rho, abs(c))
    ratio = c / rho if rho > 0 else (2.0 if c > 0 else (-2.0 if c < 0 else 0.0))
    ls = abs(ratio) > 1.0 + EXACT or rho <= EXACT * max(scale, 1e-300)
    ls = ls and not (rho == 0 and c == 0)
    delta = math.acos(min(1.0, max(-1.0, ratio)))
    if ls and abs(ratio) <= 1.0:
        delta = 0.0
    return phi + delta, (phi + delta if ls else phi - delta), ls


@_jit
def _sp1(k, p, q):
    pp, qq = _lc(1.0, p, -_d(k, p), k), _lc(1.0, q, -_d(k, q), k)
    return math.atan2(_d(k, _x(pp, qq)), _d(pp, qq))


@_jit
def _sp2(k1, k2, p, q):
    """subproblems.sp2: (t1+, t2+, t1-, t2-, one solution only)."""
    n = _x(k1, k2)
    nn, u, k1q, k2p = _d(n, n), _d(k1, k2), _d(k1, q), _d(k2, p)
    a, b = (k1q - u * k2p) / nn, (k2p - u * k1q) / nn
    g = math.sqrt(max((_d(p, p) - a * a - b * b - 2 * a * b * u) / nn, 0.0))
    base = _lc(a, k1, b, k2)
    cp, cm = _lc(1.0, base, g, n), _lc(1.0, base, -g, n)
    return -_sp1(k1, q, cp), _sp1(k2, p, cp), -_sp1(k1, q, cm), _sp1(k2, p, cm), g == 0.0


@_jit
def _sp3_gap(k, p, q, d):
    """How far ``d`` lies outside the distances ``|q - rot(k, t) p|`` reaches (0 inside)."""
    kp, kq = _d(k, p), _d(k, q)
    pp, qq = _lc(1.0, p, -kp, k), _lc(1.0, q, -kq, k)
    npp, nqq, h = math.sqrt(_d(pp, pp)), math.sqrt(_d(qq, qq)), (kp - kq) ** 2
    return max(math.sqrt(h + (npp - nqq) ** 2) - d, d - math.sqrt(h + (npp + nqq) ** 2), 0.0)


@_jit
def _sp3(k, p, q, d):
    """subproblems.sp3: ``|q - rot(k, t) p| = d``; (first, second, least squares)."""
    kp, kq = _d(k, p), _d(k, q)
    pp, qq = _lc(1.0, p, -kp, k), _lc(1.0, q, -kq, k)
    t0 = math.atan2(_d(k, _x(pp, qq)), _d(pp, qq))
    npp, nqq = math.sqrt(_d(pp, pp)), math.sqrt(_d(qq, qq))
    den, num = 2.0 * npp * nqq, npp * npp + nqq * nqq - (d * d - (kp - kq) ** 2)
    scale = max(max(npp, nqq) ** 2, 1.0)
    ratio = num / den if den > 0 else (2.0 if num > 0 else (-2.0 if num < 0 else 0.0))
    ls = ((abs(ratio) > 1.0 and abs(abs(num) - den) > EXACT * scale)
          or (den <= EXACT * scale and abs(num) > EXACT * scale))
    delta = math.acos(min(1.0, max(-1.0, ratio)))
    return t0 - delta, (t0 - delta if ls else t0 + delta), ls

