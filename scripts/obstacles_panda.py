"""The Panda among held-out scenes: ``scripts/benchmark_obstacles.py --urdf --robots panda``.

Robot: example-robot-data's Panda at ``panda_hand_tcp`` with its collision meshes (the solver
uses them as coal convex hulls, self-collision with adjacent and SRDF-disabled pairs skipped).

Scenes: drawn by a seeded generator (:func:`generate_scenes`), never the bundled tuning scenes:
``table`` (a slab in front of the arm, its top between 0.05 and 0.35 m, a ball on it),
``shelf`` (two or three boards, a back and a side wall, turned about z), ``pillars`` (two or
three vertical posts and a ball overhead) and ``wall`` (a wall at 0.35-0.6 m and a side wall).
No obstacle comes within 0.08 m of the base column (a blocked base blocks every answer).

Targets: the Pinocchio FK pose (full pose) or position of a configuration drawn uniformly inside
the joint limits (fingers at 0) whose original meshes (the independent judge below) clear the
scene by the margin with no self contact, and whose hull model (the solver's) is clear too: a
collision-free answer exists for every target, its witness is kept. ``hard``: the obstacle-free
answer of ``IKSolver(panda)`` collides with the scene or itself under the judge (or comes within
the margin of the scene).

Judge (:class:`MeshJudge`): a Pinocchio ``GeometryModel`` of the URDF's original collision shapes
(the meshes as BVH, no hulls), fresh coal objects: every robot-obstacle signed distance, and
every self pair but adjacent links and the SRDF's disabled pairs by coal's collision test.
A success needs FK within 1e-6 m (and 1e-6 rad), the limits, a clearance above 0 and no self
contact; ``colliding`` counts the reported successes that fail the collision part.

Peers: ``catenary`` (``IKSolver(panda, obstacles=..., geometry="urdf", margin=m)``, built and
warmed up before timing, no initial guess), ``drake-home`` and ``drake-restarts`` (Drake's
``InverseKinematics`` on the same meshes, :mod:`drake_meshes`: from the home configuration, then
up to :data:`RESTARTS` random in-limit seeds while SNOPT reports failure; the time includes
every attempt and building the program). Drake is skipped, with the reason, when it is not
installed. The FK floor (one ``framesForwardKinematics``, the frame read, one norm, from
Python) is measured beside each scene; the table divides the medians by the median floor.
"""

from __future__ import annotations

import math
import time
from pathlib import Path

import coal
import numpy as np
import pinocchio as pin

import catenary_pin as cp
from catenary_pin.obstacles.robot_geometry import RobotGeometry, find_srdf
from catenary_pin.obstacles.scene import rpy_matrix

TOL_POS, TOL_ROT = 1e-6, 1e-6
KINDS = ("table", "shelf", "pillars", "wall")
BASE_CLEAR = 0.08  # no obstacle within this of the base column (0,0,-0.05)-(0,0,0.4), r 0.12


def load_panda():
    return cp.load_robot("panda", ee_frame="panda_hand_tcp")


# --- scenes --------------------------------------------------------------------------------------
def _yawed(c, yaw):
    R = rpy_matrix(0, 0, yaw)
    return R @ np.asarray(c, dtype=float), R


def _scene(kind: str, rng) -> list:
    yaw = rng.uniform(-math.pi, math.pi)
    out = []

    def box(c, h, extra_yaw=0.0):
        cw, R = _yawed(c, yaw + extra_yaw)
        out.append(cp.Box(cw, h, rpy_matrix(0, 0, yaw + extra_yaw)))

    if kind == "table":
        top = rng.uniform(0.05, 0.35)
        x = rng.uniform(0.45, 0.6)
        box([x, 0.0, top - 0.02], [rng.uniform(0.15, 0.25), rng.uniform(0.3, 0.5), 0.02])
        c, _ = _yawed([x - 0.05, rng.uniform(-0.25, 0.25), top + 0.08], yaw)
        out.append(cp.Sphere(c, rng.uniform(0.05, 0.08)))
    elif kind == "shelf":
        x = rng.uniform(0.55, 0.7)
        heights = np.sort(rng.uniform(0.1, 0.9, size=int(rng.integers(2, 4))))
        for z in heights:
            box([x, 0.0, z], [0.15, 0.4, 0.012])
        box([x + 0.16, 0.0, 0.5], [0.012, 0.4, 0.5])  # back
        box([x, rng.choice([-1, 1]) * 0.41, 0.5], [0.15, 0.012, 0.5])  # one side
    elif kind == "pillars":
        for _ in range(int(rng.integers(2, 4))):
            r, a = rng.uniform(0.3, 0.6), rng.uniform(-math.pi, math.pi)
            out.append(cp.Capsule([r * math.cos(a), r * math.sin(a), 0.5],
                                  rng.uniform(0.03, 0.07), 0.6))
        out.append(cp.Sphere([rng.uniform(-0.3, 0.3), rng.uniform(-0.3, 0.3), 1.05],
                             rng.uniform(0.08, 0.14)))
    elif kind == "wall":
        d = rng.uniform(0.35, 0.6)
        box([d, 0.0, 0.5], [0.02, 0.8, 0.5])
        box([0.0, rng.choice([-1, 1]) * rng.uniform(0.35, 0.55), 0.5], [0.5, 0.02, 0.5])
    else:
        raise ValueError(kind)
    return out


