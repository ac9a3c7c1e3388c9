"""The compiled single full pose of offset 7-DOF arms (decode.offset_pose): the q7 search, the
configuration and, for an approximate structure (xArm7's URDF rounding), the polish onto the
arm, in one call; one Pinocchio FK confirms. Unusual input goes to the general path."""

from __future__ import annotations

import numpy as np
import pytest

import catenary_pin as cp
from catenary_pin.decode.offset_pose import _polish
from catenary_pin.robots.model import example_robot_data_dir

pytestmark = pytest.mark.skipif(example_robot_data_dir() is None,
                                reason="example-robot-data's robots are not installed")

ARMS = [("panda", "panda_hand_tcp"), ("xarm7", "link_eef")]


def _poses(r, n, seed):
    rng = np.random.default_rng(seed)
    qs = [r.random_configuration(rng) for _ in range(n)]
    return qs, [(np.array(M.translation), np.array(M.rotation)) for M in map(r.ee_pose, qs)]


def _potential(r, q, f):
    _, E, W, _ = r.nodes(q)
    return float((E + W) @ f)


@pytest.mark.parametrize("name, frame", ARMS)
def test_compiled_full_pose_is_confirmed_and_chosen_as_asked(name, frame):
    r = cp.load_robot(name, ee_frame=frame)
    s = cp.IKSolver(r)
    st = s.strategy
    assert st.kernel is not None and st.pose.W[11] == (1.0 if r.approximate else 0.0)
    lo, hi = r.chain_limits()
    qs, poses = _poses(r, 25, 4)
    f = np.array([0.4, 0.3, -1.0])
    fast = 0
    for q, (p, R) in zip(qs, poses, strict=True):
        a = st.solve_pose_compiled(p, R, None, None)
        b = st.solve_pose_compiled(p, R, q, None)  # q_prev at a solution: it comes back
        c = st.solve_pose_compiled(p, R, None, f)
        for res in (a, b, c):
            if res is None:  # declined (xArm7: a polish that left the limits): the general path
                res = s.solve(p, R)
            else:
                fast += 1
            assert res.success
            F = r.ee_pose(res.q)
            assert np.linalg.norm(F.translation - p) <= 1e-7 * max(1, r.structure.reach)
            assert np.arccos(np.clip((np.trace(F.rotation.T @ R) - 1) / 2, -1, 1)) <= 1e-7
            x = r.chain_angles(res.q)
            assert np.all(x >= lo - 1e-9) and np.all(x <= hi + 1e-9)
        if b is not None:  # (an approximate structure's solution is a polish away from q)
            near = 1e-3 if r.approximate else 1e-5
            assert np.max(np.abs(r.chain_angles(b.q) - r.chain_angles(q))) < near
        if a is not None and c is not None:  # each field's answer is its own best
            assert _potential(r, c.q, f) <= _potential(r, a.q, f) + 1e-6
            f0 = st.default_field
            assert _potential(r, a.q, f0) <= _potential(r, c.q, f0) + 1e-6
    assert fast >= 70  # the compiled path answers almost every target itself
    # the defaults come back after a solve with q_prev and a field
    p, R = poses[0]
    a1 = st.solve_pose_compiled(p, R, qs[1], f)
    a2 = st.solve_pose_compiled(p, R, None, None)
    a3 = s._solve_free(p, R, None, None, None, None, tried=True)
    assert a1 is not None and a2 is not None
    np.testing.assert_allclose(a2.q, a3.q, atol=1e-9)


