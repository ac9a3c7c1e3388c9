"""The benchmark script in its CI mode (``--short``): structure of its JSON, no timing checks."""

from __future__ import annotations

import importlib.util
import json
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
SCRIPT = ROOT / "scripts" / "benchmark.py"
PEERS = ("catenary-auto", "catenary-clarabel", "catenary-scs", "pink", "clik", "ikpy", "rtb-lm",
         "rtb-nr", "trac-ik", "drake-snopt")
OPTIONAL = {"pink": "pink", "ikpy": "ikpy", "rtb-lm": "roboticstoolbox",
            "rtb-nr": "roboticstoolbox", "trac-ik": "pytracik",
            "drake-snopt": "pydrake"}  # peer -> module
ARMS = (("panda", "panda_hand_tcp", "offset_srs"), ("xarm7", "link_eef", "offset_srs"),
        ("ur5", "tool0", "six_r"), ("kinova", "j2s6s200_end_effector", "six_r"),
        ("z1", "link06", "six_r"), ("baxter", "left_gripper_base_link", "searched_six_r"),
        ("tiago_no_hand", "arm_tool_link", "searched_six_r"),
        ("centauro", "ball1_tip", "searched_six_r"),
        ("pr2", "l_gripper_tool_frame", "searched_six_r"),
        ("alexander_v1.lowerBodyOnly", "LEFT_FOOT_IMU_LINK", "six_r"))
CASES = ("pa10/pose", "pa10/position", "iiwa14/pose", "iiwa14/position")
THIRD_PARTY = ROOT.parent / "shared" / "real-robots" / "iiwa14_drake.urdf"
ROW_KEYS = {"case", "robot", "mode", "peer", "status", "reason", "n_targets", "n_success",
            "success_rate", "median_ms", "p95_ms", "ratio", "build_s", "failures"}


@pytest.fixture(scope="module")
def bench(tmp_path_factory):
    out = tmp_path_factory.mktemp("bench") / "bench.json"
    proc = subprocess.run([sys.executable, str(SCRIPT), "--short", "--json", str(out)],
                          capture_output=True, text=True, timeout=900, cwd=ROOT)
    assert proc.returncode == 0, proc.stderr[-4000:]
    return json.loads(out.read_text()), proc.stdout


def _row(data, case, peer):
    rows = [r for r in data["rows"] if r["case"] == case and r["peer"] == peer]
    assert len(rows) == 1, f"expected one row for {case} {peer}, got {len(rows)}"
    return rows[0]


def test_structure(bench):
    data, stdout = bench
    assert {"machine", "config", "rows", "published_reference"} <= set(data)
    m = data["machine"]
    assert {"processor", "cpu_count", "python", "libraries"} <= set(m)
    assert data["config"]["short"] is True
    for r in data["rows"]:
        assert ROW_KEYS <= set(r), r
        assert r["status"] in ("ok", "skipped", "n/a")
        if r["status"] == "ok":
            assert 0.0 <= r["success_rate"] <= 100.0
            assert r["n_success"] <= r["n_targets"]
            if r["n_success"]:
                assert r["median_ms"] > 0 and r["p95_ms"] >= r["median_ms"]
        else:
            assert r["reason"]
    for case in ("planar7/obstacles", "cart9/track"):
        rows = [r for r in data["rows"] if r["case"] == case]
        assert len(rows) == 1 and rows[0]["steps"] > 0 and rows[0]["median_ms"] > 0
    assert "success %" in stdout and "published, not measured" in stdout
    # The issues' targets, each with a measured figure (met or not: no timing is asserted).
    kinds = {t["target"].split(":")[0] for t in data["targets"]}
    assert {"S-R-S full pose", "general node problem", "batch S-R-S full pose",
            "issue 16.1 full pose single query", "issue 16.2 position only",
            "issue 16.3 batch"} <= kinds, kinds
    assert ">= 10x faster than pink at >= its success" in kinds or \
        importlib.util.find_spec("pink") is None, kinds
    assert all(isinstance(t["met"], bool) and t["value"] for t in data["targets"])
    assert "issue targets (measured in this run):" in stdout


def test_batch_rows(bench):
    data, _ = bench
    assert data["config"]["batch_targets"] == 2000
    for robot in ("pa10", "iiwa14"):
        for peer in ("catenary-batch", "catenary-batch-1t"):
            r = _row(data, f"{robot}/pose", peer)
            assert r["n_targets"] == 2000 and r["targets_per_s"] > 0
            assert r["success_rate"] == 100.0, r["failures"]


