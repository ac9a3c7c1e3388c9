"""Continuity and completeness of S-R-S tracking (issue 13, items 1-4).

* A PA-10 whose base is turned by about pi follows circles that take joint 1 to its +-3.09 rad
  limits: the field's answer would jump by 3.6-4.6 rad (the other side of the wrap); with
  ``q_prev`` the solver turns the elbow instead and reports it.
* An arm stretched straight up (joints 1, 3, 5 on one axis) spreads the attitude over them.
* Near-S-R-S URDFs at their boundaries (joint 4 at its limit, the elbow stretched) are polished
  from every branch and elbow candidate before a failure is reported.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import catenary_pin as cp

ROOT = Path(__file__).resolve().parent.parent
REAL = ROOT.parent / "shared" / "real-robots"
TOOL_X = np.array([[0.0, 0.0, 1.0], [0.0, 1.0, 0.0], [-1.0, 0.0, 0.0]])  # tool axis along +x


def yawed_pa10(tmp_path, yaw: float) -> cp.Robot:
    text = (ROOT / "robots" / "pa10.urdf").read_text()
    old = '<origin xyz="0 0 0.315" rpy="0 0 0"/>'
    assert old in text
    path = tmp_path / "pa10_yaw.urdf"
    path.write_text(text.replace(old, f'<origin xyz="0 0 0.315" rpy="0 0 {yaw}"/>', 1))
    return cp.load_robot(path)


@pytest.mark.parametrize("yaw", [3.0, 3.2])
def test_circle_through_the_joint1_wrap_has_no_jump(tmp_path, yaw):
    robot = yawed_pa10(tmp_path, yaw)
    solver = cp.IKSolver(robot)
    centre = np.array([0.55, 0.0, 0.45])
    q_prev, steps, rescued = None, [], 0
    for i in range(201):
        t = 2 * np.pi * i / 200  # 200 samples of 3.1 mm
        p = centre + 0.1 * np.array([np.cos(t), np.sin(t), 0.0])
        res = solver.solve(p, TOOL_X, q_prev=q_prev)
        assert res.success, (i, res.status, res.message)
        if q_prev is not None:
            steps.append(float(np.max(np.abs(res.q - q_prev))))
        rescued += "continuity" in res.extras
        q_prev = res.q
    assert max(steps) < 0.25, max(steps)
    if yaw == 3.0:  # the field's elbow would jump here: the rule must have acted
        assert rescued > 0


def test_field_answer_stands_without_a_conflict():
    """Continuity only overrides a jump: an ordinary tracking step keeps the field's elbow."""
    robot = cp.load_robot("pa10")
    solver = cp.IKSolver(robot)
    q = robot.configuration(np.array([0.3, 0.5, 0.1, 1.2, 0.2, 0.6, 0.1]))
    M = robot.ee_pose(q)
    free = solver.solve(M.translation + [0.003, 0.0, 0.0], M.rotation)
    tracked = solver.solve(M.translation + [0.003, 0.0, 0.0], M.rotation, q_prev=free.q)
    assert "continuity" not in tracked.extras
    np.testing.assert_allclose(tracked.q, free.q, atol=1e-9)


@pytest.mark.parametrize("q2", [0.0, 1e-4])
def test_arm_stretched_straight_up_spreads_the_attitude(q2):
    robot = cp.load_robot("iiwa14")
    q = np.array([-0.62, q2, -1.13, 0.0, -1.46, 0.5055, -0.05])  # |q1 + q3 + q5| = 3.21 > 2.97
    M = robot.ee_pose(robot.configuration(q))
    res = cp.IKSolver(robot).solve(M.translation, M.rotation)
    assert res.success, res.message
    assert res.position_error < 1e-6 and res.orientation_error < 1e-6


