"""Tests of catenary_pin.track: the Section 4 scenarios, their outputs and the command line."""

from __future__ import annotations

import csv
import importlib.util
import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from catenary_pin import CatenaryError, InvalidArgumentError, load_robot
from catenary_pin.cli.track import main
from catenary_pin.delta import DEFAULT_DELTA, analytic_forward
from catenary_pin.robots.structure import axis_lines
from catenary_pin.track import (
    INTERPOLATED,
    TrackResult,
    available_scenarios,
    csv_text,
    euler_zyz,
    json_safe,
    run_cart,
    run_delta,
    run_ellipse,
    run_scenario,
    write_csv,
    write_json,
)
from catenary_pin.viz import write_plot

REPO = Path(__file__).resolve().parents[1]
REAL_ROBOTS = REPO.parent / "shared" / "real-robots"
needs_real = pytest.mark.skipif(not REAL_ROBOTS.is_dir(),
                                reason=f"real-robot URDFs not found at {REAL_ROBOTS}")
STEP_KEYS = {"index", "target_position", "target_rotation", "q", "nodes", "status",
             "position_error", "orientation_error", "solve_time_s"}
R_ELLIPSE = np.array([[0.0, 0.0, 1.0], [0.0, 1.0, 0.0], [-1.0, 0.0, 0.0]])  # Ry(pi/2)


def _cli(*args: str, timeout: float = 120) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "catenary_pin.track", *args], cwd=REPO,
                          capture_output=True, text=True, timeout=timeout)


def _fk_errors(robot, step) -> tuple[float, float]:
    M = robot.ee_pose(np.asarray(step["q"]))
    pos = float(np.linalg.norm(M.translation - np.asarray(step["target_position"])))
    rot = float(np.linalg.norm(pin.log3(M.rotation.T @ np.asarray(step["target_rotation"]))))
    return pos, rot


def _joint_steps(robot, steps) -> np.ndarray:
    qs = [np.asarray(s["q"]) for s in steps]
    return np.array([np.max(np.abs(pin.difference(robot.model, a, b)))
                     for a, b in zip(qs[:-1], qs[1:], strict=True)])


def _check_ellipse(result: TrackResult, robot, samples: int) -> None:
    steps = result.steps
    assert len(steps) == samples + 1
    bad = [(s["index"], s["status"], s["message"]) for s in steps if not s["success"]]
    assert not bad, bad[:3]
    for s in steps:
        pos, rot = _fk_errors(robot, s)
        assert pos <= 1e-6 and rot <= 1e-6, (s["index"], pos, rot)
    np.testing.assert_array_equal(steps[-1]["target_position"], steps[0]["target_position"])
    js = _joint_steps(robot, steps)
    assert js.max() < 10 * np.median(js)
    assert js.max() < 0.2 * 240 / samples
    closure = np.max(np.abs(pin.difference(robot.model, np.asarray(steps[0]["q"]),
                                           np.asarray(steps[-1]["q"]))))
    assert closure <= 1e-6
    assert result.summary["closure_joint"] <= 1e-6
    assert result.summary["succeeded"] == samples + 1 and result.ok


# --- fixtures: one run of each kind, shared ----------------------------------------------------
@pytest.fixture(scope="module")
def pa10():
    return load_robot("pa10")


@pytest.fixture(scope="module")
def ellipse_pa10():
    return run_ellipse("pa10")


@pytest.fixture(scope="module")
def cart9():
    return load_robot("cart9")


@pytest.fixture(scope="module")
def cart_modes():
    return {h: run_cart(horizontal=h, steps=12) for h in ("forward", "none", "backward")}


@pytest.fixture(scope="module")
def cart_fast():
    return run_cart(mode="fast", steps=10)


@pytest.fixture(scope="module")
def delta_run():
    return run_delta(n=4)


# --- ellipse -----------------------------------------------------------------------------------
def test_ellipse_pa10_tracks_and_closes(ellipse_pa10, pa10):
    _check_ellipse(ellipse_pa10, pa10, 240)


