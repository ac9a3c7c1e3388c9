"""Tests of catenary_pin.obstacles: coal distances against independent computations, the local
constraints of Section 3.2 (Figure 17's two cases, 3-D), and the safety property that any node
motion satisfying the constraints keeps every link capsule clear of every obstacle."""

from __future__ import annotations

import json
import math

import coal
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.optimize import minimize, minimize_scalar
from scipy.spatial.transform import Rotation

from catenary_pin.errors import InvalidArgumentError
from catenary_pin.obstacles import (
    INACTIVE_OFFSET,
    INACTIVE_RADIUS,
    Box,
    Capsule,
    ConvexMesh,
    HalfSpace,
    Sphere,
    box_2d,
    halfplane,
    halfspace_from_dict,
    halfspace_violation,
    link_distance,
    local_constraints,
    min_distance,
    obstacle_from_dict,
)

# ----------------------------------------------------------------------------------------------
# Independent geometry (no coal)
# ----------------------------------------------------------------------------------------------


def _pad(p):
    p = np.asarray(p, dtype=float)
    return p if p.shape[-1] == 3 else np.append(p, 0.0)


def point_segment(p, a, b):
    """Exact distance from point p to segment a-b."""
    p, a, b = map(_pad, (p, a, b))
    v = b - a
    L2 = v @ v
    t = 0.0 if L2 == 0 else float(np.clip((p - a) @ v / L2, 0.0, 1.0))
    return float(np.linalg.norm(p - (a + t * v)))


def point_box_signed(p, box):
    """Exact signed distance from point p to a box (negative inside)."""
    q = box.rotation.T @ (_pad(p) - box.center)
    excess = np.abs(q) - box.half_extents
    outside = np.linalg.norm(np.maximum(excess, 0.0))
    return float(outside if outside > 0 else np.max(excess))


def minimise_along_segment(f, a, b, samples=2001):
    """min over t in [0, 1] of the convex function t -> f(a + t (b - a)): sampling + Brent."""
    a, b = _pad(a), _pad(b)
    ts = np.linspace(0.0, 1.0, samples)
    vals = [f(a + t * (b - a)) for t in ts]
    i = int(np.argmin(vals))
    lo, hi = ts[max(i - 1, 0)], ts[min(i + 1, samples - 1)]
    res = minimize_scalar(
        lambda t: f(a + t * (b - a)), bounds=(lo, hi), method="bounded", options={"xatol": 1e-13}
    )
    return float(min(res.fun, vals[i]))


def segment_box(a, b, r, box):
    """Exact distance when separated. When they overlap this is minus the depth of the deepest
    link point, an upper bound on the signed distance (minus the penetration depth)."""
    return minimise_along_segment(lambda p: point_box_signed(p, box), a, b) - r


def segment_sphere(a, b, r, sphere):
    return point_segment(sphere.center, a, b) - sphere.radius - r


def segment_capsule(a, b, r, cap):
    e = cap.half_length * cap.rotation[:, 2]
    return (
        minimise_along_segment(lambda p: point_segment(p, cap.center - e, cap.center + e), a, b)
        - cap.radius
        - r
    )


def segment_hull(a, b, r, vertices):
    """min ||a + t (b - a) - V^T w|| over t in [0, 1] and w in the simplex (SLSQP)."""
    a, b = _pad(a), _pad(b)
    V = np.asarray(vertices)
    k = V.shape[0]

    def f(z):
        x = a + z[0] * (b - a) - V.T @ z[1:]
        return x @ x

    best = math.inf
    for t0 in (0.0, 0.5, 1.0):
        z0 = np.concatenate([[t0], np.full(k, 1.0 / k)])
        res = minimize(
            f,
            z0,
            method="SLSQP",
            bounds=[(0, 1)] * (k + 1),
            constraints=[{"type": "eq", "fun": lambda z: z[1:].sum() - 1.0}],
            options={"ftol": 1e-16, "maxiter": 500},
        )
        best = min(best, res.fun)
    return math.sqrt(max(best, 0.0)) - r


