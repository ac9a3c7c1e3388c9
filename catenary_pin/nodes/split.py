"""Held intermediate nodes: the admissibility fallback after Proposition 4 and Remark 2.

The paper's forces stretch a chain whose links are comparable (Proposition 4's assumption: each
link shorter than the sum of any other two); Remark 2 adds a pair for one long link. Neither is a
guarantee. What is: a chain held at its two ends is the concatenation of two sub-chains that meet
at a node ``k``, and the target is reachable if and only if some point ``X`` is at a distance
from the start inside the first sub-chain's annulus ``[inner, outer]`` and at a distance from
the end inside the second's (the reachable set of a concatenation is the Minkowski sum of the
annuli). So when a link stays slack, one end of the slack link is held at such a point, chosen
well inside both annuli and near where the relaxed optimum put it, and the convex problem is
solved again with the node held, each stretch between held nodes getting its own Proposition 4
and Remark 2 forces (:func:`~catenary_pin.nodes.fields.segment_forces`). A stretch of one link
is stretched by construction and a stretch of two by the corner force, so at most ``n - 1``
holds settle every reachable target of a free chain (:meth:`~catenary_pin.ik.context.SolveContext.
admissible` documents the search when constraints are present).
"""

from __future__ import annotations

import math

import numpy as np

from catenary_pin.geometry import perpendicular, point_on_circle, sphere_circle, unit

#: The split radii: how far from the relaxed optimum's distances towards the middle of the
#: feasible radii, in the order tried (a fraction of the largest margin available): near the
#: field's choice first, then well inside both annuli.
MARGINS = (0.2, 0.6, 0.95)


def annulus(lengths) -> tuple[float, float]:
    """The distances a chain of ``lengths`` spans between its ends: ``[inner, outer]``."""
    L = np.asarray(lengths, dtype=float)
    total = float(L.sum())
    return max(0.0, 2.0 * float(L.max()) - total), total


def split_radii(D: float, first, second, want: tuple[float, float], margin: float,
                n_grid: int = 121) -> tuple[float, float] | None:
    """Distances ``(rho1, rho2)`` of a held node from the ends of its stretch (``D`` apart):
    ``rho1`` in the annulus of the ``first`` sub-chain, ``rho2`` in the ``second``'s, and a
    triangle with ``D``. Among the pairs whose margin to those bounds is at least ``margin`` times
    the largest available, the nearest to ``want``. None when no pair exists (the stretch cannot
    reach)."""
    i1, o1 = annulus(first)
    i2, o2 = annulus(second)
    scale = max(o1 + o2, 1e-300)
    tol = 1e-12 * scale
    best = []
    for r1 in np.linspace(i1, o1, n_grid if o1 - i1 > tol else 1):
        lo, hi = max(i2, abs(D - r1)), min(o2, D + r1)
        if lo > hi + tol:
            continue
        hi = max(hi, lo)
        for r2 in np.linspace(lo, hi, 21 if hi - lo > tol else 1):
            m = [r1 - i1, o1 - r1] if o1 - i1 > tol else []
            m += [r2 - i2, o2 - r2] if o2 - i2 > tol else []
            if D > tol:  # the triangle's sides (a degenerate triangle is allowed at full stretch)
                m += [(r1 + r2 - D) / math.sqrt(2), (D - abs(r1 - r2)) / math.sqrt(2)]
            best.append((min(m) if m else 0.0, r1, r2))
    if not best:
        return None
    top = max(b[0] for b in best)
    ok = [b for b in best if b[0] >= margin * top - tol]
    _, r1, r2 = min(ok, key=lambda b: (b[1] - want[0]) ** 2 + (b[2] - want[1]) ** 2)
    return float(r1), float(r2)


def split_point(A: np.ndarray, B: np.ndarray, first, second, near: np.ndarray,
                pull: np.ndarray, margin: float = 0.5, mirror: bool = False):
    """A point for the node between the sub-chains ``first`` (from ``A``) and ``second`` (to
    ``B``): on the circle of the radii of :func:`split_radii`, nearest to ``near`` (the relaxed
    optimum's node), or on the other side with ``mirror``. None when the stretch cannot reach."""
    A, B, near = (np.asarray(v, dtype=float) for v in (A, B, near))
    D = float(np.linalg.norm(B - A))
    radii = split_radii(D, first, second, (float(np.linalg.norm(near - A)),
                                           float(np.linalg.norm(near - B))), margin)
    if radii is None:
        return None
    r1, r2 = radii
    side = near - A
    if D < 1e-12 * max(1.0, r1 + r2):
        # The stretch's ends coincide: any point at distance r1 (= r2); towards the relaxed node.
        u = unit(side) if np.linalg.norm(side) > 1e-12 else unit(-pull) if np.any(pull) else \
            np.eye(len(A))[0]
        return A + r1 * (-u if mirror else u)
    centre, z, rho = sphere_circle(A, B, r1, r2, clamp=True)
    radial = side - (side @ z) * z
    if np.linalg.norm(radial) < 1e-9 * max(1.0, r1):
        radial = perpendicular(z, -np.asarray(pull, dtype=float))
    if mirror:
        radial = -radial
    if len(A) == 2:
        return centre + rho * unit(radial)
    p = point_on_circle(centre, z, rho, radial)
    return p if p is not None else centre + rho * perpendicular(z)


def inside_annuli(X, A, B, first, second, tol: float) -> bool:
    """Whether ``X`` is a valid held point between ``A`` and ``B``: its distances inside the
    annuli of the sub-chains ``first`` and ``second`` (up to ``tol``)."""
    (i1, o1), (i2, o2) = annulus(first), annulus(second)
    r1, r2 = float(np.linalg.norm(X - A)), float(np.linalg.norm(X - B))
    return i1 - tol <= r1 <= o1 + tol and i2 - tol <= r2 <= o2 + tol