def test_refine_rows(bench):
    """The ProxSuite polish on the near-S-R-S ROS-Industrial iiwa: what it adds is measured."""
    data, _ = bench
    on = _row(data, "lbr_iiwa_rosi/pose", "catenary-auto-refine=on")
    off = _row(data, "lbr_iiwa_rosi/pose", "catenary-auto-refine=off")
    if on["status"] != "ok":
        pytest.skip(on["reason"])
    assert on["success_rate"] >= off["success_rate"]
    assert on["success_rate"] == 100.0, on["failures"]


@pytest.mark.parametrize("case", CASES)
def test_catenary_solves_every_short_target(bench, case):
    data, _ = bench
    for peer in ("catenary-auto", "catenary-clarabel", "catenary-direct", "catenary-closed",
                 "catenary-scs"):
        r = _row(data, case, peer)
        assert r["status"] == "ok", r["reason"]
        assert r["n_targets"] == 10
        assert r["success_rate"] == 100.0, (peer, r["failures"])
    assert _row(data, case, "catenary-auto")["ratio"] == pytest.approx(1.0)


@pytest.mark.parametrize("case", CASES)
def test_fk_floor_rows(bench, case):
    """The FK-check floor runs beside the peers; every solved row has its ratio to it."""
    data, stdout = bench
    floor = _row(data, case, "fk-floor")
    assert floor["status"] == "ok" and floor["median_ms"] > 0
    assert floor["floor_ratio"] == pytest.approx(1.0)
    auto = _row(data, case, "catenary-auto")
    assert auto["floor_ratio"] == pytest.approx(auto["median_ms"] / floor["median_ms"])
    assert "x floor" in stdout


def test_third_party_robot_rows(bench):
    data, _ = bench
    rows = [r for r in data["rows"] if r["robot"] == "iiwa14_drake"]
    assert rows
    if not THIRD_PARTY.is_file():
        assert all(r["status"] == "skipped" and "absent" in r["reason"] for r in rows)
        return
    for case in ("iiwa14_drake/pose", "iiwa14_drake/position"):
        r = _row(data, case, "catenary-auto")
        assert r["status"] == "ok" and r["success_rate"] == 100.0, r["failures"]
    assert _row(data, "iiwa14_drake/pose", "catenary-batch")["success_rate"] == 100.0


def test_absent_third_party_robot_is_skipped():
    mod = _load("benchmark_absent")
    robot, reason = mod.resolve_robot("no_such_robot_here.urdf")
    assert robot is None and "absent" in reason
    rows = mod.skipped_rows("no_such_robot_here.urdf", ["pose"], ["catenary-auto"], reason)
    assert rows[0]["status"] == "skipped" and ROW_KEYS <= set(rows[0])
    assert "skipped" in mod.format_table(rows)


@pytest.mark.parametrize("peer", ("pink", "clik", "ikpy", "rtb-lm", "rtb-nr", "trac-ik",
                                  "drake-snopt"))
@pytest.mark.parametrize("case", CASES)
def test_peer_rows(bench, case, peer):
    data, _ = bench
    r = _row(data, case, peer)
    if r["status"] != "ok":
        pytest.skip(f"{peer} {r['status']} on {case}: {r['reason']}")
    assert r["n_targets"] == 10
    if r["n_success"]:
        assert r["ratio"] is not None and r["ratio"] > 0


def test_missing_peer_reported_as_skipped(bench):
    data, _ = bench
    for peer, module in OPTIONAL.items():
        installed = importlib.util.find_spec(module) is not None
        for case in CASES:
            r = _row(data, case, peer)
            if not installed:
                assert r["status"] == "skipped" and "not installed" in r["reason"]


def _load(name):
    spec = importlib.util.spec_from_file_location(name, SCRIPT)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_unknown_peer_is_refused():
    mod = _load("benchmark")
    with pytest.raises(mod.UnknownPeerError, match="known peers"):
        mod.get_peer("no-such-peer")
    with pytest.raises(SystemExit):
        mod.parse_args(["--peers", "no-such-peer"])


def test_uninstalled_peer_row_is_skipped(monkeypatch):
    mod = _load("benchmark_nopeers")
    for name in ("pink", "pink.limits", "pink.tasks", "ikpy", "ikpy.chain", "roboticstoolbox",
                 "pydrake", "pydrake.multibody", "pydrake.multibody.parsing",
                 "pydrake.multibody.plant", "pydrake.solvers", "pytracik"):
        monkeypatch.setitem(sys.modules, name, None)  # import raises ImportError
    from catenary_pin import load_robot

    robot = load_robot("pa10")
    poses = mod.make_targets(robot, 1, 0)
    peers = ["pink", "ikpy", "rtb-lm", "trac-ik", "drake-snopt"]
    rows = mod.run_case(robot, "pose", poses, peers, 0)
    assert [r["status"] for r in rows] == ["skipped"] * len(peers)
    assert all("not installed" in r["reason"] for r in rows)
    assert "skipped" in mod.format_table(rows)


