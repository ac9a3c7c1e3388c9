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
PEERS = ("catenary-clarabel", "catenary-scs", "pink", "clik", "ikpy")
CASES = ("pa10/pose", "pa10/position", "iiwa14/pose", "iiwa14/position")
ROW_KEYS = {"case", "robot", "mode", "peer", "status", "reason", "n_targets", "n_success",
            "success_rate", "median_ms", "p95_ms", "ratio", "build_s", "failures"}


@pytest.fixture(scope="module")
def bench(tmp_path_factory):
    out = tmp_path_factory.mktemp("bench") / "bench.json"
    proc = subprocess.run([sys.executable, str(SCRIPT), "--short", "--json", str(out)],
                          capture_output=True, text=True, timeout=300, cwd=ROOT)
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
    planar = [r for r in data["rows"] if r["case"] == "planar7/obstacles"]
    assert len(planar) == 1 and planar[0]["steps"] > 0 and planar[0]["median_ms"] > 0
    assert "success %" in stdout and "published, not measured" in stdout


@pytest.mark.parametrize("case", CASES)
def test_catenary_solves_every_short_target(bench, case):
    data, _ = bench
    for peer in ("catenary-clarabel", "catenary-scs"):
        r = _row(data, case, peer)
        assert r["status"] == "ok", r["reason"]
        assert r["n_targets"] == 10
        assert r["success_rate"] == 100.0, (peer, r["failures"])
    assert _row(data, case, "catenary-clarabel")["ratio"] == pytest.approx(1.0)


@pytest.mark.parametrize("peer", ("pink", "clik", "ikpy"))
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
    for peer, module in (("pink", "pink"), ("ikpy", "ikpy")):
        installed = importlib.util.find_spec(module) is not None
        for case in CASES:
            r = _row(data, case, peer)
            if not installed:
                assert r["status"] == "skipped" and "not installed" in r["reason"]


def test_unknown_peer_is_refused():
    spec = importlib.util.spec_from_file_location("benchmark", SCRIPT)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    with pytest.raises(mod.UnknownPeerError, match="known peers"):
        mod.get_peer("trac-ik")
    with pytest.raises(SystemExit):
        mod.parse_args(["--peers", "trac-ik"])


def test_uninstalled_peer_row_is_skipped(monkeypatch):
    spec = importlib.util.spec_from_file_location("benchmark_nopeers", SCRIPT)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    for name in ("pink", "pink.limits", "pink.tasks", "ikpy", "ikpy.chain"):
        monkeypatch.setitem(sys.modules, name, None)  # import raises ImportError
    from catenary_pin import load_robot

    robot = load_robot("pa10")
    poses = mod.make_targets(robot, 1, 0)
    rows = mod.run_case(robot, "pose", poses, ["pink", "ikpy"], 0)
    assert [r["status"] for r in rows] == ["skipped", "skipped"]
    assert all("not installed" in r["reason"] for r in rows)
    assert "skipped" in mod.format_table(rows)
