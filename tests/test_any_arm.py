"""Serial arms beyond S-R-S: example-robot-data's arms load by name with the frame asked for, and
their FK targets are solved exactly on that frame (the FK/IK consistency test of test_ik.py)."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import fk_consistency, robot

import catenary_pin as cp
from catenary_pin.robots.model import example_robot_data_dir, resolve_urdf

pytestmark = pytest.mark.skipif(example_robot_data_dir() is None,
                                reason="example-robot-data's robots are not installed")

#: (name, frame, kind): arms of example-robot-data and the structure each is solved as.
ARMS = [
    ("panda", "panda_hand_tcp", "offset_srs"),
    ("xarm7", "link_eef", "offset_srs"),
    ("ur5", "tool0", "six_r"),
    ("kinova", "j2s6s200_end_effector", "six_r"),
    ("z1", "link06", "six_r"),
]


def test_torso_arm_full_poses_are_solved():
    """Tiago: a prismatic torso and a joint ahead of a closed-form 6R arm, searched."""
    r = cp.load_robot("tiago_no_hand", ee_frame="arm_tool_link")
    assert r.kind == "searched_six_r"
    ok, ep, er = fk_consistency(r, "pose", 6, 3)
    assert ok == 6 and ep <= 1e-6 and er <= 1e-6


@pytest.mark.parametrize("name, frame, kind", ARMS)
def test_arms_load_with_their_structure(name, frame, kind):
    r = cp.load_robot(name, ee_frame=frame)
    assert r.kind == kind and r.ee_frame == frame


@pytest.mark.parametrize("name, frame, kind", ARMS)
def test_full_pose_fk_targets_are_solved_on_the_requested_frame(name, frame, kind):
    r = cp.load_robot(name, ee_frame=frame)
    ok, ep, er = fk_consistency(r, "pose", 25, 7)
    print(f"{name} full pose: {ok}/25, worst {ep:.2g} m, {er:.2g}")
    assert ok == 25 and ep <= 1e-6 and er <= 1e-6


@pytest.mark.parametrize("name, frame", [("panda", "panda_hand_tcp"), ("xarm7", "link_eef"),
                                         ("ur5", "tool0")])
def test_position_fk_targets_are_solved(name, frame):
    r = cp.load_robot(name, ee_frame=frame)
    ok, ep, _ = fk_consistency(r, "position", 15, 8)
    print(f"{name} position: {ok}/15, worst {ep:.2g} m")
    assert ok == 15 and ep <= 1e-6


@pytest.mark.slow
@pytest.mark.parametrize("mode", ["pose", "position"])
def test_panda_tcp_thousand_targets(mode):
    """The issue's target: at least 99.5 % of 1,000 random in-limit FK targets, every success
    confirmed on ``panda_hand_tcp`` by Pinocchio FK (1e-6 m, 1e-6 rad)."""
    r = cp.load_robot("panda", ee_frame="panda_hand_tcp")
    ok, ep, er = fk_consistency(r, mode, 1000, 11)
    print(f"panda {mode}: {ok}/1000, worst {ep:.2g} m, {er:.2g}")
    assert ok >= 995 and ep <= 1e-6 and er <= 1e-6


#: Every other structure on the issue's target (Panda, Baxter and Centauro have their own).
THOUSAND = [("xarm7", "link_eef"), ("ur5", "tool0"), ("kinova", None), ("z1", "link06"),
            ("talos_left_arm", None), ("tiago_no_hand", "arm_tool_link"),
            ("tiago_dual", "hand_left_tool_link"), ("pr2", "l_gripper_tool_frame"),
            ("romeo_small", "l_gripper")]


@pytest.mark.slow
@pytest.mark.parametrize("mode", ["pose", "position"])
@pytest.mark.parametrize("name, frame", THOUSAND)
def test_thousand_targets(name, frame, mode):
    """At least 99.5 % of 1,000 random in-limit FK targets, each success confirmed on the
    requested frame by Pinocchio FK (1e-6 m, 1e-6 rad) and inside the limits."""
    r = cp.load_robot(name, ee_frame=frame)
    ok, ep, er = fk_consistency(r, mode, 1000, 12)
    print(f"{name} {mode}: {ok}/1000, worst {ep:.2g} m, {er:.2g}")
    assert ok >= 995 and ep <= 1e-6 and er <= 1e-6


def test_a_position_the_attitude_lattice_misses_is_repaired():
    """Kinova near the edge of its workspace (joint 3 almost straight): the attitudes that reach
    these points are a thin set that the 577 sampled ones miss (5 of 1,000 random targets were
    not_found); limit-bounded Gauss-Newton steps from the reference reach them, FK-confirmed."""
    r = cp.load_robot("kinova")
    s = cp.IKSolver(r)
    lo, hi = r.chain_limits()
    for a in ([2.27, 3.65, 3.05, 0.11, 3.27, -0.56], [1.81, 1.76, 3.02, -2.28, 3.38, -0.02]):
        M = r.ee_pose(r.configuration(np.array(a)))
        res = s.solve(M.translation)
        assert res.success, res.message
        assert res.extras["admissibility"]["stage"] == "limit_repair"
        assert np.linalg.norm(r.ee_pose(res.q).translation - M.translation) <= 1e-6
        b = r.chain_angles(res.q)
        assert np.all(b >= lo - 1e-9) and np.all(b <= hi + 1e-9)


def test_a_frame_on_the_last_axis_is_the_frame_solved():
    """The TCP lies on axis 7: it used to be swapped for the last body's centre of mass, and
    successes were up to 111 mm off the TCP target."""
    r = cp.load_robot("panda", ee_frame="panda_hand_tcp")
    assert r.ee_frame == "panda_hand_tcp" and not r.notes
    assert r.model.frames[r.ee_frame_id].name == "panda_hand_tcp"


def test_default_tip_is_the_arm_not_a_finger_or_jaw():
    z1 = cp.load_robot("z1")
    assert "jointGripper" not in z1.chain_names and len(z1.chain_names) == 6
    panda = cp.load_robot("panda")
    assert "finger" not in panda.ee_frame and len(panda.chain_names) == 7


def test_several_arms_are_refused_with_their_frames():
    with pytest.raises(cp.InvalidArgumentError) as e:
        cp.load_robot("baxter")
    assert "left_gripper_base_link" in str(e.value) and "right_gripper_base_link" in str(e.value)


def test_shipped_robots_resolve_by_name():
    for name in ("kinova", "tiago", "talos_left_arm", "baxter", "z1", "so101", "tiago_pro"):
        _, path = resolve_urdf(name)
        assert path.is_file()


def test_frame_name_shared_by_a_joint_and_its_link():
    """z1's ``gripperStator`` names a fixed joint and its child link (one place): served,
    not a raw ValueError."""
    r = cp.load_robot("z1", ee_frame="gripperStator")
    assert r.ee_frame == "gripperStator"


def test_refusals_say_what_to_try():
    with pytest.raises(cp.UnsupportedStructureError) as e:
        robot("panda_on_rail_mplib.urdf")
    assert "tolerance" in str(e.value) and "ee_frame" in str(e.value)


def test_unreachable_full_pose_of_a_six_r_arm_is_infeasible():
    r = cp.load_robot("ur5")
    res = cp.IKSolver(r).solve([5.0, 0.0, 0.0], np.eye(3))
    assert not res.success and res.status == "infeasible"


def test_q_prev_picks_the_nearest_solution():
    r = cp.load_robot("ur5")
    s = cp.IKSolver(r)
    q = r.random_configuration(np.random.default_rng(2))
    M = r.ee_pose(q)
    res = s.solve(M.translation, M.rotation, q_prev=q)
    assert res.success
    np.testing.assert_allclose(r.chain_angles(res.q), r.chain_angles(q), atol=1e-7)


def test_compiled_q7_scan_agrees_with_the_numpy_decoder():
    """The kernel's answer is one of the numpy decoder's solutions at its q7, and its potential
    is no worse than the numpy search's best over the same grid (the kernel refines a cell)."""
    r = cp.load_robot("panda")
    st = cp.IKSolver(r).strategy
    f = st.default_field
    rng = np.random.default_rng(5)
    for _ in range(20):
        M = r.ee_pose(r.random_configuration(rng))
        got = st._full_pose_compiled(M.translation, M.rotation, None, f)
        assert isinstance(got, np.ndarray)
        cands, ok = st.dec.full_pose(M.translation, M.rotation, np.array([got[6]]))
        gap = np.angle(np.exp(1j * (cands[0][ok[0]] - got)))
        assert np.min(np.max(np.abs(gap), axis=1)) < 1e-8
        c, k = st.dec.full_pose(M.translation, M.rotation, st.q7_grid)
        best, a = st._pick(c.reshape(-1, 7), k.reshape(-1), f, st.ref0, None, ())
        E, W = st.dec.elbow_wrist(np.array([got, a[best]]))
        pot = E @ f + W @ f
        assert pot[0] <= pot[1] + 1e-9