def random_rotation(rng):
    return Rotation.from_quat(rng.normal(size=4)).as_matrix()


# ----------------------------------------------------------------------------------------------
# coal's conventions (the assumptions link_distance relies on)
# ----------------------------------------------------------------------------------------------


def _raw(g1, T1, g2, T2):
    req = coal.DistanceRequest()
    req.enable_signed_distance = True
    res = coal.DistanceResult()
    d = coal.distance(g1, T1, g2, T2, req, res)
    return d, np.array(res.getNearestPoint1()), np.array(res.getNearestPoint2()), res.normal


@pytest.mark.parametrize("offset", [2.0, 0.5])  # separated, penetrating
def test_coal_normal_points_from_first_to_second_and_points_are_world(offset):
    rng = np.random.default_rng(3)
    R, t = random_rotation(rng), rng.normal(size=3)
    cap = coal.Capsule(0.1, 2.0)  # full length 2, along local z
    box = coal.Box(1.0, 1.0, 1.0)
    T1 = coal.Transform3s(R, t)
    T2 = coal.Transform3s(R, t + R @ [offset, 0.0, 0.0])
    d, p1, p2, n = _raw(cap, T1, box, T2)
    assert d == pytest.approx(offset - 0.6, abs=1e-9)
    # A penetration's normal comes from coal's EPA, iterative with its own tolerance (it moved by
    # 7e-7 after other tests had run in the same process): the convention is the direction.
    tol = 1e-9 if offset > 0.6 else 1e-5
    np.testing.assert_allclose(n, R @ [1.0, 0.0, 0.0], atol=tol)  # from capsule towards box
    np.testing.assert_allclose(p2 - p1, d * n, atol=tol)
    assert R.T @ (p1 - t) == pytest.approx([0.1, 0.0, (R.T @ (p1 - t))[2]], abs=tol)
    assert (R.T @ (p2 - t))[0] == pytest.approx(offset - 0.5, abs=tol)  # box face, world frame


# ----------------------------------------------------------------------------------------------
# Distances against independent computations
# ----------------------------------------------------------------------------------------------


def _check_witness(w, a, b, r):
    assert np.linalg.norm(w.normal) == pytest.approx(1.0, abs=1e-12)
    np.testing.assert_allclose(
        w.point_on_link - w.point_on_obstacle, w.distance * w.normal, atol=1e-8
    )
    # point_on_link is on the capsule surface
    assert point_segment(w.point_on_link, a, b) == pytest.approx(r, abs=1e-8)


@pytest.mark.parametrize("dim", [2, 3])
@pytest.mark.parametrize("r", [0.0, 0.15])
def test_sphere_distance_matches_analytic(dim, r):
    rng = np.random.default_rng(10 + dim)
    worst = 0.0
    for _ in range(40):
        a, b = rng.uniform(-2, 2, size=(2, dim))
        c = _pad(rng.uniform(-2, 2, size=dim)) + (0 if dim == 3 else [0, 0, rng.uniform(-0.3, 0.3)])
        s = Sphere(c, rng.uniform(0.1, 1.0))
        w = link_distance(a, b, r, s)
        exact = segment_sphere(a, b, r, s)
        worst = max(worst, abs(w.distance - exact))
        _check_witness(w, a, b, r)
        assert np.linalg.norm(w.point_on_obstacle - s.center) == pytest.approx(s.radius, abs=1e-8)
    assert worst < 1e-9


@pytest.mark.parametrize("dim", [2, 3])
@pytest.mark.parametrize("r", [0.0, 0.1])
def test_box_distance_matches_independent(dim, r):
    rng = np.random.default_rng(20 + dim)
    worst, separated = 0.0, 0
    for _ in range(40):
        a, b = rng.uniform(-3, 3, size=(2, dim))
        if dim == 2:
            box = box_2d(rng.uniform(-2, 2, 2), rng.uniform(0.2, 1.0, 2), rng.uniform(-3, 3))
        else:
            box = Box(rng.uniform(-2, 2, 3), rng.uniform(0.2, 1.0, 3), random_rotation(rng))
        w = link_distance(a, b, r, box)
        ref = segment_box(a, b, r, box)
        _check_witness(w, a, b, r)
        assert point_box_signed(w.point_on_obstacle, box) == pytest.approx(0.0, abs=1e-8)
        if ref > 0:
            worst = max(worst, abs(w.distance - ref))
            separated += 1
        else:  # penetration depth >= depth of the deepest point of the link
            assert w.distance <= ref + 1e-9
    assert separated >= 10
    assert worst < 1e-8


