r"""The exact search of a circle of configurations (the S-R-S elbow circle) among obstacles.

For a full-pose target of a spherical-revolute-spherical arm the shoulder S, the wrist W and the
tip are held; the only freedom left is the elbow on its circle (centre on S-W, radius
:math:`\rho`), parametrised by the arm angle :math:`\psi` with :math:`\psi = 0` the field's
optimum, :math:`E(\psi) = S + \mathrm{rot}(z, \psi)(E_0 - S)`, and the 8 decoding branches. The
field's cost :math:`c^\top E(\psi) = \text{const} - \rho\,|c_\perp| \cos\psi` grows with
:math:`|\psi|`, so the field-optimal collision-free point is the admissible :math:`\psi` of
smallest :math:`|\psi|`.

Let :math:`d(\psi)` be the smallest signed distance of the two moving capsules (S-E, E-W) to the
obstacles. The elbow moves by the chord :math:`2\rho\sin(|\Delta\psi|/2) \le \rho|\Delta\psi|`,
so (:mod:`catenary_pin.obstacles.capsules`) :math:`|d(\psi') - d(\psi)| \le \rho|\psi' - \psi|`:
one coal evaluation with :math:`d(\psi) < 0` *certifies* that the whole arc
:math:`|\psi' - \psi| < |d(\psi)|/\rho` collides, and one with :math:`d(\psi) > 0` that it is
clear. :func:`search_circle` walks outwards from :math:`\psi = 0` on both sides, always on the
side nearer to 0, jumping over certified arcs. Where :math:`|d| < \rho h` (near a tangency) it
steps by the resolution :math:`h` instead, and the joint limits (and any other check without such
a bound) are sampled every :math:`h` on the clear arcs. The first admissible sample is refined by
bisection towards the last inadmissible point: the result is the field-optimal admissible angle to
the bisection tolerance, up to arcs narrower than :math:`h` in the sampled parts. When nothing is
admissible, the walk has covered the circle: the returned measures (certified colliding, stepped
over at the resolution, clear but inadmissible) are the certificate.

With an ``anchor`` (the previous elbow, when tracking) that is admissible, the search instead
walks from the anchor towards 0 and stops at the first inadmissible point: the field-optimal point
of the arc that holds the previous elbow, so that a path does not jump across an obstacle.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

__all__ = ["CircleSearch", "centre_arc", "search_circle"]

Clearance = Callable[[float], tuple[float, int, int]]
"""``psi -> (signed distance minus margin, segment, obstacle)``."""
Admissible = Callable[[float], Any]
"""``psi -> value`` (e.g. joint angles) when ``psi`` passes the sampled checks, else None."""


@dataclass
class CircleSearch:
    """The outcome of :func:`search_circle`.

    Attributes:
        psi: the admissible angle found (None when none is).
        value: what ``admissible(psi)`` returned there.
        clearance: the clearance (minus the margin) at ``psi`` (or the largest seen).
        certified: measure (rad) of the arcs certified colliding by the Lipschitz bound.
        stepped: measure stepped over at the resolution while colliding (near tangencies).
        inadmissible: measure of clear arcs the sampled checks rejected (joint limits...).
        blocking: ``{(segment, obstacle): measure}`` of the colliding arcs, by who collides.
        evaluations: coal evaluations of the clearance; ``checks``: calls of ``admissible``.
        resolution: the sampling step ``h`` (rad); ``anchored``: the anchor's arc was used.
    """

    psi: float | None = None
    value: Any = None
    clearance: float = -math.inf
    certified: float = 0.0
    stepped: float = 0.0
    inadmissible: float = 0.0
    blocking: dict = field(default_factory=dict)
    evaluations: int = 0
    checks: int = 0
    resolution: float = math.radians(1.0)
    anchored: bool = False

    @property
    def found(self) -> bool:
        return self.psi is not None

    def main_blocker(self) -> tuple[int, int] | None:
        """The (segment, obstacle) pair that blocks the largest part of the circle."""
        if not self.blocking:
            return None
        return max(self.blocking.items(), key=lambda kv: kv[1])[0]


class _Walker:
    """Evaluations along the circle, with the certified-clear arc of the last evaluation."""

    def __init__(self, clearance: Clearance, admissible: Admissible, lipschitz: float,
                 out: CircleSearch, dtol: float = 0.0):
        self.clearance, self.admissible = clearance, admissible
        self.L = max(float(lipschitz), 1e-300)
        self.out = out
        self.dtol = dtol

    def distance(self, psi: float) -> tuple[float, int, int]:
        self.out.evaluations += 1
        return self.clearance(psi)

    def check(self, psi: float):
        self.out.checks += 1
        return self.admissible(psi)

    def feasible(self, psi: float):
        """``(value or None, clearance)`` at ``psi``: clear (> 0) and admissible."""
        d = self.distance(psi)[0]
        if d <= 0.0:
            return None, d
        return self.check(psi), d


def _bisect(w: _Walker, sign: float, bad: float, good: float, good_value, tol: float,
            d_bad: float | None = None, d_good: float | None = None):
    """Shrink ``(bad, good]`` (distances from 0 along ``sign``, ``bad < good``) to ``tol``; the
    good end and its value.

    Where collision decides both ends (``d_bad <= 0 < d_good``) the step is regula falsi on the
    clearance (every other step a bisection, so that it cannot stall on one end), and it stops
    once the good end is within ``w.dtol`` of the margin; where a sampled check decides, it
    bisects."""
    secant = True
    while good - bad > tol:
        if d_bad is not None and d_good is not None and 0.0 < d_good <= w.dtol:
            break
        if secant and d_bad is not None and d_good is not None and d_good > 0.0 >= d_bad:
            f = -d_bad / (d_good - d_bad) if d_good > d_bad else 0.5
            mid = bad + min(max(f, 0.02), 0.98) * (good - bad)
        else:
            mid = 0.5 * (bad + good)
        secant = not secant
        v, d = w.feasible(sign * mid)
        if v is not None:
            good, good_value, d_good = mid, v, d
        else:
            bad, d_bad = mid, (d if d <= 0.0 else None)
    return good, good_value


def _record(out: CircleSearch, key: tuple[int, int], measure: float) -> None:
    out.blocking[key] = out.blocking.get(key, 0.0) + measure


def search_circle(clearance: Clearance, admissible: Admissible, lipschitz: float,
                  resolution: float = math.radians(1.0), tolerance: float = 1e-9,
                  anchor: float | None = None, clearance_tolerance: float = 0.0
                  ) -> CircleSearch:
    r"""The admissible angle of smallest :math:`|\psi|` on the circle (see the module docstring).

    Args:
        clearance: ``psi -> (d, segment, obstacle)``, ``d`` the signed clearance minus the margin
            (admissible needs ``d > 0``), Lipschitz in ``psi`` with constant ``lipschitz``.
        admissible: ``psi -> value or None``: the checks without a bound (joint limits).
        lipschitz: the constant :math:`\rho` (the elbow circle's radius).
        resolution: sampling step :math:`h` of the checks without a bound (rad).
        tolerance: bisection tolerance on the boundary of the admissible set (rad).
        anchor: previous angle; when admissible, its arc is searched (towards 0) instead.
        clearance_tolerance: a boundary set by a collision is refined until the clearance
            (minus the margin) is at most this (0: to ``tolerance`` in angle).
    """
    out = CircleSearch(resolution=resolution)
    w = _Walker(clearance, admissible, lipschitz, out, clearance_tolerance)
    if anchor is not None and math.isfinite(anchor) and abs(anchor) > tolerance:
        a = math.remainder(anchor, 2 * math.pi)
        v, d = w.feasible(a)
        if v is not None:
            out.anchored = True
            _towards_zero(w, a, v, d, resolution, tolerance)
            out.clearance = w.distance(out.psi)[0]
            return out
    _outwards(w, resolution, tolerance)
    if out.psi is not None:
        out.clearance = w.distance(out.psi)[0]
    return out


def _towards_zero(w: _Walker, anchor: float, value, d0: float, h: float, tol: float) -> None:
    """From the admissible ``anchor`` towards 0: the last admissible point before the first
    inadmissible one (0 itself when the whole way is admissible)."""
    out = w.out
    sign = 1.0 if anchor > 0 else -1.0
    t, good_v, good_d = abs(anchor), value, d0
    free_from = t - d0 / w.L  # certified clear from here up to t (t decreases towards 0)
    while t > 0.0:
        nxt = max(t - h, 0.0)
        d = None
        if nxt <= free_from:
            v, d = w.feasible(sign * nxt)
            if v is not None:
                free_from = nxt - d / w.L
        else:
            v = w.check(sign * nxt)
        if v is None:
            t, good_v = _bisect(w, sign, nxt, t, good_v, tol,
                                d if d is not None and d <= 0.0 else None, good_d)
            break
        t, good_v, good_d = nxt, v, d
    out.psi, out.value = sign * t, good_v


def _outwards(w: _Walker, h: float, tol: float) -> None:
    """Both sides from 0, the side nearer to 0 first, up to pi each (see the module docstring).

    Per side: ``t`` the next distance from 0 to look at, ``bad`` the last inadmissible distance
    evaluated (the refinement's other end, with its clearance when a collision made it
    inadmissible) and ``free`` the distance up to which the last clear evaluation certifies
    clearance."""
    out = w.out
    L = w.L
    d, seg, obs = w.distance(0.0)
    out.clearance = d
    if d > 0.0:
        v = w.check(0.0)
        if v is not None:
            out.psi, out.value = 0.0, v
            return
        out.inadmissible += 2 * h  # both sides
        t0, free0, d0 = h, d / L, None
    else:
        t0 = -d / L
        if t0 >= h:
            out.certified += 2 * t0
        else:
            t0 = h
            out.stepped += 2 * h
        _record(out, (seg, obs), 2 * t0)
        free0, d0 = -1.0, d
    t = {1.0: t0, -1.0: t0}
    bad = {1.0: (0.0, d0), -1.0: (0.0, d0)}
    free = {1.0: free0, -1.0: free0}
    while True:
        live = [s for s in (1.0, -1.0) if t[s] <= math.pi]
        if not live:
            return
        s = min(live, key=lambda k: t[k])
        ts = t[s]
        psi = s * ts
        d = None
        if ts > free[s]:
            d, seg, obs = w.distance(psi)
            out.clearance = max(out.clearance, d)
            if d <= 0.0:
                jump = -d / L
                if jump >= h:
                    out.certified += jump
                else:
                    jump = h
                    out.stepped += h
                _record(out, (seg, obs), jump)
                bad[s] = (ts, d)
                t[s] = ts + jump
                continue
            free[s] = ts + d / L
        v = w.check(psi)
        if v is not None:
            good, value = _bisect(w, s, bad[s][0], ts, v, tol, bad[s][1], d)
            out.psi, out.value = s * good, value
            return
        out.inadmissible += h
        bad[s] = (ts, None)
        t[s] = ts + h


def centre_arc(edge: float, value, clearance, admissible, lip: float, weight: float,
               step: float):
    """Move from ``edge`` (an admissible angle at the edge of its clear arc) the fraction
    ``weight`` of the way to the middle of that arc (found by the bound: jumps of
    ``d / lip``, at least ``step``, both ways, 2 pi at most in all); the point must be
    admissible, else half as far (four times), else ``edge``. Returns (angle, value)."""
    if weight <= 0.0:
        return edge, value
    ends = []
    for s in (1.0, -1.0):
        t = 0.0
        while t < 2 * math.pi:
            d = clearance(edge + s * t)[0]
            if d <= 0.0:
                break
            t += max(d / max(lip, 1e-300), step)
        ends.append(min(t, 2 * math.pi))
    hi, lo = ends
    if hi + lo > 2 * math.pi:  # the whole circle (but the edge): no middle to go to
        return edge, value
    middle = 0.5 * (hi - lo)
    for k in range(5):
        psi = edge + weight * middle / 2**k
        if abs(psi - edge) < step:
            break
        if clearance(psi)[0] > 0.0:
            v = admissible(psi)
            if v is not None:
                return psi, v
    return edge, value
