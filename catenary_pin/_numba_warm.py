"""Fill numba's cache with every kernel of the package: ``python -m catenary_pin._numba_warm``.

Runs the code paths that compile kernels (:func:`warm`) and prints, per kernel, the signatures
loaded from the cache and those compiled in this process, and where the cache is
(:mod:`catenary_pin._numba_cache` says how that place is chosen). ``scripts/bootstrap.py`` runs it
after installing, so that the first solve of a fresh environment loads the kernels instead of
compiling them (seconds instead of tens of seconds); after a wheel install, run it once.

By default it compiles what the main job uses (``python -m catenary_pin.track ellipse``: the
full-pose kernels); ``--all`` goes through every kernel (the batch, position targets, the planar
and cart chains, offset arms). Whatever a run needs beyond that compiles on its first use, with
its progress printed. With a warm cache this takes seconds: a manifest (in the package's
temporary folder, per install) lists the kernels that the last run of that scope went through;
when every one of them has a current entry in the cache, the solves are skipped (``--force``
runs them anyway). A compile prints its progress (:mod:`catenary_pin._numba_cache`), so that
no stretch is silent.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import os
import sys
import time
from pathlib import Path

from catenary_pin import _numba_cache as registry


def warm_main() -> float:
    """Compile (or load) what the main job (``python -m catenary_pin.track ellipse``: full poses
    of the PA-10, with a previous configuration after the first) uses. Returns the seconds."""
    t0 = time.perf_counter()
    _eager()
    from catenary_pin.track.ellipse import run_ellipse

    run_ellipse(samples=8)
    return time.perf_counter() - t0


def _eager() -> None:
    """The solvers of this process compile at once (ik.compile_policy's ``eager``): a warm-up
    is for compiling."""
    from catenary_pin.ik.compile_policy import ENV

    os.environ[ENV] = "eager"


def warm() -> float:
    """Compile (or load from the cache) every kernel through the package's own code paths: the
    full-pose and position solves of an S-R-S arm (with and without a previous configuration,
    the default and another field), the batch, and the chain solves of the planar arm and the
    cart. Returns the seconds it took."""
    import numpy as np

    import catenary_pin as cp
    from catenary_pin.ik.batch import solve_srs_batch

    t0 = time.perf_counter()
    _eager()
    warm_main()
    rng = np.random.default_rng(0)
    for name in ("pa10", "iiwa14"):
        robot = cp.load_robot(name)
        solver = cp.IKSolver(robot)
        q = [robot.random_configuration(rng) for _ in range(4)]
        poses = [robot.ee_pose(x) for x in q]
        for M, prev in zip(poses, [None] + q[:-1], strict=True):
            solver.solve(M.translation, M.rotation, q_prev=prev)
            solver.solve(M.translation, None, q_prev=prev)
        solver.solve(poses[0].translation, poses[0].rotation, field=(0.0, 0.3, -1.0))
        # Pinocchio's rotations are column-major; numpy's row-major: the kernels take both.
        solver.solve(poses[0].translation.copy(), np.ascontiguousarray(poses[0].rotation))
        solver.solve(poses[0].translation, None, field=(0.0, 0.3, -1.0))
        P = np.array([M.translation for M in poses])
        R = np.array([M.rotation for M in poses])
        solve_srs_batch(robot, P, R)
        # The threaded batch (its chunk flags): enough rows for two kernel threads.
        solve_srs_batch(robot, np.repeat(P, 1000, axis=0), np.repeat(R, 1000, axis=0), threads=2)
    # An offset 7-DOF arm's q7 scan (decode.offset_kernel), with and without q_prev.
    robot = cp.load_robot("panda")
    solver = cp.IKSolver(robot)
    q = robot.random_configuration(rng)
    M = robot.ee_pose(q)
    solver.solve(M.translation, M.rotation)
    solver.solve(M.translation, M.rotation, q_prev=q)
    solver.solve(M.translation)  # the node chain's compiled decoding
    # 6-DOF arms (decode.six_r_kernel): three parallel axes and a spherical wrist.
    for name in ("ur5", "kinova"):
        robot = cp.load_robot(name)
        M = robot.ee_pose(robot.random_configuration(rng))
        cp.IKSolver(robot).solve(M.translation, M.rotation)
    # A searched arm's compiled scan (decode.searched_pose), with and without q_prev.
    robot = cp.load_robot("tiago_no_hand")
    solver = cp.IKSolver(robot)
    q = robot.random_configuration(rng)
    M = robot.ee_pose(q)
    solver.solve(M.translation, M.rotation)
    solver.solve(M.translation, M.rotation, q_prev=q)
    # Baxter's bounded first stage (decode.potential_bound.lower_bounds), and the compiled
    # step of the limit-bounded repair (ik.box_lstsq) with the types refine_bounded passes.
    robot = cp.load_robot("baxter", ee_frame="left_gripper_base_link")
    M = robot.ee_pose(robot.random_configuration(rng))
    cp.IKSolver(robot).solve(M.translation, M.rotation)
    from catenary_pin.ik.box_lstsq import box_lstsq

    box_lstsq(np.vstack([np.eye(3), np.eye(3)]), np.ones(6), -np.ones(3), np.ones(3))
    for name in ("planar7", "cart9"):
        robot = cp.load_robot(name)
        solver = cp.IKSolver(robot)
        for _ in range(3):
            solver.solve(robot.ee_pose(robot.random_configuration(rng)).translation)
    return time.perf_counter() - t0


def _manifest() -> Path:
    """Where the kernels of the last full run are listed (one file per installed package)."""
    here = str(Path(__file__).resolve().parent)
    key = hashlib.sha1(f"{here}|{sys.version_info[:2]}".encode()).hexdigest()[:16]
    return registry.temp_cache_dir() / f"warm-{key}.json"


def current(scope: str = "main") -> tuple[bool, int]:
    """Whether every kernel of the manifest of a run of ``scope`` (or of ``all``, which covers
    it) has a current cache entry (numba imported, the package's kernel modules registered);
    with the number of kernels checked."""
    import catenary_pin.ik.batch  # noqa: F401 - every kernel module registers its kernels
    from catenary_pin.ik.solver import STRATEGIES, strategy_class

    for kind in STRATEGIES:  # imported when first used: here, all of them
        strategy_class(kind)

    try:
        data = json.loads(_manifest().read_text())
        names = set(data["kernels"])
    except (OSError, ValueError, KeyError, TypeError):
        return False, 0
    if data.get("scope") not in (scope, "all"):
        return False, 0
    by_name = {f"{k.py_func.__module__}.{k.py_func.__qualname__}": k for k in registry.KERNELS}
    if not names or not names <= set(by_name):
        return False, 0
    registry.materialize()
    return all(registry.cached(by_name[n]) for n in names), len(names)


def _write_manifest(stats: list[dict], scope: str) -> None:
    used = sorted(s["kernel"] for s in stats if s["hits"] or s["misses"])
    try:
        path = _manifest()
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = path.with_suffix(f".{os.getpid()}.tmp")
        tmp.write_text(json.dumps({"scope": scope, "kernels": used}))
        os.replace(tmp, path)
    except OSError:  # no writable temporary folder: the next run checks by solving
        pass


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description="Compile or load catenary_pin's numba kernels.")
    p.add_argument("--json", metavar="FILE", help="write the per-kernel figures as JSON")
    p.add_argument("--quiet", action="store_true", help="print the summary line only")
    p.add_argument("--force", action="store_true",
                   help="run the solves even when the cache is current")
    p.add_argument("--all", action="store_true",
                   help="every kernel (the batch, position targets, planar and cart chains, "
                        "offset arms), not only the main job's")
    a = p.parse_args(argv)
    scope = "all" if a.all else "main"
    t0 = time.perf_counter()
    ok, n = (False, 0) if a.force else current(scope)
    if ok:
        print(f"catenary_pin kernels: all {n} kernels current in the cache (checked in "
              f"{time.perf_counter() - t0:.1f} s)", flush=True)
        if a.json:
            Path(a.json).write_text(json.dumps({"seconds": time.perf_counter() - t0,
                                                "current": True, "kernels":
                                                registry.kernel_stats(),
                                                "fallback": registry._FALLBACK}, indent=2))
        return 0
    print("catenary_pin: loading or compiling the numba kernels ...", file=sys.stderr,
          flush=True)
    seconds = warm() if a.all else warm_main()
    stats = registry.kernel_stats()
    _write_manifest(stats, scope)
    hits = sum(s["hits"] for s in stats)
    misses = sum(s["misses"] for s in stats)
    if not a.quiet:
        for s in stats:
            print(f"{s['kernel']:<48} loaded {s['hits']:>2}  compiled {s['misses']:>2}  "
                  f"{s['cache_path']}")
    paths = sorted({s["cache_path"] for s in stats if s["cache_path"]})
    print(f"catenary_pin kernels: {len(stats)} kernels, {hits} signatures loaded from the "
          f"cache, {misses} compiled, in {seconds:.1f} s; cache: {', '.join(paths) or 'none'}")
    if a.json:
        Path(a.json).write_text(json.dumps({"seconds": seconds, "current": False,
                                            "kernels": stats, "fallback": registry._FALLBACK},
                                           indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
