"""Convex forward kinematics of the Delta robot (paper Section 2.5) against the analytic one."""

from __future__ import annotations

import math

import cvxpy as cp
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from catenary_pin.delta import (
    DEFAULT_DELTA,
    DeltaForwardProblem,
    DeltaGeometry,
    DeltaResult,
    _cached_problem,
    analytic_forward,
    arm_tensions,
    attachment_offsets,
    base_joints,
    delta_forward,
    elbows,
    main,
    shifted_elbows,
    sweep,
)
from catenary_pin.errors import CatenaryError, InvalidArgumentError

TOL = 1e-6
FIELDS = ("base_radius", "platform_radius", "upper_arm", "lower_arm")
SHORT_ARMS = DeltaGeometry(base_radius=0.2, platform_radius=0.05, upper_arm=0.3, lower_arm=0.3)
NO_ASSEMBLY_DEFAULT = (math.pi, math.pi / 2, -math.pi / 3)  # spheres do not meet
PUSHING_ARM = (0.0, 0.5, 1.0)  # assembles, but arm 3 would have to push (negative tension)


@pytest.fixture(scope="module")
def problem() -> DeltaForwardProblem:
    return DeltaForwardProblem(DEFAULT_DELTA)


@pytest.fixture(scope="module")
def sweep_results(problem: DeltaForwardProblem) -> list[DeltaResult]:
    return [problem.solve(t) for t in sweep(DEFAULT_DELTA, 5)]


# --- geometry and the analytic reference ----------------------------------------------------


def test_points_follow_the_documented_convention():
    g = DEFAULT_DELTA
    b = base_joints(g)
    assert b.shape == (3, 3)
    np.testing.assert_allclose(np.linalg.norm(b, axis=1), g.base_radius)
    np.testing.assert_allclose(b[:, 2], 0.0)
    np.testing.assert_allclose(np.arctan2(b[:, 1], b[:, 0]), np.deg2rad([0, 120, -120]))
    e = elbows(g, [0.0, math.pi / 2, 0.3])
    np.testing.assert_allclose(np.linalg.norm(e - b, axis=1), g.upper_arm)
    np.testing.assert_allclose(e[0], [g.base_radius + g.upper_arm, 0, 0], atol=1e-15)
    np.testing.assert_allclose(e[1], b[1] - [0, 0, g.upper_arm], atol=1e-15)  # straight down
    assert e[2, 2] < 0  # positive angle: arm below z = 0
    np.testing.assert_allclose(np.linalg.norm(attachment_offsets(g), axis=1), g.platform_radius)


def test_analytic_symmetric_closed_form():
    g = DEFAULT_DELTA
    for th in (-0.3, 0.0, 0.4, 1.0):
        horizontal = g.base_radius - g.platform_radius + g.upper_arm * math.cos(th)
        z = -g.upper_arm * math.sin(th) - math.sqrt(g.lower_arm**2 - horizontal**2)
        np.testing.assert_allclose(analytic_forward(g, [th] * 3), [0, 0, z], atol=1e-12)


def test_analytic_is_the_lower_assembly():
    g = DEFAULT_DELTA
    for t in sweep(g, 3, -0.3, 1.0):
        p, c = analytic_forward(g, t), shifted_elbows(g, t)
        np.testing.assert_allclose(np.linalg.norm(p - c, axis=1), g.lower_arm, rtol=1e-12)
        # the mirror image through the centres' plane is the other assembly, and it is higher
        n = np.cross(c[1] - c[0], c[2] - c[0])
        n /= np.linalg.norm(n)
        mirror = p - 2 * ((p - c[0]) @ n) * n
        np.testing.assert_allclose(np.linalg.norm(mirror - c, axis=1), g.lower_arm, rtol=1e-12)
        assert p[2] <= mirror[2] + 1e-12


def test_sweep_is_deterministic_and_full_for_the_default():
    s = sweep(DEFAULT_DELTA, 5)
    assert s.shape == (125, 3)
    np.testing.assert_array_equal(s, sweep(DEFAULT_DELTA, 5))
    assert s.min() == 0.0 and s.max() == 0.6
    wide = sweep(DEFAULT_DELTA, 5, -0.3, 1.0)
    assert 0 < len(wide) < 125  # over the wider box some triples need a pushing arm


# --- the convex program -----------------------------------------------------------------------


