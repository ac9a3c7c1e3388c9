"""Forward kinematics of the Delta robot by convex programming (Section 2.5 of the paper).

The catenary idea applied to a closed chain: give the moving platform a fictitious weight, relax
every rigid bar into "at most its length", and let the platform fall. If the mechanism assembles
and the gravity direction is one the three lower arms can hold in tension, the lowest point of the
relaxed (convex) feasible set is the assembled configuration, and the convex program finds it
without any initial guess.

Geometry and notation
---------------------
Let :math:`u_i = (\\cos\\varphi_i, \\sin\\varphi_i, 0)` with :math:`\\varphi_i = 0, 120, 240`
degrees, :math:`e_z = (0, 0, 1)`, :math:`r_b` the base radius, :math:`r_p` the platform radius,
:math:`L_1` the upper arm and :math:`L_2` the lower arm. For actuator angles
:math:`\\theta = (\\theta_1, \\theta_2, \\theta_3)`

.. math::

    B_i = r_b u_i, \\qquad
    \\bar P_i = B_i + L_1(\\cos\\theta_i\\, u_i - \\sin\\theta_i\\, e_z), \\qquad
    a_i = r_p u_i,

(base joint, elbow, attachment offset on the platform). The platform centre :math:`C` is assembled
when :math:`\\|\\bar P_i - (C + a_i)\\| = L_2` for :math:`i = 1, 2, 3`, i.e. :math:`C` lies on the
three spheres of radius :math:`L_2` centred at the *shifted elbows* :math:`c_i = \\bar P_i - a_i`.

The paper's program (23)-(29) and why catenary_pin adds equalities
------------------------------------------------------------------
With variables :math:`P_i` (the attachment points) the paper solves

.. math::

    \\min z_1 \\ \\text{s.t.}\\ \\|\\bar P_i - P_i\\| \\le L_2 \\ (24),\\quad
    \\|P_i - P_j\\| \\le d_{ij} \\ (25\\text{-}27),\\quad z_1 = z_2 = z_3 \\ (28, 29),

with :math:`d_{ij} = \\|a_i - a_j\\| = \\sqrt 3\\, r_p` (the paper prints
:math:`d_{ij} = \\|\\bar P_i - P_j\\|`, a typo: :math:`d_{ij}` must be a constant of the
platform). Constraints (28)-(29) only remove roll and pitch. The three triangle balls (25)-(27) do
*not* make the platform rigid: they allow it to shrink, and they leave the yaw about the vertical
axis free. Counting: 9 coordinates, 3 edge lengths and 2 height equalities leave 4 degrees of
freedom (3 translations and the yaw), whereas the real Delta (whose parallelograms keep the
platform's orientation) has 3. At the assembled configuration the KKT conditions would need the
horizontal arm forces to have zero moment about the vertical axis, a fourth equation on three
arm tensions, which fails for generic (non-symmetric) angles: the optimum then rotates and
deforms the triangle, and one lower arm goes slack (``DeltaForwardProblem(lock_platform=False)``
reproduces this; the tests check it). catenary_pin therefore replaces (25)-(29) by the linear
equalities

.. math::   P_i - P_1 = a_i - a_1, \\qquad i = 2, 3,

which say that the platform translates only. They imply (25)-(29), the edges with equality; those
cones are then dropped, because a cone that is tight at every feasible point destroys Slater's
condition and slows down an interior-point solver. The program is still an SOCP whose only
parameters are the elbows :math:`\\bar P_i` (entering affinely, so it is DPP and cvxpy compiles
it once).

When the convex optimum is the assembly
---------------------------------------
The locked program is :math:`\\min z` over :math:`C` in the intersection of the three balls
:math:`\\|C - c_i\\| \\le L_2`. Its KKT conditions at an assembled :math:`C` read

.. math::   \\sum_i \\lambda_i\\, \\frac{C - c_i}{L_2} = -e_z, \\qquad \\lambda_i \\ge 0,

i.e. the tensions :math:`\\lambda_i` of the three lower arms hold a unit weight; equivalently,
:math:`C + e_z / \\sum_i \\lambda_i` is a convex combination of the :math:`c_i`: the upward vertical
through the platform centre pierces the triangle of the shifted elbows. Hence the convex
optimum is the (lower) assembly exactly when those static tensions are non-negative
(:func:`arm_tensions`); otherwise the optimum has a lower arm not stretched (status
``'inadmissible'``). If the balls do not intersect, no assembly exists and the program is
infeasible.
"""