# --- the arms beyond S-R-S (issue 23) ---------------------------------------------------------
@pytest.mark.parametrize("mode", ("pose", "position"))
@pytest.mark.parametrize(("robot", "frame", "kind"), ARMS)
def test_arm_rows(bench, robot, frame, kind, mode):
    """Each arm, on its requested frame, beside the FK floor: catenary_pin solves the 5 short
    targets (seeded, so always the same 5), none of its successes refused by the judge."""
    data, _ = bench
    case = f"{robot}/{mode}"
    assert {"robot": robot, "frame": frame, "kind": kind} in data["config"]["arms"]
    floor = _row(data, case, "fk-floor")
    assert floor["status"] == "ok" and floor["median_ms"] > 0 and floor["frame"] == frame
    r = _row(data, case, "catenary-auto")
    assert r["status"] == "ok" and r["section"] == "arms", r["reason"]
    assert r["frame"] == frame and r["kind"] == kind and r["n_targets"] == 5
    assert r["n_false_success"] == 0, r["failures"]
    assert r["success_rate"] == 100.0, r["failures"]
    assert r["floor_ratio"] == pytest.approx(r["median_ms"] / floor["median_ms"])


@pytest.mark.parametrize(("robot", "frame", "kind"), ARMS)
def test_arm_peer_rows(bench, robot, frame, kind):
    """rtb ik_LM reads the same URDF (its meshes stripped) and TRAC-IK runs full poses; both
    judged by the same FK test on the requested frame, or skipped with the reason."""
    data, _ = bench
    for mode in ("pose", "position"):
        lm = _row(data, f"{robot}/{mode}", "rtb-lm")
        if importlib.util.find_spec("roboticstoolbox") is None:
            assert lm["status"] == "skipped" and "not installed" in lm["reason"]
        else:  # loads: the package:// meshes no longer stop it, and its FK matched Pinocchio's
            assert lm["status"] == "ok" and lm["n_targets"] == 5, lm["reason"]
        tik = _row(data, f"{robot}/{mode}", "trac-ik")
        if importlib.util.find_spec("pytracik") is None:
            assert tik["status"] == "skipped" and "not installed" in tik["reason"]
        elif mode == "position":
            assert tik["status"] == "n/a" and "full pose only" in tik["reason"]
        else:
            assert tik["status"] == "ok" and tik["n_targets"] == 5, tik["reason"]
    kinds = {(t["target"].split(":")[0], t["case"]) for t in data["targets"]}
    assert ("issue 23 success", f"{robot}/pose") in kinds
    assert ("issue 23 " + ("6-DOF" if kind == "six_r" else "offset 7-DOF") + " full pose",
            f"{robot}/pose") in kinds


def test_arms_alone(tmp_path):
    """``--arms NAME`` runs that arm alone (no S-R-S robots, batch or scenarios)."""
    out = tmp_path / "arms.json"
    proc = subprocess.run([sys.executable, str(SCRIPT), "--arms", "panda", "--targets", "2",
                           "--peers", "fk-floor", "catenary-auto", "--json", str(out)],
                          capture_output=True, text=True, timeout=600, cwd=ROOT)
    assert proc.returncode == 0, proc.stderr[-4000:]
    data = json.loads(out.read_text())
    assert data["config"]["arms_only"] is True and data["config"]["robots"] == []
    assert {(r["case"], r["peer"]) for r in data["rows"]} == {
        (f"panda/{m}", p) for m in ("pose", "position") for p in ("fk-floor", "catenary-auto")}
    assert all(r["frame"] == "panda_hand_tcp" and r["n_targets"] == 2 for r in data["rows"])
    assert "panda panda_hand_tcp offset_srs" in proc.stdout


@pytest.mark.parametrize(("arg", "message"), (
    ("no_such_arm_here", "RobotNotFoundError"),
    ("panda:", "expected NAME or NAME:FRAME"),
))
def test_bad_arm_is_refused(arg, message):
    proc = subprocess.run([sys.executable, str(SCRIPT), "--arms", arg], capture_output=True,
                          text=True, timeout=300, cwd=ROOT)
    assert proc.returncode == 2 and message in proc.stderr, proc.stderr[-2000:]
    assert "case" not in proc.stdout  # refused before any table