def test_convex_matches_analytic_over_sweep(sweep_results: list[DeltaResult]):
    assert len(sweep_results) >= 100
    g = DEFAULT_DELTA
    for r in sweep_results:
        assert r.status == "success" and r.success, (r.angles, r.message)
        reference = analytic_forward(g, r.angles)
        assert np.linalg.norm(r.platform_position - reference) < TOL
        assert r.analytic_error < TOL
        # every lower arm stretched: the relaxed cone (24) is active
        assert np.max(np.abs(r.arm_slack)) <= TOL
        np.testing.assert_allclose(
            np.linalg.norm(r.elbows - r.attachments, axis=1), g.lower_arm, atol=TOL
        )
        # the platform is rigid, level and unrotated
        np.testing.assert_allclose(
            r.attachments - r.platform_position, attachment_offsets(g), atol=TOL
        )
        np.testing.assert_allclose(r.elbows, elbows(g, r.angles))
        np.testing.assert_allclose(r.base_joints, base_joints(g))
        assert r.solve_time > 0


def test_duals_are_the_static_arm_tensions(sweep_results: list[DeltaResult]):
    for r in sweep_results[::7]:
        expected = arm_tensions(DEFAULT_DELTA, r.angles)
        assert np.all(expected > 0)
        np.testing.assert_allclose(r.arm_tension, expected, rtol=1e-3, atol=1e-4)  # duals: looser


def test_problem_is_dpp(problem: DeltaForwardProblem):
    assert problem.problem.is_dpp()
    assert DeltaForwardProblem(DEFAULT_DELTA, lock_platform=False).problem.is_dpp()
    assert problem.problem.parameters() == [problem.elbow_param]


def test_problem_is_built_once(problem: DeltaForwardProblem):
    built = problem.problem
    problem.solve([0.1, 0.2, 0.3])
    compiled = built._cache.param_prog  # cvxpy's compiled parametric program
    assert compiled is not None
    for t in ([0.5, 0.0, 0.2], [0.3, 0.3, 0.3], list(NO_ASSEMBLY_DEFAULT)):
        problem.solve(t)
        assert problem.problem is built
        assert built._cache.param_prog is compiled
    # the convenience function keeps one problem per geometry
    same = DeltaGeometry(**{f: getattr(DEFAULT_DELTA, f) for f in FIELDS})
    assert _cached_problem(DEFAULT_DELTA) is _cached_problem(same)


def test_delta_forward_convenience(problem: DeltaForwardProblem):
    t = [0.2, 0.4, 0.1]
    r = delta_forward(t)
    assert r.success
    np.testing.assert_allclose(r.platform_position, problem.solve(t).platform_position, atol=1e-9)
    other = DeltaGeometry(base_radius=0.25, platform_radius=0.06, upper_arm=0.35, lower_arm=0.9)
    r2 = delta_forward(t, other)
    assert r2.success and r2.analytic_error < TOL
    with pytest.raises(InvalidArgumentError) as info:
        delta_forward(t, geometry="delta")
    assert info.value.argument == "geometry"


# --- failures ------------------------------------------------------------------------------------


@pytest.mark.parametrize("name", FIELDS)
@pytest.mark.parametrize("value", [0.0, -0.1, math.nan, math.inf, "0.3", None, True])
def test_bad_geometry_raises(name: str, value: object):
    kwargs = {f: getattr(DEFAULT_DELTA, f) for f in FIELDS}
    kwargs[name] = value
    with pytest.raises(InvalidArgumentError) as info:
        DeltaGeometry(**kwargs)
    assert info.value.argument == name
    assert isinstance(info.value, (CatenaryError, ValueError))


BAD_ANGLES = [
    [0.1, 0.2],
    [0.1, 0.2, 0.3, 0.4],
    [[0.1, 0.2, 0.3]],
    [0.1, math.nan, 0.3],
    [math.inf, 0.2, 0.3],
    ["a", 0.2, 0.3],
    None,
]


@pytest.mark.parametrize("angles", BAD_ANGLES)
def test_bad_angles_raise(problem: DeltaForwardProblem, angles: object):
    calls = (
        lambda: elbows(DEFAULT_DELTA, angles),
        lambda: analytic_forward(DEFAULT_DELTA, angles),
        lambda: problem.solve(angles),
        lambda: delta_forward(angles),
    )
    for call in calls:
        with pytest.raises(InvalidArgumentError) as info:
            call()
        assert info.value.argument == "angles"


def test_no_assembly_is_infeasible_never_success():
    t = [0.0, 0.0, 0.0]
    with pytest.raises(InvalidArgumentError, match="no assembly") as info:
        analytic_forward(SHORT_ARMS, t)
    assert info.value.argument == "angles"
    r = DeltaForwardProblem(SHORT_ARMS).solve(t)
    assert not r.success
    assert r.status == "infeasible"
    assert math.isnan(r.analytic_error)
    assert np.all(np.isnan(r.platform_position))