def _base_clear(obstacles) -> bool:
    cap = coal.Capsule(0.12, 0.45)
    T = coal.Transform3s(np.eye(3), np.array([0.0, 0.0, 0.175]))
    req = coal.DistanceRequest()
    for o in obstacles:
        if coal.distance(cap, T, o.geometry, o.transform, req, coal.DistanceResult()) \
                < BASE_CLEAR:
            return False
    return True


def generate_scenes(n_per_kind: int, seed: int) -> dict[str, list]:
    """``n_per_kind`` scenes of each kind, seeded, with the base column left free."""
    rng = np.random.default_rng(seed)
    out = {}
    for kind in KINDS:
        k = 0
        while k < n_per_kind:
            sc = _scene(kind, rng)
            if _base_clear(sc):
                out[f"{kind}{k}"] = sc
                k += 1
    return out


# --- the independent judge -----------------------------------------------------------------------
class MeshJudge:
    """The URDF's original collision shapes against ``obstacles`` and themselves."""

    def __init__(self, robot, obstacles):
        self.robot = robot
        self.model = robot.model
        self.data = self.model.createData()
        urdf = Path(robot.urdf).resolve()
        # package://example-robot-data/... : the folder above the one of that name
        dirs = [str(a.parent) for a in urdf.parents if a.name == "example-robot-data"]
        self.geom = pin.buildGeomFromUrdf(self.model, str(urdf), pin.GeometryType.COLLISION,
                                          package_dirs=dirs + [str(urdf.parent)])
        self.gdata = pin.GeometryData(self.geom)
        self.obstacles = obstacles
        self.req = coal.DistanceRequest()
        self.req.enable_signed_distance = True
        self.creq = coal.CollisionRequest()
        par = self.model.parents
        pairs = pin.GeometryModel()
        for go in self.geom.geometryObjects:
            pairs.addGeometryObject(go)
        gos = self.geom.geometryObjects
        for a in range(len(gos)):
            for b in range(a + 1, len(gos)):
                ja, jb = gos[a].parentJoint, gos[b].parentJoint
                if ja == jb or par[ja] == jb or par[jb] == ja:
                    continue
                pairs.addCollisionPair(pin.CollisionPair(a, b))
        srdf = find_srdf(robot.urdf)
        if srdf is not None:
            pin.removeCollisionPairs(self.model, pairs, str(srdf))
        self.self_pairs = [(p.first, p.second) for p in pairs.collisionPairs]

    def place(self, q):
        pin.updateGeometryPlacements(self.model, self.data, self.geom, self.gdata,
                                     np.asarray(q, dtype=float))
        return [coal.Transform3s(M.rotation, M.translation) for M in self.gdata.oMg]

    def distance(self, q) -> float:
        """Smallest signed distance robot-obstacle."""
        Ts = self.place(q)
        best = math.inf
        for go, T in zip(self.geom.geometryObjects, Ts, strict=True):
            for o in self.obstacles:
                best = min(best, coal.distance(go.geometry, T, o.geometry, o.transform,
                                               self.req, coal.DistanceResult()))
        return best

    def self_contact(self, q) -> bool:
        Ts = self.place(q)
        gos = self.geom.geometryObjects
        for a, b in self.self_pairs:
            if coal.collide(gos[a].geometry, Ts[a], gos[b].geometry, Ts[b], self.creq,
                            coal.CollisionResult()):
                return True
        return False

    def clear(self, q, margin) -> bool:
        return self.distance(q) > margin and not self.self_contact(q)


