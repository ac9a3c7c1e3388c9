#!/usr/bin/env python
"""Collision-free IK among obstacles: catenary_pin against Drake, on the same scenes and targets.

Usage::

    python scripts/benchmark_obstacles.py                       # 60 targets per scene and mode
    python scripts/benchmark_obstacles.py --short --json o.json # CI: 8 per scene and mode
    pip install drake   # or pip install -e '.[drake]': the peer (a large wheel, kept apart)

Robot: the bundled iiwa14. Collision model, the same for every peer: capsules of radius
``--radius`` (0.06 m) around the base column (base to shoulder), the upper arm, the forearm and
the hand (wrist to flange): for Drake the URDF's collision cylinders, which span exactly those
segments, turned into capsules of that radius, every robot-robot pair filtered out.

Scenes: ``beam`` (a beam, a ball and a wall), ``pillars`` (two posts, a ball overhead, a convex
mesh), ``canopy`` (a plate overhead, a turned box, a wall, a ball) and ``shelf`` (the scene of
``python -m catenary_pin.track shelf``). Targets: the Pinocchio FK poses (full pose) or positions
of configurations drawn uniformly inside the joint limits (seeded by ``--seed``) whose capsules
clear the scene by 1 mm: a collision-free answer exists for every target. Two sets per scene
and mode: ``hard``, the targets whose obstacle-free catenary answer collides (the obstacles
matter), and ``all``.

Peers:

* ``catenary``: ``IKSolver(robot, obstacles=..., link_radius=r)`` (built and warmed up before
  timing; no initial guess: the method needs none).
* ``drake-home``: Drake's ``InverseKinematics`` (``with_joint_limits=True``) with a position
  constraint (equal bounds), an orientation constraint (``theta_bound = 0``) for a full pose and
  ``AddMinimumDistanceLowerBoundConstraint(1e-3)``, solved by SNOPT (major feasibility and
  optimality tolerances 1e-9) from the home configuration (all joints 0).
* ``drake-restarts``: the same, and while SNOPT reports failure, again from up to 4 random
  in-limit seeds (a seeded generator): what users do. Its time includes every attempt.

``--urdf`` runs the URDF-geometry study instead: for iiwa14 and pa10 (full poses, the scenes
above) and planar7 (position targets, boxes in its plane), targets whose free answer's URDF
collision geometry collides (or comes within the margin) while a random configuration reaching
them is clear by the margin; each collision model is judged by an independent Pinocchio
``GeometryModel`` + coal check of the URDF's original collision shapes: the share of reported
successes that collide, the smallest clearance of the successes, success and time. Models: the
bare segments (the former default), capsules of 0.03 and 0.05 (x10 for planar7), and
``geometry="urdf"`` with margin 0 and ``--margin`` (0.01; x10 for planar7). ``panda`` (in
``--robots``, the default list included): example-robot-data's Panda with its collision meshes
among generated held-out scenes, hard full poses and positions, catenary_pin beside Drake on the
same meshes with self-collision (``scripts/obstacles_panda.py``, ``scripts/drake_meshes.py``).

Every answer is judged by the same function: Pinocchio FK within 1e-6 m (and 1e-6 rad for a full
pose), every joint inside the limits, and an independent coal check of the capsule chain (fresh
coal capsules around the FK nodes): ``success`` needs a clearance above 0; ``collisions`` counts
the answers the peer reported as solved that collide. Times (``time.perf_counter``) are per
query, the Drake ones including building the program; median and 95th percentile over all the
queries of a case.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import platform
import re
import sys
import tempfile
import time
from pathlib import Path

import coal
import numpy as np
import pinocchio as pin

# Timings of the compiled paths from the first solve (catenary_pin.ik.compile_policy: the
# default policy runs the numpy twin until it has paid for loading the kernels).
os.environ.setdefault("CATENARY_PIN_COMPILE", "eager")

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "scripts"))

import catenary_pin as cp  # noqa: E402
from catenary_pin.obstacles import box_2d  # noqa: E402
from catenary_pin.obstacles.scene import rpy_matrix  # noqa: E402
from catenary_pin.track import shelf as shelf_scenario  # noqa: E402

TOL_POS, TOL_ROT = 1e-6, 1e-6
DRAKE_SNOPT_TOL = 1e-9
DRAKE_BOUND = 1e-3  # the minimum distance Drake is asked for (m)
RESTARTS = 4
BASE = np.zeros(3)  # the bundled iiwa14's base


def scenes() -> dict[str, list]:
    return {
        "beam": [cp.Box([0.45, 0.0, 0.75], [0.08, 0.5, 0.05]), cp.Sphere([0.2, 0.35, 0.75], 0.12),
                 cp.Box([0.0, -0.4, 0.6], [0.3, 0.05, 0.3])],
        "pillars": [cp.Capsule([0.35, 0.25, 0.6], 0.05, 0.6),
                    cp.Capsule([0.35, -0.25, 0.6], 0.05, 0.6), cp.Sphere([0.1, 0.0, 1.05], 0.12),
                    cp.ConvexMesh(np.array([[-0.35, 0.2, 0.35], [-0.2, 0.45, 0.35],
                                            [-0.45, 0.45, 0.35], [-0.33, 0.37, 0.7]]))],
        "canopy": [cp.Box([0.4, 0.0, 1.0], [0.3, 0.4, 0.02]),
                   cp.Box([0.5, -0.45, 0.3], [0.15, 0.1, 0.3], rpy_matrix(0, 0, 0.5)),
                   cp.Box([-0.3, 0.0, 0.45], [0.05, 0.5, 0.45]), cp.Sphere([0.3, 0.4, 0.5], 0.1)],
        "shelf": shelf_scenario.scene().obstacles,
    }


# --- the independent judge -----------------------------------------------------------------------
def clearance(points, radius, obstacles) -> float:
    """Smallest signed coal distance of fresh capsules around ``points`` to ``obstacles``."""
    req = coal.DistanceRequest()
    req.enable_signed_distance = True
    best = math.inf
    for a, b in zip(points[:-1], points[1:], strict=True):
        v = b - a
        L = float(np.linalg.norm(v))
        z = v / L
        x = np.cross(z, [1.0, 0, 0] if abs(z[0]) < 0.9 else [0, 1.0, 0])
        x /= np.linalg.norm(x)
        T = coal.Transform3s(np.column_stack([x, np.cross(z, x), z]), 0.5 * (a + b))
        cap = coal.Capsule(radius, L)
        for o in obstacles:
            best = min(best, coal.distance(cap, T, o.geometry, o.transform, req,
                                           coal.DistanceResult()))
    return best


def judge(robot, q, p, R, radius, obstacles) -> tuple[bool, bool]:
    """(reaches the target inside the limits, and is collision-free)."""
    M = robot.ee_pose(q)
    ok = np.linalg.norm(M.translation - p) <= TOL_POS
    if R is not None:
        ok = ok and np.linalg.norm(pin.log3(R.T @ M.rotation)) <= TOL_ROT
    lo, hi = robot.chain_limits()
    a = robot.chain_angles(q)
    ok = ok and bool(np.all(a >= lo - 1e-9) and np.all(a <= hi + 1e-9))
    clear = clearance(np.vstack([BASE, robot.nodes(q)]), radius, obstacles) > 0
    return bool(ok), bool(clear)


def targets(robot, obstacles, radius, n_hard, n_all, pose, seed, max_draws=40000):
    """``hard`` (the free catenary answer collides) and ``all`` targets, each with a witness."""
    free = cp.IKSolver(robot)
    rng = np.random.default_rng(seed)
    hard, every = [], []
    for _ in range(max_draws):
        if len(hard) >= n_hard and len(every) >= n_all:
            break
        q = robot.random_configuration(rng)
        if clearance(np.vstack([BASE, robot.nodes(q)]), radius, obstacles) <= 1e-3:
            continue
        M = robot.ee_pose(q)
        t = (M.translation.copy(), M.rotation.copy() if pose else None)
        if len(every) < n_all:
            every.append(t)
        if len(hard) < n_hard:
            f = free.solve(*t)
            if f.success and clearance(np.vstack([BASE, f.nodes]), radius, obstacles) <= 0:
                hard.append(t)
    return {"hard": hard, "all": every}


# --- Drake ---------------------------------------------------------------------------------
class DrakeUnavailable(Exception):
    pass


class DrakeScene:
    """The iiwa14 with capsule collision geometry and the scene's obstacles in Drake."""

    def __init__(self, robot, obstacles, radius):
        try:
            from pydrake.geometry import CollisionFilterDeclaration
            from pydrake.multibody.parsing import Parser
            from pydrake.multibody.plant import AddMultibodyPlantSceneGraph
            from pydrake.solvers import SnoptSolver, SolverOptions
            from pydrake.systems.framework import DiagramBuilder
        except ImportError as e:
            raise DrakeUnavailable(f"drake is not installed ({e}); install it with "
                                   "`pip install drake` (or pip install -e '.[drake]')") from None
        self.snopt = SnoptSolver()
        if not (self.snopt.available() and self.snopt.enabled()):
            raise DrakeUnavailable("this drake build has no SNOPT")
        self._tmp = tempfile.TemporaryDirectory()
        text = Path(robot.urdf).read_text()
        # the URDF's collision cylinders span base-shoulder, shoulder-elbow, elbow-wrist and
        # wrist-flange: as capsules of the benchmark's radius they are the catenary model
        text = re.sub(r"(<collision>.*?)<cylinder radius=\"[^\"]*\" length=\"([^\"]*)\"/>",
                      lambda m: f'{m.group(1)}<capsule radius="{radius}" length="{m.group(2)}"/>',
                      text, flags=re.S)
        urdf = Path(self._tmp.name) / "iiwa14_capsules.urdf"
        urdf.write_text(text)
        builder = DiagramBuilder()
        plant, sg = AddMultibodyPlantSceneGraph(builder, 0.0)
        model = Parser(plant).AddModels(str(urdf))[0]
        plant.WeldFrames(plant.world_frame(), plant.GetBodyByName("base_link").body_frame())
        from drake_meshes import add_obstacles  # scripts/ is on sys.path

        add_obstacles(plant, obstacles, Path(self._tmp.name))
        plant.Finalize()
        bodies = [plant.get_body(i) for i in plant.GetBodyIndices(model)]
        robot_geoms = plant.CollectRegisteredGeometries(bodies)
        sg.collision_filter_manager().Apply(CollisionFilterDeclaration().ExcludeWithin(
            robot_geoms))
        self.diagram = builder.Build()
        self.context = self.diagram.CreateDefaultContext()
        self.plant = plant
        self.plant_context = plant.GetMyMutableContextFromRoot(self.context)
        self.ee = plant.GetFrameByName(robot.ee_frame)
        self.index = np.empty(plant.num_positions(), dtype=int)
        for jid in range(1, robot.model.njoints):
            joint = plant.GetJointByName(robot.model.names[jid])
            self.index[joint.position_start()] = robot.model.joints[jid].idx_q
        self.opts = SolverOptions()
        for name in ("Major feasibility tolerance", "Major optimality tolerance"):
            self.opts.SetOption(self.snopt.solver_id(), name, DRAKE_SNOPT_TOL)
        self.robot = robot
        self._check_fk()

    def _check_fk(self):
        rng = np.random.default_rng(0)
        for _ in range(3):
            q = self.robot.random_configuration(rng)
            self.plant.SetPositions(self.plant_context, q[self.index])
            X = self.plant.CalcRelativeTransform(self.plant_context, self.plant.world_frame(),
                                                 self.ee).GetAsMatrix4()
            if not np.allclose(X, self.robot.ee_pose(q).homogeneous, atol=1e-9):
                raise DrakeUnavailable("drake's FK differs from Pinocchio's")

    def solve(self, p, R, seed) -> tuple[np.ndarray, bool]:
        from pydrake.math import RotationMatrix
        from pydrake.multibody.inverse_kinematics import InverseKinematics

        ik = InverseKinematics(self.plant, self.plant_context, with_joint_limits=True)
        world = self.plant.world_frame()
        ik.AddPositionConstraint(self.ee, np.zeros(3), world, p, p)
        if R is not None:
            ik.AddOrientationConstraint(world, RotationMatrix(R), self.ee, RotationMatrix(), 0.0)
        ik.AddMinimumDistanceLowerBoundConstraint(DRAKE_BOUND, 0.05)
        res = self.snopt.Solve(ik.prog(), np.asarray(seed, dtype=float)[self.index], self.opts)
        x = res.GetSolution(ik.q())
        q = np.zeros(self.robot.nq)
        q[self.index] = x
        return q, bool(res.is_success())