@pytest.mark.skipif(not REAL.is_dir(), reason=f"third-party URDFs not found at {REAL}")
@pytest.mark.parametrize("name", ["lbr_iiwa_14_r820_rosi.urdf", "pa10_openhrp3.urdf"])
@pytest.mark.parametrize("family", ["q4_at_limit", "stretched"])
def test_near_srs_boundaries_are_solved(name, family):
    robot = cp.load_robot(REAL / name, tolerance=5e-3)
    solver = cp.IKSolver(robot)
    lo, hi = robot.chain_limits()
    rng = np.random.default_rng(11)
    n, ok, statuses = 60, 0, {}
    for _ in range(n):
        a = lo + (hi - lo) * rng.uniform(size=7)
        a[3] = (hi[3] if rng.uniform() < 0.5 else lo[3]) if family == "q4_at_limit" else 0.0
        M = robot.ee_pose(robot.configuration(a))
        res = solver.solve(M.translation, M.rotation)
        ok += res.success
        statuses[res.status] = statuses.get(res.status, 0) + 1
        if res.success:  # every success FK-confirmed and inside the limits
            got = robot.chain_angles(res.q)
            assert np.all(got >= lo - 1e-9) and np.all(got <= hi + 1e-9)
            assert res.position_error <= solver.pos_tol
    # 99-100 % was measured on 200 targets per family (scripts/near_srs.py, in the README);
    # 60 here keep the test short, so one miss is allowed.
    assert ok >= n - 1, statuses


# Joint 4 at its +2.0942 limit, joint 3 near 0, joint 6 near its limit: the two targets of
# ``scripts/near_srs.py`` (seed 0, family q4_at_limit, targets 9 and 125) that every polish from
# the elbow circle left 3e-4-7e-4 m off (issue 13, item 4). Their solutions lie half a turn from
# the field's elbow, and the ProxSuite polish stalls in the nearly singular elbow-turn direction;
# the exact-step fallback (SRSSearch._polish_exactly) reaches them.
ROSI_AT_LIMIT = [
    [-0.35377811477842425, 1.9040068237742838, -0.00061819990297751204, 2.0942,
     0.71329853887844585, 2.0736622025276317, 2.7422377552548580],
    [-2.8896176692627806, 1.3728022134207691, -0.02229069375905279, 2.0942,
     0.6040091247004473, 1.4660581307012248, -1.275021240627675],
]


@pytest.mark.skipif(not REAL.is_dir(), reason=f"third-party URDFs not found at {REAL}")
@pytest.mark.parametrize("a", ROSI_AT_LIMIT, ids=["target9", "target125"])
def test_near_srs_joint4_at_limit_is_reached(a):
    robot = cp.load_robot(REAL / "lbr_iiwa_14_r820_rosi.urdf", tolerance=5e-3)
    solver = cp.IKSolver(robot)
    lo, hi = robot.chain_limits()
    M = robot.ee_pose(robot.configuration(np.array(a)))
    res = solver.solve(M.translation, M.rotation)
    assert res.success, (res.status, res.message, res.position_error)
    got = robot.chain_angles(res.q)
    assert np.all(got >= lo - 1e-9) and np.all(got <= hi + 1e-9)
    from catenary_pin.geometry import pose_error

    err = pose_error(robot.ee_pose(res.q), M.translation, M.rotation)
    assert err[0] <= solver.pos_tol and err[1] <= solver.options.orientation_tolerance


def test_exact_box_least_squares_matches_bvls():
    """The fallback polish's step (refine.box_lstsq) is the exact box-constrained optimum, also
    with a nearly singular matrix and a variable at its bound."""
    from scipy.optimize import lsq_linear

    from catenary_pin.ik.refine import box_lstsq

    rng = np.random.default_rng(3)
    for k in range(200):
        A, b = rng.normal(size=(13, 7)), rng.normal(size=13)
        if k % 3 == 0:
            A[:, 3] = A[:, 2] * (1 + 1e-7)
        lo, hi = -rng.uniform(0, 0.5, 7), rng.uniform(0, 0.5, 7)
        lo[k % 7] = 0.0
        x = box_lstsq(A, b, lo, hi)
        y = lsq_linear(A, b, bounds=(lo, hi), method="bvls", tol=1e-14).x
        assert np.all(x >= lo) and np.all(x <= hi)
        fx, fy = np.sum((A @ x - b) ** 2), np.sum((A @ y - b) ** 2)
        assert fx <= fy + 1e-12 * (1 + fy)