def test_capsule_and_mesh_distance_match_independent():
    rng = np.random.default_rng(5)
    worst_cap = worst_mesh = worst_cube = 0.0
    for _ in range(15):
        a, b = rng.uniform(-3, 3, size=(2, 3))
        r = rng.uniform(0.0, 0.2)
        cap = Capsule(
            rng.uniform(-1, 1, 3),
            rng.uniform(0.1, 0.5),
            rng.uniform(0.2, 1.0),
            random_rotation(rng),
        )
        worst_cap = max(
            worst_cap, abs(link_distance(a, b, r, cap).distance - segment_capsule(a, b, r, cap))
        )
        V = rng.normal(size=(12, 3)) * 0.7
        d_mesh = link_distance(a, b, r, ConvexMesh(V)).distance
        if d_mesh > 0:  # the SLSQP reference is the unsigned distance
            worst_mesh = max(worst_mesh, abs(d_mesh - segment_hull(a, b, r, V)))
        # a cube given as a mesh must agree with the exact box distance
        box = Box(rng.uniform(-1, 1, 3), rng.uniform(0.2, 1.0, 3), random_rotation(rng))
        corners = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)])
        cube = ConvexMesh(box.center + (corners * box.half_extents) @ box.rotation.T)
        d_cube = link_distance(a, b, r, cube).distance
        d_box = link_distance(a, b, r, box).distance
        ref = segment_box(a, b, r, box)
        worst_cube = max(worst_cube, abs(d_cube - (ref if ref > 0 else d_box)))
    assert worst_cap < 1e-9
    assert worst_mesh < 1e-6  # limited by SLSQP, not by coal
    assert worst_cube < 1e-8


def test_zero_length_and_zero_radius_links():
    s = Sphere([3.0, 4.0, 0.0], 1.0)
    assert link_distance([0, 0], [0, 0], 0.0, s).distance == pytest.approx(4.0, abs=1e-12)
    assert link_distance([0, 0], [0, 0], 0.5, s).distance == pytest.approx(3.5, abs=1e-12)
    assert link_distance([0, 0, 0], [6, 8, 0], 0.0, s).distance == pytest.approx(-1.0, abs=1e-12)


def test_min_distance_is_the_minimum():
    rng = np.random.default_rng(8)
    nodes = np.cumsum(rng.uniform(-1, 1, size=(5, 3)), axis=0)
    obs = [Sphere(rng.uniform(-3, 3, 3), 0.3) for _ in range(4)]
    d, i, k = min_distance(nodes, 0.05, obs)
    brute = min(
        (segment_sphere(nodes[j], nodes[j + 1], 0.05, o), j, q)
        for j in range(4)
        for q, o in enumerate(obs)
    )
    assert d == pytest.approx(brute[0], abs=1e-9)
    assert (i, k) == brute[1:]
    assert min_distance(nodes, 0.05, []) == (math.inf, -1, -1)
    assert min_distance(nodes[:1], 0.05, obs) == (math.inf, -1, -1)


# ----------------------------------------------------------------------------------------------
# Figure 17 (2-D) and a 3-D case
# ----------------------------------------------------------------------------------------------

R_LINK = 0.1
MU = 1e-3


def _single_plane(lc, link):
    recs = [rec for rec in lc.records if rec["kind"] == "plane" and rec["link"] == link]
    assert len(recs) == 1
    return recs[0]


