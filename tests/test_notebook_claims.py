"""What the example notebooks claim, checked directly against the library.

The notebooks (``notebooks/NN_name.py``) show results in tables and figures and hold no assert;
each statement they make in words is a test here, with the notebook's own parameters, so that a
change in behaviour fails with a name instead of going unnoticed in a figure.
``tests/test_notebooks.py`` only checks that the notebooks run.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

import catenary_pin
from catenary_pin.delta import (
    DEFAULT_DELTA,
    DeltaForwardProblem,
    arm_tensions,
    delta_forward,
    sweep,
)
from catenary_pin.obstacles import ConvexMesh, Sphere, min_distance
from catenary_pin.track import run_scenario
from catenary_pin.track.planar import DEFAULT_MOVES, run

# --- 01_planar_obstacles: the default scene and operator script --------------------------------


@pytest.fixture(scope="module")
def planar():
    return run()


def test_01_every_step_succeeds(planar):
    s = planar.summary
    assert s["failed"] == 0
    assert s["succeeded"] == s["steps"] == len(planar.steps) == len(DEFAULT_MOVES)


def test_01_every_step_is_safe(planar):
    s = planar.summary
    assert s["min_obstacle_distance"] > 0  # at the steps
    assert s["min_interpolated_distance"] > 0  # along the joint-space motion between steps
    assert s["max_halfspace_violation"] < 0  # every node strictly inside the half-planes


def test_01_only_a_couple_of_problem_shapes(planar):
    assert 1 <= planar.summary["problems_built"] <= 3


def test_01_some_steps_carry_plane_constraints(planar):
    planes = [sum(c["kind"] == "plane" for c in st["active_constraints"]) for st in planar.steps]
    assert max(planes) > 0
    assert planar.summary["steps_with_active_planes"] == sum(p > 0 for p in planes)


def test_01_proposition_5_partial_steps(planar):
    partial = [st for st in planar.steps if st["status"] == "partial"]
    assert len(partial) == planar.summary["partial"] > 0
    assert all(st["success"] and 0 <= st["reached_fraction"] < 1 for st in partial)
    full = [st for st in planar.steps if st["status"] != "partial"]
    assert all(st["reached_fraction"] == 1 for st in full)


def test_01_blocked_steps_are_nw_w_moves_against_the_lower_box(planar):
    blocked = [st for st in planar.steps if st["reached_fraction"] == 0]
    assert len(blocked) == planar.summary["blocked"] > 0
    assert {st["move"] for st in blocked} <= {"NW", "W"}
    assert all(1e-3 < st["min_distance"] < 5e-3 for st in blocked)  # "about 0.002 from it"


# --- 02_cart_gravity_modes: 3 horizontal modes x 2 concavities ------------------------------------

MODES = ("forward", "none", "backward")
CONCAVITIES = ("up", "down")


@pytest.fixture(scope="module")
def cart_runs():
    return {(h, c): run_scenario("cart", horizontal=h, concavity=c, floor=(c == "down"))
            for h in MODES for c in CONCAVITIES}


def test_02_every_step_succeeds_and_reaches_the_target(cart_runs):
    for key, r in cart_runs.items():
        assert r.summary["failed"] == 0, key
        assert len(r.steps) == 51, key  # 50 steps from the start pose: 51 solves
        assert np.allclose(r.steps[-1]["nodes"][-1], [20, 20, 30], atol=1e-6), key


def test_02_arm_stays_in_its_vertical_plane(cart_runs):
    for key, r in cart_runs.items():
        assert r.summary["max_plane_offset_relative"] < 1e-9, key


def test_02_concavity_sign(cart_runs):
    for (h, c), r in cart_runs.items():
        sags = c == "up"  # up: below the chord (positive area, negative offset); down: above
        assert (r.summary["signed_area"] > 0) == sags, (h, c)
        assert (r.summary["mean_offset"] < 0) == sags, (h, c)


def test_02_horizontal_mode_orders_the_cart(cart_runs):
    for c in CONCAVITIES:
        pos = [cart_runs[h, c].summary["cart_position"] for h in MODES]
        assert pos[0] > pos[1] > pos[2], (c, pos)


# --- 03_pa10_ellipse ------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def ellipse():
    return run_scenario("ellipse", robot="pa10")


def test_03_every_sample_succeeds_and_the_path_closes(ellipse):
    assert ellipse.summary["failed"] == 0
    assert len(ellipse.steps) == 241  # 240 samples, the last one back at the first target
    first, last = ellipse.steps[0], ellipse.steps[-1]
    assert np.allclose(first["target_position"], last["target_position"], atol=1e-12)


def test_03_tool_axis_is_constant_along_x(ellipse):
    for st in ellipse.steps:
        assert np.allclose(np.asarray(st["target_rotation"])[:, 2], [1, 0, 0], atol=1e-12)


def test_03_joints_are_continuous_and_close(ellipse):
    Q = np.array([st["q"] for st in ellipse.steps])
    dq = np.abs(np.diff(Q, axis=0)).max(axis=1)
    assert dq.max() < 0.05  # "about 0.02 rad"
    assert np.abs(Q[-1] - Q[0]).max() < 1e-6
    assert ellipse.summary["closure_joint"] < 1e-6


def test_03_pinocchio_fk_errors(ellipse):
    robot = ellipse.model
    for st in ellipse.steps:
        M = robot.ee_pose(np.asarray(st["q"]))
        R = np.asarray(st["target_rotation"])
        assert np.linalg.norm(M.translation - np.asarray(st["target_position"])) < 1e-7
        assert np.linalg.norm(pin.log3(M.rotation.T @ R)) < 1e-7


# --- 04_delta_forward_kinematics ------------------------------------------------------------------


@pytest.fixture(scope="module")
def locked():
    return DeltaForwardProblem(DEFAULT_DELTA)


@pytest.fixture(scope="module")
def paper():
    return DeltaForwardProblem(DEFAULT_DELTA, lock_platform=False)


@pytest.fixture(scope="module")
def angles():
    return sweep(DEFAULT_DELTA, n=6)


def _yaw_deg(res) -> float:
    off = res.attachments - res.platform_position
    return float(np.degrees(np.arctan2(off[0, 1], off[0, 0])))


def test_04_single_triple_succeeds():
    assert delta_forward([0.2, 0.4, 0.1]).success


def test_04_sweep_has_positive_tensions(angles):
    assert len(angles) == 6**3
    assert all(arm_tensions(DEFAULT_DELTA, a).min() > 0 for a in angles)


def test_04_convex_and_analytic_agree_over_the_sweep(locked, angles):
    results = [locked.solve(a) for a in angles]
    assert all(r.success for r in results)
    assert max(r.analytic_error for r in results) < 1e-6


def test_04_paper_formulation_fails_off_symmetry(locked, paper, angles):
    assert paper.solve([0.3, 0.3, 0.3]).success  # symmetric: no moment about the vertical
    for a in ([0.0, 0.3, 0.6], [0.6, 0.0, 0.3]):
        p, q = paper.solve(a), locked.solve(a)
        assert not p.success and q.success, a
        # the paper's optimum yaws a little (about 0.1 degree, a few 1e-5 m), the locked does not
        assert 0.01 < abs(_yaw_deg(p)) < 1 and 1e-6 < p.analytic_error < 1e-3, a
        assert abs(_yaw_deg(q)) < 1e-6, a
    assert sum(paper.solve(a).success for a in angles) < len(angles)


def test_04_convex_success_exactly_where_the_arms_pull(locked):
    vals = np.linspace(-0.3, 1.0, 14)
    T = np.array([[arm_tensions(DEFAULT_DELTA, [t1, t2, 0.0]).min() for t1 in vals]
                  for t2 in vals])
    ok = np.array([[locked.solve([t1, t2, 0.0]).success for t1 in vals] for t2 in vals])
    margin = np.abs(T) > 1e-3  # away from the boundary itself
    assert np.array_equal(ok[margin], (T > 0)[margin])
    assert ok.any() and (~ok).any()


def test_04_delta_scenario_runs():
    assert run_scenario("delta", n=3).summary["failed"] == 0


# --- 05_gravity_shapes_the_arm: planar7, the field direction picks the configuration -------------

LINK_RADIUS = 0.5


@pytest.fixture(scope="module")
def planar7():
    return catenary_pin.load_robot("planar7")


def _solve(robot, theta, target, **kw):
    return catenary_pin.IKSolver(robot, theta=theta, **kw).solve([*target, 0.0])


def _cross2(d, pts):
    return d[0] * pts[:, 1] - d[1] * pts[:, 0]


def _clearance(robot, theta, target, obstacles):
    res = _solve(robot, theta, target)
    assert res.success, (theta, res.status)
    return min_distance(res.nodes, LINK_RADIUS, obstacles)[0], res.nodes


def test_05_eight_fields_reach_the_target(planar7):
    for th in np.arange(8) * np.pi / 4:
        res = _solve(planar7, th, (30.0, 30.0))
        assert res.success, th
        assert np.linalg.norm(res.nodes[-1, :2] - (30.0, 30.0)) < 1e-5, th


def test_05a_orthogonal_field_avoids_the_disc(planar7):
    centre, radius, target = np.array([20.0, 20.0]), 9.0, (40.0, 40.0)
    disc = [Sphere([*centre, 0.0], radius)]
    d_seg = centre / np.linalg.norm(centre)
    orth = [3 * np.pi / 4, 7 * np.pi / 4]
    for th in orth:  # clear of the disc, every free node on one side of base - centre
        dist, nodes = _clearance(planar7, th, target, disc)
        assert dist > 0, th
        assert len(set(np.sign(_cross2(d_seg, nodes[1:-1, :2])))) == 1, th
    assert _clearance(planar7, np.pi / 4, target, disc)[0] < 0  # along the segment: collides
    sweep_th = np.linspace(0, 2 * np.pi, 33)[:-1]
    clear = [_clearance(planar7, th, target, disc)[0] for th in sweep_th]
    best = sweep_th[int(np.argmax(clear))]
    assert min(abs(best - th) for th in orth) < 1e-9  # the orthogonal fields are the best


def test_05b_guideline_field_avoids_the_wedge(planar7):
    V, half, length = np.array([15.0, 15.0]), np.deg2rad(30), 60.0
    axis = V / np.linalg.norm(V)

    def rotate(v, a):
        return np.array([np.cos(a) * v[0] - np.sin(a) * v[1],
                         np.sin(a) * v[0] + np.cos(a) * v[1]])

    corners = np.array([V, V + length * rotate(axis, half), V + length * rotate(axis, -half)])
    wedge = [ConvexMesh(np.array([[*p, z] for p in corners for z in (-20.0, 20.0)]))]
    target = (10.0, 50.0)
    good, bad = 7 * np.pi / 4, 3 * np.pi / 4
    assert abs(np.cos(good) * axis[0] + np.sin(good) * axis[1]) < 1e-12  # orthogonal to base-V
    dist, nodes = _clearance(planar7, good, target, wedge)
    assert dist > 0
    assert np.all(_cross2(axis, nodes[1:, :2]) > 0)  # all on the target's side
    assert _clearance(planar7, bad, target, wedge)[0] < 0  # the opposite sense collides


def test_05c_vertical_field_keeps_the_arm_in_the_stripe(planar7):
    xmin, xmax, target = -4.0, 8.0, (3.0, 50.0)
    walls = [((1, 0, 0), xmax), ((-1, 0, 0), -xmin)]

    def outcome(th, with_walls):
        res = _solve(planar7, th, target, halfspaces=walls if with_walls else ())
        x = res.nodes[:, 0]
        return res.success, bool(np.all((x >= xmin - 1e-6) & (x <= xmax + 1e-6))), res.status

    for th in (np.pi / 2, -np.pi / 2):
        assert outcome(th, True)[:2] == (True, True), th  # vertical field, walls imposed
    assert outcome(np.pi / 2, False)[:2] == (True, True)  # ... and even without the walls
    success, inside, _ = outcome(0.0, False)
    assert success and not inside  # horizontal field: the chain leaves the stripe
    success, inside, status = outcome(0.0, True)
    # Pressed against the walls, the paper's forces leave a link slack; the held-node stage
    # (issue 13, item 6) then stretches the arm along the wall.
    assert success and inside and status == "success"