# --- running -------------------------------------------------------------------------------
def run_case(robot, obstacles, radius, tset, pose, peer, drake, rng) -> dict:
    times, ok, collide, reported = [], 0, 0, 0
    solver = None
    if peer == "catenary":
        solver = cp.IKSolver(robot, obstacles=obstacles, link_radius=radius)
        for p, R in tset[:2]:
            solver.solve(p, R)  # warm-up: numba kernels, problem shapes
    lo, hi = robot.chain_limits()
    for p, R in tset:
        t0 = time.perf_counter()
        if peer == "catenary":
            res = solver.solve(p, R)
            q, claimed = res.q, res.success
        else:
            q, claimed = drake.solve(p, R, np.zeros(robot.nq))
            tries = 0
            while peer == "drake-restarts" and not claimed and tries < RESTARTS:
                q, claimed = drake.solve(p, R, robot.configuration(rng.uniform(lo, hi)))
                tries += 1
        times.append(time.perf_counter() - t0)
        reaches, clear = judge(robot, q, p, R, radius, obstacles)
        reported += claimed
        ok += claimed and reaches and clear
        collide += claimed and reaches and not clear
    t = np.array(times) if times else np.array([np.nan])
    return {"peer": peer, "targets": len(tset), "success": ok, "reported": reported,
            "collisions": collide, "success_rate": ok / max(1, len(tset)),
            "median_ms": 1e3 * float(np.median(t)), "p95_ms": 1e3 * float(np.percentile(t, 95))}


