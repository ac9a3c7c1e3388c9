"""Collision-free IK (``IKSolver(robot, obstacles=..., link_radius=...)``), against real coal.

The scenes below are held out: they were designed for these tests, not tuned on. Targets are the
FK poses of random in-limit configurations whose capsule chain is clear of the scene (so a
collision-free answer exists) and for which the obstacle-free solver's answer collides (so the
obstacles matter). Every reported success is checked again here with coal capsules built from
scratch, by Pinocchio FK and within the limits.
"""

from __future__ import annotations

import importlib.util
import math
from pathlib import Path

import coal
import numpy as np
import pytest

import catenary_pin as cp
import catenary_pin.obstacles as col
from catenary_pin.errors import InvalidArgumentError
from catenary_pin.ik import result as st
from catenary_pin.obstacles.scene import rpy_matrix
from catenary_pin.obstacles.search import search_circle

RADIUS = 0.06
BENCHMARK = Path(__file__).resolve().parent.parent / "scripts" / "benchmark_obstacles.py"
BASE = np.zeros(3)  # the bundled iiwa14's base, under the shoulder


def held_out_scenes() -> dict[str, list]:
    """The held-out scenes of ``scripts/benchmark_obstacles.py`` (one definition for the test and
    the benchmark), without the shelf, which ``track shelf`` covers."""
    spec = importlib.util.spec_from_file_location("benchmark_obstacles", BENCHMARK)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    scenes = module.scenes()
    scenes.pop("shelf")
    return scenes


def independent_clearance(points, radii, obstacles) -> float:
    """Smallest signed coal distance of fresh capsules around ``points`` to ``obstacles``."""
    P = np.asarray(points, dtype=float)
    radii = np.broadcast_to(np.asarray(radii, dtype=float), (len(P) - 1,))
    req = coal.DistanceRequest()
    req.enable_signed_distance = True
    best = math.inf
    for i in range(len(P) - 1):
        a, b = P[i], P[i + 1]
        v = b - a
        L = float(np.linalg.norm(v))
        z = v / L
        x = np.cross(z, [1.0, 0, 0] if abs(z[0]) < 0.9 else [0, 1.0, 0])
        x /= np.linalg.norm(x)
        R = np.column_stack([x, np.cross(z, x), z])
        cap, T = coal.Capsule(float(radii[i]), L), coal.Transform3s(R, 0.5 * (a + b))
        for o in obstacles:
            best = min(best, coal.distance(cap, T, o.geometry, o.transform, req,
                                           coal.DistanceResult()))
    return best


@pytest.fixture(scope="module")
def iiwa():
    return cp.load_robot("iiwa14")


@pytest.fixture(scope="module")
def free_iiwa(iiwa):
    return cp.IKSolver(iiwa)


def hard_targets(robot, free, obstacles, n_draws, seed, pose=True, radius=RADIUS):
    """FK targets of collision-free random configurations whose free answer collides."""
    rng = np.random.default_rng(seed)
    base = BASE if robot.kind == "srs" else None
    pts = (lambda n: np.vstack([base, n])) if base is not None else (lambda n: n)
    out = []
    for _ in range(n_draws):
        q = robot.random_configuration(rng)
        if independent_clearance(pts(robot.nodes(q)), radius, obstacles) <= 1e-3:
            continue
        M = robot.ee_pose(q)
        R = M.rotation if pose else None
        f = free.solve(M.translation, R)
        if f.success and independent_clearance(pts(f.nodes), radius, obstacles) <= 0:
            out.append((M.translation.copy(), None if R is None else R.copy()))
    return out


def check_success(robot, res, p, R, obstacles, radius=RADIUS):
    assert res.success and res.status == st.SUCCESS
    pts = robot.nodes(res.q) if robot.kind != "srs" else np.vstack([BASE, robot.nodes(res.q)])
    d = independent_clearance(pts, radius, obstacles)
    assert d > 0, f"reported success collides: {d}"
    assert res.min_distance == pytest.approx(d, abs=1e-5)  # GJK's tolerance on meshes
    M = robot.ee_pose(res.q)
    assert np.linalg.norm(M.translation - p) <= 1e-6
    if R is not None:
        assert np.linalg.norm(cp.geometry.pin.log3(M.rotation.T @ R)) <= 1e-6
    lo, hi = robot.chain_limits()
    a = robot.chain_angles(res.q)
    assert np.all(a >= lo - 1e-9) and np.all(a <= hi + 1e-9)
    return d


