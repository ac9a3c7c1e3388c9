"""The small pieces of geometry every stage shares, each written once.

The compiled kernel (:mod:`catenary_pin.decode.kernel`) has its own scalar copies of a few of
these, since numba code cannot call them; the tests compare the two paths.
"""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin

TWO_PI = 2 * np.pi
_EX = np.array([1.0, 0.0, 0.0])
_EY = np.array([0.0, 1.0, 0.0])


def norm(v) -> float:
    return math.sqrt(float(v @ v))


def unit(v: np.ndarray) -> np.ndarray:
    """``v / |v|``, or ``v`` itself when it is zero."""
    n = np.linalg.norm(v)
    return v / n if n > 0 else v


def cross(a, b) -> np.ndarray:
    """Cross product of two 3-vectors (numpy's general ``cross`` costs ~10x more here)."""
    return np.array([a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2],
                     a[0] * b[1] - a[1] * b[0]])


def rot(axis: np.ndarray, angle: float) -> np.ndarray:
    """Rotation by ``angle`` about the unit ``axis`` (Rodrigues, through Pinocchio's exp3)."""
    return pin.exp3(np.asarray(axis) * angle)


def wrap(a):
    """Angles into ``[-pi, pi)``."""
    return (np.asarray(a) + np.pi) % TWO_PI - np.pi


def perpendicular(v: np.ndarray, hint: np.ndarray | None = None) -> np.ndarray:
    """A unit vector orthogonal to ``v`` (2-D or 3-D).

    Along the part of ``hint`` orthogonal to ``v`` when it has one. Otherwise one fixed rule,
    which every decoder (numpy and compiled) reads angles against: in 3-D, ``v x e_x``, or
    ``v x e_y`` when ``v`` is within 30 degrees of ``e_x``; in 2-D, ``v`` turned by +90 degrees.
    """
    v = np.asarray(v, dtype=float)
    if not norm(v) > 0:  # a zero (or NaN) vector: every direction is orthogonal to it
        return np.eye(len(v))[0]
    if hint is not None:
        u = unit(v)
        h = hint - (hint @ u) * u
        if np.linalg.norm(h) > 1e-9:
            return unit(h)
    if len(v) == 2:
        return unit(np.array([-v[1], v[0]]))
    x = cross(v, _EX)
    if norm(x) < 0.5 * norm(v):
        x = cross(v, _EY)
    return x / norm(x)


def sphere_circle(c1: np.ndarray, c2: np.ndarray, r1: float, r2: float,
                  slack: float = 0.0,
                  clamp: bool = False) -> tuple[np.ndarray, np.ndarray, float] | None:
    r"""The circle where the spheres :math:`|x - c_1| = r_1` and :math:`|x - c_2| = r_2` meet.

    With :math:`d = |c_2 - c_1|` and :math:`z = (c_2 - c_1)/d`, the circle has centre
    :math:`c_1 + h z` and radius :math:`\rho = \sqrt{r_1^2 - h^2}` in the plane normal to
    :math:`z`, where :math:`h = (r_1^2 - r_2^2 + d^2)/(2d)`. In 2-D the "circle" is the pair of
    points :math:`c_1 + h z \pm \rho z_\perp`. Returns ``(centre, z, rho)``, or None when the
    spheres do not meet (``slack`` admits a distance a few ulps beyond a stretched or folded
    pair: on the boundary, not beyond it) or are concentric. With ``clamp``, spheres that do not
    meet give the point circle (``rho = 0``) at the same ``h``.
    """
    z = c2 - c1
    d = norm(z)
    if d < 1e-12 or (not clamp and (d > r1 + r2 + slack or d < abs(r1 - r2) - slack)):
        return None
    z = z / d
    h = (r1 * r1 - r2 * r2 + d * d) / (2 * d)
    return c1 + h * z, z, math.sqrt(max(r1 * r1 - h * h, 0.0))


def point_on_circle(centre: np.ndarray, z: np.ndarray, rho: float,
                    toward: np.ndarray) -> np.ndarray | None:
    """The point of the circle ``(centre, z, rho)`` nearest to the direction ``toward`` (taken
    orthogonally to ``z``); None when ``toward`` is parallel to ``z``."""
    radial = toward - (toward @ z) * z
    n = norm(radial)
    if n < 1e-12:
        return None
    return centre + rho * radial / n


def pose_error(M: pin.SE3, position: np.ndarray,
               rotation: np.ndarray | None) -> tuple[float, float]:
    """Position error ``|t - p|`` and attitude error ``|log3(R^T R_target)|`` (rad; 0 without a
    target attitude) of the placement ``M``."""
    pos_err = float(np.linalg.norm(M.translation - position))
    if rotation is None:
        return pos_err, 0.0
    return pos_err, float(np.linalg.norm(pin.log3(M.rotation.T @ rotation)))