def reaches(robot, q, p, R) -> bool:
    M = robot.ee_pose(q)
    ok = np.linalg.norm(M.translation - p) <= TOL_POS
    if R is not None:
        ok = ok and np.linalg.norm(pin.log3(R.T @ M.rotation)) <= TOL_ROT
    lo, hi = robot.chain_limits()
    a = robot.chain_angles(q)
    return bool(ok and np.all(a >= lo - 1e-9) and np.all(a <= hi + 1e-9))


# --- targets ------------------------------------------------------------------------------------
def hard_targets(robot, obstacles, judge, margin, n, pose, seed, max_draws=20000) -> dict:
    """``n`` hard targets (with their witnesses) and the draw counts."""
    free = cp.IKSolver(robot)
    hull = RobotGeometry(robot, obstacles)
    rng = np.random.default_rng(seed)
    out, draws, mesh_only = [], 0, 0
    while len(out) < n and draws < max_draws:
        draws += 1
        q = robot.random_configuration(rng)
        q[7:] = 0.0
        if not judge.clear(q, margin):
            continue
        if not hull.check(q).clear(margin):
            mesh_only += 1  # clear on the meshes, not on their hulls: no witness for the solver
            continue
        M = robot.ee_pose(q)
        t = (M.translation.copy(), M.rotation.copy() if pose else None)
        f = free.solve(*t)
        if f.success and not judge.clear(f.q, margin):
            out.append((t[0], t[1], q))
    return {"targets": out, "draws": draws, "mesh_only": mesh_only}


def run_catenary(robot, obstacles, judge, tset, margin) -> dict:
    solver = cp.IKSolver(robot, obstacles=obstacles, geometry="urdf", margin=margin)
    for p, R, _ in tset[:2]:
        solver.solve(p, R)  # warm-up
    times, ok, colliding, clear, fails = [], 0, 0, [], []
    for p, R, _w in tset:
        t0 = time.perf_counter()
        res = solver.solve(p, R)
        times.append(time.perf_counter() - t0)
        if not res.success:
            # the witness's clearance in the solver's hull model: how narrow the way is
            wc = solver.collision.rg.check(_w) if solver.collision.rg is not None else None
            fails.append({"status": res.status, "message": res.message[:300],
                          "witness_hull_clearance": None if wc is None else wc.distance})
            continue
        good = reaches(robot, res.q, p, R)
        d = judge.distance(res.q)
        hit = d <= 0 or judge.self_contact(res.q)
        ok += good and not hit
        colliding += good and hit
        clear.append(d)
    return {"times": times, "success": ok, "colliding": colliding,
            "min_clearance": min(clear) if clear else None, "failures": fails}


def fk_floor(robot, n=2000, seed=0) -> float:
    """One ``framesForwardKinematics``, reading the frame and one norm, from Python (s)."""
    rng = np.random.default_rng(seed)
    qs = [robot.random_configuration(rng) for _ in range(n)]
    data = robot.model.createData()
    fid = robot.ee_frame_id
    best = math.inf
    for _ in range(3):
        t0 = time.perf_counter()
        for q in qs:
            pin.framesForwardKinematics(robot.model, data, q)
            np.linalg.norm(data.oMf[fid].translation)
        best = min(best, (time.perf_counter() - t0) / n)
    return best


# --- the study ----------------------------------------------------------------------------------
RESTARTS = 4  # Drake: random in-limit seeds after a failure from the home configuration


def run_drake(robot, drake, judge, tset, restarts: int, rng) -> dict:
    """Drake from the home configuration (all joints 0, clipped into the limits) and, with
    ``restarts``, again from random in-limit seeds while SNOPT reports failure."""
    lo, hi = robot.chain_limits()
    home = robot.configuration(np.clip(np.zeros(len(lo)), lo, hi))
    times, ok, colliding, reported = [], 0, 0, 0
    for p, R, w in tset:
        t0 = time.perf_counter()
        q, claimed = drake.solve(p, R, home, w)
        tries = 0
        while not claimed and tries < restarts:
            q, claimed = drake.solve(p, R, robot.configuration(rng.uniform(lo, hi)), w)
            tries += 1
        times.append(time.perf_counter() - t0)
        if not claimed:
            continue
        reported += 1
        good = reaches(robot, q, p, R)
        hit = judge.distance(q) <= 0 or judge.self_contact(q)
        ok += good and not hit
        colliding += good and hit
    return {"times": times, "success": ok, "colliding": colliding, "reported": reported}


