"""Paden-Kahan subproblems on stacks: every argument broadcasts over leading dimensions, so
the offset decoders solve many samples of their free angle in one call.

Rotations are about unit axes through the origin, :math:`R(k, \\theta) x = x\\cos\\theta +
(k \\times x)\\sin\\theta + k (k\\cdot x)(1 - \\cos\\theta)` (Rodrigues). A subproblem with two
solutions returns them stacked on a new last axis, with a mask of the ones that exist (a
tangency keeps both, equal; beyond it the mask is False and the angles are the nearest ones).
"""

from __future__ import annotations

import numpy as np


def dot(a, b):
    return np.einsum("...i,...i->...", a, b)


def rotate(k, theta, x):
    """:math:`R(k, \\theta) x`."""
    c, s = np.cos(theta)[..., None], np.sin(theta)[..., None]
    kx = dot(k, x)[..., None]
    return x * c + np.cross(k, x) * s + k * kx * (1.0 - c)


def rotation(k, theta):
    """:math:`R(k, \\theta)` as matrices (..., 3, 3)."""
    k = np.broadcast_to(k, np.shape(theta) + (3,))
    c, s = np.cos(theta)[..., None, None], np.sin(theta)[..., None, None]
    K = np.zeros(k.shape[:-1] + (3, 3))
    K[..., 0, 1], K[..., 0, 2], K[..., 1, 2] = -k[..., 2], k[..., 1], -k[..., 0]
    K[..., 1, 0], K[..., 2, 0], K[..., 2, 1] = k[..., 2], -k[..., 1], k[..., 0]
    return np.eye(3) + s * K + (1.0 - c) * (K @ K)


def sp1(k, p, q):
    """Subproblem 1: the angle that turns ``p`` towards ``q`` about ``k`` (exact when their
    components along ``k`` agree and their lengths too)."""
    pp = p - k * dot(k, p)[..., None]
    qq = q - k * dot(k, q)[..., None]
    return np.arctan2(dot(k, np.cross(pp, qq)), dot(pp, qq))


def _sincos(A, B, C):
    """Both roots of :math:`A\\cos\\theta + B\\sin\\theta = C` and whether they exist."""
    A, B, C = np.broadcast_arrays(A, B, C)
    rho = np.hypot(A, B)
    ratio = np.divide(C, rho, out=np.full(rho.shape, 2.0), where=rho > 1e-12)
    ok = np.abs(ratio) <= 1.0 + 1e-9
    base, delta = np.arctan2(B, A), np.arccos(np.clip(ratio, -1.0, 1.0))
    return np.stack([base + delta, base - delta], -1), np.stack([ok, ok], -1)


def sp3(k, p, c, d):
    """Subproblem 3: the angles with :math:`|c - R(k,\\theta) p| = d`."""
    pk, ck = dot(k, p), dot(k, c)
    pp = p - k * pk[..., None]
    cp = c - k * ck[..., None]
    # |c - Rp|^2 = (ck - pk)^2 + |cp|^2 + |pp|^2 - 2 cp . R pp
    rhs = 0.5 * ((ck - pk) ** 2 + dot(cp, cp) + dot(pp, pp) - d**2)
    return _sincos(dot(cp, pp), dot(cp, np.cross(k, pp)), rhs)


def sp4(k, x, u, c):
    """Subproblem 4: the angles with :math:`u \\cdot R(k,\\theta) x = c`."""
    xk = dot(k, x)
    xp = x - k * xk[..., None]
    return _sincos(dot(u, xp), dot(u, np.cross(k, xp)), c - dot(u, k) * xk)


def sp2(k1, k2, p, q):
    """Subproblem 2: :math:`R(k_1,\\theta_1) R(k_2,\\theta_2) p = q`, two solutions stacked on
    the last axis of ``theta1`` and ``theta2``."""
    c12 = dot(k1, k2)
    den = 1.0 - c12**2
    a1, a2 = dot(k1, q), dot(k2, p)
    alpha = (a1 - c12 * a2) / den
    beta = (a2 - c12 * a1) / den
    n = np.cross(k1, k2)
    g2 = (dot(p, p) - alpha**2 - beta**2 - 2 * alpha * beta * c12) / den
    ok = g2 >= -1e-9 * np.maximum(dot(p, p), 1e-30)
    g = np.sqrt(np.maximum(g2, 0.0))
    zs = [alpha[..., None] * k1 + beta[..., None] * k2 + s * g[..., None] * n for s in (1.0, -1.0)]
    z = np.stack(zs, -2)  # (..., 2, 3)
    t2 = sp1(k2[..., None, :] if np.ndim(k2) > 1 else k2, p[..., None, :], z)
    t1 = sp1(k1[..., None, :] if np.ndim(k1) > 1 else k1, z, q[..., None, :])
    return t1, t2, np.stack([ok, ok], -1)