def test_figure17a_vertex_closest_plane_parallel_to_link():
    # a square turned by 45 deg, its lowest vertex at (2, 1), above the link (0, 0)-(4, 0)
    s = 0.5
    box = box_2d((2.0, 1.0 + s * math.sqrt(2.0)), (s, s), angle=math.pi / 4)
    nodes = np.array([[0.0, 0.0], [4.0, 0.0]])
    lc = local_constraints(nodes, R_LINK, [box], activation_distance=5.0, fixed=())
    rec = _single_plane(lc, 0)
    d = 1.0 - R_LINK
    assert rec["distance"] == pytest.approx(d, abs=1e-9)
    np.testing.assert_allclose(rec["point_on_obstacle"], [2.0, 1.0, 0.0], atol=1e-8)
    n = np.array(rec["normal"])
    assert n @ (nodes[1] - nodes[0]) == pytest.approx(0.0, abs=1e-9)  # parallel to the link
    np.testing.assert_allclose(n, [0.0, 1.0], atol=1e-9)
    # the paper's (47)-(48): the link's line y = 0 translated by d towards the obstacle
    assert rec["offset"] == pytest.approx(d - MU * d, abs=1e-8)
    for j, slot in ((0, 1), (1, 0)):
        np.testing.assert_allclose(lc.plane_normal[j, slot], n)
        assert lc.plane_offset[j, slot] == pytest.approx(rec["offset"])
    assert np.all(lc.ball_radius == INACTIVE_RADIUS)  # one obstacle: plane only


@pytest.mark.parametrize(
    "nodes",
    [
        np.array([[0.0, 0.0], [4.0, 0.0]]),  # link parallel to the closest edge
        np.array([[-1.0, -2.0], [2.0, 0.5]]),  # slanted link, endpoint closest to the edge
    ],
)
def test_figure17b_edge_closest_plane_is_edge_line(nodes):
    box = box_2d((2.5, 1.5), (1.5, 0.5))  # bottom edge on y = 1, x in [1, 4]
    lc = local_constraints(nodes, R_LINK, [box], activation_distance=5.0, fixed=())
    rec = _single_plane(lc, 0)
    d = 1.0 - float(np.max(nodes[:, 1])) - R_LINK
    assert rec["distance"] == pytest.approx(d, abs=1e-9)
    np.testing.assert_allclose(rec["normal"], [0.0, 1.0], atol=1e-9)
    # the edge's line y = 1 shifted by the link radius (and the small margin)
    assert rec["offset"] == pytest.approx(1.0 - R_LINK - MU * d, abs=1e-8)


def test_3d_plane_is_tangent_to_sphere_and_face_of_box():
    nodes = np.array([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [2.0, 0.0, 0.0]])
    sphere = Sphere([0.5, 0.0, 1.0], 0.4)  # closest to link 0, at (0.5, 0, 0.6)
    box = Box([2.0, -1.0, 0.0], [0.5, 0.5, 0.5], Rotation.from_euler("z", 0.0).as_matrix())
    lc = local_constraints(nodes, R_LINK, [sphere, box], activation_distance=10.0, fixed=())
    p0 = _single_plane(lc, 0)
    assert p0["obstacle"] == 0
    np.testing.assert_allclose(p0["normal"], [0.0, 0.0, 1.0], atol=1e-9)
    assert p0["offset"] == pytest.approx(0.6 - R_LINK - MU * p0["distance"], abs=1e-8)
    p1 = _single_plane(lc, 1)
    assert p1["obstacle"] == 1  # box face y = -0.5 at 0.5 - r, the sphere is farther
    np.testing.assert_allclose(p1["normal"], [0.0, -1.0, 0.0], atol=1e-9)
    assert p1["offset"] == pytest.approx(0.5 - R_LINK - MU * p1["distance"], abs=1e-8)
    # the other obstacle of each link is a ball on both of its nodes
    balls = {(rec["link"], rec["obstacle"]): rec for rec in lc.records if rec["kind"] == "ball"}
    assert set(balls) == {(0, 1), (1, 0)}
    d01 = link_distance(nodes[0], nodes[1], R_LINK, box).distance
    d10 = link_distance(nodes[1], nodes[2], R_LINK, sphere).distance
    assert lc.ball_radius[0] == pytest.approx((1 - MU) * d01)
    assert lc.ball_radius[1] == pytest.approx((1 - MU) * min(d01, d10))
    assert lc.ball_radius[2] == pytest.approx((1 - MU) * d10)


