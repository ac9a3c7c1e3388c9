"""Scene files (JSON, meshes by path), the ``scene`` and ``shelf`` scenarios and their CLI, and
the drawing of scenes, capsules and clearances. Real coal and meshcat objects, no mocks."""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import catenary_pin as cp
from catenary_pin.errors import InvalidArgumentError
from catenary_pin.obstacles.scene import (
    Pose,
    Scene,
    dumps,
    load_path,
    load_scene,
    rpy_matrix,
    save_scene,
    scene_from_dict,
)
from catenary_pin.track import run_scenario
from catenary_pin.track import shelf as shelf_mod
from catenary_pin.track.scene import densify

ROOT = Path(__file__).resolve().parent.parent
SCENES = ROOT / "scenes"
ENV = {**os.environ, "PYTHONPATH": str(ROOT)}


def _independent(robot, q, radius, obstacles) -> float:
    return cp.obstacles.min_distance(np.vstack([np.zeros(3), robot.nodes(q)]), radius,
                                     obstacles)[0]


# --- the file format ------------------------------------------------------------------------
def test_round_trip_of_every_shape(tmp_path):
    (tmp_path / "m").mkdir()
    (tmp_path / "m" / "tet.obj").write_text(
        "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nf 1 2 3\nf 1 2 4\nf 1 3 4\nf 2 3 4\n")
    doc = {"name": "all", "link_radius": [0.0, 0.05, 0.04, 0.03], "obstacles": [
        {"name": "b", "type": "box", "center": [1, 2, 3], "half_extents": [0.1, 0.2, 0.3],
         "rpy": [0.1, 0.2, 0.3]},
        {"type": "sphere", "position": [0, 0, 1], "radius": 0.2},
        {"type": "capsule", "center": [0, 1, 0], "radius": 0.1, "half_length": 0.4,
         "quaternion": [0, 0, math.sin(0.3), math.cos(0.3)]},
        {"type": "mesh", "file": "m/tet.obj", "scale": [0.2, 0.3, 0.4], "center": [1, 1, 1],
         "rpy": [0, 0, 1.0]},
        {"type": "mesh", "vertices": [[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]]}],
        "path": [{"position": [0.5, 0, 0.5], "rpy": [0, math.pi / 2, 0]},
                 {"position": [0.5, 0.1, 0.5]}]}
    f = tmp_path / "s.json"
    f.write_text(json.dumps(doc))
    s = load_scene(f)
    assert s.names == ["b", "sphere 1", "capsule 2", "mesh 3", "mesh 4"]
    assert s.link_radius == [0.0, 0.05, 0.04, 0.03]
    assert np.allclose(s.obstacles[0].rotation, rpy_matrix(0.1, 0.2, 0.3))
    assert np.allclose(s.obstacles[2].rotation[:2, :2], [[math.cos(0.6), -math.sin(0.6)],
                                                        [math.sin(0.6), math.cos(0.6)]])
    # the mesh file: scaled, turned, then moved
    R = rpy_matrix(0, 0, 1.0)
    V = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]]) * [0.2, 0.3, 0.4] @ R.T + 1.0
    assert np.allclose(np.sort(s.obstacles[3].hull_vertices, axis=0), np.sort(V, axis=0))
    assert s.path[1].rotation is None and np.allclose(s.path[0].rotation[:, 2], [1, 0, 0])
    again = load_scene(save_scene(s, tmp_path / "again.json"))
    assert again.obstacles == s.obstacles and again.names == s.names
    assert [p.to_dict() for p in again.path] == [p.to_dict() for p in s.path]
    assert again.link_radius == s.link_radius
    assert json.loads(dumps(s.to_dict())) == s.to_dict()


def test_bundled_scene_files():
    shelf = load_scene(SCENES / "shelf.json")
    assert shelf.obstacles == shelf_mod.scene().obstacles  # the file is the scenario's scene
    assert shelf.names == ["table", "bottom board", "middle board", "top board", "side wall"]
    work = load_scene(SCENES / "workcell.json")
    assert isinstance(work.obstacles[1], cp.ConvexMesh)  # bin.obj, through coal's loader
    assert len(work.obstacles[1].hull_vertices) == 8
    assert len(load_path(SCENES / "workcell_path.json")) == 3