def test_compiled_chain_decoding_agrees_with_the_numpy_decoder():
    """The kernel's decoding of a node chain is one of the numpy decoder's 8 branches, the one
    nearest the reference among those inside the limits."""
    from catenary_pin.decode.angles import nearest_equivalent

    r = cp.load_robot("panda")
    st = cp.IKSolver(r).strategy
    lo, hi = r.chain_limits()
    rng = np.random.default_rng(6)
    for _ in range(20):
        q = r.random_configuration(rng)
        _, E, W, T = r.nodes(q)
        ref = st.ref0
        got = st._decode(E[None], W[None], T, float(ref[6]), ref)
        cands, ok = st.dec.from_nodes(E, W, T, float(ref[6]))
        a = nearest_equivalent(cands, ref, lo, hi, st.ctx.revolute)
        inside = ok & np.all((a >= lo - 1e-9) & (a <= hi + 1e-9), axis=1)
        if not inside.any():
            assert got is None
            continue
        dist = np.where(inside, np.max(np.abs(a - ref), axis=1), np.inf)
        np.testing.assert_allclose(got[0], a[np.argmin(dist)], atol=1e-9)


def test_straight_ur_wrist_is_solved_not_called_infeasible():
    """q5 = 0 exactly (a straight wrist, common at home poses) leaves q6 free: the closed form
    missed its solutions and the solver called a reachable pose infeasible. The pose's
    neighbours are solved and polished onto it."""
    r = cp.load_robot("ur5")
    s = cp.IKSolver(r)
    for a in ([-2.118, -2.805, -0.124, -0.699, 0.0, -2.502], [0.3, -1.2, 1.1, -0.4, 0.0, 0.7]):
        M = r.ee_pose(r.configuration(np.array(a)))
        res = s.solve(M.translation, M.rotation)
        assert res.success, (res.status, res.message)
        F = r.ee_pose(res.q)
        assert np.linalg.norm(F.translation - M.translation) <= 1e-6
        assert np.linalg.norm(F.rotation - M.rotation) <= 1e-6