@pytest.mark.parametrize("pose", [True, False], ids=["full_pose", "position"])
def test_held_out_scenes_success_and_no_false_success(iiwa, free_iiwa, pose):
    """Bars of issue 14: >= 99 % (full pose), >= 95 % (position) of the reachable
    collision-free targets whose free answer collides, and no success that collides."""
    solved = total = 0
    for k, (name, obstacles) in enumerate(held_out_scenes().items()):
        solver = cp.IKSolver(iiwa, obstacles=obstacles, link_radius=RADIUS)
        targets = hard_targets(iiwa, free_iiwa, obstacles, 1500, 100 + k, pose)
        assert len(targets) >= 10, name
        for p, R in targets:
            res = solver.solve(p, R)
            total += 1
            if res.success:
                check_success(iiwa, res, p, R, obstacles)
                solved += 1
            else:
                assert res.status == st.COLLISION, (name, res.status, res.message)
    assert total >= 100
    rate = solved / total
    print(f"{'full pose' if pose else 'position'}: {solved}/{total} hard targets solved "
          f"collision-free ({100 * rate:.1f} %)")
    assert rate >= (0.99 if pose else 0.95)


def test_free_answer_kept_when_clear(iiwa, free_iiwa):
    """Far obstacles change nothing: the same configuration as without them, and its clearance."""
    far = [cp.Sphere([3.0, 3.0, 3.0], 0.2)]
    solver = cp.IKSolver(iiwa, obstacles=far, link_radius=RADIUS)
    rng = np.random.default_rng(1)
    for _ in range(20):
        M = iiwa.ee_pose(iiwa.random_configuration(rng))
        a, b = free_iiwa.solve(M.translation, M.rotation), solver.solve(M.translation, M.rotation)
        assert a.success == b.success
        if a.success:
            assert np.allclose(a.q, b.q)
            assert b.min_distance == pytest.approx(
                independent_clearance(np.vstack([BASE, iiwa.nodes(b.q)]), RADIUS, far))
    assert math.isnan(free_iiwa.solve(M.translation, M.rotation).min_distance)


def test_elbow_search_leaves_the_field_optimum_as_little_as_needed(iiwa, free_iiwa):
    """With ``clearance=0`` the answer is the admissible arm angle nearest to the field's
    optimum: turning the elbow back towards it by a little collides, or leaves the joint
    limits."""
    from catenary_pin.decode.angles import nearest_equivalent

    obstacles = held_out_scenes()["beam"]
    solver = cp.IKSolver(iiwa, obstacles=obstacles, link_radius=RADIUS, clearance=0.0)
    dec = solver.srs
    lo, hi = iiwa.chain_limits()
    checked = 0
    for p, R in hard_targets(iiwa, free_iiwa, obstacles, 400, 5)[:12]:
        res = solver.solve(p, R)
        assert res.success, res.message
        psi = res.elbow_rotation
        assert psi != 0.0
        S, W = dec.S, dec.wrist_point(p, R)
        z = (W - S) / np.linalg.norm(W - S)
        back = S + cp.geometry.rot(z, -1e-3 * np.sign(psi)) @ (iiwa.nodes(res.q)[1] - S)
        a = np.array(dec.candidates(back, W, tip=p, rotation=R))
        a = nearest_equivalent(a, iiwa.chain_angles(res.q), lo, hi, iiwa.revolute)
        in_limits = bool(np.any(np.all((a >= lo - 1e-9) & (a <= hi + 1e-9), axis=1)))
        # a collision boundary (to the search's clearance tolerance), or a joint-limit one
        assert res.min_distance < 1e-3 or not in_limits
        checked += 1
    assert checked >= 5


