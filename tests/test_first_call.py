"""The first solve of a process loads the numba kernels from their on-disk cache.

A fresh process that solves once compiles the kernels it needs into the cache; the next fresh
process loads them (numba's own hit and miss counters, no timing). Where numba has no cache
location, the kernels go to the package's folder in the temporary directory, and where that
fails too they compile without a cache, with a warning: the package still works
(:mod:`catenary_pin._numba_cache`).
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent

SOLVE = """
import json, numpy as np
import catenary_pin as cp
from catenary_pin import _numba_cache
robot = cp.load_robot("pa10")
M = robot.ee_pose(robot.random_configuration(np.random.default_rng(3)))
res = cp.IKSolver(robot, compile="eager").solve(M.translation, M.rotation)  # compile now
used = [k for k in _numba_cache.kernel_stats() if k["hits"] or k["misses"]]
print(json.dumps({"status": res.status, "kernels": used}))
"""

SMALL = """
import json, warnings
import numpy as np
{patch}
with warnings.catch_warnings(record=True) as caught:
    warnings.simplefilter("always")
    import catenary_pin.ik.batch  # noqa: F401 - registers the batch's kernels
    from catenary_pin import _numba_cache
    (rotation_defects,) = [k for k in _numba_cache.KERNELS
                           if k.py_func.__name__ == "rotation_defects"]
    dev, det, _ = rotation_defects(np.eye(3)[None])  # numba and the caches: on first use
print(json.dumps({{"dev": dev, "det": det, "fallback": sorted(set(_numba_cache._FALLBACK.values())),
                   "temp": str(_numba_cache.temp_cache_dir()),
                   "warnings": [str(w.message) for w in caught]}}))
"""

NO_LOCATOR = """
import numba.core.caching as caching
caching.CacheImpl._locator_classes = []  # numba finds no place for a cache
"""


def _env(**extra) -> dict:
    env = {k: v for k, v in os.environ.items() if k != "NUMBA_CACHE_DIR"}
    env.update(extra)
    return env


def _run(code: str, env: dict, cwd: Path) -> dict:
    proc = subprocess.run([sys.executable, "-c", code], env=env, cwd=cwd, capture_output=True,
                          text=True, timeout=600)
    assert proc.returncode == 0, proc.stdout[-2000:] + proc.stderr[-4000:]
    out = json.loads(proc.stdout.strip().splitlines()[-1])
    out["stderr"] = proc.stderr
    return out


def _kernel(out: dict, name: str) -> dict:
    (k,) = [k for k in out["kernels"] if k["kernel"].rsplit(".", 1)[-1] == name]
    return k


def test_a_fresh_process_loads_the_kernels_another_compiled(tmp_path):
    cache = tmp_path / "numba-cache"
    env = _env(NUMBA_CACHE_DIR=str(cache))
    first = _run(SOLVE, env, tmp_path)
    assert first["status"] == "success"
    solve = _kernel(first, "solve_pose_w")
    assert solve["misses"] >= 1 and solve["hits"] == 0  # compiled into the empty cache
    assert str(cache) in solve["cache_path"]
    assert list(cache.rglob("*.nbi")) and list(cache.rglob("*.nbc"))
    second = _run(SOLVE, env, tmp_path)
    assert second["status"] == "success"
    for k in second["kernels"]:  # everything the solve needed came from the cache
        assert k["misses"] == 0 and k["hits"] >= 1, k
    assert _kernel(second, "solve_pose_w")["hits"] >= 1
    # the compile is announced once, with progress; a cached run says nothing
    assert first["stderr"].count("compiling kernels for this machine (once, about") == 1
    assert "catenary_pin:   compiled " in first["stderr"]
    assert "compil" not in second["stderr"]
    # only what the run used: a full pose compiles none of the chain kernels
    assert not any(".nodes." in k["kernel"] for k in first["kernels"]), first["kernels"]


def test_no_cache_location_falls_back_to_the_temporary_folder(tmp_path):
    out = _run(SMALL.format(patch=NO_LOCATOR), _env(TMPDIR=str(tmp_path)), tmp_path)
    assert out["dev"] == 0.0 and out["det"] == 1.0
    assert out["fallback"] == [out["temp"]]
    assert Path(out["temp"]).is_relative_to(tmp_path)
    assert list(Path(out["temp"]).rglob("*.nbi"))  # the cache went there
    assert not any("no writable cache folder" in w for w in out["warnings"])


def test_no_writable_folder_at_all_compiles_without_a_cache(tmp_path):
    # The module loaded and patched before the package's __init__ imports the kernels.
    patch = NO_LOCATOR + f"""
