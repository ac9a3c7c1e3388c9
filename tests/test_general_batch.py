"""solve_batch: many targets of any arm, each row what the scalar solver says."""

from __future__ import annotations

import numpy as np
import pytest

import catenary_pin as cp
from catenary_pin.robots.model import example_robot_data_dir

needs_erd = pytest.mark.skipif(example_robot_data_dir() is None,
                               reason="example-robot-data's robots are not installed")


def _poses(robot, n, seed):
    rng = np.random.default_rng(seed)
    M = [robot.ee_pose(robot.random_configuration(rng)) for _ in range(n)]
    return np.array([m.translation for m in M]), np.array([m.rotation for m in M])


@needs_erd
@pytest.mark.parametrize("name, frame", [("panda", "panda_hand_tcp"), ("ur5", "tool0"),
                                         ("baxter", "left_gripper_base_link")])
@pytest.mark.parametrize("threads", [1, 2])
def test_rows_are_the_scalar_solvers_answers(name, frame, threads):
    robot = cp.load_robot(name, ee_frame=frame)
    P, R = _poses(robot, 12, 5)
    out = cp.solve_batch(robot, P, R, threads=threads)
    assert out.threads == threads and out.q.shape == (12, robot.nq)
    assert out.success.all(), out.status
    s = cp.IKSolver(robot)
    for i in range(12):
        F = robot.ee_pose(out.q[i])
        assert np.linalg.norm(F.translation - P[i]) <= 1e-6
        assert np.linalg.norm(F.rotation - R[i]) <= 1e-6
        one = s.solve(P[i], R[i])
        np.testing.assert_allclose(robot.chain_angles(out.q[i]), robot.chain_angles(one.q),
                                   atol=1e-9)


def test_position_targets_and_failures_say_why():
    robot = cp.load_robot("pa10")
    P, _ = _poses(robot, 5, 2)
    P = np.vstack([P, [[10.0, 0.0, 0.0]]])  # far out of reach
    out = cp.solve_batch(robot, P, threads=2)
    assert out.success[:5].all() and not out.success[5]
    assert out.status[5] == "infeasible"


def test_srs_full_poses_go_to_the_compiled_batch():
    robot = cp.load_robot("pa10")
    P, R = _poses(robot, 20, 3)
    out = cp.solve_batch(robot, P, R)
    assert out.success.all() and not out.fallback.any()


def test_bad_input_is_refused_by_name():
    robot = cp.load_robot("pa10")
    with pytest.raises(cp.InvalidArgumentError, match="positions"):
        cp.solve_batch(robot, np.zeros((3, 4)))
    with pytest.raises(cp.InvalidArgumentError, match="rotations"):
        cp.solve_batch(robot, np.zeros((3, 3)), np.zeros((2, 3, 3)))
    with pytest.raises(cp.InvalidArgumentError, match="threads"):
        cp.solve_batch(robot, np.zeros((3, 3)), threads=0)
    with pytest.raises(cp.InvalidArgumentError, match="no_such_option"):
        cp.solve_batch(robot, np.zeros((3, 3)), no_such_option=1)