def test_balls_mode_matches_equations_39_40_and_fixed_nodes():
    rng = np.random.default_rng(4)
    nodes = np.array([[0.0, 0.0], [1.0, 0.5], [2.0, 0.2], [3.0, 1.0]])
    obs = [
        box_2d([1.5, 2.0], [0.4, 0.3]),
        Sphere([2.5, -1.0, 0.0], 0.5),
        box_2d([0.2, -1.2], [0.3, 0.3], angle=rng.uniform(0, 1)),
    ]
    act = 1.8
    lc = local_constraints(nodes, 0.05, obs, act, mode="balls", fixed=(0,))
    assert np.all(lc.plane_normal == 0) and np.all(lc.plane_offset == INACTIVE_OFFSET)
    d = np.array(
        [[link_distance(nodes[i], nodes[i + 1], 0.05, o).distance for o in obs] for i in range(3)]
    )
    for j in range(4):
        links = [i for i in (j - 1, j) if 0 <= i < 3]
        ds = [d[i, k] for i in links for k in range(3) if d[i, k] < act]
        want = INACTIVE_RADIUS if (j == 0 or not ds) else (1 - 1e-3) * min(ds)
        assert lc.ball_radius[j] == pytest.approx(want)
    assert all(0 not in rec["nodes"] for rec in lc.records)
    assert {(rec["link"], rec["obstacle"]) for rec in lc.records} == {
        (i, k) for i in range(3) for k in range(3) if d[i, k] < act
    }
    json.dumps(lc.records)


# ----------------------------------------------------------------------------------------------
# Fixed shapes, inactive slots
# ----------------------------------------------------------------------------------------------


@pytest.mark.parametrize("dim", [2, 3])
@pytest.mark.parametrize("mode", ["planes", "balls"])
def test_shapes_do_not_depend_on_the_data(dim, mode):
    m = 5
    nodes = np.zeros((m, dim))
    nodes[:, 0] = np.arange(m)
    near = [Sphere([1.5, 0.5, 0.0], 0.2), Sphere([3.0, -0.6, 0.0], 0.3)]
    far = [Sphere([100.0, 100.0, 0.0], 1.0)]
    for obs in ([], far, near, near + far):
        lc = local_constraints(nodes, 0.05, obs, 1.0, mode=mode)
        assert lc.ball_center.shape == (m, dim)
        assert lc.ball_radius.shape == (m,)
        assert lc.plane_normal.shape == (m, 2, dim)
        assert lc.plane_offset.shape == (m, 2)
        for a in (lc.ball_center, lc.ball_radius, lc.plane_normal, lc.plane_offset):
            assert a.dtype == np.float64 and np.all(np.isfinite(a))
        np.testing.assert_array_equal(lc.ball_center, nodes)
        assert lc.satisfied(nodes)  # the current configuration is feasible
        if obs in ([], far):
            assert lc.records == []


def test_inactive_slots_are_harmless():
    nodes = np.array([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [2.0, 0.0, 0.0]])
    lc = local_constraints(nodes, 0.1, [Sphere([50.0, 0, 0], 1.0)], 5.0)
    assert np.all(lc.ball_radius == INACTIVE_RADIUS)
    assert np.all(lc.plane_normal == 0) and np.all(lc.plane_offset == INACTIVE_OFFSET)
    anywhere = np.random.default_rng(0).uniform(-1e4, 1e4, size=(20, 3, 3))
    assert all(lc.satisfied(p) for p in anywhere)
    # base node (fixed by default) and the unused outer slots stay inactive when others are active
    lc = local_constraints(nodes, 0.1, [Sphere([1.0, 1.0, 0.0], 0.5)], 5.0)
    assert lc.ball_radius[0] == INACTIVE_RADIUS and np.all(lc.plane_normal[0] == 0)
    assert np.all(lc.plane_normal[2, 1] == 0) and lc.plane_offset[2, 1] == INACTIVE_OFFSET


