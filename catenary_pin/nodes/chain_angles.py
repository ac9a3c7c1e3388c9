"""A planar chain's joint angles from its nodes, compiled: the decoding of the planar and cart
steps' compiled path (:func:`planar_arm_angles`, :func:`nearest_angles`)."""

from __future__ import annotations

import math

import numpy as np

from catenary_pin._numba_cache import jit as _cached_jit

_jit = _cached_jit(nogil=True)


@_jit
def nearest_angles(angles, ref, lo, hi, revolute, slack):
    """:func:`catenary_pin.decode.angles.nearest_equivalent` (revolute joints shifted by 2 pi:
    inside the limits if possible, nearest to ``ref``) followed by
    :meth:`~catenary_pin.ik.context.SolveContext.finish`'s snap of a prismatic joint that a
    track bound left a rounding error (under ``slack``) outside its limit."""
    two_pi = 2.0 * math.pi
    out = np.empty_like(angles)
    for i in range(angles.shape[0]):
        a = angles[i]
        if not revolute[i]:
            if hi[i] < a < hi[i] + slack:
                a = hi[i]
            elif lo[i] - slack < a < lo[i]:
                a = lo[i]
            out[i] = a
            continue
        x = (ref[i] - a) / two_pi
        k0 = math.floor(x)
        f = x - k0
        if f > 0.5 or (f == 0.5 and k0 % 2 != 0):
            k0 += 1.0  # numpy's round: half to even
        best, key = a, math.inf
        for sh in (-1.0, 0.0, 1.0):
            c = a + (k0 + sh) * two_pi
            kk = (0.0 if lo[i] - 1e-9 <= c <= hi[i] + 1e-9 else 1e9) + abs(c - ref[i])
            if kk < key:
                best, key = c, kk
        out[i] = best
    return out




@_jit
def planar_arm_angles(nodes, phi0, signs):
    """:func:`catenary_pin.decode.planar.planar_angles` compiled: the relative joint angles of a
    planar chain from its node coordinates (m, 2), wrapped into ``[-pi, pi)``."""
    n = nodes.shape[0] - 1
    two_pi = 2.0 * math.pi
    out = np.empty(n)
    prev = 0.0
    for i in range(n):
        phi = math.atan2(nodes[i + 1, 1] - nodes[i, 1], nodes[i + 1, 0] - nodes[i, 0]) - phi0[i]
        out[i] = ((phi - prev) * signs[i] + math.pi) % two_pi - math.pi
        prev = phi
    return out