@pytest.mark.parametrize("doc, field", [
    ({"obstacles": [{"type": "box", "center": [0, 0, 0]}]}, "obstacles[0].half_extents"),
    ({"obstacles": [{"type": "cone", "center": [0, 0, 0]}]}, "obstacles[0].type"),
    ({"obstacles": [{"type": "box", "center": [0, 0], "half_extents": [1, 1, 1]}]},
     "obstacles[0].center"),
    ({"obstacles": [{"type": "box", "center": [0, 0, 0], "half_extents": [1, -1, 1]}]},
     "obstacles[0].half_extents"),
    ({"obstacles": [{"type": "box", "center": [0, 0, 0], "half_extents": [1, 1, 1],
                     "rpy": [0, 0]}]}, "obstacles[0].rpy"),
    ({"obstacles": [{"type": "box", "center": [0, 0, 0], "half_extents": [1, 1, 1],
                     "rpy": [0, 0, 0], "rotation": np.eye(3).tolist()}]}, "obstacles[0].rpy"),
    ({"obstacles": [{"type": "box", "center": [0, 0, 0], "half_extents": [1, 1, 1],
                     "rotation": [[1, 0, 0], [0, 1, 0], [0, 0, 2]]}]}, "obstacles[0].rotation"),
    ({"obstacles": [{"type": "sphere", "center": [0, 0, 0], "radius": "big"}]},
     "obstacles[0].radius"),
    ({"obstacles": [{"type": "capsule", "center": [0, 0, 0], "radius": 1,
                     "quaternion": [0, 0, 0, 2], "half_length": 1}]}, "obstacles[0].quaternion"),
    ({"obstacles": [{"type": "sphere", "center": [0, 0, 0], "radius": 1, "colour": "red"}]},
     "obstacles[0].colour"),
    ({"obstacles": [{"type": "mesh", "file": "nowhere.obj"}]}, "obstacles[0].file"),
    ({"obstacles": [{"type": "mesh", "vertices": [[0, 0, 0], [1, 0, 0], [0, 1, 0],
                                                  [1, 1, 0]]}]}, "obstacles[0].vertices"),
    ({"obstacles": [{"type": "mesh"}]}, "obstacles[0].file"),
    ({"obstacles": {"type": "sphere"}}, "obstacles"),
    ({}, "obstacles"),
    ({"obstacles": [], "units": "mm"}, "units"),
    ({"obstacles": [], "link_radius": -1}, "link_radius"),
    ({"obstacles": [], "speed": 3}, "speed"),
    ({"obstacles": [], "path": [{"rpy": [0, 0, 0]}]}, "path[0].position"),
    ({"obstacles": [], "path": [{"position": [0, 0, 0], "attitude": 1}]}, "path[0].attitude"),
])
def test_errors_name_the_field(tmp_path, doc, field):
    with pytest.raises(InvalidArgumentError) as e:
        scene_from_dict(doc, base_dir=tmp_path)
    assert e.value.argument == field, str(e.value)


def test_file_errors(tmp_path):
    with pytest.raises(InvalidArgumentError, match="scene") as e:
        load_scene(tmp_path / "missing.json")
    assert e.value.argument == "scene"
    bad = tmp_path / "bad.json"
    bad.write_text("{'obstacles': []")
    with pytest.raises(InvalidArgumentError, match="not valid JSON"):
        load_scene(bad)
    garbage = tmp_path / "garbage.stl"
    garbage.write_text("this is not a mesh")
    (tmp_path / "s.json").write_text(json.dumps(
        {"obstacles": [{"type": "mesh", "file": "garbage.stl"}]}))
    with pytest.raises(InvalidArgumentError) as e:
        load_scene(tmp_path / "s.json")
    assert e.value.argument == "obstacles[0].file"
    (tmp_path / "p.json").write_text(json.dumps({"poses": []}))
    with pytest.raises(InvalidArgumentError, match="path"):
        load_path(tmp_path / "p.json")


