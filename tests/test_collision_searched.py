"""Searched arms among obstacles on their own collision geometry: the field's choice among the
exact solutions that are clear (catenary_pin/ik/collision_searched.py), judged by an independent
check of the URDF's original meshes (scripts/obstacles_panda.py's MeshJudge)."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

import catenary_pin as cp
from catenary_pin.robots.model import example_robot_data_dir

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "scripts"))

import obstacles_panda as op  # noqa: E402

pytestmark = pytest.mark.skipif(example_robot_data_dir() is None,
                                reason="example-robot-data's robots are not installed")
MARGIN = 0.01
SCENE = [cp.Box([0.6, -0.3, 0.6], [0.05, 0.2, 0.3]), cp.Sphere([0.4, 0.35, 0.9], 0.08),
         cp.Box([0.7, 0.2, 0.3], [0.1, 0.1, 0.1])]


@pytest.fixture(scope="module")
def tiago():
    return cp.load_robot("tiago_no_hand", ee_frame="arm_tool_link")


def _hard(robot, judge, pose, n, seed):
    """``n`` targets whose obstacle-free answer collides, each with a clear witness."""
    free = cp.IKSolver(robot)
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(400):
        q = robot.random_configuration(rng)
        if not judge.clear(q, MARGIN):
            continue
        M = robot.ee_pose(q)
        p, R = M.translation.copy(), (M.rotation.copy() if pose else None)
        f = free.solve(p, R)
        if f.success and not judge.clear(f.q, MARGIN):
            out.append((p, R))
            if len(out) == n:
                break
    return out


@pytest.mark.parametrize("pose", [True, False], ids=["full_pose", "position"])
def test_colliding_answers_are_replaced_by_clear_exact_ones(tiago, pose):
    judge = op.MeshJudge(tiago, SCENE)
    targets = _hard(tiago, judge, pose, 3, seed=3 if pose else 4)
    assert len(targets) == 3
    solver = cp.IKSolver(tiago, obstacles=SCENE, geometry="urdf", margin=MARGIN)
    for p, R in targets:
        res = solver.solve(p, R)
        assert res.success, res.message
        assert op.reaches(tiago, res.q, p, R)  # FK 1e-6 on the frame, limits
        assert judge.distance(res.q) > 0 and not judge.self_contact(res.q)
        assert res.min_distance >= MARGIN
        assert "searched_search" in res.extras


def test_blocked_target_is_reported_not_answered(tiago):
    """A box around the target: every configuration reaching it collides."""
    q = tiago.random_configuration(np.random.default_rng(5))
    M = tiago.ee_pose(q)
    box = [cp.Box(M.translation, [0.05, 0.05, 0.05])]
    res = cp.IKSolver(tiago, obstacles=box, geometry="urdf", margin=MARGIN).solve(
        M.translation, M.rotation)
    assert not res.success and res.status in ("collision", "self_collision")
    assert "not a certificate" in res.message