from __future__ import annotations

import argparse
import math
import time
import warnings
from collections.abc import Sequence
from dataclasses import dataclass, field
from functools import lru_cache

import cvxpy as cp
import numpy as np

from catenary_pin.errors import InvalidArgumentError
from catenary_pin.validate import finite_real

__all__ = [
    "DEFAULT_DELTA",
    "DeltaForwardProblem",
    "DeltaGeometry",
    "DeltaResult",
    "analytic_forward",
    "arm_tensions",
    "attachment_offsets",
    "base_joints",
    "delta_forward",
    "elbows",
    "main",
    "shifted_elbows",
    "sweep",
]

AZIMUTHS = np.deg2rad([0.0, 120.0, 240.0])
"""Azimuths of the three actuated joints (and of the platform attachments), radians."""

STATUSES = ("success", "infeasible", "inadmissible", "solver_error")

_EZ = np.array([0.0, 0.0, 1.0])

_CLARABEL_TOLERANCES = {"tol_gap_abs": 1e-9, "tol_gap_rel": 1e-9}


@dataclass(frozen=True)
class DeltaGeometry:
    """Dimensions of a symmetric Delta robot (metres).

    - The three actuated revolute joints sit on a circle of radius ``base_radius`` in the plane
      :math:`z = 0`, at azimuths 0, 120 and 240 degrees, with horizontal axes tangent to that
      circle.
    - The upper arm, of length ``upper_arm``, rotates in the vertical plane through the z axis and
      its joint. The actuator angle :math:`\\theta_i` is measured downward from the horizontal
      plane: positive means the arm points below :math:`z = 0`, and :math:`\\theta_i = 0` points
      radially outward.
    - The lower arm (a parallelogram, modelled as one bar) of length ``lower_arm`` joins the elbow
      to the platform attachment point.
    - The platform attachments sit on a circle of radius ``platform_radius`` around the platform
      centre, at the same azimuths; the platform stays parallel to the base (and does not yaw).

    Every field must be a finite number greater than 0, else
    :class:`~catenary_pin.errors.InvalidArgumentError` names it.
    """

    base_radius: float
    platform_radius: float
    upper_arm: float
    lower_arm: float

    def __post_init__(self) -> None:
        for name in ("base_radius", "platform_radius", "upper_arm", "lower_arm"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, float, np.number)):
                raise InvalidArgumentError(name, f"expected a real number, got {value!r}")
            if finite_real(value) is None or float(value) <= 0.0:
                raise InvalidArgumentError(name, f"must be finite and > 0, got {value!r}")
            object.__setattr__(self, name, float(value))  # frozen: store the float once


DEFAULT_DELTA = DeltaGeometry(base_radius=0.2, platform_radius=0.05, upper_arm=0.3, lower_arm=0.8)
"""A Delta robot of plausible proportions (metres). The numbers are chosen by catenary_pin for
tests and examples, not taken from any manufacturer's datasheet. With these dimensions every
actuator triple in ``[-0.3, 1.0]^3`` rad assembles, but only about two thirds of that box have
non-negative :func:`arm_tensions`, which the convex method needs; the sub-box ``[0, 0.6]^3``
(the default of :func:`sweep`) has them all positive (at least 0.04 for a unit weight)."""


def _check_geometry(geom: object) -> DeltaGeometry:
    if not isinstance(geom, DeltaGeometry):
        raise InvalidArgumentError("geometry", f"expected a DeltaGeometry, got {type(geom)!r}")
    return geom


