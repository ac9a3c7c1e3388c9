"""Continuity of tracking on held-out paths: circles through joint-limit wraps and near singular
arcs, tracked sample by sample with ``q_prev``.

    python scripts/continuity.py [--paths 20] [--samples 200] [--json out.json]

For each robot, random circles of radius 0.1 m (family ``random``; a fixed attitude, the one of the
circle's start, or position only) are followed in ``samples`` steps. Reported per robot and mode:
failed samples, the largest joint step between consecutive samples that both succeeded, and how
many steps jump (> 0.5 rad) or were rescued by the continuity rule (``extras["continuity"]``).
``pa10_yaw`` is the bundled PA-10 with its base turned by pi about z, so that reaching forward puts
joint 1 next to its +-3.09 rad limits; the ``wrap`` family's circles in front of it cross that
wrap.
"""

from __future__ import annotations

import argparse
import json
import tempfile
from pathlib import Path

import numpy as np

import catenary_pin as cp

ROOT = Path(__file__).resolve().parent.parent


def yawed_pa10() -> cp.Robot:
    text = (ROOT / "robots" / "pa10.urdf").read_text().replace(
        '<origin xyz="0 0 0.315" rpy="0 0 0"/>', '<origin xyz="0 0 0.315" rpy="0 0 3.0"/>', 1)
    path = Path(tempfile.mkdtemp()) / "pa10_yaw.urdf"
    path.write_text(text)
    return cp.load_robot(path)


def circles(robot: cp.Robot, n: int, rng) -> list[tuple[np.ndarray, np.ndarray, np.ndarray]]:
    """Centres from FK of random in-limit configurations (so the start is reachable), random
    planes, the start attitude held."""
    out = []
    for _ in range(n):
        q = robot.random_configuration(rng)
        M = robot.ee_pose(q)
        u = rng.normal(size=3)
        u /= np.linalg.norm(u)
        v = np.cross(u, rng.normal(size=3))
        v /= np.linalg.norm(v)
        out.append((M.translation - 0.1 * u, u, v, M.rotation))
    return out


def wrap_circles(n: int) -> list[tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]]:
    """Horizontal and vertical 0.1 m circles in front of the turned PA-10, tool axis along +x:
    reaching forward puts its joint 1 next to the +-3.09 rad limits (the issue's case)."""
    tool_x = np.array([[0.0, 0.0, 1.0], [0.0, 1.0, 0.0], [-1.0, 0.0, 0.0]])
    out = []
    ex, ey, ez = np.eye(3)
    for k in range(n):
        c = np.array([0.5 + 0.02 * (k % 4), -0.06 + 0.04 * (k % 3), 0.4 + 0.03 * (k % 5)])
        u, v = (ex, ey) if k % 2 == 0 else (ey, ez)
        out.append((c - 0.1 * u, u, v, tool_x))
    return out


def track(robot, path, samples: int, full: bool) -> dict:
    c, u, v, R = path
    solver = cp.IKSolver(robot)
    q_prev, steps, fails, rescued, last_ok = None, [], 0, 0, False
    for i in range(samples + 1):
        t = 2 * np.pi * i / samples
        p = c + 0.1 * (np.cos(t) * u + np.sin(t) * v)
        res = solver.solve(p, R if full else None, q_prev=q_prev)
        if not res.success:  # the tracker holds its last configuration
            fails += 1
            last_ok = False
            continue
        rescued += "continuity" in res.extras
        if q_prev is not None and last_ok:  # steps between consecutive successful samples
            steps.append(float(np.max(np.abs(res.q - q_prev))))
        q_prev, last_ok = res.q, True
    return {"fails": fails, "max_step": max(steps, default=0.0), "steps": steps,
            "rescued": rescued}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--paths", type=int, default=20)
    ap.add_argument("--samples", type=int, default=200)
    ap.add_argument("--seed", type=int, default=3)
    ap.add_argument("--json", default=None)
    ap.add_argument("--family", choices=("all", "random", "wrap"), default="all")
    ap.add_argument("--robots", default="pa10,pa10_yaw,iiwa14",
                    help="comma-separated subset of pa10, pa10_yaw, iiwa14")
    ap.add_argument("--mode", choices=("both", "full", "position"), default="both")
    args = ap.parse_args(argv)
    make = {"pa10": lambda: cp.load_robot("pa10"), "pa10_yaw": yawed_pa10,
            "iiwa14": lambda: cp.load_robot("iiwa14")}
    names = [n.strip() for n in args.robots.split(",") if n.strip()]
    unknown = sorted(set(names) - set(make))
    if unknown:
        ap.error(f"--robots: unknown {', '.join(unknown)}; choose from {', '.join(make)}")
    robots = {n: make[n]() for n in names}
    modes = {"both": (True, False), "full": (True,), "position": (False,)}[args.mode]
    table = []
    families = [(name, robot, "random") for name, robot in robots.items()
                if args.family in ("all", "random")]
    if args.family in ("all", "wrap") and "pa10_yaw" in robots:
        families.append(("pa10_yaw", robots["pa10_yaw"], "wrap"))
    for name, robot, family in families:
        rng = np.random.default_rng(args.seed)
        paths = circles(robot, args.paths, rng) if family == "random" else wrap_circles(
            args.paths)
        for full in modes:
            runs = [track(robot, p, args.samples, full) for p in paths]
            steps = [s for r in runs for s in r["steps"]]
            row = {"robot": name, "family": family,
                   "mode": "full pose" if full else "position",
                   "paths": len(runs), "samples": len(runs) * (args.samples + 1),
                   "failed": sum(r["fails"] for r in runs),
                   "max_step": max(steps, default=0.0),
                   "p99_step": float(np.percentile(steps, 99)) if steps else 0.0,
                   "jumps_over_0.5": sum(s > 0.5 for s in steps),
                   "rescued": sum(r["rescued"] for r in runs)}
            table.append(row)
            print(f"{name:9s} {family:6s} {row['mode']:9s} paths {row['paths']:3d}"
                  f" samples {row['samples']:6d}"
                  f" failed {row['failed']:5d} max step {row['max_step']:.3f} rad"
                  f" p99 {row['p99_step']:.3f} jumps>0.5 {row['jumps_over_0.5']:4d}"
                  f" rescued {row['rescued']:4d}", flush=True)
    if args.json:
        Path(args.json).write_text(json.dumps(table, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
