"""The compiled scan of a searched arm's full pose (decode.searched_pose) against the Python
strategy it replaces: the same answers (up to ties of the key), on the same requested frame.
Also the 6R read from its tip with no joint searched (alexander's leg: axes 3-5 parallel),
Baxter's paired 6R (its roots found by a 1-D search at each sample), and the arms whose samples
take the elbow's band (Baxter, PR2, Romeo)."""

from __future__ import annotations

import numpy as np
import pytest

import catenary_pin as cp
from catenary_pin.decode.searched_pose import LIMITS, NO_SOLUTION

ARMS = [("tiago_no_hand", None), ("centauro", "ball1_tip"), ("pr2", "l_gripper_tool_frame"),
        ("alexander_v1.lowerBodyOnly", "LEFT_FOOT_IMU_LINK"),
        ("baxter", "left_gripper_base_link"),  # the paired axes' 1-D search per sample
        ("romeo_small", "l_gripper")]  # two searched joints and the elbow's band


def _targets(robot, solver, n, seed):
    rng = np.random.default_rng(seed)
    lo = np.maximum(solver.ctx.lo, -np.pi)
    hi = np.minimum(solver.ctx.hi, np.pi)
    qs = [robot.configuration(rng.uniform(lo, hi)) for _ in range(n)]
    return qs, [robot.ee_pose(q) for q in qs]


def _key(robot, q, field, prev):
    a = robot.chain_angles(q)
    if prev is not None:
        return float(np.max(np.abs(a - robot.chain_angles(prev))))
    return float(np.sum(robot.nodes(q) @ field))


@pytest.fixture(scope="module", params=ARMS, ids=[a for a, _ in ARMS])
def arm(request):
    name, frame = request.param
    robot = cp.load_robot(name, ee_frame=frame) if frame else cp.load_robot(name)
    return robot, cp.IKSolver(robot)


@pytest.mark.parametrize("tracking", [False, True], ids=["field", "q_prev"])
def test_the_scan_gives_the_python_strategys_answer(arm, tracking):
    robot, solver = arm
    strategy = solver.strategy
    kernel = strategy.kernel
    assert kernel is not None
    qs, poses = _targets(robot, solver, 40, 3)
    field = strategy.default_field
    served = 0
    for i, M in enumerate(poses):
        prev = qs[i - 1] if tracking and i else None
        p, R = M.translation.copy(), np.ascontiguousarray(M.rotation)
        fast = strategy.solve_pose_compiled(p, R, prev, None)
        solver._kernel = None  # the Python strategy alone
        try:
            slow = solver.solve(p, R, q_prev=prev)
        finally:
            solver._kernel = kernel
        assert slow.success, slow.message
        if fast is None:  # the general path decided (a denser grid, the repair)
            continue
        served += 1
        assert fast.success
        stage = "closed_form" if robot.kind == "six_r" else "q1_search"
        assert fast.extras["admissibility"]["stage"] == stage
        # confirmed on the requested frame, inside the limits
        got = robot.ee_pose(fast.q)
        assert np.linalg.norm(got.translation - p) <= 1e-6
        assert np.linalg.norm(got.rotation - R) <= 1e-6
        a = robot.chain_angles(fast.q)
        assert np.all((a >= solver.ctx.lo - 1e-9) & (a <= solver.ctx.hi + 1e-9))
        # the same choice: equal keys (two solutions can tie, as a wrist flip's nodes do)
        k_fast = _key(robot, fast.q, field, prev)
        k_slow = _key(robot, slow.q, field, prev)
        assert k_fast == pytest.approx(k_slow, abs=1e-8), i
    assert served >= 36  # the scan serves almost every target itself


def test_solve_goes_through_the_scan(arm):
    """IKSolver.solve answers a Pinocchio pose (column-major rotation) from the kernel's call:
    the configuration is the one the kernel wrote."""
    robot, solver = arm
    kernel = solver.strategy.kernel
    idx, two, _ = robot._chain_slots()
    slots = np.concatenate([idx, idx[two] + 1])  # the chain's entries of a configuration
    qs, poses = _targets(robot, solver, 5, 4)
    for M in poses:
        kernel.q[slots] = np.nan  # only the kernel's call can fill them again
        res = solver.solve(M.translation, M.rotation)
        assert res.success and res.backend == "closed_form"
        assert np.all(np.isfinite(kernel.q))
        np.testing.assert_array_equal(res.q, kernel.q)


