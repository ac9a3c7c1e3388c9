"""Small-vector algebra for the compiled S-R-S kernels.

Vectors are 3-tuples and matrices row-major 9-tuples: numba keeps them in registers, where small
arrays would cost an allocation each. Rotations by Rodrigues' formula
:math:`R = I + \\sin\\theta\\,[w]_\\times + (1 - \\cos\\theta)[w]_\\times^2`.
"""

from __future__ import annotations

import math

from catenary_pin.decode.compiled import jit


@jit
def _v(a):
    return (a[0], a[1], a[2])


@jit
def _m(A):
    return (A[0, 0], A[0, 1], A[0, 2], A[1, 0], A[1, 1], A[1, 2], A[2, 0], A[2, 1], A[2, 2])


@jit
def _add(a, b):
    return (a[0] + b[0], a[1] + b[1], a[2] + b[2])


@jit
def _sub(a, b):
    return (a[0] - b[0], a[1] - b[1], a[2] - b[2])


@jit
def _scale(k, a):
    return (k * a[0], k * a[1], k * a[2])


@jit
def _dot(a, b):
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


@jit
def _cross(a, b):
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


@jit
def _norm(a):
    return math.sqrt(a[0] * a[0] + a[1] * a[1] + a[2] * a[2])


@jit
def _rot_cs(w, c, s):
    """Rotation about the unit ``w`` by the angle of cosine ``c`` and sine ``s`` (Rodrigues)."""
    t = 1.0 - c
    x, y, z = w[0], w[1], w[2]
    return (c + t * x * x, t * x * y - s * z, t * x * z + s * y,
            t * x * y + s * z, c + t * y * y, t * y * z - s * x,
            t * x * z - s * y, t * y * z + s * x, c + t * z * z)


@jit
def _rodrigues(w, ang):
    return _rot_cs(w, math.cos(ang), math.sin(ang))


@jit
def _mv(M, v):
    return (M[0] * v[0] + M[1] * v[1] + M[2] * v[2],
            M[3] * v[0] + M[4] * v[1] + M[5] * v[2],
            M[6] * v[0] + M[7] * v[1] + M[8] * v[2])


@jit
def _mm(A, B):
    return (A[0] * B[0] + A[1] * B[3] + A[2] * B[6], A[0] * B[1] + A[1] * B[4] + A[2] * B[7],
            A[0] * B[2] + A[1] * B[5] + A[2] * B[8],
            A[3] * B[0] + A[4] * B[3] + A[5] * B[6], A[3] * B[1] + A[4] * B[4] + A[5] * B[7],
            A[3] * B[2] + A[4] * B[5] + A[5] * B[8],
            A[6] * B[0] + A[7] * B[3] + A[8] * B[6], A[6] * B[1] + A[7] * B[4] + A[8] * B[7],
            A[6] * B[2] + A[7] * B[5] + A[8] * B[8])


@jit
def _t(A):
    return (A[0], A[3], A[6], A[1], A[4], A[7], A[2], A[5], A[8])


@jit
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


@jit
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

