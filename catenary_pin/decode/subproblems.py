"""Paden-Kahan subproblems: the closed-form pieces of screw-theoretic inverse kinematics.

Every axis passes through the origin: callers subtract a point of the axis from ``p`` and ``q``
first. ``rot(k, t)`` is the rotation by ``t`` about the unit vector ``k`` (right hand),

    rot(k, t) p = (k.p) k + cos t p' + sin t (k x p'),   p' = p - (k.p) k.

All functions broadcast over leading dimensions (``k, p, q`` of shape (..., 3), scalars of shape
(...)). Subproblems with two solutions return both, shape (..., 2), in a fixed order (``+`` branch
first); where no exact solution exists they return the least-squares one twice and flag it in
``ls`` (shape (...)). A flag means "no exact solution", never "wrong": callers that need exact
answers drop flagged ones or check them.
"""

from __future__ import annotations

import numpy as np

#: Relative residual below which a subproblem is considered exactly solvable.
EXACT_TOL = 1e-9


def _dot(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return np.einsum("...i,...i->...", a, b)


def cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``a x b`` over the last axis, broadcasting (``np.cross`` costs several times more on the
    few-row arrays of a solve)."""
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    a0, a1, a2 = a[..., 0], a[..., 1], a[..., 2]
    b0, b1, b2 = b[..., 0], b[..., 1], b[..., 2]
    return np.stack([a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0], axis=-1)


def _norm(a: np.ndarray) -> np.ndarray:
    return np.sqrt(_dot(a, a))


def rotate(k: np.ndarray, t: np.ndarray, p: np.ndarray) -> np.ndarray:
    """``rot(k, t) p`` (Rodrigues), broadcasting ``k, p`` (..., 3) with ``t`` (...)."""
    t = np.asarray(t, dtype=float)[..., None]
    kp = _dot(k, p)[..., None]
    c, s = np.cos(t), np.sin(t)
    return c * p + s * cross(k, p) + (1.0 - c) * kp * k


def rotation_matrix(k: np.ndarray, t: np.ndarray) -> np.ndarray:
    """``rot(k, t)`` as matrices (..., 3, 3): ``I + sin t K + (1 - cos t) K^2``."""
    k = np.asarray(k, dtype=float)
    t = np.asarray(t, dtype=float)
    c, s = np.cos(t)[..., None, None], np.sin(t)[..., None, None]
    kk = k[..., :, None] * k[..., None, :]
    kx = np.zeros(np.broadcast_shapes(k.shape[:-1], t.shape) + (3, 3))
    kx[..., 0, 1], kx[..., 0, 2], kx[..., 1, 2] = -k[..., 2], k[..., 1], -k[..., 0]
    kx[..., 1, 0], kx[..., 2, 0], kx[..., 2, 1] = k[..., 2], -k[..., 1], k[..., 0]
    return c * np.eye(3) + s * kx + (1.0 - c) * kk


def trig(a: np.ndarray, b: np.ndarray, c: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Solutions of ``a cos t + b sin t = c``.

    With ``rho = hypot(a, b)`` and ``phi = atan2(b, a)`` the equation reads
    ``rho cos(t - phi) = c``, so ``t = phi +- acos(c / rho)``. When ``|c| > rho`` (or
    ``rho = 0``) there is no solution: ``t = phi`` (``phi + pi`` for ``c < 0``) minimises
    ``|a cos t + b sin t - c|`` and is returned twice, flagged.

    Returns:
        ``(t, ls)``: angles (..., 2) and the no-exact-solution flag (...).
    """
    a, b, c = np.broadcast_arrays(*(np.asarray(x, dtype=float) for x in (a, b, c)))
    rho = np.hypot(a, b)
    phi = np.arctan2(b, a)
    scale = np.maximum(rho, np.abs(c))
    ratio = np.where(rho > 0, c / np.where(rho > 0, rho, 1.0), np.sign(c) * 2.0)
    ls = (np.abs(ratio) > 1.0 + EXACT_TOL) | (rho <= EXACT_TOL * np.maximum(scale, 1e-300))
    ls &= ~((rho == 0) & (c == 0))  # 0 = 0: every angle works; 0 is returned
    delta = np.arccos(np.clip(ratio, -1.0, 1.0))
    delta = np.where(ls & (np.abs(ratio) <= 1.0), 0.0, delta)
    first = phi + delta
    return np.stack([first, np.where(ls, first, phi - delta)], axis=-1), ls


def sp1(k: np.ndarray, p: np.ndarray, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Subproblem 1: the angle ``t`` with ``rot(k, t) p = q``.

    With ``p' = p - (k.p) k`` and ``q' = q - (k.q) k`` (projections on the plane normal to ``k``),
    ``t = atan2(k . (p' x q'), p' . q')``. It is exact when ``k.p = k.q`` and ``|p'| = |q'|``;
    otherwise it is the least-squares angle (it minimises ``|rot(k, t) p - q|``), flagged. When
    ``p'`` or ``q'`` vanishes every angle is a minimiser and ``t = 0`` (flagged unless ``p = q``).

    Returns:
        ``(t, ls)``: angles (...) and the no-exact-solution flag (...).
    """
    k, p, q = (np.asarray(x, dtype=float) for x in (k, p, q))
    kp, kq = _dot(k, p), _dot(k, q)
    pp = p - kp[..., None] * k
    qq = q - kq[..., None] * k
    t = np.arctan2(_dot(k, cross(pp, qq)), _dot(pp, qq))
    npp, nqq = _norm(pp), _norm(qq)
    scale = np.maximum(np.maximum(_norm(p), _norm(q)), 1.0)
    tol = EXACT_TOL * scale
    ls = (np.abs(kp - kq) > tol) | (np.abs(npp - nqq) > tol)
    ls |= (np.minimum(npp, nqq) <= tol) & (_norm(p - q) > tol)
    return t, ls


def sp2(k1: np.ndarray, k2: np.ndarray, p: np.ndarray, q: np.ndarray
        ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Subproblem 2: angles with ``rot(k1, t1) rot(k2, t2) p = q`` (two axes meeting at 0).

    The intermediate point ``c = rot(k2, t2) p = rot(k1, -t1) q`` satisfies ``k1.c = k1.q``,
    ``k2.c = k2.p`` and ``|c| = |p|``. Writing ``c = a k1 + b k2 + g (k1 x k2)`` with
    ``u = k1.k2``:

        a = (k1.q - u k2.p) / (1 - u^2),   b = (k2.p - u k1.q) / (1 - u^2),
        g^2 |k1 x k2|^2 = |p|^2 - a^2 - b^2 - 2 a b u,

    two points ``c`` (``g = +-sqrt``), then ``t2 = sp1(k2, p, c)`` and ``t1 = -sp1(k1, q, c)``.
    When ``g^2 < 0`` the spheres miss: ``g = 0`` gives the least-squares pair, flagged. Parallel
    axes (``|k1 x k2| = 0``) are outside the subproblem and raise ``ValueError``.

    Returns:
        ``(t1, t2, ls)``: (..., 2), (..., 2) and the flag (...).
    """
    k1, k2, p, q = (np.asarray(x, dtype=float) for x in (k1, k2, p, q))
    n = cross(k1, k2)
    nn = _dot(n, n)
    if np.any(nn < 1e-24):
        raise ValueError("sp2: the two axes are parallel")
    u = _dot(k1, k2)
    k1q, k2p = _dot(k1, q), _dot(k2, p)
    a = (k1q - u * k2p) / nn
    b = (k2p - u * k1q) / nn
    g2 = (_dot(p, p) - a * a - b * b - 2 * a * b * u) / nn
    scale = np.maximum(_dot(p, p), 1.0)
    g = np.sqrt(np.maximum(g2, 0.0))
    ls = g2 < -EXACT_TOL * scale
    base = a[..., None] * k1 + b[..., None] * k2
    cs = np.stack([base + g[..., None] * n, base - g[..., None] * n], axis=-2)  # (..., 2, 3)
    k1e, k2e = k1[..., None, :], k2[..., None, :]
    t2, ls2 = sp1(k2e, p[..., None, :], cs)
    t1, ls1 = sp1(k1e, q[..., None, :], cs)
    ls = ls | np.any(ls1 | ls2, axis=-1)
    return -t1, t2, ls


def sp3(k: np.ndarray, p: np.ndarray, q: np.ndarray, d: np.ndarray
        ) -> tuple[np.ndarray, np.ndarray]:
    """Subproblem 3: angles ``t`` with ``|q - rot(k, t) p| = d``.

    Along ``k`` the distance is fixed: ``d'^2 = d^2 - (k.(p - q))^2`` is what the projections
    ``p', q'`` (on the plane normal to ``k``) must keep. With ``t0`` the angle from ``p'`` to
    ``q'`` (sp1), the cosine law gives ``|p'|^2 + |q'|^2 - 2 |p'||q'| cos(t0 - t) = d'^2``, so
    ``t = t0 -+ acos((|p'|^2 + |q'|^2 - d'^2) / (2 |p'||q'|))``. Out of range (the circle of
    ``rot(k, t) p`` misses the sphere about ``q``), the nearest angle is returned twice, flagged.

    Returns:
        ``(t, ls)``: angles (..., 2) and the no-exact-solution flag (...).
    """
    k, p, q = (np.asarray(x, dtype=float) for x in (k, p, q))
    d = np.asarray(d, dtype=float)
    kp, kq = _dot(k, p), _dot(k, q)
    pp = p - kp[..., None] * k
    qq = q - kq[..., None] * k
    t0 = np.arctan2(_dot(k, cross(pp, qq)), _dot(pp, qq))
    d2 = d * d - (kp - kq) ** 2
    npp, nqq = _norm(pp), _norm(qq)
    den = 2.0 * npp * nqq
    num = npp * npp + nqq * nqq - d2
    scale = np.maximum(np.maximum(npp, nqq) ** 2, 1.0)
    ratio = np.where(den > 0, num / np.where(den > 0, den, 1.0), np.sign(num) * 2.0)
    ls = (np.abs(ratio) > 1.0) & (np.abs(np.abs(num) - den) > EXACT_TOL * scale)
    ls |= (den <= EXACT_TOL * scale) & (np.abs(num) > EXACT_TOL * scale)
    delta = np.arccos(np.clip(ratio, -1.0, 1.0))
    first = t0 - delta
    return np.stack([first, np.where(ls, first, t0 + delta)], axis=-1), ls


def sp4(h: np.ndarray, k: np.ndarray, p: np.ndarray, d: np.ndarray
        ) -> tuple[np.ndarray, np.ndarray]:
    """Subproblem 4: angles ``t`` with ``h . rot(k, t) p = d``.

    By Rodrigues, ``h . rot(k, t) p = cos t (h.p') + sin t (h.(k x p')) + (k.p)(h.k)``, an equation
    ``a cos t + b sin t = c`` solved by :func:`trig` (least squares flagged when ``|c| > rho``).

    Returns:
        ``(t, ls)``: angles (..., 2) and the no-exact-solution flag (...).
    """
    h, k, p = (np.asarray(x, dtype=float) for x in (h, k, p))
    kp = _dot(k, p)
    pp = p - kp[..., None] * k
    return trig(_dot(h, pp), _dot(h, cross(k, pp)), np.asarray(d) - kp * _dot(h, k))