def test_unusual_input_goes_to_the_general_path():
    r = cp.load_robot("panda", ee_frame="panda_hand_tcp")
    s = cp.IKSolver(r)
    st = s.strategy
    _, [(p, R)] = _poses(r, 1, 5)
    assert st.solve_pose_compiled(list(p), R, None, None) is None
    assert st.solve_pose_compiled(p, R.astype(np.float32), None, None) is None
    assert st.solve_pose_compiled(p, R * (1 + 1e-8), None, None) is None
    assert st.solve_pose_compiled(np.array([np.nan, 0, 0.5]), R, None, None) is None
    assert st.solve_pose_compiled(np.array([3.0, 0, 0.5]), R, None, None) is None
    assert st.solve_pose_compiled(p, R, np.zeros(3), None) is None  # a q_prev of a bad shape
    assert s.solve(list(p), R).success
    assert s.solve(p, R * (1 + 1e-8)).success
    with pytest.raises(cp.CatenaryError):
        s.solve(np.array([np.nan, 0, 0.5]), R)
    with pytest.raises(cp.CatenaryError):
        s.solve(p, R, q_prev=np.zeros(3))
    assert not s.solve(np.array([3.0, 0, 0.5]), R).success


def test_polish_brings_an_approximate_answer_onto_the_arm():
    """xArm7's shoulder axes miss by 0.5 um: the structure's answer is that far off, and the
    compiled Gauss-Newton steps on the arm's own axes remove it; a start far off is refused."""
    r = cp.load_robot("xarm7", ee_frame="link_eef")
    assert r.approximate
    st = cp.IKSolver(r).strategy
    k = st.pose
    W = k.W
    oc, ol = int(W[0]), int(W[1])
    C, X = W[oc:oc + 51].reshape(17, 3), W[oc + 51:ol]
    lo, hi = k.L[0].copy(), k.L[1].copy()
    qs, poses = _poses(r, 10, 6)
    for q, (p, R) in zip(qs, poses, strict=True):
        a = r.chain_angles(q) + 1e-6
        assert _polish(C, X, a, p, np.ascontiguousarray(R), lo, hi)
        F = r.ee_pose(r.configuration(a))
        assert np.linalg.norm(F.translation - p) < 1e-12
        assert np.linalg.norm(F.rotation - R) < 1e-12
        assert not _polish(C, X, r.chain_angles(q) + 0.5, p, np.ascontiguousarray(R), lo, hi)


@pytest.mark.parametrize("name, frame", ARMS)
def test_bounded_scan_is_the_full_scan(name, frame):
    """The scan taken best bound first and stopped at the first bound no better than its best
    finds the full scan's best (score and angles), by the field or by the joint motion."""
    from catenary_pin.decode.offset_kernel import _scan, offset_scan
    from catenary_pin.decode.offset_pose import _bounds

    r = cp.load_robot(name, ee_frame=frame)
    st = cp.IKSolver(r).strategy
    ctx, grid = st.ctx, st.q7_grid
    n = len(grid)
    qs, poses = _poses(r, 40, 8)
    for f in (np.array([0.0, 0.0, -1.0]), np.array([0.5, -0.3, 0.2])):
        for i, (p, R) in enumerate(poses):
            R = np.ascontiguousarray(R)
            for use_prev, ref in ((False, st.ref0), (True, r.chain_angles(qs[i - 1]))):
                a, b = np.zeros(7), np.zeros(7)
                ca, sa = offset_scan(st._C, p, R, grid, ctx.lo, ctx.hi, ref, tuple(f),
                                     tuple(f), use_prev, a, np.empty(n), np.empty(n))
                bounds = np.empty(n)
                _bounds(st._C, p, R, grid, n, tuple(f), tuple(f), use_prev, ref, ctx.lo,
                        ctx.hi, bounds)
                cb, sb = _scan(st._C, p, R, grid, ctx.lo, ctx.hi, ref, tuple(f), tuple(f),
                               use_prev, b, np.empty(n), np.empty(n), np.argsort(bounds),
                               bounds)
                assert ca == cb
                if ca == 0:  # the same best (angles that score it: ties may differ)
                    assert sb == pytest.approx(sa, abs=1e-12)
                    E, W = st.dec.elbow_wrist(b)
                    own = np.max(np.abs(b - ref)) if use_prev else (E + W) @ f
                    assert own == pytest.approx(sb, abs=1e-9)
