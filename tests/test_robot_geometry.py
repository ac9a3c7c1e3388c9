"""Collision-free IK against the robot's own URDF geometry (``geometry="urdf"``), self-collision,
margins and the clearance preference, judged by an independent Pinocchio GeometryModel + coal
check of the original URDF shapes (no convex hulls, fresh coal objects)."""

from __future__ import annotations

import math
from types import SimpleNamespace

import coal
import numpy as np
import pinocchio as pin
import pytest

import catenary_pin as cp
from catenary_pin.errors import InvalidArgumentError
from catenary_pin.ik import result as st
from catenary_pin.obstacles.robot_geometry import RobotGeometry, find_srdf
from catenary_pin.robots.model import example_robot_data_dir
from tests.test_obstacle_ik import hard_targets, held_out_scenes

MARGIN = 0.02


class Judge:
    """The original URDF collision shapes placed by Pinocchio FK, measured one by one by coal."""

    def __init__(self, robot, obstacles):
        self.robot = robot
        self.model = pin.buildModelFromUrdf(str(robot.urdf))
        self.data = self.model.createData()
        self.geom = pin.buildGeomFromUrdf(self.model, str(robot.urdf),
                                          pin.GeometryType.COLLISION)
        self.gdata = pin.GeometryData(self.geom)
        self.obstacles = obstacles

    def distance(self, q) -> float:
        pin.updateGeometryPlacements(self.model, self.data, self.geom, self.gdata,
                                     np.asarray(q, dtype=float)[: self.model.nq])
        req = coal.DistanceRequest()
        req.enable_signed_distance = True
        best = math.inf
        for g, go in enumerate(self.geom.geometryObjects):
            M = self.gdata.oMg[g]
            T = coal.Transform3s(M.rotation, M.translation)
            for o in self.obstacles:
                best = min(best, coal.distance(go.geometry, T, o.geometry, o.transform, req,
                                               coal.DistanceResult()))
        return best


def reaches(robot, res, p, R) -> bool:
    M = robot.ee_pose(res.q)
    ok = np.linalg.norm(M.translation - p) <= 1e-6
    if R is not None:
        ok = ok and np.linalg.norm(pin.log3(M.rotation.T @ R)) <= 1e-6
    lo, hi = robot.chain_limits()
    a = robot.chain_angles(res.q)
    return bool(ok and np.all(a >= lo - 1e-9) and np.all(a <= hi + 1e-9))


@pytest.fixture(scope="module")
def iiwa():
    return cp.load_robot("iiwa14")


@pytest.fixture(scope="module")
def free_iiwa(iiwa):
    return cp.IKSolver(iiwa)


def test_default_is_the_urdf_geometry(iiwa):
    """Obstacles without a radius: the URDF geometry (the bundled robots have cylinders)."""
    solver = cp.IKSolver(iiwa, obstacles=[cp.Sphere([0.5, 0.0, 0.5], 0.1)])
    assert solver.options.geometry == "urdf"
    assert solver.collision.rg.names == ["link1_0", "link3_0", "link5_0", "link7_0"]
    capsules = cp.IKSolver(iiwa, obstacles=[cp.Sphere([0.5, 0.0, 0.5], 0.1)], link_radius=0.06)
    assert capsules.options.geometry == "capsules"
    with pytest.raises(InvalidArgumentError, match="link_radius"):
        cp.IKSolver(iiwa, obstacles=[cp.Sphere([0.5, 0.0, 0.5], 0.1)], link_radius=0.0)
    with pytest.raises(InvalidArgumentError, match="link_radius"):
        cp.IKSolver(iiwa, obstacles=[cp.Sphere([0.5, 0.0, 0.5], 0.1)], geometry="urdf",
                    link_radius=0.05)
    seg = cp.IKSolver(iiwa, obstacles=[cp.Sphere([0.5, 0.0, 0.5], 0.1)], geometry="segments")
    assert seg.options.link_radius == 0.0
    for bad, arg in (({"margin": -1.0}, "margin"), ({"clearance": 2.0}, "clearance"),
                     ({"geometry": "mesh"}, "geometry"), ({"srdf": "/no/such.srdf"}, "srdf")):
        with pytest.raises(InvalidArgumentError, match=arg):
            cp.IKSolver(iiwa, obstacles=[cp.Sphere([0.5, 0.0, 0.5], 0.1)], **bad)


def test_self_pairs_skip_adjacent_links(iiwa):
    """Base column-upper arm and each link with the next geometry-bearing one are skipped (they
    meet at a joint whatever its angle); the others are checked, and a folded arm collides."""
    rg = RobotGeometry(iiwa, [])
    pairs = {(rg.links[a], rg.links[b]) for a, b in rg.self_pairs}
    assert pairs == {("link1", "link5"), ("link1", "link7"), ("link3", "link7")}
    q = iiwa.neutral()
    assert rg.check(q).self_distance > 0
    rng = np.random.default_rng(3)
    hits = [c for c in (rg.check(iiwa.random_configuration(rng)) for _ in range(3000))
            if c.self_distance < 0]
    assert hits, "some in-limit configurations of the iiwa fold the hand onto the arm"
    assert {c.self_pair for c in hits} <= pairs