def _check_angles(angles: object) -> np.ndarray:
    try:
        a = np.array(angles, dtype=float)
    except (TypeError, ValueError, OverflowError) as exc:
        raise InvalidArgumentError("angles", f"not an array of 3 numbers: {exc}") from None
    if a.shape != (3,):
        raise InvalidArgumentError("angles", f"expected shape (3,), got {a.shape}")
    if not np.all(np.isfinite(a)):
        raise InvalidArgumentError("angles", f"must be finite, got {a.tolist()}")
    return a


def _radial() -> np.ndarray:
    return np.column_stack([np.cos(AZIMUTHS), np.sin(AZIMUTHS), np.zeros(3)])


def base_joints(geom: DeltaGeometry) -> np.ndarray:
    """Rows :math:`B_i = r_b u_i`: the three actuated joint points, shape (3, 3)."""
    geom = _check_geometry(geom)
    return geom.base_radius * _radial()


def attachment_offsets(geom: DeltaGeometry) -> np.ndarray:
    """Rows :math:`a_i = r_p u_i`: attachments relative to the platform centre, shape (3, 3)."""
    geom = _check_geometry(geom)
    return geom.platform_radius * _radial()


def elbows(geom: DeltaGeometry, angles: Sequence[float] | np.ndarray) -> np.ndarray:
    """Rows :math:`\\bar P_i = B_i + L_1(\\cos\\theta_i u_i - \\sin\\theta_i e_z)`, shape (3, 3)."""
    geom = _check_geometry(geom)
    th = _check_angles(angles)
    u = _radial()
    return base_joints(geom) + geom.upper_arm * (
        np.cos(th)[:, None] * u - np.sin(th)[:, None] * _EZ
    )


def shifted_elbows(geom: DeltaGeometry, angles: Sequence[float] | np.ndarray) -> np.ndarray:
    """Rows :math:`c_i = \\bar P_i - a_i`: the platform centre lies at distance
    :math:`L_2` from each of them, shape (3, 3)."""
    return elbows(geom, angles) - attachment_offsets(geom)


def _three_sphere_lower(centres: np.ndarray, radius: float) -> tuple[np.ndarray | None, str]:
    """Lowest common point of three spheres of equal ``radius`` and ``''``, or None and why not.

    Equal radii make the two solutions symmetric about the plane of the centres, around its
    circumcentre :math:`p_0`: :math:`C = p_0 \\pm h\\,\\hat n` with :math:`\\hat n` the unit
    normal of that plane and :math:`h^2 = r^2 - \\|p_0 - c_1\\|^2`. Collinear centres (no unique
    plane) count as no solution: the spheres then meet in a circle (a singular, non-unique
    assembly) or not at all.
    """
    c1, c2, c3 = centres
    a, b = c1 - c3, c2 - c3
    n = np.cross(a, b)
    nn = float(n @ n)
    scale = max(float(a @ a), float(b @ b), 1e-300)
    if nn <= 1e-24 * scale * scale:
        return None, "the shifted elbows are collinear (the spheres meet in a circle or not at all)"
    p0 = c3 + np.cross(float(a @ a) * b - float(b @ b) * a, n) / (2.0 * nn)
    h2 = radius * radius - float((p0 - c1) @ (p0 - c1))
    if h2 < 0.0:
        return None, "the three spheres of radius lower_arm around the shifted elbows do not meet"
    offset = math.sqrt(h2) * n / math.sqrt(nn)
    lo, hi = p0 - offset, p0 + offset
    return (lo if lo[2] <= hi[2] else hi), ""


def analytic_forward(geom: DeltaGeometry, angles: Sequence[float] | np.ndarray) -> np.ndarray:
    """Platform centre (3,) by the classical three-sphere intersection.

    Intersects the spheres of radius ``lower_arm`` centred at :func:`shifted_elbows` and keeps
    the solution with the smaller z (the platform hanging below the base).

    Raises :class:`~catenary_pin.errors.InvalidArgumentError` (argument ``'angles'``) for a
    wrong shape or non-finite value, and when the mechanism does not assemble.
    """
    geom = _check_geometry(geom)
    c = shifted_elbows(geom, angles)
    p, why = _three_sphere_lower(c, geom.lower_arm)
    if p is None:
        raise InvalidArgumentError("angles", f"no assembly: {why}")
    return p