def test_fixed_links_and_per_link_radii():
    nodes = np.array([[0.0, 0.0], [1.0, 0.0], [2.0, 0.0]])
    obs = [Sphere([0.5, 0.6, 0.0], 0.2), Sphere([1.5, -0.6, 0.0], 0.2)]
    lc = local_constraints(nodes, 0.05, obs, 5.0, fixed=range(3))
    assert lc.records == [] and np.all(lc.ball_radius == INACTIVE_RADIUS)
    lc = local_constraints(nodes, [0.05, 0.2], obs, 5.0, fixed=(0, -1))  # -1: the last node
    assert lc.ball_radius[2] == INACTIVE_RADIUS and np.all(lc.plane_normal[2] == 0)
    d = {(rec["link"], rec["obstacle"]): rec["distance"] for rec in lc.records}
    assert d[(0, 0)] == pytest.approx(0.6 - 0.2 - 0.05)
    assert d[(1, 1)] == pytest.approx(0.6 - 0.2 - 0.2)
    assert all(rec["nodes"] == [1] for rec in lc.records)


def test_planar_nodes_with_tilted_obstacle_use_the_3d_normal():
    # a box tilted out of the plane: the witness normal has a z component, the 2-D plane is the
    # trace of the 3-D supporting plane on z = 0 and stays valid (and feasible) for planar nodes
    R = Rotation.from_euler("xy", [0.6, 0.4]).as_matrix()
    box = Box([1.0, 1.2, 0.3], [0.6, 0.3, 0.4], R)
    nodes = np.array([[0.0, 0.0], [2.0, 0.0]])
    lc = local_constraints(nodes, 0.05, [box], 5.0, fixed=())
    rec = _single_plane(lc, 0)
    assert abs(rec["witness_normal"][2]) > 1e-3
    n, off = np.array(rec["normal"]), rec["offset"]
    assert np.all(nodes @ n <= off)
    # every point of the z = 0 plane on the allowed side is at distance >= r from the box
    rng = np.random.default_rng(0)
    pts = rng.uniform(-3, 3, size=(4000, 2))
    pts = pts[pts @ n <= off]
    assert min(point_box_signed(p, box) for p in pts) >= 0.05


# ----------------------------------------------------------------------------------------------
# Safety property: constraint-satisfying moves keep every capsule clear of every obstacle
# ----------------------------------------------------------------------------------------------


def _scenario(rng, dim):
    m = int(rng.integers(3, 7))
    steps = rng.normal(size=(m - 1, dim))
    steps /= np.linalg.norm(steps, axis=1, keepdims=True)
    nodes = np.vstack([np.zeros(dim), np.cumsum(steps, axis=0)])
    lo, hi = nodes.min(axis=0) - 1.0, nodes.max(axis=0) + 1.0
    obstacles = []
    for _ in range(int(rng.integers(2, 6))):
        c = rng.uniform(lo, hi)
        c3 = np.append(c, rng.uniform(-0.3, 0.3)) if dim == 2 else c
        kind = rng.integers(4)
        R = random_rotation(rng)
        if kind == 0:
            o = Sphere(c3, rng.uniform(0.1, 0.5))
        elif kind == 1:
            o = Box(c3, rng.uniform(0.1, 0.5, 3), R)
        elif kind == 2:
            o = Capsule(c3, rng.uniform(0.05, 0.3), rng.uniform(0.1, 0.5), R)
        else:
            o = ConvexMesh(c3 + rng.normal(size=(8, 3)) * 0.3)
        obstacles.append(o)
    return nodes, obstacles


def _max_step(lc, j, u):
    """Largest t with ball_center[j] + t u inside node j's ball and half-spaces (u unit)."""
    t = lc.ball_radius[j]
    c = lc.ball_center[j]
    for s in range(2):
        n, off = lc.plane_normal[j, s], lc.plane_offset[j, s]
        nu = n @ u
        if nu > 1e-15:
            t = min(t, (off - n @ c) / nu)
    return max(t, 0.0)


