"""A lower bound on a searched arm's node potential at one sample of its searched joints,
before the 6R behind them is solved: the compiled scan
(:mod:`catenary_pin.decode.searched_pose`) takes the samples in the order of this bound and
stops once it reaches the best potential found, which no sample left can then beat.

The 6R's joints are ``o .. n - 1``. A point on a joint's axis is fixed in both links that the
joint joins. So node ``x_k``, carried by joint ``j``, keeps its distance to a point ``a`` on axis
``o`` (placed by the sample) within ``[l_a, r_a]`` over the angles of joints ``o + 1 .. j``
inside their limits, and to a point ``b`` on the last axis (placed by the target) within
``[l_b, r_b]`` over joints ``j + 1 .. n - 2``. Across one joint the squared distance of two
points is ``A + B cos t + C sin t``, whose least and greatest over the joint's range are exact;
across more, the bounds go through points on the axes in between (``_Reach``). So ``x_k``
lies in the lens of two balls, and for the field row ``f`` the least of ``f . x`` over it is one
of

- ``f . (a - r_a u)`` or ``f . (b - r_b u)``, ``u = f / |f|``, where that point lies in the
  other ball;
- else ``f . c - rho |f - (f . n) n|`` on the circle where the spheres meet (centre ``c``,
  normal ``n``, radius ``rho``).

A node carried by joint ``o`` lies on a circle about axis ``o``, and one carried by joint
``n - 2`` on a circle about axis ``n - 1`` fixed to the target: each term is the least over the
arc inside the other ball. One carried by the last joint is placed by the target. The bound
holds for every configuration at the sample inside the limits (the scan chooses among those
only); where the shells cannot meet (further apart, or nearer, than a pose error of ``far``
allows), the sample has no solution inside the limits, and the bound is infinite.
"""

from __future__ import annotations

import math

import numpy as np

from catenary_pin._numba_cache import jit
from catenary_pin.decode.six_r_subproblems import _add, _d, _lc, _mv, _sub, _v, _x

_jit = jit(nogil=True, fastmath=False)

#: Per node: its kind; a point ``a`` on axis ``o`` and its radius; a point ``b`` on the last axis
#: (or the node itself, where the target places it) and its radius; a circle's centre, axis
#: and radius; the slack of an empty set; the inner radii about ``a`` and ``b``.
TIP, FIRST, LAST, LENS = 1.0, 2.0, 3.0, 4.0
B_STRIDE = 19


def _feet(w1, r1, w2, r2) -> tuple[np.ndarray, np.ndarray]:
    """Points on the axis lines ``(w1, r1)`` and ``(w2, r2)`` at their common perpendicular
    (parallel axes: ``r1`` and its foot on the second)."""
    c = np.cross(w1, w2)
    d = r2 - r1
    if c @ c < 1e-18:
        return r1, r1 + (d - (d @ w2) * w2)
    return (r1 + np.cross(d, w2) @ c / (c @ c) * w1,
            r2 + np.cross(d, w1) @ c / (c @ c) * w2)


def _in_range(t, lo, hi) -> bool:
    """Whether some 2 pi shift of angle ``t`` lies in ``[lo, hi]``."""
    return bool(t + np.ceil((lo - t) / (2 * np.pi)) * 2 * np.pi <= hi)