def test_two_link_elbow_does_not_flip():
    """asr_twodof once flipped its elbow (q2 +1.497 -> -1.499) between two samples."""
    robot = cp.load_robot("asr_twodof")
    solver = cp.IKSolver(robot)
    rng = np.random.default_rng(0)
    flips = rescued = 0
    for _ in range(12):
        q0, q1 = robot.random_configuration(rng), robot.random_configuration(rng)
        # Joint 1 clear of its +-3.14 limits, joint 2 clear of the fold (|q2| near pi, where the
        # two elbows meet and a path may cross from one to the other).
        q0, q1 = 0.8 * q0, 0.8 * q1
        q_prev = q0  # on the path's branch: the path itself is a continuous in-limit answer
        for k in range(61):
            p = robot.ee_pose(q0 + (q1 - q0) * k / 60).translation
            res = solver.solve(p, q_prev=q_prev)
            assert res.success
            if q_prev is not None:
                flips += np.max(np.abs(res.q - q_prev)) > 1.0
            rescued += "continuity" in res.extras
            q_prev = res.q
    assert flips == 0 and rescued > 0


def test_joint_with_unset_limits_unwraps_past_pi(tmp_path):
    """URDF limits 0/0 mean 'no limit': a circle around the base turns joint 1 by 2 pi
    continuously instead of wrapping it back by 2 pi."""
    import re

    text = re.sub(r'lower="[^"]*" upper="[^"]*"', 'lower="0" upper="0"',
                  (ROOT / "robots" / "planar7.urdf").read_text())
    path = tmp_path / "planar7_unlimited.urdf"
    path.write_text(text)
    robot = cp.load_robot(path)
    assert any("unlimited" in n for n in robot.notes)
    solver = cp.IKSolver(robot)
    q_prev, turned = None, False
    for i in range(201):
        a = 2 * np.pi * i / 200
        res = solver.solve([50 * np.cos(a), 50 * np.sin(a), 0.0], q_prev=q_prev)
        assert res.success
        if q_prev is not None:  # with [-pi, pi] limits one step here moves by 6.17 rad
            assert np.max(np.abs(res.q - q_prev)) < 0.25
        turned |= bool(np.any(np.abs(res.q) > np.pi))
        q_prev = res.q
    assert turned  # some joint went past +-pi


def test_a_jump_is_measured_against_the_path_step():
    """Issue 23, item 5: below 0.25 rad a joint step is a jump when the move from ``q_prev``'s
    end effector to the target does not warrant it (a 3 mm step, 0.15 rad), not when it does
    (a 0.3 m move, or the ellipse's 0.018 rad for 4.6 mm)."""
    robot = cp.load_robot("pa10")
    strategy = cp.IKSolver(robot).strategy
    prev = np.array([0.3, 0.5, 0.1, 1.2, 0.2, 0.6, 0.1])
    M = robot.ee_pose(robot.configuration(prev))
    near = M.translation + [0.003, 0.0, 0.0]
    far = M.translation + [0.3, 0.0, 0.0]
    assert strategy.jumps(0.15, prev, near, M.rotation)
    assert not strategy.jumps(0.018, prev, M.translation + [0.0046, 0.0, 0.0], M.rotation)
    assert not strategy.jumps(0.15, prev, far, M.rotation)
    assert not strategy.jumps(0.15, prev, near, M.rotation @ _rot_z(0.2))  # a turn warrants it
    assert strategy.jumps(0.3, prev, far, M.rotation)  # above 0.25 rad, whatever the move
    assert strategy.jumps(0.15, prev, near, None)  # a position target too


def _rot_z(a: float) -> np.ndarray:
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