def _radius_grid(D, first, second, n1: int = 41, n2: int = 21):
    """Pairs ``(rho1, rho2, margin)`` over the feasible split radii (see :func:`split_radii`)."""
    i1, o1 = annulus(first)
    i2, o2 = annulus(second)
    tol = 1e-12 * max(o1 + o2, 1e-300)
    out = []
    for r1 in np.linspace(i1, o1, n1 if o1 - i1 > tol else 1):
        lo, hi = max(i2, abs(D - r1)), min(o2, D + r1)
        if lo > hi + tol:
            continue
        hi = max(hi, lo)
        for r2 in np.linspace(lo, hi, n2 if hi - lo > tol else 1):
            m = [r1 - i1, o1 - r1] if o1 - i1 > tol else []
            m += [r2 - i2, o2 - r2] if o2 - i2 > tol else []
            if D > tol:
                m += [(r1 + r2 - D) / math.sqrt(2), (D - abs(r1 - r2)) / math.sqrt(2)]
            out.append((float(r1), float(r2), min(m) if m else 0.0))
    return out


def _circle_points(A, B, r1, r2, rows_eq, near, pull, n_angles: int = 24):
    """Points at distances ``r1`` from ``A`` and ``r2`` from ``B`` that meet the first equality
    row exactly (3-D: the circle cut by its plane), else a ring of them (the nearest to ``near``
    first)."""
    D = float(np.linalg.norm(B - A))
    if D < 1e-12:
        return []
    centre, z, rho = sphere_circle(A, B, r1, r2, clamp=True)
    if len(A) == 2:
        e = perpendicular(z)
        return [centre + rho * e, centre - rho * e]
    e1 = perpendicular(z, near - centre if np.linalg.norm(near - centre) > 1e-12 else -pull)
    e2 = np.cross(z, e1)
    if rows_eq:
        n, o = rows_eq[0]
        a, b, c = rho * (n @ e1), rho * (n @ e2), o - n @ centre
        r = math.hypot(a, b)
        if r < 1e-12 or abs(c) > r:
            return []
        phi, t = math.atan2(b, a), math.acos(max(-1.0, min(1.0, c / r)))
        return [centre + rho * (math.cos(phi + s * t) * e1 + math.sin(phi + s * t) * e2)
                for s in (1.0, -1.0)]
    ang = np.linspace(0.0, 2 * np.pi, n_angles, endpoint=False)
    return [centre + rho * (math.cos(t) * e1 + math.sin(t) * e2) for t in ang]


def constrained_points(A, B, first, second, near, pull, rows_eq, rows_in, margin: float,
                       tol: float) -> list:
    """Held points for a node bound by linear rows ``(normal, offset)`` of its own (equalities
    ``rows_eq``, inequalities ``rows_in``): on the split circles of :func:`split_radii`'s radii,
    meeting every row within ``tol``. In 3-D a circle is cut by the first equality's plane; in
    2-D, where a circle is a pair of points, the radius ``rho2`` is solved for on the line (a
    sign change on the radii grid, then bisection). Ordered by preference: radii with at least
    ``margin`` times the best margin first, then nearest to ``near``."""
    A, B, near = (np.asarray(v, dtype=float) for v in (A, B, near))
    pull = np.asarray(pull, dtype=float)
    D = float(np.linalg.norm(B - A))
    grid = _radius_grid(D, first, second)
    if not grid:
        return []
    found = []  # (margin, point)
    if len(A) == 2 and rows_eq:
        n, o = rows_eq[0]
        by_r1: dict[float, list] = {}
        for r1, r2, mg in grid:
            by_r1.setdefault(r1, []).append((r2, mg))
        for r1, row in by_r1.items():
            for side in (1.0, -1.0):
                def f(r2, r1=r1, side=side):
                    c, z, rho = sphere_circle(A, B, r1, r2, clamp=True)
                    return n @ (c + side * rho * perpendicular(z)) - o
                vals = [(r2, mg, f(r2)) for r2, mg in row]
                for (ra, ma, fa), (rb, mb, fb) in zip(vals[:-1], vals[1:], strict=True):
                    if fa == 0.0 or fa * fb < 0:
                        lo, hi = ra, rb
                        for _ in range(60):
                            mid = 0.5 * (lo + hi)
                            if f(lo) * f(mid) <= 0:
                                hi = mid
                            else:
                                lo = mid
                        r2 = 0.5 * (lo + hi)
                        c, z, rho = sphere_circle(A, B, r1, r2, clamp=True)
                        found.append((min(ma, mb), c + side * rho * perpendicular(z)))
                if len(row) == 1 and abs(vals[0][2]) <= tol:
                    c, z, rho = sphere_circle(A, B, r1, row[0][0], clamp=True)
                    found.append((row[0][1], c + side * rho * perpendicular(z)))
    else:
        for r1, r2, mg in grid:
            for X in _circle_points(A, B, r1, r2, rows_eq, near, pull):
                found.append((mg, X))
    ok = [(mg, X) for mg, X in found
          if all(abs(n @ X - o) <= tol for n, o in rows_eq)
          and all(n @ X - o <= tol for n, o in rows_in)]
    if not ok:
        return []
    top = max(mg for mg, _ in ok)
    ok.sort(key=lambda c: (c[0] < margin * top - 1e-12, float(np.linalg.norm(c[1] - near))))
    return [X for _, X in ok]
