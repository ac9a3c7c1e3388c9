"""A tighter lower bound on the node potential of a searched arm at one sample of its searched
joints, where its 6R's nodes are two meeting points, an elbow and the tip (Baxter, Romeo): where
the elbow can be, not only the circle it lies on.

The 6R's axes 1 and 2 meet at ``A``, its axes 5 and 6 at ``C``; its elbow node ``B`` lies on
axis 3's line and is carried no further, so joints 1 and 2 alone move it, and ``B`` and ``C``
are both fixed in one link (one of them lies on axis 4's line: Baxter's ``B`` on axes 3 and 4,
Romeo's wrist centre on axes 4-6). So ``r_A = |B - A|`` and ``r_C = |C - B|`` are constant. At
a sample, ``A`` and axis 1 are placed by the searched joints and ``C`` by the target, so ``B``
lies on the circle of the two spheres: ``B(phi) = c + rho (cos phi e_1 + sin phi e_2)``. That
circle is all that :mod:`catenary_pin.decode.potential_bound` knows of it.

But ``B - A = R_1 R_2 (B_0 - A)``. Turning about axis 2 keeps its angle ``theta_2`` to that
axis, and axis 2 keeps its angle ``theta_12`` to axis 1. So the angle of ``B - A`` to axis 1 lies
in ``[|theta_12 - theta_2|, theta_12 + theta_2]``: a band about a cone. On Baxter ``B`` lies
0.19 rad off axis 2 (the upper arm's roll), a narrow band about the plane normal to axis 1; on
Romeo the elbow lies on axis 2 itself, normal to axis 1, and the band is that plane. It cuts the
circle in a few short arcs (Romeo: two points), and every configuration's ``B`` lies on one of
them.

With ``e_1`` against the field's part across the circle, ``f . B(phi) = f . c - rho |f_perp| cos
phi`` grows with ``|phi|``. Its least over the arcs is at ``phi = 0`` where that point lies in
the band. Elsewhere it is at the arcs' end nearest 0. Each end solves ``w_1 . (B(phi) - A) = r_A
cos theta``, a sinusoid in ``phi``. Where the circle misses the band, no configuration exists
at the sample, and the bound is infinite.

The other nodes (``A``, ``C``, the tip) are exact at a sample. The bound is their potential plus
that least, so it holds only when the 6R's nodes are exactly these four
(:func:`band_constants` checks the structure and says whether).
"""

from __future__ import annotations

import math

import numpy as np

from catenary_pin._numba_cache import jit
from catenary_pin.decode.six_r import _meet as _axes_meet
from catenary_pin.decode.six_r_subproblems import _add, _d, _lc, _mv, _sub, _v, _x

_jit = jit(nogil=True, fastmath=False)

#: Widening of the band's cosines and of the spheres' meeting (rounding, and the pose error
#: of a candidate the scan still polishes): far below any potential difference that matters.
SLACK = 1e-7
#: Constants: whether the bound applies, ``r_A``, ``r_C``, the band's least and greatest cosine,
#: axis 1, ``A`` and ``C`` at angles 0.
ON, R_A, R_C, K_LO, K_HI, W1, PA, PC = 0, 1, 2, 3, 4, 5, 8, 11
SIZE = 14


def _meet(w, r, i, j, tol):
    """The point where axis lines ``i`` and ``j`` meet, or None (parallel, or further apart
    than ``tol``)."""
    x, miss = _axes_meet(w, r, i, j)
    return np.asarray(x, float) if miss <= tol else None


def _off_line(x, w, r) -> float:
    d = x - r
    return float(np.linalg.norm(d - (d @ w) * w))


def band_constants(axes, points, node_joint, node_home, tip_home, tol: float = 1e-9) -> np.ndarray:
    """The bound's constants of a 6R with axis lines ``axes``, ``points`` (6, 3), whose nodes
    (in the order the scan keeps them) are carried by its joints ``node_joint`` (0-5) and sit
    at ``node_home`` at angles 0, and whose tip is ``tip_home``: zeros (the bound off) unless
    those nodes are ``A`` (axes 1, 2 meet), an elbow ``B`` moved by joints 1 and 2 alone, ``C``
    (axes 5, 6 meet) fixed in one link with ``B``, and the tip."""
    w, r = np.asarray(axes, float), np.asarray(points, float)
    out = np.zeros(SIZE)
    X, J = np.asarray(node_home, float), np.asarray(node_joint)
    if w.shape != (6, 3) or X.shape != (4, 3) or J.shape != (4,):
        return out
    A, C = _meet(w, r, 0, 1, tol), _meet(w, r, 4, 5, tol)
    if A is None or C is None:
        return out
    B = X[1]
    near = lambda a, b: bool(np.linalg.norm(a - b) <= tol)  # noqa: E731
    if not (near(X[0], A) and near(X[2], C) and near(X[3], np.asarray(tip_home, float))):
        return out
    # on axis 3's line and carried no further: joint 3 leaves it, so it is fixed in links 2
    # and 3 (1-based); C, on axes 5 and 6, in links 4-6, and in link 3 where it lies on axis 4
    moved_by_two = J[1] <= 2 and _off_line(B, w[2], r[2]) <= tol
    one_link = _off_line(B, w[3], r[3]) <= tol or _off_line(C, w[3], r[3]) <= tol
    if not (moved_by_two and one_link) or near(B, A):
        return out
    p = B - A
    t12 = math.acos(float(np.clip(w[0] @ w[1], -1.0, 1.0)))
    t2 = math.acos(float(np.clip(w[1] @ p / np.linalg.norm(p), -1.0, 1.0)))
    out[:PA] = (1.0, np.linalg.norm(p), np.linalg.norm(C - B), math.cos(t12 + t2) - SLACK,
                math.cos(abs(t12 - t2)) + SLACK, *w[0])
    out[PA:PA + 3], out[PC:PC + 3] = A, C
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
    C = _add(_mv(T[0], _v(P, PC)), T[1])
    return C, _d(_v(F, 6), C) + _d(_v(F, 9), (p[0], p[1], p[2]))


@_jit
def band_bound(G, target, F, P):
    """The least node potential ``sum_k F[k] . x_k`` of the nodes ``A``, ``B``, ``C``, tip
    over every configuration at a sample: ``G`` places axis 1 (the searched joint's motion: a
    rotation, 9 row-major, and a translation), ``target`` is :func:`band_target`'s, ``P`` the
    :func:`band_constants`' constants. Infinite where the elbow's circle misses its band."""
    C, fixed = target
    A = _add(_mv(G[0], _v(P, PA)), G[1])
    w1 = _mv(G[0], _v(P, W1))
    rA, rC, klo, khi = P[R_A], P[R_C], P[K_LO], P[K_HI]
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
