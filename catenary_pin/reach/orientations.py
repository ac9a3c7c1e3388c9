"""Deterministic orientation sets: super-Fibonacci spirals over SO(3), or spins about a tool axis.

A reachability map asks, at each voxel, which of ``K`` attitudes the tool can take. The attitudes
must cover SO(3) evenly (so that the fraction reachable estimates the reachable measure) and be
the same set at every voxel and on every run (so that maps compare cell by cell). Both sets here
are closed-form sequences: no random numbers, no optimisation.
"""

from __future__ import annotations

import numbers

import numpy as np

from catenary_pin import InvalidArgumentError

# Constants of Alexa's super-Fibonacci spiral: phi = sqrt(2) and psi, the real root of
# psi^4 = psi + 4, are "maximally irrational" together, so the two angles never line up.
_PHI = np.sqrt(2.0)
_PSI = 1.533751168755204288118041


def super_fibonacci(n: int) -> np.ndarray:
    """``n`` unit quaternions ``(x, y, z, w)`` spread evenly over the 3-sphere (Alexa 2022).

    Sample :math:`i` (with :math:`s = i + 1/2`, :math:`t = s/n`) is

    .. math::

        r = \\sqrt{t},\\quad R = \\sqrt{1 - t},\\quad \\alpha = 2\\pi s/\\phi,\\quad
        \\beta = 2\\pi s/\\psi,\\qquad
        q_i = (r \\sin\\alpha,\\ r\\cos\\alpha,\\ R\\sin\\beta,\\ R\\cos\\beta),

    with :math:`\\phi = \\sqrt 2` and :math:`\\psi^4 = \\psi + 4`. The map
    :math:`t \\mapsto (\\sqrt t, \\sqrt{1-t})` makes the samples uniform for the Haar measure of
    :math:`S^3`, and the two irrational winding numbers spread them with a minimum separation of
    order :math:`n^{-1/3}` (the best possible rate in three dimensions). ``q`` and ``-q`` are the
    same rotation: the set covers SO(3) with about twice the density, which does not harm
    evenness.

    Parameters
    ----------
    n : int
        Number of samples, at least 1.

    Returns
    -------
    numpy.ndarray
        ``(n, 4)`` unit quaternions, scalar last.
    """
    n = _count(n, "n")
    s = np.arange(n, dtype=float) + 0.5
    t = s / n
    r, big_r = np.sqrt(t), np.sqrt(1.0 - t)
    alpha = 2.0 * np.pi * s / _PHI
    beta = 2.0 * np.pi * s / _PSI
    return np.stack([r * np.sin(alpha), r * np.cos(alpha),
                     big_r * np.sin(beta), big_r * np.cos(beta)], axis=1)


def quaternion_matrices(q: np.ndarray) -> np.ndarray:
    """Rotation matrices ``(N, 3, 3)`` of unit quaternions ``(N, 4)`` (``x, y, z, w``)."""
    q = np.asarray(q, dtype=float)
    q = q / np.linalg.norm(q, axis=1, keepdims=True)
    x, y, z, w = q.T
    return np.stack([
        np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)], axis=-1),
        np.stack([2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)], axis=-1),
        np.stack([2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)], axis=-1),
    ], axis=1)


def tool_axis_rotation(axis) -> np.ndarray:
    """A rotation whose third column (the tool z axis) is the unit vector along ``axis``.

    The first column is the world axis least aligned with ``axis``, made orthogonal to it, so the
    result is a smooth, deterministic function of ``axis`` away from those switches.
    """
    a = as_axis(axis, "tool_axis")
    e = np.eye(3)[int(np.argmin(np.abs(a)))]
    x = e - (e @ a) * a
    x /= np.linalg.norm(x)
    return np.column_stack([x, np.cross(a, x), a])


def orientation_set(k: int, tool_axis=None) -> np.ndarray:
    """The ``k`` attitudes of a reachability map, ``(k, 3, 3)`` proper rotations.

    Parameters
    ----------
    k : int
        Number of attitudes per voxel, at least 1.
    tool_axis : array_like of 3 floats, optional
        None: the super-Fibonacci set over all of SO(3) (:func:`super_fibonacci`). A direction
        :math:`a`: the attitudes whose tool z axis is :math:`a`, spun about it evenly,
        :math:`R_j = R_0\\,\\mathrm{Rot}_z(2\\pi j/k)` with :math:`R_0 e_z = a`
        (:func:`tool_axis_rotation`), for tasks such as drilling or picking from above, where
        the spin is free.

    Raises
    ------
    InvalidArgumentError
        ``k`` not a positive integer, or ``tool_axis`` not a non-zero finite 3-vector.
    """
    k = _count(k, "orientations")
    if tool_axis is None:
        return quaternion_matrices(super_fibonacci(k))
    r0 = tool_axis_rotation(tool_axis)
    theta = 2.0 * np.pi * np.arange(k) / k
    c, s = np.cos(theta), np.sin(theta)
    spin = np.zeros((k, 3, 3))
    spin[:, 0, 0], spin[:, 0, 1], spin[:, 1, 0], spin[:, 1, 1] = c, -s, s, c
    spin[:, 2, 2] = 1.0
    return r0 @ spin


def geodesic_distances(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Rotation angles between every ``a[i]`` and ``b[j]``, ``(len(a), len(b))``, radians.

    The angle of :math:`A^\\top B` is :math:`\\arccos((\\mathrm{tr}(A^\\top B) - 1)/2)`, and
    :math:`\\mathrm{tr}(A^\\top B) = \\sum_{rc} A_{rc} B_{rc}`.
    """
    tr = np.einsum("irc,jrc->ij", np.asarray(a, dtype=float), np.asarray(b, dtype=float))
    return np.arccos(np.clip((tr - 1.0) / 2.0, -1.0, 1.0))


def nearest_orientation(rotations: np.ndarray, orientations: np.ndarray) -> tuple[np.ndarray,
                                                                                    np.ndarray]:
    """Index of the nearest set member to each rotation and the angle to it.

    The nearest member maximises :math:`\\mathrm{tr}(R_k^\\top R)`, which is monotone in the
    geodesic distance, so no arccos is taken over the whole ``(N, K)`` table.
    """
    tr = np.einsum("nrc,krc->nk", np.asarray(rotations, dtype=float), orientations)
    k = np.argmax(tr, axis=1)
    best = tr[np.arange(len(k)), k]
    return k, np.arccos(np.clip((best - 1.0) / 2.0, -1.0, 1.0))


def as_axis(value, name: str) -> np.ndarray:
    """A unit 3-vector from ``value`` (non-zero, finite)."""
    try:
        a = np.asarray(value, dtype=float).reshape(-1)
    except (TypeError, ValueError, OverflowError):
        raise InvalidArgumentError(name, f"must be 3 finite numbers, got {value!r}") from None
    if a.shape != (3,) or not np.all(np.isfinite(a)) or np.linalg.norm(a) < 1e-12:
        raise InvalidArgumentError(name, f"must be 3 finite numbers, not all zero, got {value!r}")
    return a / np.linalg.norm(a)


def _count(value, name: str) -> int:
    if isinstance(value, bool) or not isinstance(value, numbers.Integral) or value < 1:
        raise InvalidArgumentError(name, f"must be a positive integer, got {value!r}")
    return int(value)