class _Reach:
    """Bounds on the distance between a point fixed in link ``j`` (moved by joints up to
    ``j``) and one fixed in link ``m > j``, over the angles of joints ``j + 1 .. m`` inside
    their limits (widened by ``margin``).

    Across one joint (``m = j + 1``) the squared distance is ``A + B cos t + C sin t``; its
    least and greatest over the joint's range are exact. Across more, a point ``z`` on an
    axis ``i`` in between is fixed in links ``i - 1`` and ``i``: ``|x - y|`` is at most
    ``|x - z| + |z - y|`` (joints ``j + 1 .. i - 1`` and ``i + 1 .. m``) and at least either
    least distance less the other's greatest. ``z`` is taken among the feet of the common
    perpendiculars on that axis and the feet of ``x`` and ``y``, the tightest kept. A point on
    the axis of the joint after its link is fixed in the next link too (an elbow's distance
    from the shoulder then depends on the elbow alone, and takes its limits)."""

    def __init__(self, axes, points, lo, hi, margin):
        self.w, self.r, n = np.asarray(axes), np.asarray(points), len(axes)
        self.lo, self.hi = np.asarray(lo, float) - margin, np.asarray(hi, float) + margin
        self.feet = [[] for _ in range(n)]
        for i in range(n - 1):
            a, b = _feet(axes[i], points[i], axes[i + 1], points[i + 1])
            self.feet[i].append(a)
            self.feet[i + 1].append(b)
        self._memo = {}

    def on(self, i, x):
        """The foot of ``x`` on axis ``i``."""
        return self.r[i] + ((x - self.r[i]) @ self.w[i]) * self.w[i]

    def _on_axis(self, i, x) -> bool:
        return bool(np.linalg.norm(x - self.on(i, x)) <= 1e-9)

    def _joint(self, x, y, m) -> tuple[float, float]:
        w, r = self.w[m], self.r[m]
        u, v = x - r, y - r
        va = (v @ w) * w
        A, B, C = u @ u + v @ v - 2 * (u @ va), -2 * (u @ (v - va)), -2 * (u @ np.cross(w, v))
        rho, t0 = np.hypot(B, C), np.arctan2(C, B)  # A + rho cos(t - t0)
        lo, hi = self.lo[m], self.hi[m]
        if not (np.isfinite(lo) and np.isfinite(hi)) or hi - lo >= 2 * np.pi:
            return np.sqrt(max(A - rho, 0.0)), np.sqrt(A + rho)
        ends = [A + B * np.cos(t) + C * np.sin(t) for t in (lo, hi)]
        top = A + rho if _in_range(t0, lo, hi) else max(ends)
        bottom = A - rho if _in_range(t0 + np.pi, lo, hi) else min(ends)
        return np.sqrt(max(bottom, 0.0)), np.sqrt(max(top, 0.0))

    def __call__(self, x, j, y, m) -> tuple[float, float]:
        """(least, greatest) distance."""
        if m <= j:
            d = float(np.linalg.norm(x - y))
            return d, d
        if self._on_axis(j + 1, x):  # fixed in link j + 1 as well
            return self(x, j + 1, y, m)
        if self._on_axis(m, y):  # fixed in link m - 1 as well
            return self(x, j, y, m - 1)
        key = (j, m, *np.round(x, 12), *np.round(y, 12))
        if key not in self._memo:
            if m == j + 1:
                self._memo[key] = self._joint(x, y, m)
            else:
                least, most = 0.0, np.inf
                for i in range(j + 2, m + 1):
                    for z in (*self.feet[i], self.on(i, x), self.on(i, y)):
                        (l1, h1), (l2, h2) = self(x, j, z, i - 1), self(z, i, y, m)
                        least, most = max(least, l1 - h2, l2 - h1), min(most, h1 + h2)
                self._memo[key] = (least, most)
        return self._memo[key]


def bound_rows(axes, points, lo, hi, o, node_joint, home, tip, far) -> np.ndarray:
    """The rows (one per node carried by the 6R, in order) that :func:`lower_bound` reads:
    ``axes``, ``points`` the whole chain's axis lines at angles 0, ``lo``, ``hi`` its limits,
    ``o`` the searched joints, ``node_joint`` the chain joint carrying each of these nodes,
    ``home`` their places at 0, ``tip`` the tip's position at 0. ``far``: the largest pose
    error (largest entry) of a configuration that counts as a solution; shells further apart
    than that allows mark the sample as having none. ``a`` (on axis ``o``) and ``b`` (on the
    last axis) are each the foot, or the node's own foot, that gives the smaller radius."""
    n, reach = len(axes), _Reach(axes, points, lo, hi, 1e-6)
    rows = np.zeros((len(node_joint), B_STRIDE))
    for k, (j, x) in enumerate(zip(node_joint, home, strict=True)):
        row = rows[k]
        if j == n - 1:
            row[0], row[5:8] = TIP, x
            continue
        # a: fixed in link o, so joints o + 1 .. j; b: fixed in link n - 2, so j + 1 .. n - 2
        (la, ra), a = min(((reach(z, o, x, j), z) for z in (*reach.feet[o], reach.on(o, x))),
                          key=lambda t: t[0][1])
        (lb, rb), b = min(((reach(x, j, z, n - 2), z) for z in (*reach.feet[n - 1],
                                                                 reach.on(n - 1, x))),
                          key=lambda t: t[0][1])
        row[0] = FIRST if j == o else LAST if j == n - 2 else LENS
        row[1:4], row[4], row[5:8], row[8], row[17], row[18] = a, ra, b, rb, la, lb
        if j in (o, n - 2):
            i = o if j == o else n - 1
            c = reach.on(i, x)
            row[9:12], row[12:15], row[15] = c, axes[i], np.linalg.norm(x - c)
        # a pose within far moves a point y of the last link by far (sqrt 3 + 3 |y - tip|)
        # at most: b, and the points of a circle about the last axis
        row[16] = far * (2.0 + 3.0 * (np.linalg.norm(b - tip) + np.linalg.norm(x - tip)
                                      + row[15]))
    return rows


@_jit
def _circle_min(f, c, w, rho):
    g = _lc(1.0, f, -_d(f, w), w)
    return _d(f, c) - rho * math.sqrt(_d(g, g))


