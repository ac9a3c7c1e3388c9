"""Median time of a full closed-form 6R solve (every solution, FK-verified) next to the FK floor.

The FK floor is one Pinocchio ``framesForwardKinematics`` plus the frame read, from Python, the
unit the issue's speed targets are stated in. Targets are FK of angles uniform in [-pi, pi].
Columns: SixRSolver (numpy), the compiled SixRKernel (``solve_into``), and ``IKSolver.solve`` of
the robot as loaded by name (in-limit FK targets: the solve, the limits, the field's choice and
the Pinocchio FK check), full pose (median) and position only (median and p95 over
``--positions`` targets). ``--compile`` also times the kernel's cold compile in a fresh process
with an empty numba cache (wall and CPU seconds).

    .venv/bin/python scripts/six_r_timing.py [--poses 200] [--positions 40] [--compile]
        [--json out.json]
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time

import numpy as np
import pinocchio as pin

import catenary_pin as cp
from catenary_pin.decode.screw import ScrewChain, model_configuration
from catenary_pin.decode.six_r import SixRSolver
from catenary_pin.decode.six_r_kernel import SixRKernel
from catenary_pin.robots.model import example_robot_data_dir

ARMS = {
    "ur3": ("ur_description/urdf/ur3_robot.urdf", "tool0"),
    "ur5": ("ur_description/urdf/ur5_robot.urdf", "tool0"),
    "ur10": ("ur_description/urdf/ur10_robot.urdf", "tool0"),
    "kinova": ("kinova_description/robots/kinova.urdf", "j2s6s200_end_effector"),
    "z1": ("z1_description/urdf/z1.urdf", "link06"),
}


def _median_us(fn, args, repeat: int = 5) -> float:
    """Median over ``args`` of the best of ``repeat`` timed calls, in microseconds."""
    times = []
    for a in args:
        best = np.inf
        for _ in range(repeat):
            t0 = time.perf_counter()
            fn(a)
            best = min(best, time.perf_counter() - t0)
        times.append(best)
    return float(np.median(times) * 1e6)


def measure(name: str, poses: int, positions: int) -> dict:
    root = example_robot_data_dir()
    rel, tip = ARMS[name]
    model = pin.buildModelFromUrdf(str(root / rel))
    joints, fid = list(range(1, 7)), model.getFrameId(tip)
    chain = ScrewChain.from_model(model, joints, fid)
    solver = SixRSolver(chain)
    kernel = SixRKernel(solver)
    data = model.createData()
    rng = np.random.default_rng(0)
    angles = rng.uniform(-np.pi, np.pi, size=(poses, 6))
    targets = chain.fk_many(angles)
    qs = [model_configuration(model, joints, a) for a in angles]

    def fk(q):
        pin.framesForwardKinematics(model, data, q)
        return data.oMf[fid]

    floor = _median_us(fk, qs)
    solve = _median_us(solver.solve, targets)
    pr = [(t[:3, 3].copy(), t[:3, :3].copy()) for t in targets]
    compiled = _median_us(lambda a: kernel.solve_into(*a), pr)
    counts = [len(solver.solve(t)) for t in targets]
    robot = cp.load_robot(name)
    ik = cp.IKSolver(robot)
    poses_in = [robot.ee_pose(robot.random_configuration(rng)) for _ in range(poses)]
    full = [(M.translation.copy(), M.rotation.copy()) for M in poses_in]
    ok = sum(ik.solve(*a).success for a in full)
    ik_full = _median_us(lambda a: ik.solve(*a), full, repeat=3)
    pos_t, pos_ok = [], 0
    for M in poses_in[:positions]:
        t0 = time.perf_counter()
        pos_ok += ik.solve(M.translation.copy()).success
        pos_t.append((time.perf_counter() - t0) * 1e6)
    return {"robot": name, "family": solver.kind, "case": solver.case,
            "solve_us": round(solve, 2), "kernel_us": round(compiled, 2),
            "ik_full_us": round(ik_full, 2), "ik_full_success": f"{ok}/{poses}",
            "ik_position_median_us": round(float(np.median(pos_t)), 1),
            "ik_position_p95_us": round(float(np.percentile(pos_t, 95)), 1),
            "ik_position_success": f"{pos_ok}/{positions}", "fk_floor_us": round(floor, 3),
            "ratio": round(solve / floor, 1), "kernel_ratio": round(compiled / floor, 2),
            "ik_full_ratio": round(ik_full / floor, 1),
            "mean_solutions": round(float(np.mean(counts)), 2)}


COLD = """import time, numpy as np
t0, c0 = time.perf_counter(), time.process_time()
from catenary_pin.decode.screw import ScrewChain
from catenary_pin.decode.six_r_kernel import SixRKernel
import catenary_pin as cp
for name in ("ur5", "kinova"):
    k = SixRKernel(ScrewChain.from_robot(cp.load_robot(name)))
    T = k.solver.chain.fk(np.ones(6))
    k.solve(T[:3, 3], T[:3, :3])
print(time.perf_counter() - t0, time.process_time() - c0)
"""


def cold_compile() -> dict:
    """The kernel's first solves (both families) in a fresh process, empty numba cache, then
    again from the cache just filled: (wall, CPU) seconds each."""
    with tempfile.TemporaryDirectory() as cache:
        env = dict(os.environ, NUMBA_CACHE_DIR=cache, CATENARY_PIN_COMPILE_MESSAGES="0")
        out = [subprocess.run([sys.executable, "-c", COLD], env=env, capture_output=True,
                              text=True, check=True).stdout.split() for _ in range(2)]
    return {"cold_wall_s": float(out[0][0]), "cold_cpu_s": float(out[0][1]),
            "cached_wall_s": float(out[1][0]), "cached_cpu_s": float(out[1][1])}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--poses", type=int, default=200)
    ap.add_argument("--positions", type=int, default=40)
    ap.add_argument("--compile", action="store_true", help="also time the cold compile")
    ap.add_argument("--json", help="also write the rows to this file")
    args = ap.parse_args()
    rows = [measure(name, args.poses, args.positions) for name in ARMS]
    print(f"{'robot':8} {'family':16} {'numpy us':>9} {'kernel us':>9} {'IK full us':>10} "
          f"{'FK floor us':>11} {'x numpy':>7} {'x kernel':>8} {'x IK':>6} {'pos med ms':>10} "
          f"{'pos p95 ms':>10} {'solutions':>9}")
    for r in rows:
        print(f"{r['robot']:8} {r['family']:16} {r['solve_us']:9.1f} {r['kernel_us']:9.2f} "
              f"{r['ik_full_us']:10.1f} {r['fk_floor_us']:11.2f} {r['ratio']:7.1f} "
              f"{r['kernel_ratio']:8.2f} {r['ik_full_ratio']:6.1f} "
              f"{r['ik_position_median_us'] / 1e3:10.2f} {r['ik_position_p95_us'] / 1e3:10.2f} "
              f"{r['mean_solutions']:9.2f}")
    out = {"poses": args.poses, "positions": args.positions, "rows": rows}
    if args.compile:
        out["compile"] = cold_compile()
        print("kernel compile (fresh cache, ur5 and kinova):", out["compile"])
    print(json.dumps(out))
    if args.json:
        with open(args.json, "w") as f:
            json.dump(out, f, indent=1)


if __name__ == "__main__":
    main()
