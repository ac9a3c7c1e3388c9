"""Which example-robot-data robots load, as what, and how many FK targets each solves (issue 23).

    python scripts/robot_survey.py [--names NAME ...] [--targets 20] [--json out.json]

Every URDF that example-robot-data ships is loaded by name, as a new user would: with its
default tip, or, for a robot with several arms of the same length (Baxter, Tiago dual, the
humanoids), once per arm with the tip frame its refusal names. Each arm prints its joint count,
the structure found (or the refusal's type and first words) and, for those that load, the
successes on ``--targets`` random in-limit FK targets, full pose and position only, each judged
by Pinocchio FK on the requested frame (1e-6 m, 1e-6 rad) and inside the limits. The summary
counts the serial 6-, 7- and 8-DOF arms (the issue's target) that load and are solved.
"""

from __future__ import annotations

import argparse
import json
import sys

import numpy as np
import pinocchio as pin

import catenary_pin as cp
from catenary_pin.robots.model import arm_tips, example_robot_data_dir, resolve_urdf

POS_TOL, ROT_TOL = 1e-6, 1e-6


def arms(name: str) -> list[tuple[str | None, int]]:
    """(frame or None for the default tip, joints) of each arm of robot ``name``."""
    _, path = resolve_urdf(name)
    model = pin.buildModelFromUrdf(str(path))
    try:
        dof, ends, tips = arm_tips(model)
    except cp.CatenaryError:
        return [(None, 0)]
    if len(ends) == 1:
        return [(None, dof)]
    return [(model.frames[f].name if f is not None else None, dof) for f in tips]


def solved(robot, n: int, seed: int, full: bool) -> int:
    """Successes on ``n`` random in-limit FK targets, each checked here by Pinocchio FK."""
    s = cp.IKSolver(robot)
    rng = np.random.default_rng(seed)
    lo, hi = robot.chain_limits()
    ok = 0
    for _ in range(n):
        M = robot.ee_pose(robot.random_configuration(rng))
        res = s.solve(M.translation, M.rotation if full else None)
        if not res.success:
            continue
        F = robot.ee_pose(res.q)
        a = robot.chain_angles(res.q)
        good = (np.linalg.norm(F.translation - M.translation) <= POS_TOL
                and np.all(a >= lo - 1e-9) and np.all(a <= hi + 1e-9))
        if full:
            good = good and np.linalg.norm(pin.log3(M.rotation.T @ F.rotation)) <= ROT_TOL
        if not good:
            raise AssertionError(f"{robot.name}: a false success")  # never: say so loudly
        ok += 1
    return ok


def survey(names, n: int, seed: int) -> list[dict]:
    rows = []
    for name in names:
        for frame, dof in arms(name):
            row = {"robot": name, "frame": frame, "joints": dof}
            try:
                r = cp.load_robot(name, ee_frame=frame)
            except cp.CatenaryError as e:
                row.update(status="refused", reason=f"{type(e).__name__}: {e}")
            else:
                row.update(status="loaded", kind=r.kind, approximate=bool(r.approximate),
                           frame=r.ee_frame, joints=len(r.chain_names))
                if n:
                    row["pose"] = solved(r, n, seed, True)
                    row["position"] = solved(r, n, seed + 1, False)
            rows.append(row)
            print(_line(row, n), flush=True)
    return rows


def _line(row: dict, n: int) -> str:
    head = f"{row['robot']:28s} {str(row['frame'] or '(default)'):34s} {row['joints']:2d}"
    if row["status"] == "refused":
        return f"{head}  refused  {row['reason'][:90]}"
    solved_ = f"  pose {row['pose']}/{n}, position {row['position']}/{n}" if n else ""
    return f"{head}  {row['kind']}{' (approximate)' if row['approximate'] else ''}{solved_}"


def summary(rows: list[dict], n: int) -> dict:
    target = [r for r in rows if 6 <= r["joints"] <= 8]
    loaded = [r for r in target if r["status"] == "loaded"]
    out = {"arms_6_to_8_dof": len(target), "loaded": len(loaded),
           "refused": sorted({r["robot"] for r in target if r["status"] == "refused"})}
    if n:
        out["all_targets_solved"] = sum(r["pose"] == n and r["position"] == n for r in loaded)
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--names", nargs="*", default=None,
                    help="robots to load (default: every URDF example-robot-data ships)")
    ap.add_argument("--targets", type=int, default=20,
                    help="FK targets per arm and mode (0: load only)")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--json", default=None)
    a = ap.parse_args(argv)
    erd = example_robot_data_dir()
    if erd is None:
        print("skipped: example-robot-data's robots are not installed")
        return 0
    names = a.names or sorted({p.stem for p in erd.glob("*/*/*.urdf")})
    rows = survey(names, a.targets, a.seed)
    s = summary(rows, a.targets)
    print(f"\nserial 6-8 DOF arms: {s['loaded']} of {s['arms_6_to_8_dof']} load"
          + (f", {s['all_targets_solved']} solve all {a.targets} + {a.targets} targets"
             if a.targets else "") + f"; refused: {', '.join(s['refused']) or 'none'}")
    if a.json:
        with open(a.json, "w") as f:
            json.dump({"rows": rows, "summary": s, "targets": a.targets, "seed": a.seed}, f,
                      indent=1)
    return 0


if __name__ == "__main__":
    sys.exit(main())
