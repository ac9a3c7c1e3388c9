"""The FK/IK consistency suite and the paper's results as properties."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import robot
from hypothesis import given, settings
from hypothesis import strategies as hs

import catenary_pin as cp
from catenary_pin.nodes.clarabel_problem import DirectNodeProblem, ProblemShape
from catenary_pin.nodes.cvxpy_problem import NodeProblem

N_TARGETS = 1000
FULL_POSE = ["dlr7", "pa10", "iiwa14", "iiwa14_drake.urdf", "iiwa7_iiwa_stack.urdf"]
POSITION = ["planar7", "cart9", "asr_twodof", "double_pendulum", "pa10", "iiwa14"]


def _consistency(name, full_pose, n=N_TARGETS, seed=0):
    r = robot(name)
    solver = cp.IKSolver(r)
    rng = np.random.default_rng(seed)
    tol = 1e-6 * max(1.0, r.reach)  # metres, or relative to reach for unit-free robots
    lo, hi = r.chain_limits()
    failures = []
    worst_p = worst_r = 0.0
    for _ in range(n):
        q = r.random_configuration(rng)
        M = r.ee_pose(q)
        res = solver.solve(M.translation, M.rotation if full_pose else None)
        if not res.success:
            failures.append((res.status, res.message))
            continue
        # FK again, independently of the result's own numbers.
        M2 = r.ee_pose(res.q)
        worst_p = max(worst_p, np.linalg.norm(M2.translation - M.translation))
        if full_pose:
            import pinocchio as pin

            worst_r = max(worst_r, np.linalg.norm(pin.log3(M2.rotation.T @ M.rotation)))
        a = r.chain_angles(res.q)
        assert np.all(a >= lo - 1e-9) and np.all(a <= hi + 1e-9)
    print(f"{name} {'pose' if full_pose else 'position'}: {n} targets, {len(failures)} failures, "
          f"max position error {worst_p:.2e}, max orientation error {worst_r:.2e}, "
          f"problems built {solver.problems_built}")
    assert not failures, failures[:3]
    assert worst_p <= tol
    assert worst_r <= 1e-6
    return solver


@pytest.mark.parametrize("name", FULL_POSE)
def test_full_pose_consistency(name):
    _consistency(name, True)


@pytest.mark.parametrize("name", POSITION)
def test_position_consistency(name):
    _consistency(name, False)


@pytest.mark.parametrize("name", ["planar7", "pa10"])
def test_beyond_reach_is_infeasible(name):
    r = robot(name)
    solver = cp.IKSolver(r)
    rng = np.random.default_rng(1)
    for _ in range(50):
        d = rng.normal(size=3)
        if r.kind == "planar":
            d[2] = 0
        d /= np.linalg.norm(d)
        target = r.nodes(r.neutral())[0] + d * r.reach * rng.uniform(1.001, 3)
        res = solver.solve(target, np.eye(3) if r.kind == "srs" else None)
        assert not res.success
        assert res.status == "infeasible", res.message


def test_inner_unreachable_region_is_infeasible():
    r = robot("asr_twodof")  # links 0.089 and 0.122: nothing within 0.033 of the base
    base = r.nodes(r.neutral())[0]
    res = cp.solve_ik(r, base + np.array([0.02, 0.0, 0.0]))
    assert not res.success and res.status == "infeasible"


def test_boundary_and_near_singular_targets():
    r = robot("planar7")
    solver = cp.IKSolver(r)
    for rho in (69.999, 69.9, 0.5, 1e-3):  # nearly stretched, and nearly folded onto the base
        for ang in np.linspace(0, 2 * np.pi, 7, endpoint=False):
            res = solver.solve([rho * np.cos(ang), rho * np.sin(ang)])
            assert res.success, (rho, ang, res.status, res.message)
            assert res.position_error < 1e-6 * r.reach
    pa10 = robot("pa10")
    s = cp.IKSolver(pa10)
    q = pa10.configuration(np.zeros(7))  # fully stretched, vertical: S, E, W aligned
    M = pa10.ee_pose(q)
    res = s.solve(M.translation, M.rotation, q_prev=q)
    assert res.success and res.position_error < 1e-9
    # Elbow almost straight: continuity with the previous configuration.
    q1 = pa10.configuration([0.2, 0.3, 0.1, 1e-4, 0.2, 0.3, 0.1])
    M1 = pa10.ee_pose(q1)
    res = s.solve(M1.translation, M1.rotation, q_prev=q1)
    assert res.success


def test_problem_not_rebuilt_per_solve():
    r = robot("planar7")
    for backend in ("clarabel", "auto"):
        solver = cp.IKSolver(r, backend=backend)
        before = NodeProblem.builds + DirectNodeProblem.builds
        clarabel_before = DirectNodeProblem.solver_builds
        rng = np.random.default_rng(5)
        for _ in range(30):
            solver.solve(r.ee_pose(r.random_configuration(rng)).translation)
        assert NodeProblem.builds + DirectNodeProblem.builds - before == 1
        assert solver.problems_built == 1
        # The direct problem updates Clarabel's data in place: one solver object, built once.
        assert DirectNodeProblem.solver_builds - clarabel_before == (backend == "auto")


def test_statuses_and_result_fields():
    r = robot("pa10")
    res = cp.solve_ik(r, [0.3, 0.2, 0.6])
    assert res.success and res.status == "success"
    assert res.q.shape == (r.nq,)
    assert res.nodes.shape == (4, 3)
    assert res.link_slack.shape == (3,) and np.all(np.abs(res.link_slack) <= 1e-5)
    assert res.solve_time > 0
    assert res.error_bound == pytest.approx(3 * 1e-5 * 0.5)


def test_joint_limits_status_when_none_exists():
    """A target only reachable with the elbow bent beyond the PA-10's 137 degrees."""
    r = robot("pa10")
    S = r.nodes(r.neutral())[0]
    # Wrist 0.1 m from the shoulder needs the elbow folded to about 168 degrees.
    R = np.eye(3)
    W = S + np.array([0.1, 0, 0])
    p = W + R @ np.array([0, 0, 0.08])
    res = cp.solve_ik(r, p, R)
    assert not res.success
    assert res.status == "joint_limits"