import importlib.util, sys
spec = importlib.util.spec_from_file_location("catenary_pin._numba_cache",
                                              {str(ROOT / "catenary_pin" / "_numba_cache.py")!r})
registry = importlib.util.module_from_spec(spec)
spec.loader.exec_module(registry)
registry._temp_cache = lambda func, stamp=None: None  # the temporary folder is not writable either
sys.modules["catenary_pin._numba_cache"] = registry
"""
    out = _run(SMALL.format(patch=patch), _env(TMPDIR=str(tmp_path)), tmp_path)
    assert out["dev"] == 0.0 and out["det"] == 1.0  # still compiled, and right
    assert out["fallback"] == ["none"]
    assert any("no writable cache folder" in w for w in out["warnings"])


def test_warm_up_command_reports_every_kernel(tmp_path):
    """``python -m catenary_pin._numba_warm`` (run by scripts/bootstrap.py) goes through every
    kernel; run against the checkout's own cache, which the bootstrap filled."""
    report = tmp_path / "warm.json"
    proc = subprocess.run([sys.executable, "-m", "catenary_pin._numba_warm", "--quiet", "--all",
                           "--force",
                           "--json", str(report)], cwd=ROOT, capture_output=True, text=True,
                          timeout=900)
    assert proc.returncode == 0, proc.stderr[-4000:]
    assert "catenary_pin kernels:" in proc.stdout
    data = json.loads(report.read_text())
    names = {k["kernel"].rsplit(".", 1)[-1] for k in data["kernels"]}
    assert {"solve_pose_w", "check_pose_w", "solve_pose_chunks", "chunk_done", "decode_nodes",
            "confirm_joint_frames", "admissible", "solve_searched_w", "lower_bounds",
            "box_lstsq"} <= names
    entry = [k for k in data["kernels"] if k["hits"] or k["misses"]]
    assert entry and all(k["signatures"] >= 1 for k in entry)


def test_warm_up_with_a_current_cache_only_checks_it(tmp_path):
    """After a full run, the warm-up finds every kernel it went through current in the cache and
    skips the solves; an empty cache (another NUMBA_CACHE_DIR) is not taken for a current one."""
    cmd = [sys.executable, "-m", "catenary_pin._numba_warm", "--quiet"]
    first = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True, timeout=900)
    assert first.returncode == 0, first.stderr[-4000:]
    second = subprocess.run(cmd + ["--json", str(tmp_path / "w.json")], cwd=ROOT,
                            capture_output=True, text=True, timeout=900)
    assert second.returncode == 0, second.stderr[-4000:]
    assert "kernels current in the cache" in second.stdout
    assert json.loads((tmp_path / "w.json").read_text())["current"] is True
    assert "compil" not in second.stderr
    probe = ("from catenary_pin import _numba_warm as w; ok, n = w.current(); "
             "print(ok, n)")
    empty = subprocess.run([sys.executable, "-c", probe], cwd=ROOT, capture_output=True,
                           text=True, timeout=300,
                           env=_env(NUMBA_CACHE_DIR=str(tmp_path / "empty")))
    assert empty.returncode == 0, empty.stderr[-4000:]
    assert empty.stdout.split()[0] == "False"
