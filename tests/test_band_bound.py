"""The elbow-band bound of a paired-axes arm (decode.band_bound, Baxter): at the searched
joint's value of any configuration, the bound of that configuration's own tip pose never
exceeds its node potential, for fields pointing anywhere; it is tighter than the circle's
bound (decode.potential_bound) on most samples; and it stays off where the 6R's nodes are
not A, B, C and the tip."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

import catenary_pin as cp
from catenary_pin.decode import searched_pose as sp
from catenary_pin.decode.band_bound import BAND, band_bound, band_constants, band_target
from catenary_pin.decode.potential_bound import bound_rows, lower_bound
from catenary_pin.robots.model import example_robot_data_dir

pytestmark = pytest.mark.skipif(example_robot_data_dir() is None,
                                reason="example-robot-data's robots are not installed")


@pytest.fixture(scope="module")
def baxter():
    robot = cp.load_robot("baxter", ee_frame="left_gripper_base_link")
    return robot, cp.IKSolver(robot).strategy


def _frames(full, a, pose):
    G = full.exponentials(a[None])[0][0]
    T = pose.homogeneous @ np.linalg.inv(full.tip)
    return ((tuple(G[:3, :3].ravel()), tuple(G[:3, 3])),
            (tuple(T[:3, :3].ravel()), tuple(T[:3, 3])))


def test_the_band_bound_never_exceeds_a_configurations_potential(baxter):
    robot, strategy = baxter
    full, kernel = strategy.full, strategy.kernel
    pw = kernel._pw
    assert pw[BAND] == 1.0  # Baxter's 6R nodes are A, B, C and the tip
    post = np.flatnonzero(strategy._node_joint >= 1)
    rows = bound_rows(full.axes, full.points, strategy.ctx.lo, strategy.ctx.hi, 1,
                      strategy._node_joint[post], strategy._node_home[post], full.tip[:3, 3],
                      sp.FAR)
    rng = np.random.default_rng(11)
    pin.seed(11)
    tighter = 0
    for _ in range(300):
        q = pin.randomConfiguration(robot.model)
        a = robot.chain_angles(q)
        pose = robot.ee_pose(q)
        G, T = _frames(full, a, pose)
        X = strategy._nodes(a[None])[0][post]
        F = rng.normal(size=(len(post), 3))
        band = band_bound(G, band_target(T, np.array(pose.translation), F.ravel(), pw),
                          F.ravel(), pw)
        assert band <= np.sum(X * F) + 1e-9
        tighter += band > lower_bound(G, T, F.ravel(), rows.ravel(), len(post)) + 1e-6
    assert tighter >= 150, tighter


def test_the_band_is_off_unless_the_nodes_are_the_meeting_points(baxter):
    _, strategy = baxter
    solver = strategy.solver
    A, B, C = solver._points[:3]
    tip = strategy.full.tip[:3, 3]
    on = band_constants(solver._points[:3], solver.w, np.array([A, B, C, tip]), tip)
    assert on[0] == 1.0 and on[3] < 0.0 < on[4]
    moved = np.array([A, B + [0.0, 0.0, 0.01], C, tip])
    assert band_constants(solver._points[:3], solver.w, moved, tip)[0] == 0.0
    assert band_constants(solver._points[:3], solver.w, np.array([A, B, C]), tip)[0] == 0.0