# --- the URDF-geometry study ---------------------------------------------------------------------
class UrdfJudge:
    """The URDF's original collision shapes (no hulls, fresh coal objects) against obstacles."""

    def __init__(self, robot, obstacles):
        self.model = pin.buildModelFromUrdf(str(robot.urdf))
        self.data = self.model.createData()
        self.geom = pin.buildGeomFromUrdf(self.model, str(robot.urdf),
                                          pin.GeometryType.COLLISION)
        self.gdata = pin.GeometryData(self.geom)
        self.obstacles = obstacles
        self.req = coal.DistanceRequest()
        self.req.enable_signed_distance = True

    def distance(self, q) -> float:
        pin.updateGeometryPlacements(self.model, self.data, self.geom, self.gdata,
                                     np.asarray(q, dtype=float)[: self.model.nq])
        best = math.inf
        for g, go in enumerate(self.geom.geometryObjects):
            M = self.gdata.oMg[g]
            T = coal.Transform3s(M.rotation, M.translation)
            for o in self.obstacles:
                best = min(best, coal.distance(go.geometry, T, o.geometry, o.transform, self.req,
                                               coal.DistanceResult()))
        return best


def planar_scenes() -> dict[str, list]:
    return {"boxes": [box_2d([25.0, 25.0], [4.0, 4.0]), box_2d([-20.0, 30.0], [5.0, 3.0])],
            "posts": [box_2d([15.0, -20.0], [3.0, 3.0]), box_2d([30.0, 10.0], [2.0, 6.0]),
                      box_2d([-25.0, -15.0], [4.0, 4.0])]}