def test_ellipse_attitude_and_placement(ellipse_pa10, pa10):
    np.testing.assert_allclose(euler_zyz(0.0, math.pi / 2, 0.0), R_ELLIPSE, atol=1e-15)
    for s in ellipse_pa10.steps:
        np.testing.assert_allclose(s["target_rotation"], R_ELLIPSE, atol=1e-15)
    info = ellipse_pa10.extra["ellipse"]
    reach = pa10.reach
    S = pa10.nodes(pa10.neutral())[0]
    centre = np.asarray(info["centre"])
    np.testing.assert_allclose(centre - S, [0.58 * reach, 0.0, 0.0], atol=1e-12)
    np.testing.assert_allclose(info["semi_axes"], [0.20 * reach, 0.15 * reach])
    pts = np.array([s["target_position"] for s in ellipse_pa10.steps])
    np.testing.assert_allclose(pts[:, 0], centre[0], atol=1e-12)  # a vertical plane x = const
    u, v = (pts[:, 1] - centre[1]) / info["semi_axes"][0], (pts[:, 2] - centre[2]) / info[
        "semi_axes"][1]
    np.testing.assert_allclose(u**2 + v**2, 1.0, atol=1e-12)


@pytest.mark.parametrize("robot", ["iiwa14", "dlr7"])
def test_ellipse_bundled_arms(robot):
    _check_ellipse(run_ellipse(robot), load_robot(robot), 240)


@needs_real
@pytest.mark.parametrize("urdf", ["iiwa14_drake.urdf", "iiwa7_iiwa_stack.urdf"])
def test_ellipse_real_iiwa(urdf):
    path = REAL_ROBOTS / urdf
    if not path.is_file():
        pytest.skip(f"{path} not found")
    _check_ellipse(run_ellipse(str(path)), load_robot(path), 240)


def test_ellipse_scale_out_of_reach_fails():
    res = run_ellipse("pa10", samples=3, scale=5)
    assert not res.ok
    assert res.summary["failed"] == len(res.failures) > 0
    assert "steps failed; first failure at step" in res.failure_message()


def test_ellipse_rejects_non_srs_and_bad_options():
    with pytest.raises(CatenaryError, match="S-R-S"):
        run_ellipse("cart9", samples=3)
    with pytest.raises(InvalidArgumentError, match="samples"):
        run_ellipse("pa10", samples=2)
    with pytest.raises(InvalidArgumentError, match="scale"):
        run_ellipse("pa10", samples=3, scale=-1)


# --- cart --------------------------------------------------------------------------------------
def _max_plane_offset(robot, steps) -> float:
    data = robot.model.createData()
    worst = 0.0
    for s in steps:
        q = np.asarray(s["q"])
        lines = axis_lines(robot.model, data, q, robot.structure.joints)
        turn, arm = lines[1], lines[2]
        assert turn.revolute and arm.revolute
        assert abs(turn.direction @ arm.direction) < 1e-12  # arm axes orthogonal to the turn axis
        nodes = np.asarray(s["nodes"])
        np.testing.assert_allclose(nodes, robot.nodes(q), atol=1e-12)
        worst = max(worst, float(np.max(np.abs((nodes - turn.point) @ arm.direction))))
    return worst


def test_cart_nodes_in_vertical_plane(cart_modes, cart_fast, cart9):
    for res in [*cart_modes.values(), cart_fast]:
        assert res.ok, res.failure_message()
        assert _max_plane_offset(cart9, res.steps) < 1e-9 * cart9.reach
        assert res.summary["max_plane_offset"] < 1e-9 * cart9.reach


def test_cart_step_mode_reaches_target(cart_modes, cart9):
    for res in cart_modes.values():
        assert len(res.steps) == 13
        for s in res.steps:
            M = cart9.ee_pose(np.asarray(s["q"]))
            assert np.linalg.norm(M.translation - s["target_position"]) <= 1e-7 * cart9.reach
        np.testing.assert_allclose(res.steps[0]["target_position"], [30, 0, 10])
        np.testing.assert_allclose(res.steps[-1]["target_position"], [20, 20, 30])


def test_cart_horizontal_modes_differ(cart_modes):
    areas = {h: r.summary["signed_area"] for h, r in cart_modes.items()}
    scale = max(abs(a) for a in areas.values())
    names = list(areas)
    for i, a in enumerate(names):
        for b in names[i + 1:]:
            assert abs(areas[a] - areas[b]) > 0.05 * scale, areas
    carts = [r.summary["cart_position"] for r in cart_modes.values()]
    assert carts[0] > carts[1] > carts[2]  # forward field pushes the cart forward


def test_cart_concavity_sign():
    up = run_cart(concavity="up", steps=1)
    down = run_cart(concavity="down", steps=1)
    assert up.summary["signed_area"] > 0 > down.summary["signed_area"]  # sags / arches


