"""Position targets of S-R-S arms among obstacles with local constraints from coal's witness
points on the real link hulls (catenary_pin/obstacles/link_witness.py,
catenary_pin/ik/collision_local_urdf.py)."""

from __future__ import annotations

import math

import coal
import numpy as np
import pinocchio as pin
import pytest

import catenary_pin as cp
from catenary_pin.ik.collision_position import PositionSearch
from catenary_pin.obstacles.link_witness import (
    geometry_points,
    hull_offset,
    link_assignment,
    link_witness_constraints,
)
from catenary_pin.obstacles.repair import separating_constraints
from catenary_pin.obstacles.robot_geometry import RobotGeometry

MARGIN = 0.01


def _rot(u: np.ndarray, t: float) -> np.ndarray:
    K = np.array([[0, -u[2], u[1]], [u[2], 0, -u[0]], [-u[1], u[0], 0]])
    return np.eye(3) + math.sin(t) * K + (1 - math.cos(t)) * K @ K


def _judge(robot, obstacles, q) -> float:
    """The URDF's original collision shapes (no hulls, fresh coal objects) against obstacles."""
    model = pin.buildModelFromUrdf(str(robot.urdf))
    data = model.createData()
    geom = pin.buildGeomFromUrdf(model, str(robot.urdf), pin.GeometryType.COLLISION)
    gdata = pin.GeometryData(geom)
    pin.updateGeometryPlacements(model, data, geom, gdata, np.asarray(q)[: model.nq])
    req = coal.DistanceRequest()
    req.enable_signed_distance = True
    best = math.inf
    for g, go in enumerate(geom.geometryObjects):
        M = gdata.oMg[g]
        T = coal.Transform3s(M.rotation, M.translation)
        for o in obstacles:
            best = min(best, coal.distance(go.geometry, T, o.geometry, o.transform, req,
                                           coal.DistanceResult()))
    return best


@pytest.fixture()
def witness_first():
    PositionSearch.witness_first = True
    yield
    PositionSearch.witness_first = False


def test_hull_offset_holds_the_hull_under_rotation_about_the_segment():
    """n.x >= min(n.a, n.b) - delta for every hull point, at every rotation about a-b."""
    rng = np.random.default_rng(3)
    a, b = np.array([0.1, -0.2, 0.3]), np.array([0.5, 0.1, 0.9])
    u = (b - a) / np.linalg.norm(b - a)
    P = a + rng.uniform(-0.2, 1.2, (40, 1)) * (b - a) + rng.normal(0, 0.06, (40, 3))
    for _ in range(20):
        n = rng.normal(size=3)
        n /= np.linalg.norm(n)
        delta = hull_offset(P, 0.0, a, b, n)
        low = min(n @ a, n @ b)
        for t in np.linspace(0, 2 * math.pi, 37):
            Q = (P - a) @ _rot(u, t).T + a
            assert np.min(Q @ n) >= low - delta - 1e-12
        # tight at rotation 0 up to the rotation's slack: not a loose bound
        assert delta <= float(np.max(np.linalg.norm(P - a, axis=1))) + 1e-12


@pytest.mark.parametrize("name", ["iiwa14", "pa10"])
def test_constraint_offsets_contain_the_link_hulls(name):
    """Nodes on the planes' free side keep every hull of their link clear of the plane: at the
    current configuration each written plane has the link's whole geometry beyond
    h(n) + margin by the offset's construction."""
    robot = cp.load_robot(name)
    obstacles = [cp.Sphere([0.35, 0.0, 0.75], 0.1), cp.Box([0.0, 0.45, 0.5], [0.3, 0.05, 0.3])]
    rg = RobotGeometry(robot, obstacles)
    rng = np.random.default_rng(1)
    base = cp.IKSolver(robot, obstacles=obstacles).collision.base
    checked = 0
    for _ in range(15):
        q = robot.random_configuration(rng)
        nodes = robot.nodes(q)
        pts = nodes if base is None else np.vstack([base, nodes])
        off = 0 if base is None else 1
        lc, wits = link_witness_constraints(rg, q, pts, off, (0, len(nodes) - 1), MARGIN,
                                            0.5, 0.0, math.inf)
        owner = link_assignment(rg, pts)
        for w in wits:
            a, b = nodes[w.link], nodes[w.link + 1]
            h = obstacles[w.obstacle].support(w.normal)
            assert w.delta >= 0
            for g in np.flatnonzero(owner == off + w.link):
                P, r = geometry_points(rg, int(g))
                # every point of the hull lies at least min(n.a, n.b) - delta along n
                assert np.min(P @ w.normal) - r >= min(w.normal @ a, w.normal @ b) - w.delta \
                    - 1e-9
                # the same against coal's own shape (not the sampled points): the link's
                # geometry lies beyond the plane n.x = min(n.a, n.b) - delta
                level = min(w.normal @ a, w.normal @ b) - w.delta
                hs = coal.Halfspace(w.normal, level)
                M = rg.placement(int(g))
                d = coal.distance(rg.geom.geometryObjects[int(g)].geometry,
                                  coal.Transform3s(M.rotation, M.translation), hs,
                                  coal.Transform3s(), coal.DistanceRequest(),
                                  coal.DistanceResult())
                assert d >= -1e-6
            # so nodes meeting the plane put the hull beyond h + margin
            rec = next(x for x in lc.records if x["link"] == w.link and x["kind"] != "ball")
            assert -rec["offset"] >= h + w.delta + MARGIN - 1e-12
            checked += 1
    assert checked > 0