@settings(max_examples=100, deadline=None, database=None)
@given(
    seed=st.integers(0, 2**32 - 1),
    dim=st.sampled_from([2, 3]),
    mode=st.sampled_from(["planes", "balls"]),
    r=st.sampled_from([0.0, 0.03, 0.1]),
    activation=st.sampled_from([math.inf, 0.6]),
)
def test_satisfying_moves_stay_collision_free(seed, dim, mode, r, activation):
    rng = np.random.default_rng(seed)
    nodes, obstacles = _scenario(rng, dim)
    # keep obstacles that leave the current configuration collision-free
    obstacles = [o for o in obstacles if min_distance(nodes, r, [o])[0] > 1e-3]
    lc = local_constraints(nodes, r, obstacles, activation, mode=mode, fixed=(0,))
    assert lc.violation(nodes) <= 1e-12
    m = nodes.shape[0]
    # inactive obstacles are only safe for moves shorter than the activation distance
    cap = min(3.0, 0.999 * activation)
    for _ in range(8):
        new = nodes.copy()
        for j in range(1, m):
            u = rng.normal(size=dim)
            u /= np.linalg.norm(u)
            frac = 1.0 if rng.random() < 0.4 else rng.random()  # boundary or interior
            new[j] = nodes[j] + frac * min(_max_step(lc, j, u), cap) * u
        assert lc.violation(new) <= 1e-9
        assert min_distance(new, r, obstacles)[0] >= -1e-9


# ----------------------------------------------------------------------------------------------
# Half-spaces
# ----------------------------------------------------------------------------------------------


def test_halfplane_and_halfspace():
    h = halfplane(3.0, 4.0, -10.0)  # 3x + 4y - 10 <= 0
    np.testing.assert_allclose(h.normal, [0.6, 0.8])
    assert h.offset == pytest.approx(2.0)
    pts = np.array([[0.0, 0.0], [2.0, 1.0], [10.0, 10.0]])
    np.testing.assert_array_equal(h.contains(pts), 3 * pts[:, 0] + 4 * pts[:, 1] - 10 <= 0)
    assert h.contains([0.0, 0.0]) is True
    assert h.contains([2.0, 1.0, 7.0]) is True  # 3-D point, vertical half-space
    h3 = HalfSpace([0.0, 0.0, 2.0], 1.0)  # z <= 0.5
    assert h3.offset == pytest.approx(0.5)
    assert h3.contains([[5.0, 5.0]]).tolist() == [True]  # planar point at z = 0
    assert halfspace_violation(pts, [h]) == pytest.approx((3 * 10 + 4 * 10 - 10) / 5)
    assert halfspace_violation(pts[:1], [h, h3]) == pytest.approx(-0.5)
    assert halfspace_violation(pts, []) == -math.inf
    assert halfspace_from_dict(json.loads(json.dumps(h.to_dict()))) == h


# ----------------------------------------------------------------------------------------------
# Serialisation and validation
# ----------------------------------------------------------------------------------------------


def test_to_dict_round_trip():
    R = Rotation.from_euler("xyz", [0.1, 0.2, 0.3]).as_matrix()
    obs = [
        Box([1, 2, 3], [0.1, 0.2, 0.3], R),
        Sphere([0, 0, 0], 1.0),
        Capsule([1, 0, 0], 0.2, 0.5, R),
        ConvexMesh(np.random.default_rng(0).normal(size=(10, 3))),
        box_2d([1, 1], [0.5, 0.2], angle=0.3),
    ]
    for o in obs:
        d = json.loads(json.dumps(o.to_dict()))
        assert d["type"] in ("box", "sphere", "capsule", "mesh")
        assert obstacle_from_dict(d) == o
        assert isinstance(o.geometry, coal.CollisionGeometry)
        assert isinstance(o.transform, coal.Transform3s)
    assert set(obs[0].to_dict()) == {"type", "center", "half_extents", "rotation"}
    assert set(obs[2].to_dict()) == {"type", "center", "radius", "half_length", "rotation"}
    with pytest.raises(AttributeError):
        obs[1].radius = 2.0  # frozen