@pytest.mark.parametrize("pose", [True, False], ids=["full_pose", "position"])
def test_held_out_scenes_with_urdf_geometry_and_margin(iiwa, free_iiwa, pose):
    """Hard targets (the free answer collides): every success keeps the URDF cylinders
    ``MARGIN`` from the obstacles under the independent check, reaches the target inside the
    limits, and is free of self-collision; failures are collision certificates or reports."""
    solved = total = 0
    worst = math.inf
    for k, (name, obstacles) in enumerate(held_out_scenes().items()):
        solver = cp.IKSolver(iiwa, obstacles=obstacles, margin=MARGIN)
        judge = Judge(iiwa, obstacles)
        for p, R in hard_targets(iiwa, free_iiwa, obstacles, 600, 200 + k, pose)[:12]:
            res = solver.solve(p, R)
            total += 1
            if res.success:
                d = judge.distance(res.q)
                assert d >= MARGIN - 1e-9, (name, d)
                assert reaches(iiwa, res, p, R)
                assert solver.collision.rg.check(res.q).self_distance > 0
                assert res.min_distance == pytest.approx(d, abs=1e-5)  # GJK tolerance
                worst = min(worst, d)
                solved += 1
            else:
                assert res.status in (st.COLLISION, "self_collision"), res.message
    print(f"{'full pose' if pose else 'position'}: {solved}/{total} solved with the URDF "
          f"geometry, margin {MARGIN}, smallest clearance {worst:.4f}")
    assert solved >= 0.8 * total


def test_margin_with_capsules_and_clearance_preference(iiwa, free_iiwa):
    """``margin`` holds for capsules too; the clearance preference leaves more room than the
    edge of the clear arc (``clearance=0``) on the same targets."""
    from tests.test_obstacle_ik import independent_clearance

    obstacles = held_out_scenes()["beam"]
    edge = cp.IKSolver(iiwa, obstacles=obstacles, link_radius=0.06, margin=0.01, clearance=0.0)
    mid = cp.IKSolver(iiwa, obstacles=obstacles, link_radius=0.06, margin=0.01)
    gains = []
    for p, R in hard_targets(iiwa, free_iiwa, obstacles, 400, 7)[:10]:
        a, b = edge.solve(p, R), mid.solve(p, R)
        for res in (a, b):
            if res.success:
                d = independent_clearance(np.vstack([np.zeros(3), iiwa.nodes(res.q)]), 0.06,
                                          obstacles)
                assert d > 0.01
        if a.success and b.success:
            assert a.min_distance < 0.011  # the edge: the margin, to the search's tolerance
            gains.append(b.min_distance - a.min_distance)
    assert len(gains) >= 5 and np.median(gains) > 0.01, gains


def test_hand_certificate_names_the_link(iiwa):
    """A held hand within the margin of an obstacle is a certificate by itself."""
    R = np.array([[0.0, 0.0, 1.0], [0.0, 1.0, 0.0], [-1.0, 0.0, 0.0]])
    p = np.array([0.6, 0.0, 0.5])
    res = cp.IKSolver(iiwa, obstacles=[cp.Sphere(p + [0.0, 0.0, 0.09], 0.02)],
                      margin=0.02).solve(p, R)
    assert not res.success and res.status == st.COLLISION
    assert "link7" in res.message and "whatever the elbow" in res.message


@pytest.mark.skipif(example_robot_data_dir() is None, reason="example-robot-data not installed")
def test_panda_meshes_hulls_and_srdf():
    """example-robot-data's Panda: package:// meshes resolved, meshes as convex hulls, the
    SRDF found beside the URDF and its disabled pairs skipped (hand-link7 and others)."""
    urdf = example_robot_data_dir() / "panda_description/urdf/panda.urdf"
    model = pin.buildModelFromUrdf(str(urdf))
    robot = SimpleNamespace(urdf=urdf, model=model)
    assert find_srdf(urdf) is not None
    with_srdf = RobotGeometry(robot, [cp.Sphere([0.5, 0.0, 0.4], 0.05)])
    assert with_srdf.n_robot == 17
    assert all(isinstance(go.geometry, (coal.ConvexBase, coal.Box))
               for go in with_srdf.geom.geometryObjects[:17])
    names = {(with_srdf.links[a], with_srdf.links[b]) for a, b in with_srdf.self_pairs}
    assert ("panda_link5", "panda_link7") not in names  # disabled in panda.srdf
    q = pin.neutral(model)
    q[3] = -1.5  # joint 4 inside its limits
    c = with_srdf.check(q)
    assert c.self_distance > 0 and math.isfinite(c.distance)
