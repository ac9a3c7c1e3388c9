"""A tighter lower bound on the node potential of a paired-axes arm (Baxter) at one sample of
its searched joint: where the elbow can be, not only the circle it lies on.

The 6R's points ``A`` (axes 1, 2 meet), ``B`` (axes 3, 4) and ``C`` (axes 5, 6) keep their
distances ``r_A = |B - A|`` and ``r_C = |C - B|``. At a sample, ``A`` and axis 1 are placed by
the searched joint and ``C`` by the target, so ``B`` lies on the circle of the two spheres:
``B(phi) = c + rho (cos phi e_1 + sin phi e_2)``. That circle is all that
:mod:`catenary_pin.decode.potential_bound` knows of it.

But ``B - A = R_1 R_2 (B_0 - A)``. Turning about axis 2 keeps its angle ``theta_2`` to that
axis, and axis 2 keeps its angle ``theta_12`` to axis 1. So the angle of ``B - A`` to axis 1 lies
in ``[|theta_12 - theta_2|, theta_12 + theta_2]``. On Baxter, ``B`` lies 0.19 rad off axis 2
(the upper arm's roll), so this is a narrow band about the plane normal to axis 1. It cuts the
circle in a few short arcs, and every configuration's ``B`` lies on one of them.

With ``e_1`` against the field's part across the circle, ``f . B(phi) = f . c - rho |f_perp| cos
phi`` grows with ``|phi|``. Its least over the arcs is at ``phi = 0`` where that point lies in
the band. Elsewhere it is at the arcs' end nearest 0. Each end solves ``w_1 . (B(phi) - A) = r_A
cos theta``, a sinusoid in ``phi``. Where the circle misses the band, no configuration exists
at the sample, and the bound is infinite.

The other nodes (``A``, ``C``, the tip) are exact at a sample. The bound is their potential plus
that least, so it holds only when the 6R's nodes are exactly these four
(:func:`band_constants` says whether).
"""

from __future__ import annotations

import math

import numpy as np

from catenary_pin._numba_cache import jit
from catenary_pin.decode.six_r_subproblems import _add, _d, _lc, _mv, _sub, _v, _x

_jit = jit(nogil=True, fastmath=False)

#: Widening of the band's cosines and of the spheres' meeting (rounding, and the pose error
#: of a candidate the scan still polishes): far below any potential difference that matters.
SLACK = 1e-7
#: Constants (after the paired search's 64): whether the bound applies, ``r_A``, ``r_C``, the
#: band's least and greatest cosine.
BAND = 64
SIZE = 5


def band_constants(points, axes, node_home, tip_home, tol: float = 1e-9) -> np.ndarray:
    """The bound's constants of a paired 6R with points ``A, B, C`` and axes (6, 3), whose
    nodes are ``node_home`` (in the order the scan keeps them) and tip ``tip_home``: zeros
    (the bound off) unless those nodes are ``A``, ``B``, ``C`` and the tip."""
    A, B, C = (np.asarray(points[i], float) for i in range(3))
    out = np.zeros(SIZE)
    want = np.array([A, B, C, tip_home])
    if np.shape(node_home) != want.shape or not np.allclose(node_home, want, atol=tol, rtol=0):
        return out
    w1, w2 = np.asarray(axes[0], float), np.asarray(axes[1], float)
    p = B - A
    t12 = math.acos(float(np.clip(w1 @ w2, -1.0, 1.0)))
    t2 = math.acos(float(np.clip(w2 @ p / np.linalg.norm(p), -1.0, 1.0)))
    out[:] = (1.0, np.linalg.norm(p), np.linalg.norm(C - B), math.cos(t12 + t2) - SLACK,
              math.cos(abs(t12 - t2)) + SLACK)
    return out


@_jit
def _ends(al, b1, b2, m, best):
    """The least ``|phi|`` (wrapped) below ``best`` where ``al + b1 cos phi + b2 sin phi = m``."""
    R = math.sqrt(b1 * b1 + b2 * b2)
    if R == 0.0 or abs(m - al) > R:
        return best
    psi, dl = math.atan2(b2, b1), math.acos((m - al) / R)
    for phi in (psi + dl, psi - dl):
        best = min(best, abs(math.pi - ((math.pi - phi) % (2.0 * math.pi))))
    return best


@_jit
def band_target(T, p, F, P):
    """What a target fixes for every sample: ``C`` placed by the last link ``T`` (a rotation,
    9 row-major, and a translation), and the potential of ``C`` and of the tip at ``p``."""
    C = _add(_mv(T[0], _v(P, 24)), T[1])
    return C, _d(_v(F, 6), C) + _d(_v(F, 9), (p[0], p[1], p[2]))


@_jit
def band_bound(G, target, F, P):
    """The least node potential ``sum_k F[k] . x_k`` of the nodes ``A``, ``B``, ``C``, tip
    over every configuration at a sample: ``G`` places axis 1 (the searched joint's motion: a
    rotation, 9 row-major, and a translation), ``target`` is :func:`band_target`'s, ``P`` the
    paired search's constants. Infinite where the elbow's circle misses its band."""
    C, fixed = target
    A = _add(_mv(G[0], _v(P, 18)), G[1])
    w1 = _mv(G[0], _v(P, 0))
    rA, rC, klo, khi = P[BAND + 1], P[BAND + 2], P[BAND + 3], P[BAND + 4]
    e = _sub(C, A)
    d = math.sqrt(_d(e, e))
    if d == 0.0:
        return -math.inf  # the circle is undefined: no bound
    eh = _lc(1.0 / d, e, 0.0, e)
    h = (d * d + rA * rA - rC * rC) / (2.0 * d)
    rho2 = rA * rA - h * h
    if rho2 < -SLACK * max(rA * rA, 1.0):
        return math.inf  # the spheres do not meet: no configuration here
    rho = math.sqrt(max(rho2, 0.0))
    c = _lc(1.0, A, h, eh)
    f = _v(F, 3)
    fp = _lc(1.0, f, -_d(f, eh), eh)
    nf = math.sqrt(_d(fp, fp))
    base = _d(_v(F, 0), A) + fixed + _d(f, c)
    if nf <= 1e-12:  # the potential is flat on the circle
        return base
    e1 = _lc(-1.0 / nf, fp, 0.0, fp)
    e2 = _x(eh, e1)
    al, b1, b2 = _d(w1, _sub(c, A)), rho * _d(w1, e1), rho * _d(w1, e2)
    k0 = (al + b1) / rA
    if klo <= k0 <= khi:
        return base - rho * nf
    phi = _ends(al, b1, b2, klo * rA, math.inf)
    phi = _ends(al, b1, b2, khi * rA, phi)
    if phi == math.inf:
        return math.inf  # the circle misses the band
    return base - rho * nf * math.cos(phi)
