"""What a new user waits for: import time, the main job with a cold and a warm numba cache, and
(optionally) a fresh clone's bootstrap.

    python scripts/first_use.py [--repeats 5] [--json first_use.json] [--checkout] [--clone]

* **import**: ``python -c "import catenary_pin"`` against ``python -c "import pinocchio"``,
  each the median wall time of ``--repeats`` fresh processes, taken in turns (target: at most 2x);
* **main job**: ``python -m catenary_pin.track ellipse --quiet`` from the package installed
  from its wheel (``pip install --no-deps --target``; ``--checkout`` runs the checkout instead),
  run from a folder outside the checkout with ``NUMBA_CACHE_DIR`` an empty folder (cold: the
  default compile policy runs the numpy path and compiles nothing, :mod:`catenary_pin.ik.
  compile_policy`), then with the kernels in the cache (warm) (target: cold at most 4x warm); and
  what compiling costs: the cold run with ``CATENARY_PIN_COMPILE=eager``, which fills the cache
  of the warm run;
* ``--clone``: ``git clone`` of the checkout into a temporary folder, then ``python3
  scripts/bootstrap.py --no-system && .venv/bin/python -m catenary_pin.track ellipse``, timed in
  its phases (pip, the numba warm-up, the main job): the time to a result should be pip's.

* ``--arm NAME[:FRAME][:position]`` (repeatable): the first solve of that arm in a fresh process
  (load it, make an ``IKSolver``, solve one FK target, full pose unless ``position``) with an
  empty numba cache, then with the cache that run filled: the 6-DOF and searched arms compile
  their kernels at their first solve.

Prints a table and, with ``--json``, writes the figures. No threshold is asserted anywhere.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import subprocess
import sys
import sysconfig
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def _timed(cmd: list[str], env: dict | None = None, cwd: Path | None = None) -> tuple[float, str]:
    t0 = time.perf_counter()
    proc = subprocess.run(cmd, env=env, cwd=cwd, capture_output=True, text=True)
    dt = time.perf_counter() - t0
    if proc.returncode != 0:
        raise SystemExit(f"{' '.join(cmd)} failed ({proc.returncode}):\n{proc.stderr[-3000:]}")
    return dt, proc.stdout + proc.stderr


def import_times(python: str, repeats: int, env: dict, cwd: Path) -> dict:
    runs: dict[str, list[float]] = {"pinocchio": [], "catenary_pin": []}
    for _ in range(repeats):
        for name in runs:
            runs[name].append(_timed([python, "-c", f"import {name}"], env, cwd)[0])
    med = {k: statistics.median(v) for k, v in runs.items()}
    return {"runs_s": runs, "median_s": med, "ratio": med["catenary_pin"] / med["pinocchio"]}


def _install_wheel(tmp: Path) -> Path:
    """The wheel built from the checkout, installed into a folder of its own."""
    wheels = tmp / "wheel"
    cmd = [sys.executable, "-m", "pip", "wheel", "--no-deps", "-q", "-w", str(wheels), str(ROOT)]
    if subprocess.run(cmd[:5] + ["--no-build-isolation"] + cmd[5:], capture_output=True
                      ).returncode != 0:
        _timed(cmd)  # this environment's setuptools cannot build it: pip fetches a backend
    (whl,) = wheels.glob("catenary_pin-*.whl")
    site = tmp / "site"
    _timed([sys.executable, "-m", "pip", "install", "--no-deps", "-q", "--target", str(site),
            str(whl)])
    return site


def main_job(checkout: bool, tmp: Path) -> dict:
    """The ellipse with an empty numba cache, then with the cache it filled."""
    env = dict(os.environ)
    deps = sysconfig.get_paths()["purelib"]
    if checkout:
        env["PYTHONPATH"] = os.pathsep.join([str(ROOT), deps])
    else:
        env["PYTHONPATH"] = os.pathsep.join([str(_install_wheel(tmp)), deps])
    env["NUMBA_CACHE_DIR"] = str(tmp / "numba-cache")
    run = tmp / "run"
    run.mkdir()
    cmd = [sys.executable, "-m", "catenary_pin.track", "ellipse", "--quiet"]
    cold, out_cold = _timed(cmd, env, run)
    again, _ = _timed(cmd, env, run)  # the cold run compiled nothing (ik.compile_policy)
    # What compiling costs: the run told to compile at once, into another empty cache ...
    eager_env = dict(env, NUMBA_CACHE_DIR=str(tmp / "numba-cache-eager"),
                     CATENARY_PIN_COMPILE="eager")
    eager, out_eager = _timed(cmd, eager_env, run)
    # ... and the run with the kernels in the cache (as after the bootstrap's warm-up).
    warm, _ = _timed(cmd, dict(env, NUMBA_CACHE_DIR=eager_env["NUMBA_CACHE_DIR"]), run)
    lines = [ln for ln in out_cold.splitlines() if ln.startswith("catenary_pin:")]
    eager_lines = [ln for ln in out_eager.splitlines() if ln.startswith("catenary_pin:")]
    return {"source": "checkout" if checkout else "wheel", "cold_s": cold, "warm_s": warm,
            "ratio": cold / warm, "cold_again_s": again, "compile_lines": len(lines),
            "first_compile_line": lines[0] if lines else None,
            "eager_cold_s": eager, "eager_ratio": eager / warm,
            "eager_first_compile_line": eager_lines[0] if eager_lines else None}


FIRST_SOLVE = """
import sys, numpy as np, catenary_pin as cp
name, frame, mode = sys.argv[1], sys.argv[2] or None, sys.argv[3]
r = cp.load_robot(name, ee_frame=frame) if frame else cp.load_robot(name)
M = r.ee_pose(r.random_configuration(np.random.default_rng(0)))
res = cp.IKSolver(r).solve(M.translation, M.rotation if mode == "pose" else None)
assert res.success, res.message
"""


def first_solve(spec: str, tmp: Path, k: int) -> dict:
    """One arm's first solve (``NAME[:FRAME][:position]``) from the checkout in a fresh process,
    with an empty numba cache (the ``k``-th of ``tmp``), then with the cache that run filled."""
    parts = spec.split(":")
    mode = "position" if parts[-1] == "position" else "pose"
    parts = parts[:-1] if parts[-1] in ("pose", "position") else parts
    name, frame = parts[0], (parts[1] if len(parts) > 1 else "")
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(ROOT),
                                                       sysconfig.get_paths()["purelib"]]),
               NUMBA_CACHE_DIR=str(tmp / f"numba-cache-{k}"))
    cmd = [sys.executable, "-c", FIRST_SOLVE, name, frame, mode]
    cold, _ = _timed(cmd, env, tmp)
    warm, _ = _timed(cmd, env, tmp)
    return {"arm": spec, "mode": mode, "cold_s": cold, "warm_s": warm}


def fresh_clone(tmp: Path) -> dict:
    """A clone's bootstrap and main job, in phases (the bootstrap's own lines mark them)."""
    clone = tmp / "clone"
    _timed(["git", "clone", "-q", str(ROOT), str(clone)])
    t0 = time.perf_counter()
    proc = subprocess.Popen([sys.executable, "scripts/bootstrap.py", "--no-system"], cwd=clone,
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    marks = {}
    for line in proc.stdout:
        if "environment ready" in line:
            marks["pip_s"] = time.perf_counter() - t0
    if proc.wait() != 0:
        raise SystemExit("bootstrap failed")
    total = time.perf_counter() - t0
    pip = marks.get("pip_s", 0.0)
    job, _ = _timed([str(clone / ".venv" / "bin" / "python"), "-m", "catenary_pin.track",
                     "ellipse", "--quiet"], None, clone)
    return {"bootstrap_s": total, "pip_s": pip, "warm_up_s": total - pip, "main_job_s": job,
            "time_to_result_s": total + job}


def table(res: dict) -> str:
    rows = []
    imp = res["import"]
    rows.append(("import pinocchio (median)", f"{imp['median_s']['pinocchio']:.2f} s", ""))
    rows.append(("import catenary_pin (median)", f"{imp['median_s']['catenary_pin']:.2f} s",
                 f"{imp['ratio']:.2f}x pinocchio (target <= 2x)"))
    if "main_job" in res:
        job = res["main_job"]
        rows.append((f"track ellipse, cold cache ({job['source']})", f"{job['cold_s']:.1f} s",
                     f"{job['ratio']:.2f}x warm (target <= 4x)"))
        rows.append((f"track ellipse, warm cache ({job['source']})", f"{job['warm_s']:.1f} s",
                     "kernels loaded from the cache"))
        rows.append((f"track ellipse, cold, compiling ({job['source']})",
                     f"{job['eager_cold_s']:.1f} s",
                     f"{job['eager_ratio']:.2f}x warm (CATENARY_PIN_COMPILE=eager)"))
    for f in res.get("first_solve", ()):
        rows.append((f"first solve of {f['arm']} ({f['mode']}), cold cache", f"{f['cold_s']:.1f} s",
                     f"warm {f['warm_s']:.1f} s"))
    if "clone" in res:
        c = res["clone"]
        rows.append(("fresh clone: bootstrap pip", f"{c['pip_s']:.0f} s", ""))
        rows.append(("fresh clone: numba warm-up", f"{c['warm_up_s']:.0f} s", ""))
        rows.append(("fresh clone: track ellipse", f"{c['main_job_s']:.1f} s",
                     f"time to a result {c['time_to_result_s']:.0f} s"))
    w = max(len(r[0]) for r in rows)
    return "\n".join(f"{a:<{w}}  {b:>8}  {c}" for a, b, c in rows)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--repeats", type=int, default=5, help="fresh processes per import figure")
    p.add_argument("--json", metavar="FILE", help="write the figures as JSON")
    p.add_argument("--checkout", action="store_true",
                   help="run the main job from the checkout instead of a wheel")
    p.add_argument("--no-job", action="store_true", help="skip the cold/warm main job")
    p.add_argument("--clone", action="store_true", help="also time a fresh clone's bootstrap")
    p.add_argument("--arm", action="append", default=[], metavar="NAME[:FRAME][:position]",
                   help="also time this arm's first solve, cold and warm cache (repeatable)")
    a = p.parse_args(argv)
    if a.repeats < 1:
        p.error("--repeats must be at least 1")
    res: dict = {"machine": {"python": sys.version.split()[0], "cpus": os.cpu_count(),
                             "platform": platform.platform()}}
    with tempfile.TemporaryDirectory(prefix="catenary_first_use_") as d:
        tmp = Path(d)
        outside = tmp / "cwd"
        outside.mkdir()
        res["import"] = import_times(sys.executable, a.repeats, dict(os.environ), outside)
        if not a.no_job:
            res["main_job"] = main_job(a.checkout, tmp)
        if a.arm:
            solves = tmp / "first_solve"
            solves.mkdir()
            res["first_solve"] = [first_solve(spec, solves, k)
                                 for k, spec in enumerate(a.arm)]
        if a.clone:
            res["clone"] = fresh_clone(tmp)
    print(table(res))
    if a.json:
        Path(a.json).write_text(json.dumps(res, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