def urdf_targets(robot, obstacles, judge, margin, n, pose, seed, max_draws=6000):
    free = cp.IKSolver(robot)
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(max_draws):
        if len(out) >= n:
            break
        q = robot.random_configuration(rng)
        if judge.distance(q) <= margin:
            continue
        M = robot.ee_pose(q)
        t = (M.translation.copy(), M.rotation.copy() if pose else None)
        f = free.solve(*t)
        if f.success and judge.distance(f.q) <= margin:
            out.append(t)
    return out


def urdf_study(names, n, seed, margin, position=False) -> list[dict]:
    rows = []
    for name in names:
        robot = cp.load_robot(name)
        unit = 10.0 if robot.kind == "planar" else 1.0
        pose = robot.kind == "srs" and not position
        sc = planar_scenes() if robot.kind == "planar" else scenes()
        models = [("segments", {"geometry": "segments"}),
                  (f"capsules {0.03 * unit:g}", {"link_radius": 0.03 * unit}),
                  (f"capsules {0.05 * unit:g}", {"link_radius": 0.05 * unit}),
                  ("urdf", {"geometry": "urdf"}),
                  (f"urdf, margin {margin * unit:g}",
                   {"geometry": "urdf", "margin": margin * unit})]
        for k, (sname, obstacles) in enumerate(sc.items()):
            judge = UrdfJudge(robot, obstacles)
            tset = urdf_targets(robot, obstacles, judge, margin * unit, n, pose, seed + k)
            for label, opts in models:
                solver = cp.IKSolver(robot, obstacles=obstacles, **opts)
                times, ok, collide, clear, witness = [], 0, 0, [], 0
                want = opts.get("margin", 0.0)
                for p, R in tset:
                    t0 = time.perf_counter()
                    res = solver.solve(p, R)
                    times.append(time.perf_counter() - t0)
                    if not res.success:
                        continue
                    d = judge.distance(res.q)
                    ok += 1
                    witness += res.extras.get("position_path") == "link_witness"
                    collide += d <= 0
                    clear.append(d)
                t = np.array(times) if times else np.array([np.nan])
                rows.append({"robot": name, "scene": sname, "model": label,
                             "targets": len(tset), "success": ok, "colliding": collide,
                             "colliding_share": collide / max(1, ok),
                             "min_clearance": min(clear) if clear else None,
                             "below_margin": sum(c < want - 1e-9 for c in clear),
                             "median_ms": 1e3 * float(np.median(t)),
                             "p95_ms": 1e3 * float(np.percentile(t, 95)),
                             "link_witness": witness})
                r = rows[-1]
                print(f"{name:8s} {sname:8s} {label:18s} {ok:3d}/{len(tset):<3d} colliding "
                      f"{collide:3d} ({100 * r['colliding_share']:5.1f} %)  min clearance "
                      f"{r['min_clearance'] if clear else float('nan'):+.4f}  median "
                      f"{r['median_ms']:7.2f} ms  p95 {r['p95_ms']:7.2f} ms  witness-point "
                      f"{witness}", flush=True)
    return rows


