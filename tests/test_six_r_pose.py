"""The compiled single full pose of 6-DOF arms (decode.six_r_pose): it answers as the general
path does (the same solution, chosen by the field or by q_prev), confirms on the requested frame,
and hands everything unusual to the general path."""

from __future__ import annotations

import numpy as np
import pytest

import catenary_pin as cp
from catenary_pin.robots.model import example_robot_data_dir

pytestmark = pytest.mark.skipif(example_robot_data_dir() is None,
                                reason="example-robot-data's robots are not installed")

SIX_R = [("ur5", "tool0"), ("kinova", "j2s6s200_end_effector"), ("z1", "link06")]


def _targets(r, n, seed):
    rng = np.random.default_rng(seed)
    qs = [r.random_configuration(rng) for _ in range(n)]
    return qs, [r.ee_pose(q) for q in qs]


def _general(s, p, R, q_prev=None, field=None):
    """The general path's answer (the compiled entry skipped)."""
    return s._solve_free(p, R, q_prev, field, None, None, tried=True)


def _key(r, q, kw):
    """What chooses: the joint motion from q_prev, else the potential of the nodes."""
    if kw.get("q_prev") is not None:
        return float(np.max(np.abs(r.chain_angles(q) - r.chain_angles(kw["q_prev"]))))
    f = kw.get("field", np.array([0.0, 0.0, -1.0]))
    return float(np.sum(r.nodes(q) @ f))


@pytest.mark.parametrize("name, frame", SIX_R)
def test_compiled_answer_is_the_general_paths(name, frame):
    r = cp.load_robot(name, ee_frame=frame)
    s = cp.IKSolver(r)
    assert s.strategy.kernel is not None
    qs, poses = _targets(r, 30, 3)
    field = np.array([0.3, -0.2, -1.0])
    for i, M in enumerate(poses):
        p, R = np.array(M.translation), np.array(M.rotation)  # R column-major, as Pinocchio's
        prev = qs[i - 1] if i else None
        for kw in ({}, {"q_prev": prev}, {"field": field}, {"q_prev": qs[i], "field": field}):
            fast = s.strategy.solve_pose_compiled(p, R, kw.get("q_prev"), kw.get("field"))
            slow = _general(s, p, R, kw.get("q_prev"), kw.get("field"))
            assert fast is not None and fast.success and slow.success, (i, kw)
            # the same choice (two solutions whose nodes tie, as Kinova's may, are both right)
            assert (np.allclose(fast.q, slow.q, atol=1e-9)
                    or abs(_key(r, fast.q, kw) - _key(r, slow.q, kw)) <= 1e-9), (i, kw)
            F = r.ee_pose(fast.q)
            assert np.linalg.norm(F.translation - p) <= 1e-6
            assert np.linalg.norm(F.rotation - R) <= 1e-6
            assert fast.position_error <= 1e-6 and fast.orientation_error <= 1e-6
    # q_prev at a solution: that solution comes back
    res = s.solve(np.array(poses[0].translation), np.array(poses[0].rotation), q_prev=qs[0])
    np.testing.assert_allclose(r.chain_angles(res.q), r.chain_angles(qs[0]), atol=1e-7)
    # the defaults are restored after a solve with q_prev and a field
    M = poses[5]
    a = s.solve(np.array(M.translation), np.array(M.rotation))
    b = _general(s, np.array(M.translation), np.array(M.rotation))
    assert abs(_key(r, a.q, {}) - _key(r, b.q, {})) <= 1e-9


def test_unusual_input_goes_to_the_general_path():
    r = cp.load_robot("ur5")
    s = cp.IKSolver(r)
    st = s.strategy
    M = r.ee_pose(r.random_configuration(np.random.default_rng(4)))
    p, R = np.array(M.translation), np.array(M.rotation)
    assert st.solve_pose_compiled(list(p), R, None, None) is None
    assert st.solve_pose_compiled(p, R.astype(np.float32), None, None) is None
    assert st.solve_pose_compiled(p, R * (1 + 1e-9), None, None) is None  # not a rotation
    assert st.solve_pose_compiled(np.array([np.nan, 0.0, 0.0]), R, None, None) is None
    assert st.solve_pose_compiled(np.array([5.0, 0.0, 0.0]), R, None, None) is None
    # and the general path answers (or names the argument)
    assert s.solve(list(p), R).success
    assert s.solve(p, R * (1 + 1e-9)).success  # projected onto SO(3)
    with pytest.raises(cp.CatenaryError):
        s.solve(np.array([np.nan, 0.0, 0.0]), R)
    assert s.solve(np.array([5.0, 0.0, 0.0]), R).status == "infeasible"


def test_no_solution_inside_the_limits_is_reported_by_the_general_path():
    """Limits narrowed around one solution: another pose of the same arm has none inside."""
    r = cp.load_robot("kinova", ee_frame="j2s6s200_end_effector")
    s = cp.IKSolver(r)
    st = s.strategy
    lo, hi = st.kernel.L[0].copy(), st.kernel.L[1].copy()
    q = r.random_configuration(np.random.default_rng(9))
    a = r.chain_angles(q)
    try:
        st.kernel.L[0], st.kernel.L[1] = a - 1e-3, a + 1e-3
        M = r.ee_pose(q)
        assert st.solve_pose_compiled(np.array(M.translation), np.array(M.rotation), None,
                                      None) is not None
        far = r.configuration(a + 0.5)
        M = r.ee_pose(far)
        assert st.solve_pose_compiled(np.array(M.translation), np.array(M.rotation), None,
                                      None) is None
    finally:
        st.kernel.L[0], st.kernel.L[1] = lo, hi


@pytest.mark.parametrize("name, frame", SIX_R)
def test_thousand_full_poses(name, frame):
    """The issue's target on 6-DOF arms: >= 99.5 % of 1,000 in-limit FK targets, every success
    confirmed on the requested frame by Pinocchio FK (1e-6 m, 1e-6 rad), inside the limits."""
    r = cp.load_robot(name, ee_frame=frame)
    s = cp.IKSolver(r)
    lo, hi = r.chain_limits()
    _, poses = _targets(r, 1000, 12)
    ok = 0
    for M in poses:
        p, R = np.array(M.translation), np.array(M.rotation)
        res = s.solve(p, R)
        if not res.success:
            continue
        F = r.ee_pose(res.q)
        assert np.linalg.norm(F.translation - p) <= 1e-6
        assert np.arccos(np.clip((np.trace(F.rotation.T @ R) - 1) / 2, -1, 1)) <= 1e-6
        a = r.chain_angles(res.q)
        assert np.all(a >= lo - 1e-9) and np.all(a <= hi + 1e-9)
        ok += 1
    print(f"{name} full pose: {ok}/1000")
    assert ok >= 995
