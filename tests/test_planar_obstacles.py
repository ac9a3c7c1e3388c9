"""Planar chains among obstacles (issue 27, item 5): no raw ``ZeroDivisionError`` from the
compiled constrained stage, and every success FK-confirmed and clear.

The stage's active-set solve divides by each link's tension; a tension exactly zero (a guessed
active set that cancels the field on a link) once escaped as ``ZeroDivisionError`` on 4 of about
2,000 random scenes. Such a solve is not certified: the target goes to the convex solve
(Clarabel), as every uncertified stage does.
"""

from __future__ import annotations

import numpy as np
import pytest

import catenary_pin as cp
import catenary_pin.ik.planar as planar
from catenary_pin.obstacles import box_2d


def _scene(robot, rng):
    q = robot.random_configuration(rng)
    P = robot.nodes(q)
    obstacles = []
    for _ in range(int(rng.integers(1, 3))):
        c = P[int(rng.integers(1, len(P)))][:2] + rng.normal(0.0, 5.0, 2)
        kind = int(rng.integers(0, 3))
        if kind == 0:
            obstacles.append(box_2d(c, rng.uniform(0.5, 6.0, 2), rng.uniform(0.0, 3.0)))
        elif kind == 1:
            obstacles.append(cp.Sphere([*c, rng.uniform(-3.0, 3.0)], rng.uniform(0.5, 6.0)))
        else:
            obstacles.append(cp.Capsule([*c, 0.0], rng.uniform(0.3, 3.0), rng.uniform(0.5, 5.0)))
    return q, obstacles, float(rng.choice([0.3, 1.0, 2.5]))


def _check(robot, res, target):
    if res.success:
        err = np.linalg.norm(robot.ee_pose(res.q).translation[:2] - target)
        assert err <= 1e-6 * max(1.0, robot.reach), err
        assert res.min_distance >= 0.0


def test_random_planar_scenes_answer_or_raise_typed_errors():
    robot = cp.load_robot("planar7")
    rng = np.random.default_rng(2027)
    successes = 0
    for _ in range(120):
        q, obstacles, radius = _scene(robot, rng)
        solver = cp.IKSolver(robot, obstacles=obstacles, link_radius=radius)
        target = robot.ee_pose(q).translation[:2]
        for p, prev in ((target, None), (target + rng.normal(0.0, 3.0, 2), q)):
            res = solver.solve(p, q_prev=prev)
            _check(robot, res, p)
            successes += res.success
    assert successes > 0


def test_zero_tension_in_the_stage_goes_to_the_convex_solve(monkeypatch):
    """A stage that divides by a zero tension is not an answer: the same target is then solved
    by the convex problem, with the answer FK-confirmed and clear."""
    robot = cp.load_robot("planar7")
    obstacles = [box_2d([30.0, 20.0], [3.0, 4.0]), box_2d([-4.0, 30.0], [3.0, 3.0])]
    target = np.array([35.0, 30.0])
    reference = cp.IKSolver(robot, obstacles=obstacles, link_radius=0.5).solve(target)
    assert reference.success

    def divides_by_zero(*args, **kwargs):
        raise ZeroDivisionError("float division by zero")

    monkeypatch.setattr(planar, "constrained_stage", divides_by_zero)
    res = cp.IKSolver(robot, obstacles=obstacles, link_radius=0.5).solve(target)
    assert res.success, res.message
    _check(robot, res, target)


@pytest.mark.parametrize("radius", [[], [0.5], [0.5] * 3])
def test_short_link_radius_lists_are_refused(radius):
    """One radius per segment, or one for all: a shorter list is refused, naming the argument
    (it was accepted silently, the missing segments unchecked)."""
    robot = cp.load_robot("planar7")
    with pytest.raises(cp.InvalidArgumentError, match="link_radius"):
        cp.IKSolver(robot, obstacles=[box_2d([30.0, 20.0], [3.0, 4.0])], link_radius=radius)


# --- scene and obstacle inputs (issue 27, item 9) -----------------------------------------------
@pytest.mark.parametrize("bad", [[1e308, 0.0, 0.0], [0.0, 0.0, -2e6]])
def test_obstacles_beyond_float_precision_are_refused(bad):
    """A box at 1e308 made a clear target fail as 'collision' with a NaN clearance."""
    with pytest.raises(cp.InvalidArgumentError, match="center"):
        cp.Box(bad, [1.0, 1.0, 1.0])
    with pytest.raises(cp.InvalidArgumentError, match="center"):
        cp.Sphere(bad, 1.0)
    with pytest.raises(cp.InvalidArgumentError, match="radius"):
        cp.Sphere([0.0, 0.0, 0.0], 1e300)


@pytest.mark.parametrize("radius", [[], [0.05], [0.05] * 3])
def test_scene_link_radius_lists_must_match_the_segments(tmp_path, radius):
    import json

    from catenary_pin.track.scene import run_scene

    scene = {"obstacles": [{"type": "sphere", "center": [0.6, 0.0, 0.3], "radius": 0.05}],
             "link_radius": radius,
             "path": [{"position": [0.4, 0.2, 0.5]}, {"position": [0.4, 0.1, 0.5]}]}
    f = tmp_path / "scene.json"
    f.write_text(json.dumps(scene))
    with pytest.raises(cp.InvalidArgumentError, match="link_radius"):
        run_scene("iiwa14", f)


@pytest.mark.parametrize("content", [b"\x00\x01\x02\xff binary", "caf\xe9".encode("latin-1"),
                                     '{"obstacles": []}'.encode("utf-16"),
                                     b"[" * 100000 + b"]" * 100000])
@pytest.mark.parametrize("argument", ["scene", "path"])
def test_unreadable_scene_and_path_files_raise_typed_errors(tmp_path, content, argument):
    from catenary_pin.obstacles.scene import load_path, load_scene

    f = tmp_path / "bad.json"
    f.write_bytes(content)
    with pytest.raises(cp.InvalidArgumentError, match=argument):
        (load_scene if argument == "scene" else load_path)(f)