def test_cart_fast_mode_interpolates(cart_fast, cart9):
    steps = cart_fast.steps
    assert len(steps) == 11
    assert steps[0]["status"] == "success" and steps[-1]["status"] == "success"
    q0, qn = np.asarray(steps[0]["q"]), np.asarray(steps[-1]["q"])
    for k, s in enumerate(steps[1:-1], start=1):
        assert s["status"] == INTERPOLATED and s["success"] and not s["solved"]
        np.testing.assert_allclose(s["q"], q0 + k / 10 * (qn - q0), atol=1e-12)
        M = cart9.ee_pose(np.asarray(s["q"]))
        np.testing.assert_allclose(s["ee_position"], M.translation, atol=1e-12)
    assert cart_fast.summary["max_path_deviation"] > 0
    assert cart_fast.summary["max_position_error"] <= 1e-7 * cart9.reach


def test_cart_soft_target():
    res = run_cart(mode="fast", steps=2, soft=True)
    assert res.ok, res.failure_message()
    assert res.summary["max_position_error"] <= 1e-7 * 56
    far = run_cart(mode="fast", steps=2, soft=True, target=(200, 0, 10))
    assert not far.ok and far.steps[-1]["status"] != "success"


# --- delta -------------------------------------------------------------------------------------
def test_delta_matches_analytic(delta_run):
    assert delta_run.ok and len(delta_run.steps) == 64
    assert delta_run.summary["max_error_vs_analytic"] <= 1e-6
    for s in delta_run.steps:
        ref = analytic_forward(DEFAULT_DELTA, s["angles"])
        assert np.linalg.norm(np.asarray(s["platform_position"]) - ref) <= 1e-6
        assert s["position_error"] <= 1e-6
        assert len(s["elbows"]) == len(s["base_joints"]) == len(s["attachments"]) == 3
    # snake order: consecutive triples differ in one angle by one grid step
    a = np.array([s["angles"] for s in delta_run.steps])
    d = np.abs(np.diff(a, axis=0))
    np.testing.assert_allclose(d.max(axis=1), 0.2, atol=1e-12)
    assert np.all(np.sum(d > 1e-12, axis=1) == 1)


# --- outputs -----------------------------------------------------------------------------------
def _strict_load(path: Path):
    def bad(token):
        raise ValueError(f"non-finite JSON token {token}")

    return json.loads(path.read_text(), parse_constant=bad)


def test_json_schema(tmp_path, ellipse_pa10, cart_fast, delta_run):
    for res in (ellipse_pa10, cart_fast, delta_run):
        path = write_json(res, tmp_path / f"{res.scenario}.json")
        doc = _strict_load(path)
        assert doc["scenario"] == res.scenario
        assert {"name", "urdf", "ee_frame", "nq"} <= set(doc["robot"])
        nq = doc["robot"]["nq"]
        assert isinstance(doc["summary"], dict) and doc["summary"]["steps"] == len(doc["steps"])
        assert "obstacles" not in doc and "halfspaces" not in doc
        for s in doc["steps"]:
            assert STEP_KEYS <= set(s)
            assert len(s["q"]) == nq and len(s["target_position"]) == 3
            assert all(len(p) == 3 for p in s["nodes"])
            assert s["target_rotation"] is None or np.shape(s["target_rotation"]) == (3, 3)
    assert list(tmp_path.glob(".*.tmp")) == []  # atomic write leaves no temporary file
    e = _strict_load(tmp_path / "ellipse.json")
    assert e["robot"]["nq"] == 7 and e["robot"]["name"] == "pa10"
    assert Path(e["robot"]["urdf"]).is_file() and e["robot"]["ee_frame"] == "flange"
    assert len(e["steps"]) == 241 and len(e["steps"][0]["nodes"]) == 4
    c = _strict_load(tmp_path / "cart.json")
    assert c["robot"]["nq"] == 9 and len(c["steps"][0]["nodes"]) == 8
    assert c["steps"][1]["orientation_error"] is None  # NaN written as null
    d = _strict_load(tmp_path / "delta.json")
    assert d["robot"] == {**d["robot"], "name": "delta", "urdf": None, "ee_frame": None, "nq": 3}
    assert set(d["geometry"]) == {"base_radius", "platform_radius", "upper_arm", "lower_arm"}
    for s in d["steps"]:
        assert {"angles", "platform_position", "elbows", "base_joints", "attachments"} <= set(s)


