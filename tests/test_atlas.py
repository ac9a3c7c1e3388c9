"""The atlas of position targets (ik.atlas): the compiled scan takes the same nearest attitudes
as the Python strategies, in the same order; they are attitudes the arm holds inside its limits
near the target; and with them, Romeo's and Centauro's position targets end in the closed-form
attitude search, not in the Gauss-Newton repair (two in three did with the lattice alone)."""

from __future__ import annotations

import numpy as np
import pytest

import catenary_pin as cp
from catenary_pin.decode import searched_pose as sp
from catenary_pin.decode.screw import ScrewChain
from catenary_pin.ik.atlas import Atlas
from catenary_pin.robots.model import example_robot_data_dir

pytestmark = pytest.mark.skipif(example_robot_data_dir() is None,
                                reason="example-robot-data's robots are not installed")


@pytest.fixture(scope="module")
def romeo():
    robot = cp.load_robot("romeo_small", ee_frame="l_gripper")
    return robot, cp.IKSolver(robot)


def test_the_scan_takes_the_atlas_nearest_attitudes_in_order(romeo):
    _, solver = romeo
    strategy = solver.strategy
    k = strategy.position_kernel
    W, at = k.W, k.off["att"] + 9
    rng = np.random.default_rng(3)
    for p in rng.uniform(-0.6, 0.6, size=(50, 3)):
        sp._nearest_attitudes(p, W, at)
        got = W[at:at + 9 * strategy.atlas.k].reshape(-1, 3, 3)
        assert np.array_equal(got, strategy.atlas.attitudes(p))
    # a tie goes to the lower index in both: tip 9 moved onto tip 5, their attitudes differ
    atlas = strategy.atlas
    tied = Atlas.__new__(Atlas)
    tied.tips, tied.rotations, tied.k = atlas.tips.copy(), atlas.rotations, atlas.k
    tied.tips[9] = tied.tips[5]
    assert not np.array_equal(tied.rotations[5], tied.rotations[9])
    W2 = W.copy()
    A = int(W2[sp.H_ATLAS])
    W2[A:A + len(tied.packed())] = tied.packed()
    p = tied.tips[5] + 1e-9
    sp._nearest_attitudes(p, W2, at)
    assert list(tied.nearest(p)[:2]) == [5, 9]
    assert np.array_equal(W2[at:at + 18].reshape(2, 3, 3), tied.rotations[[5, 9]])


def test_the_atlas_poses_are_the_chains_inside_its_limits():
    robot = cp.load_robot("centauro", ee_frame="ball1_tip")
    solver = cp.IKSolver(robot)
    chain = ScrewChain.from_robot(robot)
    lo, hi = solver.ctx.lo, solver.ctx.hi
    atlas = Atlas(chain, lo, hi, n=64, seed=1)
    a = np.random.default_rng(1).uniform(np.where(np.isfinite(lo), lo, -np.pi),
                                         np.where(np.isfinite(hi), hi, np.pi), size=(64, len(lo)))
    for i in (0, 17, 63):
        M = robot.ee_pose(robot.configuration(a[i]))
        assert np.allclose(M.translation, atlas.tips[i], atol=1e-12)
        assert np.allclose(M.rotation, atlas.rotations[i], atol=1e-12)
    near = atlas.nearest(atlas.tips[17] + 1e-4)
    assert near[0] == 17 and len(near) == atlas.k


@pytest.mark.parametrize("name, frame", [("romeo_small", "l_gripper"), ("centauro", "ball1_tip")])
def test_position_targets_end_in_the_attitude_search(name, frame):
    robot = cp.load_robot(name, ee_frame=frame)
    solver = cp.IKSolver(robot)
    rng = np.random.default_rng(8)
    stages = []
    for _ in range(40):
        p = np.array(robot.ee_pose(robot.random_configuration(rng)).translation)
        res = solver.solve(p)
        assert res.success, res.message
        assert np.linalg.norm(robot.ee_pose(res.q).translation - p) <= 1e-6
        stages.append(res.extras["admissibility"]["stage"])
    repaired = stages.count("limit_repair")
    assert repaired <= 10, stages  # 4 and 2 of these 40 with the atlas, 24 and 25 without
