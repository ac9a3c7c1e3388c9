"""Axes meeting in pairs (Baxter): the 6R search and the 7-DOF arm around it.

Baxter's last six joints meet two by two (s1-e0, e1-w0, w1-w2) and nowhere three at a time, so
no closed form applies: :mod:`catenary_pin.decode.paired_6r` solves them by a 1-D search with an
exact closed form at each root, and the arm searches its first joint around that.
"""

from __future__ import annotations

import numpy as np
import pytest
from conftest import fk_consistency

import catenary_pin as cp
from catenary_pin.decode.paired_6r import PairedSixRSolver, paired_defect
from catenary_pin.decode.screw import ScrewChain
from catenary_pin.decode.six_r import wrap
from catenary_pin.robots.model import example_robot_data_dir

pytestmark = pytest.mark.skipif(example_robot_data_dir() is None,
                                reason="example-robot-data's robots are not installed")

FRAME = "left_gripper_base_link"


@pytest.fixture(scope="module")
def baxter():
    return cp.load_robot("baxter", ee_frame=FRAME)


@pytest.fixture(scope="module")
def sub(baxter):
    full = ScrewChain.from_robot(baxter)
    return ScrewChain(full.axes[1:], full.points[1:], full.revolute[1:], full.tip,
                      full.joints[1:])


def _found(sols, q, tol=1e-6):
    return len(sols) and np.min(np.max(np.abs(wrap(sols - q)), axis=1)) < tol


def test_baxter_loads_as_a_searched_joint_ahead_of_paired_axes(baxter):
    assert baxter.kind == "searched_six_r" and not baxter.approximate
    assert baxter.structure.groups == ((1, 2), (3, 4), (5, 6))
    assert baxter.chain_names == ["left_s0", "left_s1", "left_e0", "left_e1", "left_w0",
                                  "left_w1", "left_w2"]
    right = cp.load_robot("baxter", ee_frame="right_gripper_base_link")
    assert right.kind == "searched_six_r" and right.chain_names[0] == "right_s0"


def test_every_root_reproduces_its_pose_and_the_original_is_found(sub):
    """Of 400 random configurations of the six joints, each pose's roots all reproduce it by
    FK, and the configuration it came from is among them (all but the few the search may miss
    at a double root: at most 1 %)."""
    solver = PairedSixRSolver(sub)
    assert paired_defect(sub) < 1e-9
    rng = np.random.default_rng(3)
    Q = rng.uniform(-np.pi, np.pi, (400, 6))
    T = sub.fk_many(Q)
    sols = solver.solve_many(T)
    found = 0
    for q, s, t in zip(Q, sols, T, strict=True):
        if len(s):
            err = np.abs(sub.fk_many(s)[:, :3, :] - t[:3, :]).max()
            assert err <= 1e-9
        found += bool(_found(s, q))
    assert found >= 396, found
    assert max(map(len, sols)) <= 16


def test_a_denser_search_finds_what_the_default_finds(sub):
    """The default samples find the same roots as four times as many, but for the rare
    double roots: the count of roots is within 0.5 % of the dense count."""
    rng = np.random.default_rng(4)
    T = sub.fk_many(rng.uniform(-np.pi, np.pi, (200, 6)))
    n = sum(map(len, PairedSixRSolver(sub).solve_many(T)))
    dense = sum(map(len, PairedSixRSolver(sub, samples=256).solve_many(T)))
    assert n <= dense and n >= 0.995 * dense, (n, dense)


def _rot(w, t):
    K = np.array([[0.0, -w[2], w[1]], [w[2], 0.0, -w[0]], [-w[1], w[0], 0.0]])
    return np.eye(3) + np.sin(t) * K + (1.0 - np.cos(t)) * K @ K


def test_the_search_function_is_the_attitude_condition(sub):
    """The search's ``g`` (from the chain's and the placement's constants) is the attitude
    condition ``w_5 . (R^T R_G w_6) - w_5 . w_6`` of the angles the root's closed form gives at
    the same ``t_4`` (``R = R_1 R_2 R_3 R_4``, by Rodrigues here), on every branch where both
    call it exact, at 300 random angles of 20 random placements; and those angles place the
    point ``C`` where the placement does."""
    from catenary_pin.decode.paired_kernel import _frame1, _gvals, _root, _turns

    solver = PairedSixRSolver(sub)
    W, P = solver.w, solver._points
    A, B, C = (tuple(P[i]) for i in range(3))
    rng = np.random.default_rng(8)
    G = sub.fk_many(rng.uniform(-np.pi, np.pi, (20, 6))) @ solver._tip_inv
    gv, ok = np.empty((1, 4)), np.empty((1, 4), dtype=bool)
    turns = _turns(W, A, B, C)
    c56 = float(W[4] @ W[5])
    compared = 0
    for g in G:
        Rg = tuple(g[:3, :3].ravel())
        Cp = tuple(g[:3, :3] @ P[2] + g[:3, 3])
        d = float(np.linalg.norm(np.subtract(Cp, A)))
        K, Ks = _frame1(W, tuple(np.subtract(Cp, A)), tuple(g[:3, :3] @ W[5]))
        for t in rng.uniform(-np.pi, np.pi, 15):
            _gvals(W, A, B, turns, K, Ks, d, c56, np.cos(t), np.sin(t), 0, 4, gv, ok, 0, False)
            for b in range(4):
                ref, exact, t1, t2, t3 = _root(W, A, B, turns, K, Ks, Rg, Cp, d, tuple(P[3]),
                                                 t, b)[:5]
                assert ok[0, b] == exact
                if not exact:
                    continue
                R = _rot(W[0], t1) @ _rot(W[1], t2) @ _rot(W[2], t3) @ _rot(W[3], t)
                attitude = W[4] @ (R.T @ g[:3, :3] @ W[5]) - c56
                assert abs(gv[0, b] - attitude) < 1e-12, (b, gv[0, b], attitude)
                assert abs(ref - attitude) < 1e-12
                # E_1 .. E_4 take C to C' (axes 1, 2 through A; 3, 4 through B)
                c4 = P[1] + _rot(W[2], t3) @ _rot(W[3], t) @ (P[2] - P[1])
                c1 = P[0] + _rot(W[0], t1) @ _rot(W[1], t2) @ (c4 - P[0])
                assert np.allclose(c1, Cp, atol=1e-9)
                compared += 1
    assert compared > 600


