"""The lower bound on a searched arm's node potential (decode.potential_bound), which orders
and stops the compiled scan: at the searched joints' values of any configuration, the bound of
that configuration's own tip pose never exceeds its node potential, node by node and in sum,
for fields pointing anywhere; and it is not vacuous (the scan skips samples by it)."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

import catenary_pin as cp
from catenary_pin.decode import searched_pose as sp
from catenary_pin.decode.potential_bound import B_STRIDE, bound_rows, lower_bound

ARMS = [("tiago_no_hand", None), ("centauro", "ball1_tip"), ("pr2", "l_gripper_tool_frame"),
        ("romeo_small", "l_gripper")]


def _frames(full, o, a, pose):
    E = full.exponentials(a[None])[0]
    G = E[0] if o == 1 else E[0] @ E[1]
    T = pose.homogeneous @ np.linalg.inv(full.tip)
    return ((tuple(G[:3, :3].ravel()), tuple(G[:3, 3])),
            (tuple(T[:3, :3].ravel()), tuple(T[:3, 3])))


def _arm(name, frame):
    """The robot, its strategy, its nodes carried by the 6R and their bound's rows."""
    robot = cp.load_robot(name, ee_frame=frame) if frame else cp.load_robot(name)
    strategy = cp.IKSolver(robot).strategy
    full, o = strategy.full, strategy.o
    post = np.flatnonzero(strategy._node_joint >= o)
    rows = bound_rows(full.axes, full.points, strategy.ctx.lo, strategy.ctx.hi, o,
                      strategy._node_joint[post], strategy._node_home[post], full.tip[:3, 3],
                      sp.FAR)
    return robot, strategy, post, rows


@pytest.mark.parametrize("name,frame", ARMS, ids=[a for a, _ in ARMS])
def test_the_bound_never_exceeds_a_configurations_potential(name, frame):
    robot, strategy, post, rows = _arm(name, frame)
    full, o = strategy.full, strategy.o
    rng = np.random.default_rng(7)
    pin.seed(7)
    slack, n = [], len(post)
    for _ in range(200):
        q = pin.randomConfiguration(robot.model)
        a = robot.chain_angles(q)
        G, T = _frames(full, o, a, robot.ee_pose(q))
        X = strategy._nodes(a[None])[0][post]
        F = rng.normal(size=(n, 3))
        total = lower_bound(G, T, F.ravel(), rows.ravel(), n)
        assert total <= np.sum(X * F) + 1e-9
        for k in range(n):  # each node's own term
            Fk = np.zeros((n, 3))
            Fk[k] = F[k]
            assert lower_bound(G, T, Fk.ravel(), rows.ravel(), n) <= X[k] @ F[k] + 1e-9
        slack.append(np.sum(X * F) - total)
    assert rows.shape == (n, B_STRIDE)
    assert np.median(slack) < 1.0  # a bound of some use: the fields have unit-scale rows


def test_the_scan_skips_samples_whose_balls_are_apart():
    """A target beyond reach at one searched value: the lens of two balls is empty there."""
    robot, strategy, post, rows = _arm("centauro", "ball1_tip")
    full, o = strategy.full, strategy.o
    q = pin.neutral(robot.model)
    a = robot.chain_angles(q)
    pose = robot.ee_pose(q)
    far = pin.SE3(pose.rotation, pose.translation + np.array([0.0, 0.0, 3.0]))
    G, T = _frames(full, o, a, far)
    F = np.tile([0.0, 0.0, -1.0], len(post))
    assert lower_bound(G, T, F, rows.ravel(), len(post)) == np.inf
    G, T = _frames(full, o, a, pose)
    assert np.isfinite(lower_bound(G, T, F, rows.ravel(), len(post)))


def test_the_bounded_stage_chooses_what_every_sample_would():
    """Baxter's paired 6R (a search per sample): the samples taken in the order of the bound,
    stopped where it reaches the best, choose the least potential over all of them."""
    robot = cp.load_robot("baxter", ee_frame="left_gripper_base_link")
    strategy = cp.IKSolver(robot).strategy
    field, ref, q1s = strategy.default_field, strategy.ref0, strategy.q1_grid
    pin.seed(11)
    served = 0
    for _ in range(20):
        T = robot.ee_pose(pin.randomConfiguration(robot.model)).homogeneous
        every = strategy._choose(strategy._candidates(T, ref, q1s), ref, None, field, None)
        _, bounded = strategy._by_bound(T, ref, field, None, q1s)
        assert (every is None) == (bounded is None)
        if every is None:
            continue
        served += 1
        key = [float(np.sum(strategy._nodes(a[None])[0] @ field)) for a in (every, bounded)]
        assert key[1] == pytest.approx(key[0], abs=1e-9)
    assert served >= 10
