"""Which admissibility stage settles each reachable target of an unbalanced planar chain.

    python scripts/admissibility.py [--targets 552] [--seed 3]

The 7-link chain (1, 1, 1, 6, 1, 1, 1) of issue 13 breaks Proposition 4's assumption (every link
shorter than the sum of any two others). Targets are FK points of random in-limit configurations,
so every one is reachable. Prints, per outcome, how many targets the common field settles
(beta = 0), Proposition 4's forces, Remark 2's pair, and the held-node fallback.
"""

from __future__ import annotations

import argparse
import json
import tempfile
from collections import Counter
from pathlib import Path

import numpy as np

import catenary_pin as cp
from catenary_pin.robots.dh import load_table, urdf_from_table

LENGTHS = (1.0, 1.0, 1.0, 6.0, 1.0, 1.0, 1.0)


def chain(lengths=LENGTHS) -> cp.Robot:
    folder = Path(tempfile.mkdtemp())
    table = {"name": "longlink7", "radius": 0.05, "tip": "tool", "joints": [
        {"name": f"joint{i + 1}", "type": "revolute", "a": a, "alpha_deg": 0, "d": 0.0,
         "lower_deg": -180, "upper_deg": 180} for i, a in enumerate(lengths)]}
    (folder / "longlink7.dh.json").write_text(json.dumps(table))
    (folder / "longlink7.urdf").write_text(urdf_from_table(load_table(folder /
                                                                       "longlink7.dh.json")))
    return cp.load_robot(str(folder / "longlink7.urdf"))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--targets", type=int, default=552)
    ap.add_argument("--seed", type=int, default=3)
    args = ap.parse_args(argv)
    robot = chain()
    solver = cp.IKSolver(robot)
    rng = np.random.default_rng(args.seed)
    plane = robot.structure.plane
    outcome: Counter = Counter()
    for _ in range(args.targets):
        p = plane.to_plane(robot.ee_pose(robot.random_configuration(rng)).translation)
        res = solver.solve(p)
        stage = res.extras.get("admissibility", {}).get("stage", "?") if res.success else "-"
        outcome[(res.status, stage)] += 1
    for (status, stage), n in sorted(outcome.items()):
        print(f"{status:13s} {stage:13s} {n:5d}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
