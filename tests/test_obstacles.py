"""Obstacle scenarios: the planar scene of Section 4.1 (Proposition 5, local constraints)."""

from __future__ import annotations

import json

import numpy as np
import pytest

import catenary_pin as cp
import catenary_pin.obstacles as col
from catenary_pin.nodes.clarabel_problem import DirectNodeProblem
from catenary_pin.nodes.cvxpy_problem import NodeProblem
from catenary_pin.track.planar import (
    DEFAULT_MOVES,
    default_scene,
    parse_moves,
)
from catenary_pin.track.planar import run as run_track
from catenary_pin.track.safe_tracker import SafeTracker
from catenary_pin.viz import plot_planar


def run_planar(**kw):
    return run_track(**kw).to_dict()


@pytest.fixture(scope="module")
def result():
    return run_planar()


def test_default_scenario_is_collision_free(result):
    json.dumps(result)
    s = result["summary"]
    assert 60 <= s["steps"] == len(DEFAULT_MOVES) <= 120
    assert s["failed"] == 0
    assert s["succeeded"] == s["steps"]  # every step safe: reached (success) or partial
    assert sum(st["status"] == "success" for st in result["steps"]) + s["partial"] == s["steps"]
    assert s["min_obstacle_distance"] > 0
    assert s["min_interpolated_distance"] > 0
    assert s["max_halfspace_violation"] <= 1e-9
    reach = cp.load_robot("planar7").structure.reach
    assert s["max_position_error"] <= 1e-6 * reach
    assert s["steps_with_active_planes"] >= 1
    boxes, hs = default_scene()
    robot = cp.load_robot("planar7")
    for st in result["steps"]:
        assert st["status"] in ("success", "partial")
        nodes = np.array(st["nodes"])
        assert np.allclose(nodes, robot.nodes(np.array(st["q"])))
        assert col.min_distance(nodes, 0.5, boxes)[0] > 0
        assert col.halfspace_violation(nodes, hs) <= 1e-9
        if st["status"] == "success":
            assert st["position_error"] <= 1e-6 * reach
            assert st["reached_fraction"] == 1.0
        else:
            assert st["reached_fraction"] < 1.0
    # the scene is tight: the arm comes near both boxes and touches the half-plane boundaries
    for b in boxes:
        assert min(col.min_distance(np.array(st["nodes"]), 0.5, [b])[0]
                   for st in result["steps"]) < 0.5
    assert s["max_halfspace_violation"] > -0.06  # the solver sees them moved in by 0.05


def test_interpolated_motion_is_collision_free(result):
    robot = cp.load_robot("planar7")
    boxes, hs = default_scene()
    qs = [np.array(result["start"]["q"])] + [np.array(st["q"]) for st in result["steps"]]
    for q0, q1 in zip(qs[:-1], qs[1:], strict=True):
        for t in np.linspace(0, 1, 11):
            nodes = robot.nodes((1 - t) * q0 + t * q1)
            assert col.min_distance(nodes, 0.5, boxes)[0] > 0
            assert col.halfspace_violation(nodes, hs) <= 1e-6


def test_plot(result, tmp_path):
    k = max(range(len(result["steps"])),
            key=lambda i: len(result["steps"][i]["active_constraints"]))
    path = plot_planar(result, tmp_path / "planar.png", constraints_step=k)
    assert path.stat().st_size > 1000


def test_moves_file(tmp_path):
    f = tmp_path / "moves.txt"
    f.write_text("# a script\nE\nstand by\nne\n\nSW  # back\n")
    assert parse_moves(moves_file=f) == ["E", "stand by", "NE", "SW"]
    with pytest.raises(cp.InvalidArgumentError, match="moves"):
        parse_moves(["UP"])
    out = run_planar(moves_file=f)
    assert [s["move"] for s in out["steps"]] == ["E", "stand by", "NE", "SW"]
    assert out["summary"]["failed"] == 0


def test_activation_distance():
    robot = cp.load_robot("planar7")
    solver = cp.IKSolver(robot, theta=5 * np.pi / 8)
    nodes = robot.nodes(solver.solve([10.0, 45.0, 0.0]).q)
    # a box 1 unit right of node 3, far from every other link
    p = nodes[3, :2]
    box = col.box_2d(p + np.array([2.5, 0.0]), [1.0, 1.0])
    lc = col.local_constraints(nodes[:, :2], 0.5, [box], 2.0, fixed=(0,))
    d = [col.link_distance(nodes[i], nodes[i + 1], 0.5, box).distance for i in range(7)]
    active = sorted({r["link"] for r in lc.records})
    assert active == [i for i in range(7) if d[i] < 2.0]
    assert 2 in active and 3 in active and 0 not in active and 6 not in active
    for j in range(8):
        constrained = any(j in r["nodes"] for r in lc.records)
        assert constrained == np.any(lc.plane_normal[j] != 0)


def test_step_into_obstacle_is_partial():
    robot = cp.load_robot("planar7")
    solver = cp.IKSolver(robot, theta=5 * np.pi / 8)
    nodes = robot.nodes(solver.solve([10.0, 45.0, 0.0]).q)
    # a wall just east of the end effector: an E step of 0.75 would hit it
    box = col.box_2d([13.0, 47.0], [2.0, 3.0])  # x in [11, 15], y in [44, 50]
    assert col.min_distance(nodes, 0.5, [box])[0] > 0
    out = run_planar(moves=["E", "E"], obstacles=[box], halfspaces=[])
    for st in out["steps"]:
        assert st["status"] == "partial"
        assert 0 < st["reached_fraction"] < 1
        assert st["min_distance"] > 0 and st["interpolated_min_distance"] > 0
    assert out["steps"][-1]["target_position"][0] > 10.0


