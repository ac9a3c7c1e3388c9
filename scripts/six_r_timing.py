"""Median time of a full closed-form 6R solve (every solution, FK-verified) next to the FK floor.

The FK floor is one Pinocchio ``framesForwardKinematics`` plus the frame read, from Python, the
unit the issue's speed targets are stated in. Targets are FK of angles uniform in [-pi, pi].

    .venv/bin/python scripts/six_r_timing.py [--poses 200] [--json out.json]
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np
import pinocchio as pin

from catenary_pin.decode.screw import ScrewChain, model_configuration
from catenary_pin.decode.six_r import SixRSolver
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


def measure(name: str, poses: int) -> dict:
    root = example_robot_data_dir()
    rel, tip = ARMS[name]
    model = pin.buildModelFromUrdf(str(root / rel))
    joints, fid = list(range(1, 7)), model.getFrameId(tip)
    chain = ScrewChain.from_model(model, joints, fid)
    solver = SixRSolver(chain)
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
    counts = [len(solver.solve(t)) for t in targets]
    return {"robot": name, "family": solver.kind, "case": solver.case,
            "solve_us": round(solve, 2), "fk_floor_us": round(floor, 3),
            "ratio": round(solve / floor, 1), "mean_solutions": round(float(np.mean(counts)), 2)}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--poses", type=int, default=200)
    ap.add_argument("--json", help="also write the rows to this file")
    args = ap.parse_args()
    rows = [measure(name, args.poses) for name in ARMS]
    print(f"{'robot':8} {'family':16} {'solve us':>9} {'FK floor us':>12} {'ratio':>7} "
          f"{'solutions':>9}")
    for r in rows:
        print(f"{r['robot']:8} {r['family']:16} {r['solve_us']:9.1f} {r['fk_floor_us']:12.2f} "
              f"{r['ratio']:7.1f} {r['mean_solutions']:9.2f}")
    out = {"poses": args.poses, "rows": rows}
    print(json.dumps(out))
    if args.json:
        with open(args.json, "w") as f:
            json.dump(out, f, indent=1)


if __name__ == "__main__":
    main()