FLAT = [[0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 0]]  # crashes coal's own convexHull
REFLECTION = np.diag([1.0, 1.0, -1.0])
NODES = np.array([[0.0, 0.0], [1.0, 0.0], [2.0, 0.0]])
S = Sphere([1.0, 1.0, 0.0], 0.5)


@pytest.mark.parametrize(
    ("call", "argument"),
    [
        (lambda: Box([0, 0, np.nan], [1, 1, 1]), "center"),
        (lambda: Box([0, 0], [1, 1, 1]), "center"),
        (lambda: Box([0, 0, 0], [1, -1, 1]), "half_extents"),
        (lambda: Box([0, 0, 0], [1, 1, 1], REFLECTION), "rotation"),
        (lambda: Box([0, 0, 0], [1, 1, 1], 1.001 * np.eye(3)), "rotation"),
        (lambda: Sphere([0, 0, 0], 0.0), "radius"),
        (lambda: Sphere([0, 0, 0], math.inf), "radius"),
        (lambda: Sphere([0, 0, 0], "big"), "radius"),
        (lambda: Capsule([0, 0, 0], 0.1, -1.0), "half_length"),
        (lambda: Capsule([0, 0, 0], 0.1, 1.0, np.ones((3, 3))), "rotation"),
        (lambda: ConvexMesh(FLAT), "vertices"),
        (lambda: ConvexMesh([[0, 0, 0], [1, 0, 0], [0, 1, 0]]), "vertices"),
        (lambda: ConvexMesh(np.zeros((5, 2))), "vertices"),
        (lambda: HalfSpace([0, 0], 1.0), "normal"),
        (lambda: HalfSpace([1, 0, 0, 0], 1.0), "normal"),
        (lambda: HalfSpace([1, 0], math.nan), "offset"),
        (lambda: box_2d([0, 0], [1, 0]), "half_extents_xy"),
        (lambda: box_2d([0, 0], [1, 1], thickness=0.0), "thickness"),
        (lambda: link_distance([0, 0], [1, 0], -0.1, S), "link_radius"),
        (lambda: link_distance([0, 0], [1, 0, 0], 0.1, S), "b"),
        (lambda: link_distance([0, 0], [1, 0], 0.1, "sphere"), "obstacle"),
        (lambda: local_constraints(np.zeros((3, 4)), 0.1, [S], 1.0), "nodes"),
        (lambda: local_constraints([[0, 0], [np.inf, 0]], 0.1, [S], 1.0), "nodes"),
        (lambda: local_constraints(NODES, [0.1], [S], 1.0), "link_radius"),
        (lambda: local_constraints(NODES, 0.1, S, 1.0), "obstacles"),
        (lambda: local_constraints(NODES, 0.1, [S], 0.0), "activation_distance"),
        (lambda: local_constraints(NODES, 0.1, [S], 1.0, mode="cones"), "mode"),
        (lambda: local_constraints(NODES, 0.1, [S], 1.0, margin=1.0), "margin"),
        (lambda: local_constraints(NODES, 0.1, [S], 1.0, fixed=(3,)), "fixed"),
        (lambda: local_constraints(NODES, 0.1, [S], 1.0, fixed=(0.5,)), "fixed"),
        # penetrating configuration: link 0 touches the sphere's inside
        (lambda: local_constraints(NODES, 0.6, [S], 1.0), "nodes"),
        (lambda: min_distance([[0, 0], [1, math.nan]], 0.1, [S]), "nodes"),
        (lambda: halfspace_violation(NODES, [S]), "halfspaces"),
        (lambda: obstacle_from_dict({"type": "cone"}), "data"),
        (lambda: obstacle_from_dict({"type": "sphere", "center": [0, 0, 0]}), "data"),
    ],
)
def test_invalid_arguments_raise(call, argument):
    with pytest.raises(InvalidArgumentError) as info:
        call()
    assert info.value.argument == argument
    assert isinstance(info.value, ValueError)