def test_bad_input():
    r = robot("pa10")
    with pytest.raises(cp.InvalidArgumentError, match="position"):
        cp.solve_ik(r, [np.nan, 0, 0])
    with pytest.raises(cp.InvalidArgumentError, match="rotation"):
        cp.solve_ik(r, [0.3, 0, 0.5], np.diag([1, 1, -1.0]))
    with pytest.raises(cp.InvalidArgumentError, match="rotation"):
        cp.solve_ik(r, [0.3, 0, 0.5], np.ones((3, 3)))
    with pytest.raises(cp.InvalidArgumentError, match="position"):
        cp.solve_ik(r, [0.3, 0])
    with pytest.raises(cp.UnknownBackendError):
        cp.solve_ik(r, [0.3, 0, 0.5], backend="gurobi")
    with pytest.raises(cp.InvalidArgumentError, match="beta_step"):
        cp.IKSolver(r, beta_step=0)
    with pytest.raises(cp.InvalidArgumentError, match="no_such_option"):
        cp.IKSolver(r, no_such_option=1)
    with pytest.raises(cp.InvalidArgumentError, match="robot"):
        cp.IKSolver("pa10")
    with pytest.raises(cp.InvalidArgumentError, match="q_prev"):
        cp.solve_ik(r, [0.3, 0, 0.5], q_prev=np.zeros(3))


# --- the paper's results as properties (hypothesis) ------------------------------------------

def _planar_problem(n, target):
    return NodeProblem(ProblemShape(2, tuple([1.0] * n), target=target))


@settings(max_examples=40, deadline=None)
@given(theta=hs.floats(0, 2 * np.pi), n=hs.integers(2, 7))
def test_lemma1_free_end_stretched_along_gravity(theta, n):
    prob = _planar_problem(n, "free")
    c = np.array([np.cos(theta), np.sin(theta)])
    sol = prob.solve(np.tile(c, (n + 1, 1)), np.zeros(2))
    assert sol.status == "optimal"
    assert np.max(np.abs(sol.link_slack)) < 1e-6
    d = np.diff(sol.nodes, axis=0)
    np.testing.assert_allclose(d, np.tile(-c, (n, 1)), atol=1e-5)