def test_tracking_keeps_the_arc_of_the_previous_elbow(iiwa):
    """With ``q_prev``, the search stays on the arc that holds the previous elbow: along a path
    the arm angle changes smoothly instead of jumping across the obstacle."""
    R = np.array([[0.0, 0.0, 1.0], [0.0, 1.0, 0.0], [-1.0, 0.0, 0.0]])
    post = [cp.Capsule([0.25, 0.0, 0.95], 0.04, 0.25, rpy_matrix(0.0, math.pi / 2, 0.0))]
    solver = cp.IKSolver(iiwa, obstacles=post, link_radius=RADIUS)
    q, elbows = None, []
    for y in np.linspace(-0.15, 0.15, 16):
        res = solver.solve([0.6, y, 0.6], R, q_prev=q)
        assert res.success, res.message
        check_success(iiwa, res, np.array([0.6, y, 0.6]), R, post)
        elbows.append(iiwa.nodes(res.q)[1])
        q = res.q
    jumps = np.linalg.norm(np.diff(elbows, axis=0), axis=1)
    assert jumps.max() < 0.1, jumps


def test_certificate_every_elbow_angle_collides(iiwa):
    """Spheres around the whole elbow circle: no configuration, and the message says so."""
    R = np.array([[0.0, 0.0, 1.0], [0.0, 1.0, 0.0], [-1.0, 0.0, 0.0]])
    p = np.array([0.55, 0.0, 0.5])
    free = cp.IKSolver(iiwa).solve(p, R)
    assert free.success
    dec = cp.IKSolver(iiwa).srs
    S, W = dec.S, dec.wrist_point(p, R)
    E = iiwa.nodes(free.q)[1]
    z = (W - S) / np.linalg.norm(W - S)
    ring = [cp.Sphere(S + cp.geometry.rot(z, a) @ (E - S), 0.05)
            for a in np.linspace(0, 2 * np.pi, 12, endpoint=False)]
    solver = cp.IKSolver(iiwa, obstacles=ring, link_radius=RADIUS)
    res = solver.solve(p, R)
    assert not res.success and res.status == st.COLLISION
    assert "every elbow angle collides" in res.message
    assert "resolution" in res.message and "certified" in res.message
    assert "blocked mostly by the" in res.message
    assert res.extras["attempt"].shape == (iiwa.nq,)
    assert res.min_distance < 0


def test_certificate_hand_and_base_column(iiwa):
    R = np.array([[0.0, 0.0, 1.0], [0.0, 1.0, 0.0], [-1.0, 0.0, 0.0]])
    p = np.array([0.6, 0.0, 0.6])
    on_hand = cp.IKSolver(iiwa, obstacles=[cp.Sphere(p - [0.06, 0, 0], 0.03)], link_radius=0.05)
    res = on_hand.solve(p, R)
    assert res.status == st.COLLISION and "hand (wrist-tip)" in res.message
    assert "whatever the elbow" in res.message
    on_base = cp.IKSolver(iiwa, obstacles=[cp.Box([0.1, 0, 0.2], [0.05, 0.05, 0.05])],
                          link_radius=0.06)
    res = on_base.solve(p, R)
    assert res.status == st.COLLISION and "base column" in res.message
    assert "no configuration is collision-free" in res.message


def test_position_target_without_answer_names_the_link(iiwa):
    """Balls all around the target: nothing reaches it; the message says what was tried and
    which link blocks in the field's configuration."""
    p = np.array([0.5, 0.0, 0.5])
    cage = [cp.Sphere(p + 0.12 * np.array(v, dtype=float), 0.07)
            for v in np.vstack([np.eye(3), -np.eye(3)])]
    res = cp.IKSolver(iiwa, obstacles=cage, link_radius=0.06).solve(p)
    assert res.status == st.COLLISION and not res.success
    assert "no collision-free configuration found" in res.message
    assert "wrist directions" in res.message and "collides with obstacle" in res.message


def test_infeasible_stays_infeasible(iiwa):
    solver = cp.IKSolver(iiwa, obstacles=[cp.Sphere([0.5, 0, 0.5], 0.1)], link_radius=RADIUS)
    res = solver.solve([3.0, 0.0, 0.5], np.eye(3))
    assert res.status == st.INFEASIBLE