def _conservative_case(robot, rng):
    """A configuration and a sphere on the outside of the elbow's bend: the fitted capsules
    (hemispheres round the elbow node) penetrate it by 0.01 while the real links (cylinders
    ending at the elbow) are more than twice the margin from it."""
    solver = cp.IKSolver(robot, obstacles=[cp.Sphere([5.0, 5.0, 5.0], 0.01)])
    base = solver.collision.base
    radii = solver.collision.radii
    off = 0 if base is None else 1
    for _ in range(300):
        q = robot.random_configuration(rng)
        S, E, W = robot.nodes(q)[:3]
        u1, u2 = (E - S) / np.linalg.norm(E - S), (W - E) / np.linalg.norm(W - E)
        if u1 @ u2 > 0.3:  # the bend below about 70 degrees leaves no room outside it
            continue
        v = (u1 - u2) / np.linalg.norm(u1 - u2)
        for s in np.linspace(0.08, 0.3, 23):
            rho = s - max(radii[off], radii[off + 1]) + 0.01
            if rho <= 0.01:
                continue
            sphere = cp.Sphere(E + s * v, rho)
            cl = RobotGeometry(robot, [sphere]).check(q)
            if cl.distance > 2 * MARGIN and cl.self_distance > 0:
                return q, sphere, radii, base
    pytest.skip("no configuration with a conservative fitted capsule in 300 draws")


@pytest.mark.parametrize("name", ["iiwa14", "pa10"])
def test_conservative_capsule_witness_constraints_clear(name, witness_first):
    """The fitted capsule calls the forearm penetrating (a separating plane), the real hulls'
    witness points see a clear link (a plane the current nodes satisfy), and the position
    target of that configuration is solved by the witness-point path, clear under an
    independent check of the original meshes."""
    robot = cp.load_robot(name)
    q, sphere, radii, base = _conservative_case(robot, np.random.default_rng(7))
    nodes = robot.nodes(q)
    pts = nodes if base is None else np.vstack([base, nodes])
    off = 0 if base is None else 1
    lc_caps = separating_constraints(nodes, radii[off:], [sphere], fixed=(0, len(nodes) - 1))
    assert any(r["kind"] == "separating" for r in lc_caps.records)
    rg = RobotGeometry(robot, [sphere])
    lc, wits = link_witness_constraints(rg, q, pts, off, (0, len(nodes) - 1), MARGIN, 0.5,
                                        0.0, math.inf)
    assert wits and all(w.distance > MARGIN for w in wits)
    assert lc.satisfied(nodes, tol=1e-9)
    # a target the free answer can reach with the forearm into the sphere: solve it
    solver = cp.IKSolver(robot, obstacles=[sphere], margin=MARGIN)
    p = robot.ee_pose(q).translation
    res = solver.solve(p)
    assert res.success, res.message
    assert np.linalg.norm(robot.ee_pose(res.q).translation - p) < 1e-6
    assert _judge(robot, [sphere], res.q) > MARGIN - 1e-6


@pytest.mark.parametrize("name", ["iiwa14", "pa10"])
def test_seeded_sweep_no_colliding_success(name, witness_first):
    """Hard position targets (the free answer within the margin of the scene): every success
    clear under the independent check; the witness-point path solves some on its own."""
    robot = cp.load_robot(name)
    obstacles = [cp.Box([0.45, 0.0, 0.75], [0.08, 0.5, 0.05]),
                 cp.Sphere([0.2, 0.35, 0.75], 0.12), cp.Box([0.0, -0.4, 0.6], [0.3, 0.05, 0.3])]
    free = cp.IKSolver(robot)
    solver = cp.IKSolver(robot, obstacles=obstacles, margin=MARGIN)
    rng = np.random.default_rng(11)
    hard = ok = witness = 0
    for _ in range(300):
        if hard >= 8:
            break
        q = robot.random_configuration(rng)
        if _judge(robot, obstacles, q) <= MARGIN:
            continue
        p = robot.ee_pose(q).translation
        f = free.solve(p)
        if not f.success or _judge(robot, obstacles, f.q) > MARGIN:
            continue
        hard += 1
        res = solver.solve(p)
        if res.success:
            ok += 1
            witness += res.extras.get("position_path") == "link_witness"
            assert np.linalg.norm(robot.ee_pose(res.q).translation - p) < 1e-6
            assert _judge(robot, obstacles, res.q) > MARGIN - 1e-6
    assert hard >= 4
    assert ok == hard  # the fallback keeps the old path's successes
    assert witness >= 1