def arm_tensions(geom: DeltaGeometry, angles: Sequence[float] | np.ndarray) -> np.ndarray:
    """Static tensions :math:`\\lambda` (3,) of the lower arms holding a unit platform weight.

    Solves :math:`\\sum_i \\lambda_i (C - c_i)/L_2 = -e_z` at the analytic assembly :math:`C`.
    These are the KKT multipliers of the arm cones (24) in the locked convex program, so the
    convex optimum is the assembly iff all are :math:`\\ge 0`. Raises like
    :func:`analytic_forward`; also when the three arms are coplanar (singular statics).
    """
    geom = _check_geometry(geom)
    c = shifted_elbows(geom, angles)
    p = analytic_forward(geom, angles)
    m = (p - c).T / geom.lower_arm
    try:
        return np.linalg.solve(m, -_EZ)
    except np.linalg.LinAlgError:
        raise InvalidArgumentError("angles", "singular statics: coplanar lower arms") from None


def _assembles(geom: DeltaGeometry, angles: np.ndarray, margin: float = 1e-9) -> bool:
    try:
        return bool(np.all(arm_tensions(geom, angles) > margin))
    except InvalidArgumentError:
        return False


def sweep(
    geom: DeltaGeometry = DEFAULT_DELTA, n: int = 5, low: float = 0.0, high: float = 0.6
) -> np.ndarray:
    """Deterministic grid of actuator triples, shape (m, 3) with m <= n**3, in lexicographic order.

    Each angle takes ``n`` equally spaced values in ``[low, high]`` (rad); triples where the
    mechanism does not assemble, or assembles with a lower arm that would have to push
    (:func:`arm_tensions` not all positive), are left out: the convex method cannot recover those
    (see the module docstring). For :data:`DEFAULT_DELTA` and the default range nothing is left
    out (m = n**3); over ``[-0.3, 1.0]`` about a third would be.
    """
    geom = _check_geometry(geom)
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 1:
        raise InvalidArgumentError("n", f"expected an integer >= 1, got {n!r}")
    if finite_real(low) is None or finite_real(high) is None or not low <= high:
        raise InvalidArgumentError("low", f"need finite low <= high, got {low!r}, {high!r}")
    values = np.linspace(low, high, int(n))
    grid = np.stack(np.meshgrid(values, values, values, indexing="ij"), axis=-1).reshape(-1, 3)
    keep = [_assembles(geom, t) for t in grid]
    return grid[np.asarray(keep, dtype=bool)]


@dataclass
class DeltaResult:
    """Outcome of one convex forward-kinematics solve.

    ``status`` is one of ``'success'``, ``'infeasible'`` (the balls of (24) do not meet: no
    assembly), ``'inadmissible'`` (optimal, but a lower arm is not stretched within ``eps`` or
    the platform is deformed/rotated within ``eps``, so the optimum is not a configuration of the
    robot) and ``'solver_error'`` (the solver raised, or returned a status such as
    ``optimal_inaccurate``; see ``solver_status`` and ``message``). ``success`` is
    ``status == 'success'``. Arrays are NaN when the solver gave no point.
    """

    angles: np.ndarray
    platform_position: np.ndarray
    attachments: np.ndarray
    elbows: np.ndarray
    base_joints: np.ndarray
    arm_slack: np.ndarray
    status: str
    success: bool
    solve_time: float
    analytic_error: float
    arm_tension: np.ndarray = field(default_factory=lambda: np.full(3, np.nan))
    """Dual values of the arm cones (24): the lower-arm tensions for a unit weight."""
    solver_status: str = ""
    message: str = ""