def test_per_segment_radii(iiwa, free_iiwa):
    """One radius per segment (base column, upper arm, forearm, hand): a fat upper arm is kept
    off an obstacle that the thin one may touch."""
    obstacles = held_out_scenes()["canopy"]
    radii = (0.0, 0.1, 0.04, 0.02)
    solver = cp.IKSolver(iiwa, obstacles=obstacles, link_radius=radii)
    assert solver.collision.names == ["base column (base-shoulder)", "upper arm (shoulder-elbow)",
                                      "forearm (elbow-wrist)", "hand (wrist-tip)"]
    targets = hard_targets(iiwa, free_iiwa, obstacles, 500, 11, radius=np.array(radii))
    assert targets
    for p, R in targets[:15]:
        res = solver.solve(p, R)
        assert res.success, res.message
        check_success(iiwa, res, p, R, obstacles, radius=np.array(radii))
    with pytest.raises(InvalidArgumentError, match="link_radius"):
        cp.IKSolver(iiwa, obstacles=obstacles, link_radius=(0.1, 0.1, 0.1))
    with pytest.raises(InvalidArgumentError, match="link_radius"):
        cp.IKSolver(iiwa, obstacles=obstacles, link_radius=-0.1)
    with pytest.raises(InvalidArgumentError, match="link_radius"):
        cp.IKSolver(iiwa, obstacles=obstacles, link_radius="thick")


def test_option_errors(iiwa):
    with pytest.raises(InvalidArgumentError, match="obstacles"):
        cp.IKSolver(iiwa, obstacles=cp.Sphere([0, 0, 1], 0.1))
    with pytest.raises(InvalidArgumentError, match="obstacles"):
        cp.IKSolver(iiwa, obstacles=[(0, 0, 1)])
    with pytest.raises(InvalidArgumentError, match="certify"):
        cp.IKSolver(iiwa, obstacles=[cp.Sphere([0, 0, 1], 0.1)], certify="mesh")


def test_local_constraints_from_a_colliding_configuration(iiwa):
    """The separating constraints (the paper's (45)-(48) extended to penetrating links), with a
    field that pulls the nodes across their plane, take a colliding position-only answer out of
    the obstacle in one convex solve."""
    p = np.array([0.45, 0.2, 0.55])
    free = cp.IKSolver(iiwa)
    res0 = free.solve(p)
    S, E = iiwa.nodes(res0.q)[:2]
    side = np.cross(p - S, [0.0, 0.0, 1.0])
    ball = cp.Sphere(E + 0.03 * side / np.linalg.norm(side), 0.05)
    assert independent_clearance(np.vstack([BASE, res0.nodes]), RADIUS, [ball]) < 0
    lc = col.separating_constraints(iiwa.nodes(res0.q), RADIUS, [ball], fixed=(0, 3), push=2e-3)
    sep = [r for r in lc.records if r["kind"] == "separating"]
    # both links through the ball get one plane of it, on the elbow (held S and tip: no slot)
    assert {r["link"] for r in sep} == {0, 1}
    assert all(np.allclose(r["witness_normal"], sep[0]["witness_normal"]) for r in sep)
    assert np.all(lc.plane_offset[[0, 3]] == col.INACTIVE_OFFSET)
    n = np.asarray(sep[0]["witness_normal"])
    res = free.solve(p, local=lc, q_prev=res0.q, field=-n)
    assert res.success
    assert lc.violation(iiwa.nodes(res.q)) <= 1e-6
    assert independent_clearance(np.vstack([BASE, iiwa.nodes(res.q)]), RADIUS, [ball]) > 0
    # with obstacles the solver itself finds a clear configuration too
    res = cp.IKSolver(iiwa, obstacles=[ball], link_radius=RADIUS).solve(p)
    check_success(iiwa, res, p, None, [ball])


@pytest.mark.parametrize("name", ["planar7", "cart9"])
def test_planar_and_cart_position_targets(name):
    robot = cp.load_robot(name)
    free = cp.IKSolver(robot)
    rng = np.random.default_rng(3)
    if name == "planar7":
        obstacles = [col.box_2d([30.0, 20.0], [3.0, 4.0]), col.box_2d([-4.0, 30.0], [3.0, 3.0]),
                     col.box_2d([15.0, -20.0], [5.0, 3.0])]
    else:  # spheres on the free answers of random targets
        obstacles = []
        while len(obstacles) < 3:
            f = free.solve(robot.ee_pose(robot.random_configuration(rng)).translation)
            if f.success:
                obstacles.append(cp.Sphere(f.nodes[3 + len(obstacles)], 2.5))
    solver = cp.IKSolver(robot, obstacles=obstacles, link_radius=0.5)
    targets = hard_targets(robot, free, obstacles, 400, 9, pose=False, radius=0.5)
    assert len(targets) >= 10
    solved = 0
    for p, _ in targets:
        res = solver.solve(p)
        if res.success:
            check_success(robot, res, p, None, obstacles, radius=0.5)
            solved += 1
        else:
            assert res.status == st.COLLISION
    print(f"{name}: {solved}/{len(targets)} hard position targets solved collision-free")
    assert solved >= 0.9 * len(targets)