def test_no_rebuild_per_step():
    """The number of compiled problems does not depend on the number of steps."""
    counts = []
    for moves in (list(DEFAULT_MOVES[:3]), list(DEFAULT_MOVES[:30])):
        before = NodeProblem.builds + DirectNodeProblem.builds
        out = run_planar(moves=moves)
        counts.append((NodeProblem.builds + DirectNodeProblem.builds - before,
                       out["summary"]["problems_built"]))
    assert counts[0] == counts[1] == (2, 2)  # start point without and steps with obstacle slots


def test_pa10_box_full_pose():
    """Section 3.2 in 3-D: a box where the unconstrained elbow passes; the arm goes around it
    (under it) keeping the end-effector pose, with zero collisions along the whole motion."""
    robot = cp.load_robot("pa10")
    solver = cp.IKSolver(robot)
    lo, hi = robot.chain_limits()
    q = robot.configuration(np.clip(np.array([0.3, 0.6, 0, 1.2, 0, 0.8, 0]), lo, hi))
    M = robot.ee_pose(q)
    R, p0 = M.rotation, M.translation.copy()
    q = solver.solve(p0, R, q_prev=q).q
    path = [p0 + np.array([-0.008 * k, 0.0, 0.0]) for k in range(40)]
    qq, free = q, []
    for p in path:
        res = solver.solve(p, R, q_prev=qq)
        assert res.success
        qq = res.q
        free.append(res.nodes)
    box = col.Box(free[25][1] + np.array([0, 0, 0.05]), [0.02, 0.02, 0.02])
    assert col.min_distance(free[0], 0.05, [box])[0] > 0.1
    assert min(col.min_distance(n, 0.05, [box])[0] for n in free) < 0  # the free arm hits it
    tracker = SafeTracker(solver, [box], link_radius=0.05, activation_distance=0.2)
    qq, deviation, partial = q, 0.0, 0
    for p, nodes_free in zip(path, free, strict=True):
        for _ in range(20):  # partial steps (Proposition 5) until the waypoint is reached
            o = tracker.step(qq, p, R)
            assert o.min_distance > 0 and o.interpolated_min_distance > 0
            qq = o.q
            if o.status == "success":
                break
            partial += 1
            assert o.reached_fraction > 0, "blocked"
        assert o.status == "success", (o.status, o.reached_fraction)
        res = o.result
        assert res.position_error <= 1e-6 and res.orientation_error <= 1e-6
        deviation = max(deviation, np.linalg.norm(res.nodes[1] - nodes_free[1]))
    print(f"3-D box: {len(path)} waypoints, {partial} partial steps, elbow deviation "
          f"{deviation:.3f} m")
    assert deviation > 0.03  # the elbow left the unconstrained path to go around the box


@pytest.mark.parametrize("call, argument", [
    (lambda n, s: col.local_constraints(n, 0.1, [s], activation_distance="1"),
     "activation_distance"),
    (lambda n, s: col.local_constraints(n, 0.1, [s], 1.0, margin="0.1"), "margin"),
    (lambda n, s: col.separating_constraints(n, 0.1, [s], activation_distance="1"),
     "activation_distance"),
    (lambda n, s: col.min_distance(n, "0.1", [s]), "link_radius"),
    (lambda n, s: col.min_distance(n, ["0.1", "0.1"], [s]), "link_radius"),
    (lambda n, s: col.min_distance(n, 0.1, [col.Sphere([0.0, 5.0, 0.0], "1")]), "radius"),
])
def test_a_numeric_string_is_not_a_number(call, argument):
    # float("1") is 1.0: a string that Python would convert is still refused, naming the argument
    nodes = np.array([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [2.0, 0.0, 0.0]])
    with pytest.raises(cp.InvalidArgumentError) as e:
        call(nodes, col.Sphere([0.0, 5.0, 0.0], 1.0))
    assert e.value.argument == argument


@pytest.mark.parametrize("kw, argument", [
    ({"link_radius": "0.05"}, "link_radius"), ({"margin": "0.01"}, "margin"),
    ({"activation_distance": "1"}, "activation_distance"),
    ({"activation_distance": 0.0}, "activation_distance"), ({"safety": -0.1}, "safety"),
    ({"halfspace_safety": "0"}, "halfspace_safety"), ({"halvings": 2.5}, "halvings"),
    ({"substeps": 0}, "substeps")])
def test_safe_tracker_checks_its_numbers(kw, argument):
    solver = cp.IKSolver(cp.load_robot("planar7"))
    with pytest.raises(cp.InvalidArgumentError) as e:
        SafeTracker(solver, [col.Sphere([5.0, 5.0, 0.0], 0.1)], **kw)
    assert e.value.argument == argument


@pytest.mark.parametrize("value", ["0.05", -0.1, float("nan")])
def test_the_planar_scenario_checks_its_halfspace_safety(value):
    with pytest.raises(cp.InvalidArgumentError) as e:
        run_track(moves=["E"], halfspace_safety=value)
    assert e.value.argument == "halfspace_safety"