def urdf_table(rows) -> str:
    lines = ["| robot | model | targets | success | colliding successes | smallest clearance | "
             "median / p95 ms |", "|---|---|---|---|---|---|---|"]
    seen = []
    for r in rows:
        if (r["robot"], r["model"]) not in seen:
            seen.append((r["robot"], r["model"]))
    for robot, model in seen:
        rs = [r for r in rows if r["robot"] == robot and r["model"] == model]
        tot, ok = sum(r["targets"] for r in rs), sum(r["success"] for r in rs)
        col = sum(r["colliding"] for r in rs)
        mc = [r["min_clearance"] for r in rs if r["min_clearance"] is not None]
        lines.append(f"| {robot} | {model} | {tot} | {100 * ok / max(1, tot):.1f} % | "
                     f"{col} ({100 * col / max(1, ok):.0f} %) | "
                     f"{min(mc) if mc else float('nan'):.4g} | "
                     f"{np.median([r['median_ms'] for r in rs]):.3g} / "
                     f"{max(r['p95_ms'] for r in rs):.3g} |")
    return "\n".join(lines)


def machine() -> dict:
    import importlib.metadata as md

    libs = {}
    for name in ("pin", "coal", "numpy", "drake"):
        try:
            libs[name] = md.version(name)
        except md.PackageNotFoundError:
            libs[name] = None
    return {"processor": platform.processor() or platform.machine(),
            "cpu_count": os.cpu_count(), "platform": platform.platform(),
            "python": platform.python_version(), "libraries": libs}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--short", action="store_true", help="8 targets per scene, mode and set")
    ap.add_argument("--targets", type=int, default=None, help="targets per scene, mode and set")
    ap.add_argument("--radius", type=float, default=0.06, help="capsule radius (m)")
    ap.add_argument("--seed", type=int, default=2024)
    ap.add_argument("--scenes", nargs="+", default=None, help="scenes to run (default all)")
    ap.add_argument("--no-drake", action="store_true", help="the catenary side only")
    ap.add_argument("--json", metavar="FILE", help="write the results as JSON")
    ap.add_argument("--urdf", action="store_true",
                    help="the URDF-geometry study (see the module docstring) instead")
    ap.add_argument("--position", action="store_true",
                    help="--urdf: position targets for the S-R-S arms too (default full poses)")
    ap.add_argument("--witness-first", action="store_true",
                    help="--urdf --position: the witness-point local constraints of the real "
                         "links from the free answer before the fields (their share alone)")
    ap.add_argument("--margin", type=float, default=0.01, help="margin of the --urdf study (m)")
    ap.add_argument("--robots", nargs="+", default=["iiwa14", "pa10", "planar7", "panda"],
                    help="robots of the --urdf study (panda: scripts/obstacles_panda.py)")
    ap.add_argument("--scenes-per-kind", type=int, default=None,
                    help="panda: generated scenes of each kind (default 3, --short 1)")
    args = ap.parse_args(argv)
    if args.urdf:
        n = args.targets or (4 if args.short else 20)
        others = [r for r in args.robots if r != "panda"]
        if args.witness_first:
            from catenary_pin.ik.collision_position import PositionSearch
            PositionSearch.witness_first = True
        rows = urdf_study(others, n, args.seed, args.margin, args.position)
        panda = None
        if "panda" in args.robots:
            import obstacles_panda

            panda = obstacles_panda.panda_study(
                n, args.scenes_per_kind or (1 if args.short else 3), args.seed, args.margin,
                not args.no_drake)
        print()
        if rows:
            print(urdf_table(rows))
            print("peers: Drake and pyroboplan are not run on these robots by --urdf (Drake: "
                  "the capsule comparison above)")
        if panda is not None:
            print(obstacles_panda.panda_table(panda))
        print("pyroboplan: not run (it pins its own Pinocchio: it needs its own environment)")
        if args.json:
            Path(args.json).write_text(json.dumps({"rows": rows, "panda": panda,
                                                   "machine": machine(),
                                                   "margin": args.margin}, indent=1))
        return 0
    n = args.targets or (8 if args.short else 60)
    robot = cp.load_robot("iiwa14")
    all_scenes = scenes()
    names = args.scenes or list(all_scenes)
    rows, note = [], ""
    drake_ok = not args.no_drake
    if drake_ok:
        try:
            DrakeScene(robot, all_scenes[names[0]], args.radius)
        except DrakeUnavailable as e:
            note = str(e)
            print(f"note: {note}; running the catenary side only", file=sys.stderr)
            drake_ok = False
    peers = ["catenary"] + (["drake-home", "drake-restarts"] if drake_ok else [])
    for si, name in enumerate(names):
        obstacles = all_scenes[name]
        drake = DrakeScene(robot, obstacles, args.radius) if drake_ok else None
        for mode in ("pose", "position"):
            sets = targets(robot, obstacles, args.radius, n, n, mode == "pose",
                           args.seed + 10 * si + (mode == "position"))
            for set_name, tset in sets.items():
                for peer in peers:
                    row = run_case(robot, obstacles, args.radius, tset, mode == "pose", peer,
                                   drake, np.random.default_rng(args.seed))
                    row.update(scene=name, mode=mode, set=set_name)
                    rows.append(row)
                    print(f"{name:8s} {mode:8s} {set_name:4s} {peer:15s} "
                          f"{row['success']:3d}/{row['targets']:<3d} collisions "
                          f"{row['collisions']:2d}  median {row['median_ms']:8.3f} ms  "
                          f"p95 {row['p95_ms']:8.3f} ms", flush=True)
    print()
    print(summary_table(rows, peers))
    m = machine()
    print(f"\nmachine: {m['processor']}, {m['cpu_count']} CPUs, python {m['python']}, "
          f"libraries {m['libraries']}")
    if note:
        print(f"note: {note}")
    if args.json:
        doc = {"rows": rows, "machine": m, "targets_per_case": n, "radius": args.radius,
               "seed": args.seed, "drake": drake_ok, "note": note,
               "settings": {"drake_bound": DRAKE_BOUND, "snopt_tolerance": DRAKE_SNOPT_TOL,
                            "restarts": RESTARTS, "tolerances": [TOL_POS, TOL_ROT]}}
        Path(args.json).write_text(json.dumps(doc, indent=1))
    return 0


