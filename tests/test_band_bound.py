"""The elbow-band bound (decode.band_bound) of the searched arms whose 6R nodes are two meeting
points, an elbow and the tip: Baxter (its elbow 0.19 rad off the upper arm's roll axis), Romeo
and PR2 (their elbows on that axis: a band of width 0). At the searched joints' values of any
configuration, the bound of that configuration's own tip pose never exceeds its node potential,
for fields pointing anywhere; it is tighter than the circle's bound
(decode.potential_bound) on most samples; and it stays off where the structure is not there."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

import catenary_pin as cp
from catenary_pin.decode import searched_pose as sp
from catenary_pin.decode.band_bound import SIZE, band_bound, band_constants, band_target
from catenary_pin.decode.potential_bound import bound_rows, lower_bound
from catenary_pin.robots.model import example_robot_data_dir

pytestmark = pytest.mark.skipif(example_robot_data_dir() is None,
                                reason="example-robot-data's robots are not installed")

ARMS = {"baxter": "left_gripper_base_link", "romeo_small": "l_gripper",
        "pr2": "l_gripper_tool_frame"}


@pytest.fixture(scope="module", params=sorted(ARMS))
def arm(request):
    robot = cp.load_robot(request.param, ee_frame=ARMS[request.param])
    return robot, cp.IKSolver(robot).strategy


def _constants(strategy):
    k = strategy.kernel
    return k.W[k.off["band"]:k.off["band"] + SIZE]


def _frames(full, o, a, pose):
    E = full.exponentials(a[None])[0]
    G = E[0] if o == 1 else E[0] @ E[1]
    T = pose.homogeneous @ np.linalg.inv(full.tip)
    return ((tuple(G[:3, :3].ravel()), tuple(G[:3, 3])),
            (tuple(T[:3, :3].ravel()), tuple(T[:3, 3])))


def test_the_band_bound_never_exceeds_a_configurations_potential(arm):
    robot, strategy = arm
    full, o = strategy.full, strategy.o
    P = _constants(strategy)
    assert P[0] == 1.0  # the 6R's nodes are A, the elbow, C and the tip
    post = np.flatnonzero(strategy._node_joint >= o)
    rows = bound_rows(full.axes, full.points, strategy.ctx.lo, strategy.ctx.hi, o,
                      strategy._node_joint[post], strategy._node_home[post], full.tip[:3, 3],
                      sp.FAR)
    rng = np.random.default_rng(11)
    pin.seed(11)
    tighter = 0
    for _ in range(300):
        q = pin.randomConfiguration(robot.model)
        a = robot.chain_angles(q)
        pose = robot.ee_pose(q)
        G, T = _frames(full, o, a, pose)
        X = strategy._nodes(a[None])[0][post]
        F = rng.normal(size=(len(post), 3))
        band = band_bound(G, band_target(T, np.array(pose.translation), F.ravel(), P),
                          F.ravel(), P)
        assert band <= np.sum(X * F) + 1e-9
        tighter += band > lower_bound(G, T, F.ravel(), rows.ravel(), len(post)) + 1e-6
    assert tighter >= 150, tighter


def test_the_band_is_off_unless_the_structure_is_there(arm):
    _, strategy = arm
    full, o = strategy.full, strategy.o
    post = np.flatnonzero(strategy._node_joint >= o)
    w, r, tip = full.axes[o:], full.points[o:], full.tip[:3, 3]
    J, X = strategy._node_joint[post] - o, strategy._node_home[post]
    on = band_constants(w, r, J, X, tip)
    assert on[0] == 1.0 and on[3] < 0.0 < on[4]
    moved = X.copy()
    moved[1] += [0.0, 0.0, 0.01]  # the elbow off its axis: moved by joint 3 too
    assert band_constants(w, r, J, moved, tip)[0] == 0.0
    assert band_constants(w, r, J[:3], X[:3], tip)[0] == 0.0
    early = X.copy()  # carried before axis 3 but off its line: joint 3 moves it away from C
    early[1] = early[1] + 0.05 * w[3]
    assert band_constants(w, r, np.array([J[0], 1, J[2], J[3]]), early, tip)[0] == 0.0
    later = J.copy()
    later[1] = 4  # carried past the elbow's axis
    assert band_constants(w, r, later, X, tip)[0] == 0.0
    shifted = r.copy()
    shifted[1] += [0.0, 0.0, 0.01]  # axes 1 and 2 no longer meet
    assert band_constants(w, shifted, J, X, tip)[0] == 0.0


def test_tiago_and_centauro_have_no_band():
    for name, frame in (("tiago_no_hand", "arm_tool_link"), ("centauro", "ball1_tip")):
        strategy = cp.IKSolver(cp.load_robot(name, ee_frame=frame)).strategy
        assert _constants(strategy)[0] == 0.0, name