def test_scene_as_solver_option():
    """A Scene can be given as ``obstacles`` directly."""
    s = load_scene(SCENES / "shelf.json")
    robot = cp.load_robot("iiwa14")
    solver = cp.IKSolver(robot, obstacles=s, link_radius=s.link_radius)
    p = shelf_mod.waypoints()[0]
    res = solver.solve(p.position, p.rotation)
    assert res.success and res.min_distance > 0
    assert _independent(robot, res.q, 0.06, s.obstacles) > 0


def test_densify():
    R0 = np.eye(3)
    R1 = rpy_matrix(0, 0, math.radians(45))
    poses = [Pose(np.zeros(3), R0), Pose(np.array([0.1, 0, 0]), R1)]
    out, leg = densify(poses, 0.02)
    assert len(out) == 1 + 5  # 45 degrees at 10 degrees a sample: 5 samples
    assert out[-1] is poses[-1] and leg == [0, 1, 1, 1, 1, 1]
    steps = np.diff([p.position for p in out], axis=0)
    assert np.allclose(np.linalg.norm(steps, axis=1), 0.02)
    with pytest.raises(InvalidArgumentError, match="path"):
        densify([Pose(np.zeros(3), R0), Pose(np.ones(3))], 0.1)


# --- scenarios ---------------------------------------------------------------------------------
def test_shelf_scenario():
    res = run_scenario("shelf")
    robot = res.model
    sm = res.summary
    assert res.ok and sm["succeeded"] == sm["steps"] >= 40
    # the straight line between the first and last poses, and the joint-space interpolation
    # between their configurations, both run into the shelf
    assert sm["straight_line_min_distance"] < 0 and sm["joint_interpolation_min_distance"] < 0
    obstacles = shelf_mod.scene().obstacles
    for s in res.steps:
        assert s["min_distance"] > 0
        assert _independent(robot, np.array(s["q"]), 0.06, obstacles) > 0
        assert s["position_error"] <= 1e-6 and s["orientation_error"] <= 1e-6
    assert sm["min_clearance"] == min(s["min_distance"] for s in res.steps)
    assert res.extra["obstacles"][1]["type"] == "box"


def test_scene_cli(tmp_path):
    out = tmp_path / "run.json"
    p = subprocess.run([sys.executable, "-m", "catenary_pin.track", "scene", "--robot", "iiwa14",
                        "--scene", str(SCENES / "workcell.json"), "--path",
                        str(SCENES / "workcell_path.json"), "--quiet", "--out", str(out)],
                       capture_output=True, text=True, env=ENV, cwd=tmp_path, timeout=120)
    assert p.returncode == 0, p.stderr
    assert "min clearance" in p.stdout
    doc = json.loads(out.read_text())
    assert doc["scenario"] == "scene" and doc["options"]["link_radius"] == 0.06
    robot = cp.load_robot("iiwa14")
    obstacles = load_scene(SCENES / "workcell.json").obstacles
    for s in doc["steps"]:
        assert s["success"] and s["min_distance"] > 0
        assert abs(_independent(robot, np.array(s["q"]), 0.06, obstacles)
                   - s["min_distance"]) < 1e-6
    # the scene's own path, another radius
    p = subprocess.run([sys.executable, "-m", "catenary_pin.track", "scene", "--scene",
                        str(SCENES / "workcell.json"), "--link-radius", "0.05", "--quiet"],
                       capture_output=True, text=True, env=ENV, cwd=tmp_path, timeout=120)
    assert p.returncode == 0, p.stderr