def test_urdf_certification(iiwa, tmp_path):
    """Thin capsules (2 cm) miss the URDF's 6 cm cylinders: ``certify="urdf"`` still returns only
    configurations whose URDF collision geometry is clear (Pinocchio GeometryModel + coal)."""
    obstacles = held_out_scenes()["beam"]
    thin = cp.IKSolver(iiwa, obstacles=obstacles, link_radius=0.02)
    cert = cp.IKSolver(iiwa, obstacles=obstacles, link_radius=0.02, certify="urdf")
    check = col.UrdfCertifier(iiwa.model, iiwa.urdf, obstacles)
    rng = np.random.default_rng(4)
    caught = 0
    for _ in range(600):
        q = iiwa.random_configuration(rng)
        if check.check(q).distance <= 0:
            continue
        M = iiwa.ee_pose(q)
        a = thin.solve(M.translation, M.rotation)
        if not a.success or check.check(a.q).distance > 0:
            continue
        caught += 1
        b = cert.solve(M.translation, M.rotation)
        assert b.success, b.message
        assert check.check(b.q).distance > 0
        assert b.extras["urdf_min_distance"] > 0
        if caught >= 8:
            break
    assert caught >= 3
    bare = tmp_path / "bare.urdf"
    text = iiwa.urdf.read_text()
    import re

    bare.write_text(re.sub(r"<collision>.*?</collision>", "", text, flags=re.S))
    robot = cp.load_robot(str(bare))
    with pytest.raises(InvalidArgumentError, match="certify"):
        cp.IKSolver(robot, obstacles=obstacles, link_radius=0.06, certify="urdf")
    # no collision geometry: a capsule radius is needed, and the URDF geometry cannot be used
    with pytest.raises(InvalidArgumentError, match="link_radius"):
        cp.IKSolver(robot, obstacles=obstacles)
    with pytest.raises(InvalidArgumentError, match="geometry"):
        cp.IKSolver(robot, obstacles=obstacles, geometry="urdf")


def test_search_circle_on_known_functions():
    """The search on clearances with known zeros: the nearest admissible angle to 0, refined to
    the tolerance; and the certificate's measures covering the circle when none is."""
    # clear for |psi| > pi/3 (d = 0.5 - cos psi, Lipschitz 1)
    res = search_circle(lambda s: (0.5 - math.cos(s), 1, 0), lambda s: s, 1.0, tolerance=1e-9)
    assert res.found and abs(abs(res.psi) - math.pi / 3) < 1e-6
    # the joint limits allow psi < -1.2 only
    res = search_circle(lambda s: (0.5 - math.cos(s), 1, 0), lambda s: s if s < -1.2 else None,
                        1.0, tolerance=1e-9)
    assert res.found and abs(res.psi + 1.2) < 1e-3 and res.psi < -1.2
    # nothing clear: the measures cover the circle
    res = search_circle(lambda s: (-0.2 - 0.1 * math.cos(s), 2, 5), lambda s: s, 1.0)
    assert not res.found
    assert res.certified + res.stepped >= 2 * math.pi - 1e-9 and res.main_blocker() == (2, 5)
    # anchored: the arc of the anchor, towards 0
    d = lambda s: (math.sin(3 * s) ** 2 - 0.25, 1, 0)  # noqa: E731 - clear arcs around +-pi/3
    res = search_circle(d, lambda s: s, 3.0, anchor=2 * math.pi / 3 + 0.2, tolerance=1e-9)
    assert res.anchored and res.psi == pytest.approx(2 * math.pi / 3 + math.pi / 18, abs=1e-6)