def test_no_assembly_default_geometry_never_success(problem: DeltaForwardProblem):
    with pytest.raises(InvalidArgumentError, match="no assembly"):
        analytic_forward(DEFAULT_DELTA, NO_ASSEMBLY_DEFAULT)
    r = problem.solve(NO_ASSEMBLY_DEFAULT)
    assert not r.success
    assert r.status in ("infeasible", "inadmissible")
    assert math.isnan(r.analytic_error)


def test_pushing_arm_is_inadmissible(problem: DeltaForwardProblem):
    assert arm_tensions(DEFAULT_DELTA, PUSHING_ARM).min() < 0  # it does assemble
    r = problem.solve(PUSHING_ARM)
    assert r.status == "inadmissible" and not r.success
    assert r.arm_slack.max() > 1e-3  # the relaxed optimum lets that arm go slack
    assert r.analytic_error > 1e-3


def test_solver_error_is_reported(monkeypatch: pytest.MonkeyPatch):
    fp = DeltaForwardProblem(DEFAULT_DELTA)

    def fail(*args, **kwargs):
        raise cp.error.SolverError("boom")

    monkeypatch.setattr(fp.problem, "solve", fail)
    r = fp.solve([0.1, 0.2, 0.3])
    assert r.status == "solver_error" and not r.success and "boom" in r.message


def test_inaccurate_solve_is_retried_with_defaults(monkeypatch: pytest.MonkeyPatch):
    fp = DeltaForwardProblem(DEFAULT_DELTA)
    real_solve, calls = fp.problem.solve, []

    def first_inaccurate(*args, **kwargs):
        calls.append(kwargs)
        out = real_solve(*args, **kwargs)
        if len(calls) == 1:
            fp.problem._status = cp.OPTIMAL_INACCURATE
        return out

    monkeypatch.setattr(fp.problem, "solve", first_inaccurate)
    r = fp.solve([0.1, 0.2, 0.3])
    assert r.success and "retried" in r.message
    assert len(calls) == 2 and "tol_gap_abs" in calls[0] and "tol_gap_abs" not in calls[1]

    def always_inaccurate(*args, **kwargs):
        out = real_solve(*args, **kwargs)
        fp.problem._status = cp.OPTIMAL_INACCURATE
        return out

    monkeypatch.setattr(fp.problem, "solve", always_inaccurate)
    r = fp.solve([0.1, 0.2, 0.3])
    assert r.status == "solver_error" and not r.success
    assert "optimal_inaccurate" in r.message


def test_paper_formulation_leaves_the_platform_free():
    paper = DeltaForwardProblem(DEFAULT_DELTA, lock_platform=False)
    assert paper.solve([0.3, 0.3, 0.3]).success  # symmetric: no moment about the vertical
    r = paper.solve([0.0, 0.3, 0.6])
    assert r.status == "inadmissible" and not r.success
    # the locked program solves the same triple
    assert DeltaForwardProblem(DEFAULT_DELTA).solve([0.0, 0.3, 0.6]).success


def test_command_line_scenario(capsys: pytest.CaptureFixture[str]):
    assert main(["--n", "2"]) == 0
    assert "success: 8" in capsys.readouterr().out


# --- property ------------------------------------------------------------------------------------

angle = st.floats(min_value=-0.3, max_value=1.0, allow_nan=False, allow_infinity=False)


@settings(max_examples=30, deadline=None)
@given(st.tuples(angle, angle, angle))
def test_convex_equals_analytic_where_arms_pull(t: tuple[float, float, float]):
    """Success iff the static arm tensions are positive; then the answers agree."""
    r = delta_forward(t)
    tension = arm_tensions(DEFAULT_DELTA, t).min()
    if tension > 1e-3:
        assert r.success, r.message
        assert np.linalg.norm(r.platform_position - analytic_forward(DEFAULT_DELTA, t)) < TOL
    elif tension < -1e-3:
        assert not r.success
    if r.success:
        assert r.analytic_error < TOL


@settings(max_examples=30, deadline=None)
@given(st.tuples(*[st.floats(min_value=0.0, max_value=0.6)] * 3))
def test_convex_equals_analytic_in_the_sweep_box(t: tuple[float, float, float]):
    r = delta_forward(t)
    assert r.success, r.message
    assert np.linalg.norm(r.platform_position - analytic_forward(DEFAULT_DELTA, t)) < TOL