def test_scene_cli_errors(tmp_path):
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps({"obstacles": [{"type": "box", "center": [0, 0, 0]}]}))
    p = subprocess.run([sys.executable, "-m", "catenary_pin.track", "scene", "--scene",
                        str(bad), "--quiet"], capture_output=True, text=True, env=ENV,
                       timeout=120)
    assert p.returncode == 2 and "obstacles[0].half_extents" in p.stderr
    nopath = tmp_path / "nopath.json"
    nopath.write_text(json.dumps({"obstacles": [{"type": "sphere", "center": [2, 2, 2],
                                                 "radius": 0.1}]}))
    p = subprocess.run([sys.executable, "-m", "catenary_pin.track", "scene", "--scene",
                        str(nopath), "--quiet"], capture_output=True, text=True, env=ENV,
                       timeout=120)
    assert p.returncode == 2 and "'path'" in p.stderr
    # a first pose inside an obstacle: no collision-free start
    inside = tmp_path / "inside.json"
    inside.write_text(json.dumps({"obstacles": [{"type": "sphere", "center": [0.6, 0, 0.6],
                                                 "radius": 0.1}],
                                  "path": [{"position": [0.6, 0, 0.6]}]}))
    p = subprocess.run([sys.executable, "-m", "catenary_pin.track", "scene", "--scene",
                        str(inside), "--quiet"], capture_output=True, text=True, env=ENV,
                       timeout=120)
    assert p.returncode == 2 and "collision" in p.stderr


def test_shelf_cli_outputs(tmp_path):
    out, png, html = tmp_path / "s.json", tmp_path / "s.png", tmp_path / "s.html"
    p = subprocess.run([sys.executable, "-m", "catenary_pin.track", "shelf", "--quiet", "--out",
                        str(out), "--plot", str(png), "--html", str(html)],
                       capture_output=True, text=True, env=ENV, timeout=300)
    assert p.returncode == 0, p.stderr
    assert "straight line min distance" in p.stdout
    assert json.loads(out.read_text())["summary"]["failed"] == 0
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert "<html" in html.read_text()[:2000].lower()


# --- drawing -----------------------------------------------------------------------------------
def test_viewer_draws_scene_capsules_and_clearance():
    from meshcat.servers.tree import find_node

    from catenary_pin.viz import Viewer
    from catenary_pin.viz.scene import show_capsules, show_clearance, show_scene

    robot = cp.load_robot("iiwa14")
    sc = shelf_mod.scene()
    p = shelf_mod.waypoints()[0]
    res = cp.IKSolver(robot, obstacles=sc.obstacles, link_radius=0.06).solve(p.position,
                                                                            p.rotation)
    points = np.vstack([np.zeros(3), robot.nodes(res.q)])
    v = Viewer(record=True)
    try:
        show_scene(v, sc)
        show_capsules(v, points, 0.06)
        near = show_clearance(v, points, 0.06, sc)
        tree = v.vis.window.tree
        for path in ("scene/0", "capsules/0/body", "capsules/3/b", "clearance/2/line"):
            node = find_node(tree, ["meshcat", "catenary", *path.split("/")])
            assert node.object is not None, path
        assert len(near) == 4 and min(d for _, _, d in near) == pytest.approx(
            res.min_distance, abs=1e-9)
        assert "catenary" in v.static_html()
    finally:
        v.close()


def test_scene_figure_draws_obstacles(tmp_path):
    from catenary_pin.viz.scene import draw_obstacles_3d, scene_figure, write_scene_plot

    res = run_scenario("shelf", step=0.05)
    fig = scene_figure(res)
    assert len(fig.axes[0].lines) > 5 * 12  # every box's 12 edges and the robot's poses
    assert write_scene_plot(res, tmp_path / "f.png").read_bytes()[:4] == b"\x89PNG"
    from matplotlib.figure import Figure

    ax = Figure().add_subplot(111, projection="3d")
    mesh = cp.ConvexMesh(np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1.0]]))
    n = draw_obstacles_3d(ax, [cp.Sphere([0, 0, 0], 1), cp.Capsule([0, 0, 0], 0.1, 0.5),
                               mesh.to_dict()])
    assert n == 3 + 6 + 6


def test_scene_object_checks():
    with pytest.raises(InvalidArgumentError, match="names"):
        Scene([cp.Sphere([0, 0, 0], 1)], ["a", "b"])