def panda_study(n: int, per_kind: int, seed: int, margin: float, with_drake: bool,
                log=print) -> dict:
    """Every scene and mode: hard targets and catenary_pin first, then Drake (home, restarts)
    on the same targets."""
    robot = load_panda()
    floors = []  # measured beside each scene's runs: the machine's speed drifts
    rows, note, work = [], "", []

    def add(name, mode, peer, found, r):
        tset = found["targets"]
        rows.append({"scene": name, "mode": mode, "peer": peer, "targets": len(tset),
                     "draws": found["draws"], "mesh_only": found["mesh_only"],
                     **{k: v for k, v in r.items() if k != "times"},
                     "times_ms": [1e3 * t for t in r["times"]]})
        t = np.array(r["times"]) if r["times"] else np.array([np.nan])
        log(f"panda {name:9s} {mode:8s} {peer:15s} {r['success']:3d}/{len(tset):<3d} "
            f"colliding {r['colliding']:2d}  median {1e3 * np.median(t):7.2f} ms")

    for si, (name, obstacles) in enumerate(generate_scenes(per_kind, seed).items()):
        judge = MeshJudge(robot, obstacles)
        floors.append(fk_floor(robot, n=500, seed=si))
        for mode in ("pose", "position"):
            found = hard_targets(robot, obstacles, judge, margin, n, mode == "pose",
                                 seed + 100 * si + (mode == "position"))
            add(name, mode, "catenary", found,
                run_catenary(robot, obstacles, judge, found["targets"], margin))
            work.append((name, obstacles, judge, mode, found))
    drake_cls = None
    if with_drake:
        import drake_meshes

        try:
            drake_cls = drake_meshes.DrakeMeshes
            drake_meshes.DrakeMeshes(robot, [], margin, find_srdf(robot.urdf))
        except (ImportError, RuntimeError, drake_meshes.DrakeUnavailable) as e:
            note, drake_cls = f"Drake skipped: {e}", None
            log(note)
    if drake_cls is not None:
        for name, obstacles, judge, mode, found in work:
            drake = drake_cls(robot, obstacles, margin, find_srdf(robot.urdf))
            rng = np.random.default_rng(seed)
            add(name, mode, "drake-home", found,
                run_drake(robot, drake, judge, found["targets"], 0, rng))
            add(name, mode, "drake-restarts", found,
                run_drake(robot, drake, judge, found["targets"], RESTARTS, rng))
    return {"rows": rows, "fk_floor_s": float(np.median(floors)), "fk_floors_s": floors,
            "note": note, "margin": margin,
            "targets_per_scene": n, "scenes_per_kind": per_kind, "seed": seed}


def panda_table(doc: dict) -> str:
    floor = doc["fk_floor_s"]
    lines = [f"Panda (panda_hand_tcp, URDF meshes, margin {doc['margin']:g} m), held-out scenes, "
             f"hard targets; FK floor {1e6 * floor:.2f} us (median of the scenes' floors)",
             "| mode | peer | targets | success | colliding successes | median / p95 ms | "
             "median x floor |", "|---|---|---|---|---|---|---|"]
    peers = []
    for r in doc["rows"]:
        if r["peer"] not in peers:
            peers.append(r["peer"])
    for mode in ("pose", "position"):
        for peer in peers:
            rs = [r for r in doc["rows"] if r["mode"] == mode and r["peer"] == peer]
            tot, ok = sum(r["targets"] for r in rs), sum(r["success"] for r in rs)
            col = sum(r["colliding"] for r in rs)
            t = np.concatenate([r["times_ms"] for r in rs]) if rs else np.array([np.nan])
            med, p95 = float(np.median(t)), float(np.percentile(t, 95))
            label = "full pose" if mode == "pose" else "position"
            lines.append(f"| {label} | {peer} | {tot} | {100 * ok / max(1, tot):.1f} % | {col} | "
                         f"{med:.3g} / {p95:.3g} | {1e-3 * med / floor:.0f}x floor |")
    lines.append("success: FK 1e-6 m / 1e-6 rad, limits, the original meshes clear of the "
                 "scene and of themselves (MeshJudge); every target has a witness configuration "
                 "clear by the margin on the meshes and on their hulls")
    if doc["note"]:
        lines.append(doc["note"])
    return "\n".join(lines)