def test_json_safe_and_to_json():
    assert json_safe({"a": np.nan, "b": [np.inf, 1.0], "c": np.int64(3)}) == {
        "a": None, "b": [None, 1.0], "c": 3}
    r = TrackResult("x", {"name": "r", "urdf": None, "ee_frame": None, "nq": 1},
                    steps=[{"q": [np.nan]}])
    assert json.loads(r.to_json())["steps"][0]["q"] == [None]


def test_csv_one_row_per_sample(tmp_path, ellipse_pa10, cart_fast):
    for res in (ellipse_pa10, cart_fast):
        path = write_csv(res, tmp_path / f"{res.scenario}.csv")
        rows = list(csv.reader(path.open()))
        nq = res.robot["nq"]
        assert rows[0][:8] == ["index", "status", "target_x", "target_y", "target_z",
                               "position_error", "orientation_error", "solve_time_s"]
        assert rows[0][8:] == [f"q_{i}" for i in range(nq)]
        assert len(rows) == len(res.steps) + 1
        assert all(len(r) == 8 + nq for r in rows)
        np.testing.assert_allclose([float(x) for x in rows[-1][8:]], res.steps[-1]["q"])
    assert csv_text(cart_fast).count("\n") == len(cart_fast.steps) + 1


def test_plot_png(tmp_path, ellipse_pa10, delta_run):
    for res in (ellipse_pa10, delta_run):
        path = write_plot(res, tmp_path / f"{res.scenario}.png")
        data = path.read_bytes()
        assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 10_000


# --- registry and command line ---------------------------------------------------------------
def test_registry():
    names = set(available_scenarios())
    assert {"ellipse", "cart", "delta"} <= names
    planar_exists = any(importlib.util.find_spec(m) is not None for m in
                        ("catenary_pin.scenarios_planar",))
    if not planar_exists and importlib.util.find_spec("catenary_pin.track.planar") is None:
        assert "planar" not in names
    with pytest.raises(InvalidArgumentError, match="unknown scenario"):
        run_scenario("nosuch")
    with pytest.raises(InvalidArgumentError, match="not an option"):
        run_scenario("delta", samples=3)
    assert run_scenario("delta", n=2).ok


def test_main_in_process(tmp_path, capsys):
    out = tmp_path / "d.json"
    assert main(["delta", "--n", "2", "--quiet", "--out", str(out)]) == 0
    captured = capsys.readouterr()
    assert "max |convex - analytic|" in captured.out and "succeeded" in captured.out
    assert _strict_load(out)["summary"]["steps"] == 8
    assert main(["ellipse", "--robot", "cart9", "--quiet"]) == 2
    assert "S-R-S" in capsys.readouterr().err
    with pytest.raises(SystemExit) as e:
        main(["cart", "--horizontal", "sideways"])
    assert e.value.code == 2
    with pytest.raises(SystemExit) as e:
        main(["ellipse", "--out", str(tmp_path / "no" / "such" / "dir" / "x.json")])
    assert e.value.code == 2


def test_cli_success_and_outputs(tmp_path):
    out, table, png = tmp_path / "c.json", tmp_path / "c.csv", tmp_path / "c.png"
    p = _cli("cart", "--steps", "4", "--quiet", "--out", str(out), "--csv", str(table),
             "--plot", str(png))
    assert p.returncode == 0, p.stderr
    assert "signed area" in p.stdout and "succeeded" in p.stdout
    assert len(_strict_load(out)["steps"]) == 5
    assert len(table.read_text().splitlines()) == 6
    assert png.stat().st_size > 0


def test_cli_unknown_robot_exit_2():
    p = _cli("ellipse", "--robot", "no_such_robot", "--quiet")
    assert p.returncode == 2
    assert "no_such_robot" in p.stderr and "Traceback" not in p.stderr


def test_cli_failed_steps_exit_1(tmp_path):
    out = tmp_path / "f.json"
    p = _cli("ellipse", "--scale", "5", "--samples", "3", "--quiet", "--out", str(out))
    assert p.returncode == 1
    assert "steps failed; first failure at step 0: infeasible" in p.stderr
    assert "Traceback" not in p.stderr
    doc = _strict_load(out)  # written although steps failed
    assert doc["summary"]["failed"] >= 1 and len(doc["steps"]) == 4
