"""Full-pose success of near-S-R-S URDFs at their boundaries (issue 13, item 4).

    python scripts/near_srs.py [--targets 200] [--json out.json]

For the third-party URDFs of ../shared/real-robots whose axes only nearly meet (the ROS-Industrial
LBR iiwa 14 R820 and the OpenHRP3 PA-10, loaded with ``tolerance=5e-3``), full-pose targets are
FK poses of random in-limit configurations in three families: anywhere (``random``), joint 4 at
one of its limits (``q4_at_limit``) and the elbow stretched (``stretched``, q4 = 0). Prints the
success rate and the statuses of the misses per robot and family.
"""

from __future__ import annotations

import argparse
import json
import os
from collections import Counter
from pathlib import Path

import numpy as np

import catenary_pin as cp

# Timings of the compiled paths from the first solve (catenary_pin.ik.compile_policy: the
# default policy runs the numpy twin until it has paid for loading the kernels).
os.environ.setdefault("CATENARY_PIN_COMPILE", "eager")

REAL = Path(__file__).resolve().parent.parent.parent / "shared" / "real-robots"
ROBOTS = ("lbr_iiwa_14_r820_rosi.urdf", "pa10_openhrp3.urdf")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--targets", type=int, default=200)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--json", default=None)
    args = ap.parse_args(argv)
    if not REAL.is_dir():
        print(f"skipped: the third-party robots folder {REAL} is absent")
        return 0
    rows = []
    for name in ROBOTS:
        robot = cp.load_robot(REAL / name, tolerance=5e-3)
        solver = cp.IKSolver(robot)
        lo, hi = robot.chain_limits()
        for family in ("random", "q4_at_limit", "stretched"):
            rng = np.random.default_rng(args.seed)
            statuses: Counter = Counter()
            for _ in range(args.targets):
                a = lo + (hi - lo) * rng.uniform(size=7)
                if family == "q4_at_limit":
                    a[3] = hi[3] if rng.uniform() < 0.5 else lo[3]
                elif family == "stretched":
                    a[3] = 0.0
                M = robot.ee_pose(robot.configuration(a))
                statuses[solver.solve(M.translation, M.rotation).status] += 1
            rate = statuses["success"] / args.targets
            rows.append({"robot": name, "family": family, "targets": args.targets,
                         "success": rate, "statuses": dict(statuses)})
            print(f"{name:28s} {family:12s} {100 * rate:6.1f} %  {dict(statuses)}", flush=True)
    if args.json:
        Path(args.json).write_text(json.dumps(rows, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