def test_a_pose_out_of_reach_is_left_to_the_general_path(arm):
    robot, solver = arm
    strategy = solver.strategy
    p = np.array([5.0, 0.0, 1.0])  # metres away from every arm here
    R = np.eye(3)
    assert strategy.kernel.solve(p, R) in (NO_SOLUTION, LIMITS)
    assert strategy.solve_pose_compiled(p, R, None, None) is None
    res = solver.solve(p, R)
    assert not res.success
    assert res.status in ("not_found", "infeasible", "joint_limits")
    assert res.message


POSITION_ARMS = ARMS + [("ur5", "tool0"), ("kinova", None)]


@pytest.mark.parametrize("name,frame", POSITION_ARMS, ids=[a for a, _ in POSITION_ARMS])
@pytest.mark.parametrize("tracking", [False, True], ids=["field", "q_prev"])
def test_the_position_scan_gives_the_python_strategys_answer(name, frame, tracking):
    """Position targets: the attitudes' loop in one compiled call (solve_position_w) against
    the Python loop it replaces: the same successes and keys."""
    robot = cp.load_robot(name, ee_frame=frame) if frame else cp.load_robot(name)
    solver = cp.IKSolver(robot)
    strategy = solver.strategy
    assert strategy.position_kernel is not None
    qs, poses = _targets(robot, solver, 20, 6)
    field, served = strategy.default_field, 0
    for i, M in enumerate(poses):
        prev = qs[i - 1] if tracking and i else None
        p = M.translation.copy()
        fast = strategy.solve_position_compiled(p, prev, None)
        solver._fast_position = False
        try:
            slow = solver.solve(p, q_prev=prev)
        finally:
            solver._fast_position = True
        assert slow.success, slow.message
        assert fast is not None, i
        assert fast.success
        assert np.linalg.norm(robot.ee_pose(fast.q).translation - p) <= 1e-6
        a = robot.chain_angles(fast.q)
        assert np.all((a >= solver.ctx.lo - 1e-9) & (a <= solver.ctx.hi + 1e-9))
        stage = fast.extras["admissibility"]["stage"]
        assert stage == slow.extras["admissibility"]["stage"]
        if stage == "limit_repair":  # the same search found nothing: both repaired (the
            continue                 # repair reaches the target, it does not choose)
        served += 1
        assert stage == "attitude_search"
        assert _key(robot, fast.q, field, prev) == pytest.approx(
            _key(robot, slow.q, field, prev), abs=1e-8), i
    assert served >= 5


@pytest.mark.parametrize("name, frame", [("romeo_small", "l_gripper"), ("tiago_no_hand", None),
                                         ("baxter", "left_gripper_base_link")])
def test_the_frames_placed_once_are_the_scans_own(name, frame):
    """The searched joints' motion and the potential of their nodes at every sample of the
    first two stages, read from the table that the solver fills once, equal what the scan
    computes at the sample (a random field: the nodes of each searched joint count)."""
    from catenary_pin.decode import searched_pose as sp

    robot = cp.load_robot(name, ee_frame=frame) if frame else cp.load_robot(name)
    solver = cp.IKSolver(robot)
    kernel, o = solver.strategy.kernel, solver.strategy.o
    kernel.set(field=np.random.default_rng(5).normal(size=kernel.F.shape))
    W = kernel.W
    g = W[int(W[sp.H_GRID]):]
    K, nd, ntg = int(g[0]), int(g[1]), int(g[2])
    g1, tgrid = g[4:4 + K], g[4 + K + nd:4 + K + nd + ntg]
    torsos = np.concatenate([[kernel.ref0[0]], tgrid]) if o == 2 else np.zeros(1)
    S = W[int(W[sp.H_S]) + 1:int(W[sp.H_S]) + 1 + sp.S_STRIDE * o]
    frames = W[int(W[sp.H_FRAMES]):]
    vals = np.empty(2)
    for i, d in enumerate(torsos):
        for j, v in enumerate(g1):
            vals[0], vals[o - 1] = d, v
            (R1, t1), c1 = sp._frame(W, vals, o, S)
            (R2, t2), c2 = sp._framed(W, frames, i * K + j)
            assert np.allclose(R1, R2, atol=1e-14) and np.allclose(t1, t2, atol=1e-14)
            assert c1 == pytest.approx(c2, abs=1e-13)