@_jit
def _arc_min(f, c, w, rho, m, r, inner):
    """The least ``f . x`` over the circle (centre ``c``, unit normal ``w``, radius ``rho``)
    within the ball (``m``, ``r``); infinite where none of it is, or where all of it lies
    within ``inner`` of ``m``."""
    e = _sub(c, m)
    h = _lc(1.0, e, -_d(e, w), w)  # in the circle's plane: |x - m|^2 grows along h
    nh, kap = math.sqrt(_d(h, h)), r * r - _d(e, e) - rho * rho
    if _d(e, e) - nh * nh + (rho + nh) ** 2 < inner * inner:
        return math.inf
    g = _lc(1.0, f, -_d(f, w), w)
    ng = math.sqrt(_d(g, g))
    if rho == 0.0 or nh == 0.0:  # the whole circle, or none of it, is inside
        return _d(f, c) - rho * ng if kap >= 2.0 * rho * nh else math.inf
    cap = kap / (2.0 * rho * nh)  # inside: the unit direction u of x - c has u . h / |h| <= cap
    if cap < -1.0:
        return math.inf
    if ng == 0.0 or cap >= 1.0 or -_d(g, h) / (ng * nh) <= cap:
        return _d(f, c) - rho * ng
    hu = _lc(1.0 / nh, h, 0.0, h)  # the arc's ends: u = cap hu +- sqrt(1 - cap^2) (w x hu)
    hp, sn = _x(w, hu), math.sqrt(max(1.0 - cap * cap, 0.0))
    return _d(f, c) + rho * min(cap * _d(g, hu) + sn * _d(g, hp), cap * _d(g, hu) - sn * _d(g, hp))


@_jit
def _lens_min(f, a, ra, b, rb, slack, la, lb):
    e = _sub(b, a)
    dist = math.sqrt(_d(e, e))
    if dist > ra + rb + slack or dist + rb + slack < la or dist + ra + slack < lb:
        return math.inf  # the shells do not meet: no configuration at this sample
    nf = math.sqrt(_d(f, f))
    if nf == 0.0:
        return 0.0
    xa, xb = _lc(1.0, a, -ra / nf, f), _lc(1.0, b, -rb / nf, f)
    ea, eb = _sub(xa, b), _sub(xb, a)
    if _d(ea, ea) <= rb * rb:
        return _d(f, xa)
    if _d(eb, eb) <= ra * ra:
        return _d(f, xb)
    if dist >= ra + rb or dist == 0.0:  # apart by less than the slack
        return max(_d(f, xa), _d(f, xb))
    h = (dist * dist + ra * ra - rb * rb) / (2.0 * dist)
    nv = _lc(1.0 / dist, e, 0.0, e)
    return _circle_min(f, _lc(1.0, a, h, nv), nv, math.sqrt(max(ra * ra - h * h, 0.0)))


@_jit
def _at(M, B, b):
    return _add(_mv(M[0], _v(B, b)), M[1])


@_jit
def lower_bound(G, T, F, B, n):
    """The least node potential ``sum_k F[k] . x_k`` of the ``n`` nodes of rows ``B`` over
    every configuration at a sample: ``G`` places axis ``o`` (the searched joints' motion),
    ``T`` the last link (the target times the tip's inverse placement at 0); each a rotation
    (9, row-major) and a translation. Infinite where a node's set is empty for any
    configuration within ``far`` of the target (:func:`bound_rows`)."""
    out = 0.0
    for k in range(n):
        f, b = _v(F, 3 * k), B_STRIDE * k
        kind, slack = B[b], B[b + 16]
        if kind == TIP:
            out += _d(f, _at(T, B, b + 5))
        elif kind == LENS:
            out += _lens_min(f, _at(G, B, b + 1), B[b + 4], _at(T, B, b + 5), B[b + 8], slack,
                             B[b + 17], B[b + 18])
        elif kind == FIRST:  # the circle about axis o, in the shell about b
            out += _arc_min(f, _at(G, B, b + 9), _mv(G[0], _v(B, b + 12)), B[b + 15],
                            _at(T, B, b + 5), B[b + 8] + slack, B[b + 18] - slack)
        elif kind == LAST:  # the circle about the last axis, in the shell about a
            out += _arc_min(f, _at(T, B, b + 9), _mv(T[0], _v(B, b + 12)), B[b + 15],
                            _at(G, B, b + 1), B[b + 4] + slack, B[b + 17] - slack)
    return out


@_jit
def lower_bounds(Gr, Gt, Tr, Tt, F, B, n, out):
    """:func:`lower_bound` at many samples: ``Gr`` (k, 9) and ``Gt`` (k, 3) the searched
    joints' motions, ``Tr`` (9,) and ``Tt`` (3,) the last link's placement; into ``out``."""
    T = ((Tr[0], Tr[1], Tr[2], Tr[3], Tr[4], Tr[5], Tr[6], Tr[7], Tr[8]), (Tt[0], Tt[1], Tt[2]))
    for s in range(len(out)):
        g = Gr[s]
        G = ((g[0], g[1], g[2], g[3], g[4], g[5], g[6], g[7], g[8]),
             (Gt[s, 0], Gt[s, 1], Gt[s, 2]))
        out[s] = lower_bound(G, T, F, B, n)