def test_a_joint_3_limit_leaves_every_root_inside_it(sub, baxter):
    """With joint 3's limits (e1's, as the scan passes them), the search still finds every root
    whose ``t_3`` lies inside them, and refines few of those outside: 400 placements, half of
    them from an e1 angle inside its limits."""
    from catenary_pin.decode.paired_kernel import paired_roots

    solver = PairedSixRSolver(sub)
    lo, hi = baxter.model.lowerPositionLimit, baxter.model.upperPositionLimit
    j = baxter.model.getJointId("left_e1")
    lo3, hi3 = lo[baxter.model.joints[j].idx_q], hi[baxter.model.joints[j].idx_q]
    rng = np.random.default_rng(12)
    Q = rng.uniform(-np.pi, np.pi, (400, 6))
    Q[:200, 2] = rng.uniform(lo3, hi3, 200)
    G = np.ascontiguousarray(sub.fk_many(Q) @ solver._tip_inv)
    a, ia, b, ib = np.empty((80, 6)), np.empty(80, dtype=np.int64), np.empty((80, 6)), \
        np.empty(80, dtype=np.int64)
    inside, outside = 0, 0
    for g in G:
        n = paired_roots(solver.w, solver._points, g[None], 32, 40, a, ia, -np.inf, np.inf)
        m = paired_roots(solver.w, solver._points, g[None], 32, 40, b, ib, lo3 - 1e-6, hi3 + 1e-6)
        t3 = a[:n, 2] + np.ceil((lo3 - 1e-9 - a[:n, 2]) / (2 * np.pi)) * 2 * np.pi
        keep = a[:n][t3 <= hi3 + 1e-9]
        for x in keep:
            assert np.any(np.max(np.abs(wrap(b[:m] - x)), axis=1) < 1e-9)
        inside += len(keep)
        outside += m - len(keep)
    assert inside > 1000
    assert outside <= 0.02 * inside, (outside, inside)


def test_a_chain_without_meeting_pairs_is_refused(sub):
    bent = ScrewChain(sub.axes, sub.points + np.array([0, 0, 0.01]) * (np.arange(6) == 1)[:, None],
                      sub.revolute, sub.tip)
    with pytest.raises(cp.UnsupportedStructureError, match="pairs"):
        PairedSixRSolver(bent)


@pytest.mark.parametrize("mode", ["pose", "position"])
def test_baxter_fk_targets_are_solved_on_its_frame(baxter, mode):
    ok, ep, er = fk_consistency(baxter, mode, 12, 9)
    assert ep <= 1e-6 and er <= 1e-6
    assert ok >= (12 if mode == "pose" else 11), ok


def test_q_prev_on_baxter_stays_on_the_path(baxter):
    """Tracking a short straight path with ``q_prev``: every step a small joint step."""
    s = cp.IKSolver(baxter)
    q0 = baxter.configuration(np.array([0.2, -0.4, 0.3, 1.2, -0.2, 0.6, 0.1]))
    M = baxter.ee_pose(q0)
    prev = q0
    for k in range(1, 11):
        res = s.solve(M.translation + np.array([0.003 * k, 0, 0]), M.rotation, q_prev=prev)
        assert res.success, res.message
        step = np.max(np.abs(baxter.chain_angles(res.q) - baxter.chain_angles(prev)))
        assert step < 0.1, (k, step)
        prev = res.q


@pytest.mark.slow
@pytest.mark.parametrize("mode", ["pose", "position"])
def test_baxter_thousand_targets(baxter, mode):
    """The issue's target on Baxter: at least 99.5 % of 1,000 random in-limit FK targets,
    every success confirmed on the requested frame by Pinocchio FK (1e-6 m, 1e-6 rad)."""
    ok, ep, er = fk_consistency(baxter, mode, 1000, 11)
    print(f"baxter {mode}: {ok}/1000, worst {ep:.2g} m, {er:.2g}")
    assert ok >= 995 and ep <= 1e-6 and er <= 1e-6