def summary_table(rows, peers) -> str:
    """Per mode and set, over the scenes: success, collisions, median and p95 of the medians."""
    lines = ["| mode | targets | " + " | ".join(peers) + " |",
             "|---|---|" + "---|" * len(peers)]
    for mode in ("pose", "position"):
        for set_name in ("hard", "all"):
            cells = []
            total = 0
            for peer in peers:
                rs = [r for r in rows if r["mode"] == mode and r["set"] == set_name
                      and r["peer"] == peer]
                if not rs:
                    cells.append("n/a")
                    continue
                total = sum(r["targets"] for r in rs)
                ok = sum(r["success"] for r in rs)
                col = sum(r["collisions"] for r in rs)
                med = np.median([r["median_ms"] for r in rs])
                p95 = max(r["p95_ms"] for r in rs)
                cells.append(f"{100 * ok / max(1, total):.1f} %, {col} coll., "
                             f"{med:.3g} / {p95:.3g} ms")
            lines.append(f"| {mode} ({set_name}) | {total} | " + " | ".join(cells) + " |")
    lines.append("cells: success (FK 1e-6, limits, coal clearance > 0), reported successes "
                 "that collide, median / p95 time per query (median of the scenes' medians, "
                 "largest p95)")
    return "\n".join(lines)


if __name__ == "__main__":
    sys.exit(main())
