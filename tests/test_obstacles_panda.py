"""The Panda among obstacles with its own collision meshes: the search over its redundancy
(catenary_pin/ik/collision_offset.py), judged by an independent check of the original meshes
(scripts/obstacles_panda.py's MeshJudge), and the benchmark's command line."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import catenary_pin as cp

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "scripts"))

import obstacles_panda as op  # noqa: E402

MARGIN = 0.01


@pytest.fixture(scope="module")
def panda():
    return op.load_panda()


@pytest.fixture(scope="module")
def scene():
    return op.generate_scenes(1, 7)["shelf0"]


def test_generator_is_seeded_and_keeps_the_base_free():
    a, b = op.generate_scenes(1, 11), op.generate_scenes(1, 11)
    assert list(a) == ["table0", "shelf0", "pillars0", "wall0"]
    for k in a:
        assert [o.center.tolist() for o in a[k]] == [o.center.tolist() for o in b[k]]
        assert op._base_clear(a[k])
    assert op.generate_scenes(1, 12)["table0"][0].center.tolist() != \
        a["table0"][0].center.tolist()


def test_rg_quick_test_agrees_with_the_distances(panda, scene):
    from catenary_pin.obstacles.robot_geometry import RobotGeometry

    rg = RobotGeometry(panda, scene)
    rng = np.random.default_rng(3)
    for _ in range(60):
        q = panda.random_configuration(rng)
        hit, geoms = rg.collides(q, MARGIN)
        cl = rg.check(q)
        if abs(cl.distance - MARGIN) > 1e-4 and abs(cl.self_distance) > 1e-4:
            assert hit == (not cl.clear(MARGIN))
        assert (len(geoms) > 0) == hit


@pytest.mark.parametrize("pose", [True, False], ids=["full_pose", "position"])
def test_hard_targets_solved_clear_by_the_independent_judge(panda, scene, pose):
    judge = op.MeshJudge(panda, scene)
    found = op.hard_targets(panda, scene, judge, MARGIN, 4, pose, seed=3)
    tset = found["targets"]
    assert len(tset) == 4
    free = cp.IKSolver(panda)
    solver = cp.IKSolver(panda, obstacles=scene, geometry="urdf", margin=MARGIN)
    for p, R, witness in tset:
        assert judge.clear(witness, MARGIN)  # a collision-free answer exists
        f = free.solve(p, R)
        assert f.success and not judge.clear(f.q, MARGIN)  # the free answer collides
        res = solver.solve(p, R)
        assert res.success, res.message
        assert op.reaches(panda, res.q, p, R)  # FK, 1e-6, limits
        assert judge.distance(res.q) > 0 and not judge.self_contact(res.q)
        assert res.min_distance >= MARGIN
        assert "offset_search" in res.extras


def test_blocked_pose_is_reported_not_answered(panda):
    # a wall through the target: every configuration reaching it collides
    p, R = np.array([0.5, 0.0, 0.4]), np.diag([1.0, -1.0, -1.0])
    wall = [cp.Box([0.5, 0.0, 0.4], [0.02, 0.5, 0.5])]
    solver = cp.IKSolver(panda, obstacles=wall, geometry="urdf", margin=MARGIN)
    res = solver.solve(p, R)
    assert not res.success and res.status == "collision"
    # the full pose holds the hand and link 7: the certificate names the part, no search
    assert "whatever q7" in res.message and "panda_" in res.message
    assert "offset_search" not in res.extras
    res = solver.solve(p, None)  # position: the search is sampled, and says so
    assert not res.success and res.status in ("collision", "self_collision")
    assert "not a certificate" in res.message


def test_hand_certificate_needs_the_hand_to_collide(panda):
    """A wall beside the target, not through the hand: no certificate, a clear answer."""
    p, R = np.array([0.45, 0.0, 0.35]), np.diag([1.0, -1.0, -1.0])
    wall = [cp.Box([0.45, 0.3, 0.4], [0.3, 0.02, 0.5])]
    res = cp.IKSolver(panda, obstacles=wall, geometry="urdf", margin=MARGIN).solve(p, R)
    assert res.success, res.message
    assert op.reaches(panda, res.q, p, R)
    assert op.MeshJudge(panda, wall).clear(res.q, 0.0)


@pytest.mark.slow
def test_benchmark_command_line(tmp_path):
    out = tmp_path / "panda.json"
    run = subprocess.run([sys.executable, str(ROOT / "scripts/benchmark_obstacles.py"), "--urdf",
                          "--robots", "panda", "--targets", "2", "--scenes-per-kind", "1",
                          "--json", str(out)], capture_output=True, text=True, timeout=1500)
    assert run.returncode == 0, run.stderr[-2000:]
    assert "Panda (panda_hand_tcp" in run.stdout and "| full pose | catenary |" in run.stdout
    assert "| position | catenary |" in run.stdout and "x floor" in run.stdout
    doc = json.loads(out.read_text())
    rows = [r for r in doc["panda"]["rows"] if r["peer"] == "catenary"]
    assert {r["mode"] for r in rows} == {"pose", "position"}
    assert all(r["colliding"] == 0 for r in rows)


def test_tracking_step_and_clearance_weight(panda, scene):
    """With ``q_prev`` (the grids ranked by the joint step) and with ``clearance=0`` (the first
    clear solution, no walk) the answers are clear and FK-confirmed too."""
    judge = op.MeshJudge(panda, scene)
    tset = op.hard_targets(panda, scene, judge, MARGIN, 2, True, seed=5)["targets"]
    near = cp.IKSolver(panda, obstacles=scene, geometry="urdf", margin=MARGIN)
    edge = cp.IKSolver(panda, obstacles=scene, geometry="urdf", margin=MARGIN, clearance=0.0)
    for p, R, witness in tset:
        prev = witness.copy()
        prev[:7] += 0.05  # a previous configuration near a clear one
        for res in (near.solve(p, R, q_prev=prev), edge.solve(p, R)):
            assert res.success, res.message
            assert op.reaches(panda, res.q, p, R)
            assert judge.distance(res.q) > 0 and not judge.self_contact(res.q)