@settings(max_examples=60, deadline=None)
@given(theta=hs.floats(0, 2 * np.pi), rho=hs.floats(0.05, 4.95), ang=hs.floats(0, 2 * np.pi))
def test_proposition2_at_most_one_slack_link(theta, rho, ang):
    prob = _planar_problem(5, "equal")
    c = np.array([np.cos(theta), np.sin(theta)])
    sol = prob.solve(np.tile(c, (6, 1)), np.zeros(2), rho * np.array([np.cos(ang), np.sin(ang)]))
    assert sol.status == "optimal"
    assert np.sum(sol.link_slack > 1e-5) <= 1


@settings(max_examples=60, deadline=None)
@given(x=hs.floats(1.05, 4.9), y=hs.floats(-3, 3), sign=hs.sampled_from([-1, 1]))
def test_proposition3_projection_longer_than_links(x, y, sign):
    """Gravity along y (theta = pi/2) and |x_n| > largest link: no slack link."""
    if np.hypot(x, y) > 4.95:
        return
    prob = _planar_problem(5, "equal")
    c = np.array([0.0, 1.0])
    sol = prob.solve(np.tile(c, (6, 1)), np.zeros(2), np.array([sign * x, y]))
    assert sol.status == "optimal"
    assert np.max(sol.link_slack) < 1e-5


@settings(max_examples=60, deadline=None)
@given(theta=hs.floats(0, 2 * np.pi), rho=hs.floats(0.01, 69.9), ang=hs.floats(0, 2 * np.pi))
def test_proposition4_auxiliary_forces_make_it_admissible(theta, rho, ang):
    r = robot("planar7")
    solver = cp.IKSolver(r, theta=theta)
    res = solver.solve([rho * np.cos(ang), rho * np.sin(ang)])
    assert res.success, (res.status, res.message)
    assert np.max(res.link_slack) <= solver.eps


@pytest.mark.parametrize("name", ["pa10", "iiwa14_drake.urdf"])
def test_closed_form_backend_matches_the_convex_program(name):
    """The closed-form elbow is the minimiser the SOCP reaches: same configurations."""
    r = robot(name)
    convex, closed = cp.IKSolver(r), cp.IKSolver(r, backend="closed_form")
    rng = np.random.default_rng(11)
    for _ in range(100):
        M = r.ee_pose(r.random_configuration(rng))
        a = convex.solve(M.translation, M.rotation)
        b = closed.solve(M.translation, M.rotation)
        assert a.success and b.success
        assert b.solves == 0  # no cvxpy solve at all
        assert np.max(np.abs(a.q - b.q)) < 1e-5
    far = closed.solve(r.nodes(r.neutral())[0] + [2 * r.reach, 0, 0], np.eye(3))
    assert far.status == "infeasible" and not far.success


@pytest.mark.parametrize("name, full_pose", [("planar7", False), ("cart9", False),
                                             ("pa10", False), ("iiwa14", True)])
def test_direct_clarabel_backend_consistency(name, full_pose):
    """The SOCP assembled for Clarabel without cvxpy: same guarantees, 300 targets."""
    r = robot(name)
    solver = cp.IKSolver(r, backend="clarabel_direct")
    rng = np.random.default_rng(21)
    for _ in range(300):
        M = r.ee_pose(r.random_configuration(rng))
        res = solver.solve(M.translation, M.rotation if full_pose else None)
        assert res.success, (res.status, res.message)
        M2 = r.ee_pose(res.q)
        assert np.linalg.norm(M2.translation - M.translation) <= 1e-6 * max(1.0, r.reach)
    assert all(p.fallback is None for p in solver._problems.values())  # cvxpy never needed


@pytest.mark.parametrize("name, tol", [("lbr_iiwa_14_r820_rosi.urdf", 1e-3)])
def test_approximate_structures_polished_by_fk(name, tol):
    """Near-S-R-S robots: the catenary solution seeds a limit-respecting ProxSuite polish; every
    reported success is exact under Pinocchio FK, every other answer says why."""
    r = robot(name, tolerance=tol)
    solver = cp.IKSolver(r)
    rng = np.random.default_rng(0)
    n, ok, polished = 300, 0, 0
    lo, hi = r.chain_limits()
    for _ in range(n):
        M = r.ee_pose(r.random_configuration(rng))
        res = solver.solve(M.translation, M.rotation)
        if res.success:
            ok += 1
            polished += res.refined
            M2 = r.ee_pose(res.q)
            assert np.linalg.norm(M2.translation - M.translation) <= 1e-6
            a = r.chain_angles(res.q)
            assert np.all(a >= lo - 1e-9) and np.all(a <= hi + 1e-9)
        else:
            assert res.status in ("fk_mismatch", "joint_limits", "infeasible") and res.message
    print(f"{name}: {ok}/{n} succeeded, {polished} polished")
    assert ok >= 0.98 * n
    assert polished > 0


