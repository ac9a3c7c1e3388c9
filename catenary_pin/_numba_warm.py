"""Fill numba's cache with every kernel of the package: ``python -m catenary_pin._numba_warm``.

Runs the code paths that compile kernels (:func:`warm`) and prints, per kernel, the signatures
loaded from the cache and those compiled in this process, and where the cache is
(:mod:`catenary_pin._numba_cache` says how that place is chosen). ``scripts/bootstrap.py`` runs it
after installing, so that the first solve of a fresh environment loads the kernels instead of
compiling them (seconds instead of tens of seconds); after a wheel install, run it once.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

from catenary_pin import _numba_cache as registry


def warm() -> float:
    """Compile (or load from the cache) every kernel through the package's own code paths: the
    full-pose and position solves of an S-R-S arm (with and without a previous configuration,
    the default and another field), the batch, and the chain solves of the planar arm and the
    cart. Returns the seconds it took."""
    import numpy as np

    import catenary_pin as cp
    from catenary_pin.ik.batch import solve_srs_batch

    t0 = time.perf_counter()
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
    for name in ("planar7", "cart9"):
        robot = cp.load_robot(name)
        solver = cp.IKSolver(robot)
        for _ in range(3):
            solver.solve(robot.ee_pose(robot.random_configuration(rng)).translation)
    return time.perf_counter() - t0


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description="Compile or load catenary_pin's numba kernels.")
    p.add_argument("--json", metavar="FILE", help="write the per-kernel figures as JSON")
    p.add_argument("--quiet", action="store_true", help="print the summary line only")
    a = p.parse_args(argv)
    seconds = warm()
    stats = registry.kernel_stats()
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
        Path(a.json).write_text(json.dumps({"seconds": seconds, "kernels": stats,
                                            "fallback": registry._FALLBACK}, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