class DeltaForwardProblem:
    """The convex forward-kinematics program of one geometry, built once and re-solved.

    ``lock_platform=True`` (default) solves (23), (24) and the translation-only equalities
    :math:`P_i - P_1 = a_i - a_1` (see the module docstring for why the paper's (25)-(29) are not
    enough). ``lock_platform=False`` solves the paper's (23)-(29) as printed (with
    :math:`d_{ij} = \\|a_i - a_j\\|`); its optimum is generally not an assembly and is then
    reported ``'inadmissible'``.

    ``solver_options`` go to ``problem.solve``; left as None with Clarabel, they tighten its
    duality-gap tolerances to 1e-9 (``tol_gap_abs``, ``tol_gap_rel``): with Clarabel's 1e-8
    defaults the position error reaches about 1e-6 m where an arm tension is small (~1e-3); at
    1e-9 it stays near 1e-7 m there, for the same time. (Tightening ``tol_feas`` too made
    Clarabel report ``optimal_inaccurate`` now and then.) If a solve with custom options still
    ends ``optimal_inaccurate``, it is retried once with the solver's own defaults, on the same
    compiled problem.

    The elbows are a :class:`cvxpy.Parameter`; :meth:`solve` only writes it and calls
    ``problem.solve``, which reuses cvxpy's compiled (DPP) program. Not thread-safe: use one
    instance per thread.
    """

    def __init__(
        self,
        geometry: DeltaGeometry = DEFAULT_DELTA,
        *,
        lock_platform: bool = True,
        solver: str = cp.CLARABEL,
        solver_options: dict | None = None,
        eps: float = 1e-6,
    ) -> None:
        self.geometry = _check_geometry(geometry)
        if finite_real(eps) is None or eps <= 0:
            raise InvalidArgumentError("eps", f"must be finite and > 0, got {eps!r}")
        self.lock_platform = bool(lock_platform)
        self.solver = solver
        if solver_options is None:
            solver_options = dict(_CLARABEL_TOLERANCES) if solver == cp.CLARABEL else {}
        self.solver_options = dict(solver_options)
        self.eps = float(eps)
        g = self.geometry
        self._offsets = attachment_offsets(g)
        self._base = base_joints(g)

        self.elbow_param = cp.Parameter((3, 3), name="elbows")
        self.attachments_var = cp.Variable((3, 3), name="attachments")
        p, pbar, a = self.attachments_var, self.elbow_param, self._offsets
        self._arm_cones = cp.norm(pbar - p, 2, axis=1) <= g.lower_arm  # (24)
        constraints: list[cp.Constraint] = [self._arm_cones]
        if self.lock_platform:
            constraints += [p[i] - p[0] == a[i] - a[0] for i in (1, 2)]
        else:
            for i, j in ((0, 1), (1, 2), (0, 2)):  # (25)-(27)
                constraints.append(cp.norm(p[i] - p[j], 2) <= float(np.linalg.norm(a[i] - a[j])))
            constraints += [p[0, 2] == p[1, 2], p[1, 2] == p[2, 2]]  # (28), (29)
        self.problem = cp.Problem(cp.Minimize(p[0, 2]), constraints)  # (23)
        if not self.problem.is_dpp():  # the construction above guarantees it; keep it honest
            raise AssertionError("the Delta forward program is not DPP")

    def _solve_once(self, options: dict) -> str:
        with warnings.catch_warnings():
            # an inaccurate solve is reported in the result, the warning would only repeat it
            warnings.filterwarnings("ignore", message="Solution may be inaccurate")
            self.problem.solve(solver=self.solver, **options)
        return str(self.problem.status)

    def solve(self, angles: Sequence[float] | np.ndarray) -> DeltaResult:
        """Platform pose for actuator ``angles`` (rad, shape (3,)).

        Raises :class:`~catenary_pin.errors.InvalidArgumentError` for bad angles; every solver
        outcome, failures included, is reported in the returned :class:`DeltaResult`.
        """
        g = self.geometry
        th = _check_angles(angles)
        pbar = elbows(g, th)
        try:
            reference: np.ndarray | None = analytic_forward(g, th)
        except InvalidArgumentError:
            reference = None
        self.elbow_param.value = pbar

        nan3, nan33 = np.full(3, np.nan), np.full((3, 3), np.nan)
        solver_status, message = "", ""
        t0 = time.perf_counter()
        try:
            solver_status = self._solve_once(self.solver_options)
            if solver_status == cp.OPTIMAL_INACCURATE and self.solver_options:
                solver_status = self._solve_once({})
                message = "retried with the solver's default options after optimal_inaccurate"
        except cp.error.SolverError as exc:
            solver_status, message = "solver_error", str(exc)
        elapsed = time.perf_counter() - t0

        p = self.attachments_var.value
        if solver_status == cp.OPTIMAL and p is not None:
            p = np.array(p, dtype=float)
            slack = g.lower_arm - np.linalg.norm(pbar - p, axis=1)
            centre = (p - self._offsets).mean(axis=0)
            rigidity = float(np.max(np.linalg.norm(p - centre - self._offsets, axis=1)))
            tension = np.asarray(self._arm_cones.dual_value, dtype=float).reshape(3)
            if np.max(np.abs(slack)) > self.eps:
                status = "inadmissible"
                message = f"lower arm not stretched: slack {slack.tolist()}"
            elif rigidity > self.eps:
                status = "inadmissible"
                message = f"platform deformed or rotated by {rigidity:.3g} m"
            else:
                status = "success"
        else:
            p, slack, centre, tension = nan33, nan3, nan3, nan3
            if solver_status in (cp.INFEASIBLE, cp.INFEASIBLE_INACCURATE):
                status, message = "infeasible", message or "the arm balls (24) do not intersect"
            else:
                status = "solver_error"
                final = f"solver returned status {solver_status!r}"
                message = f"{message}; {final}" if message else final
        error = float(np.linalg.norm(centre - reference)) if reference is not None else math.nan
        return DeltaResult(
            angles=th,
            platform_position=centre,
            attachments=p,
            elbows=pbar,
            base_joints=self._base.copy(),
            arm_slack=slack,
            status=status,
            success=status == "success",
            solve_time=elapsed,
            analytic_error=error,
            arm_tension=tension,
            solver_status=solver_status,
            message=message,
        )