def test_offset_wrist_pa10_solved_exactly():
    """The OpenHRP3 PA-10 (wrist axes 2.5 mm apart) is an exact offset arm: its full poses are
    solved without a polish, on the q7 scan (zoomed where solutions exist only between
    samples)."""
    r = robot("pa10_openhrp3.urdf")
    solver = cp.IKSolver(r)
    rng = np.random.default_rng(0)
    lo, hi = r.chain_limits()
    for _ in range(100):
        M = r.ee_pose(r.random_configuration(rng))
        res = solver.solve(M.translation, M.rotation)
        assert res.success and not res.refined, (res.status, res.message)
        M2 = r.ee_pose(res.q)
        assert np.linalg.norm(M2.translation - M.translation) <= 1e-9
        a = r.chain_angles(res.q)
        assert np.all(a >= lo - 1e-9) and np.all(a <= hi + 1e-9)


def test_target_outside_the_workspace_is_infeasible():
    r = robot("planar7")
    res = cp.IKSolver(r, halfspaces=[((1.0, 0.0, 0.0), 0.0)]).solve([10.0, 0.0, 0.0])
    assert not res.success and res.status == "infeasible" and "workspace" in res.message
    pa10 = robot("pa10")
    M = pa10.ee_pose(pa10.configuration([0.3, 0.5, 0.0, 1.0, 0.0, 0.5, 0.0]))
    y = M.translation[1]
    res = cp.IKSolver(pa10, halfspaces=[((0.0, 1.0, 0.0), y - 0.01)]).solve(M.translation,
                                                                            M.rotation)
    assert res.status == "infeasible"


def test_wrist_on_the_shoulder_with_equal_links():
    r = robot("dlr7")  # links 2 and 2: the wrist can sit on the shoulder, folded
    res = cp.IKSolver(r).solve(r.nodes(r.neutral())[0])
    assert not res.success and res.status in ("joint_limits", "infeasible")
    res = cp.IKSolver(r, backend="closed_form").solve(r.nodes(r.neutral())[0])
    assert not res.success and res.message


@pytest.mark.parametrize("name", ["planar7", "asr_twodof", "double_pendulum"])
def test_planar_attitude_remark4(name):
    """Remark 4: a planar attitude fixes the last link, so the last-but-one node is held."""
    import pinocchio as pin

    r = robot(name)
    solver = cp.IKSolver(r)
    rng = np.random.default_rng(8)
    for _ in range(300):
        M = r.ee_pose(r.random_configuration(rng))
        res = solver.solve(M.translation, M.rotation)
        assert res.success, (res.status, res.message)
        M2 = r.ee_pose(res.q)
        assert np.linalg.norm(M2.translation - M.translation) <= 1e-6 * max(1.0, r.reach)
        assert np.linalg.norm(pin.log3(M2.rotation.T @ M.rotation)) <= 1e-6
    tilted = pin.exp3(np.array([0.3, 0.2, 0.0])) @ M.rotation  # out of the motion plane
    assert solver.solve(M.translation, tilted).status == "infeasible"


@pytest.mark.parametrize("backend", ["auto", "clarabel_direct"])
def test_position_fallbacks_stay_in_the_halfspaces(backend):
    """Found by the fuzz suite: a target straight above the PA-10's shoulder, a half-space through
    it. The fixed-wrist fallback must not hold the wrist outside, nor turn the elbow out."""
    r = robot("pa10")
    p = np.array([0.0, 2.671611830375075e-16, 1.2820464797328939])
    n = np.array([0.19610688165831894, 0.9805825263414855, 0.0])
    res = cp.IKSolver(r, backend=backend).solve(p, halfspaces=[(n, 1.282765693055832e-16)])
    assert res.success, res.message
    assert np.max(r.nodes(res.q) @ n) <= 1e-6
