"""Held wrists of a position target, compiled: the candidates on the sphere of radius
:math:`r_3` about the tip (:func:`wrist_candidates`) and the first that decodes
(:func:`first_wrist`, :func:`decode_position_q`), as :mod:`catenary_pin.ik.srs_wrist` orders them.
"""

from __future__ import annotations

import math

import numpy as np

from catenary_pin.decode.branches import _field_elbow
from catenary_pin.decode.compiled import _EYE, FOUND, LIMITS, SINGULAR, UNREACHABLE, jit
from catenary_pin.decode.pose import _write_found, _write_q
from catenary_pin.decode.scan import _decode, decode_nodes
from catenary_pin.decode.vec import _add, _cross, _dot, _norm, _perpendicular, _scale, _sub, _v


@jit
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


@jit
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


@jit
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