@lru_cache(maxsize=32)
def _cached_problem(geometry: DeltaGeometry) -> DeltaForwardProblem:
    return DeltaForwardProblem(geometry)


def delta_forward(
    angles: Sequence[float] | np.ndarray, geometry: DeltaGeometry = DEFAULT_DELTA
) -> DeltaResult:
    """Convex forward kinematics with one cached :class:`DeltaForwardProblem` per geometry."""
    return _cached_problem(_check_geometry(geometry)).solve(angles)


def main(argv: Sequence[str] | None = None) -> int:
    """Command-line scenario: ``python -m catenary_pin.delta [--n N]``.

    Solves the default Delta over :func:`sweep` and prints the success count, the largest
    distance to the analytic answer and the median solve time. Exit status 1 if any fails.
    """
    parser = argparse.ArgumentParser(prog="python -m catenary_pin.delta", description=main.__doc__)
    parser.add_argument("--n", type=int, default=5, help="grid values per actuator (default 5)")
    args = parser.parse_args(argv)
    problem = DeltaForwardProblem(DEFAULT_DELTA)
    results = [problem.solve(t) for t in sweep(DEFAULT_DELTA, args.n)]
    ok = sum(r.success for r in results)
    errors = [r.analytic_error for r in results]
    times = [r.solve_time for r in results]
    print(f"Delta FK, {DEFAULT_DELTA}")
    print(f"triples: {len(results)}, success: {ok}")
    if results:
        print(f"max |convex - analytic|: {max(errors):.3e} m")
        print(f"median solve time: {1e3 * float(np.median(times)):.2f} ms")
    return 0 if ok == len(results) else 1


if __name__ == "__main__":
    raise SystemExit(main())
