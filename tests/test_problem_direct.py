"""DirectNodeProblem (Clarabel assembled by hand) against NodeProblem (cvxpy), shape by shape."""

from __future__ import annotations

import ast
import itertools
import time
import zlib
from pathlib import Path

import numpy as np
import pytest

from catenary_pin.errors import InvalidArgumentError
from catenary_pin.nodes.clarabel_problem import DirectNodeProblem
from catenary_pin.nodes.constraints import INACTIVE_RADIUS
from catenary_pin.nodes.cvxpy_problem import NodeProblem
from catenary_pin.nodes.shape import NodeSolution, ProblemShape

ROOT = Path(__file__).resolve().parents[1]
FEAS_TOL = 1e-6  # constraint violation allowed, relative to the link lengths
# An interior point at tolerance 1e-8 fixes the objective to ~1e-8 but the nodes only to
# ~sqrt(1e-8) where the optimum is weakly determined (a link just taut, a tangent ball): the
# nodes are compared loosely, the objective and feasibility tightly.
NODE_TOL = 1e-3  # observed: median 8e-6, max 2e-4 over 760 random instances
OBJ_TOL = 1e-6


# --- random feasible instances ----------------------------------------------------------------
def _unit(rng, d, k=None):
    v = rng.normal(size=(d,) if k is None else (k, d))
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


def _chain(rng, lengths, d, start):
    """A configuration with every link strictly shorter than its length."""
    pts = [np.asarray(start, float)]
    for r in lengths:
        pts.append(pts[-1] + rng.uniform(0.5, 0.95) * r * _unit(rng, d))
    return np.array(pts)


def _instance(rng, shape: ProblemShape, kind: str = "feasible"):
    """Keyword arguments of ``solve`` and the constraint data, around a known configuration."""
    d, m = shape.dim, shape.n_nodes
    L = np.asarray(shape.lengths)
    base = rng.normal(size=d)
    kw: dict = {"field": rng.normal(size=(m, d)) * rng.choice([0.1, 1.0, 10.0])}
    s0 = 0.0
    if shape.base == "track":
        u = _unit(rng, d)
        lo, hi = sorted(rng.uniform(-2.0, 2.0, size=2))
        s0 = rng.uniform(lo, hi)
        kw.update(track_direction=u, track_bounds=(lo, hi), centring=rng.uniform(0.0, 2.0))
    Q = _chain(rng, L, d, base + s0 * (kw["track_direction"] if shape.base == "track" else 0.0))
    kw["base"] = base
    kw["target"] = Q[-1] + (0.3 * rng.normal(size=d) if shape.target != "equal" else 0.0)
    if shape.target == "soft":
        kw["soft_weight"] = rng.uniform(0.2, 3.0)
    kw["fixed"] = {k: Q[k].copy() for k in shape.fixed}
    free = list(shape.free)
    hs = None
    if shape.n_halfspaces:
        k = rng.integers(0, shape.n_halfspaces + 1)  # slots partially used
        normals = _unit(rng, d, k)
        offsets = np.array([max(n @ Q[i] for i in free) + rng.uniform(0.0, 0.2) for n in normals])
        hs = (normals, offsets)
    local = None
    if shape.obstacle_slots:
        kp = shape.planes_per_node
        center = np.zeros((m, d))
        radius = np.full(m, INACTIVE_RADIUS)
        pn = np.zeros((m, kp, d))
        po = np.ones((m, kp))
        for i in free:
            if rng.random() < 0.7:  # an active ball around the known node
                rho = rng.uniform(0.2, 1.0) * L.mean()
                center[i] = Q[i] + rng.uniform(0.0, 0.9) * rho * _unit(rng, d)
                radius[i] = rho
            for j in range(kp):
                if rng.random() < 0.6:  # an active plane through a point near the known node
                    n = _unit(rng, d)
                    pn[i, j], po[i, j] = n, n @ Q[i] + rng.uniform(0.0, 0.3)
        local = (center, radius, pn, po)
    reach = L.sum()
    if kind == "far_target":
        kw["target"] = base + (reach * 1.05 + 0.1 + 2.0 * abs(s0)) * _unit(rng, d)
        if shape.base == "track":
            kw["track_bounds"] = (-0.01, 0.01)
    elif kind == "far_fixed":
        k = shape.fixed[0]
        kw["fixed"][k] = base + (L[:k].sum() * 1.2 + 0.1) * _unit(rng, d)
        if shape.base == "track":
            kw["track_bounds"] = (-0.01, 0.01)
    elif kind == "far_ball":
        i = free[-1]
        local[0][i] = base + 3.0 * reach * _unit(rng, d)
        local[1][i] = 0.1 * L.mean()
        if shape.base == "track":
            kw["track_bounds"] = (-0.01, 0.01)
    return kw, hs, local


def _configure(problem, hs, local):
    problem.reset_constraints()
    if hs is not None:
        problem.set_halfspaces(*hs)
    if local is not None:
        problem.set_local(*local)


def _violation(shape, kw, hs, local, sol: NodeSolution) -> float:
    """Largest constraint violation of a solution of the direct problem."""
    P, d = sol.nodes, shape.dim
    v = [np.max(-sol.link_slack)]
    if shape.base == "fixed":
        v.append(np.abs(P[0] - kw["base"]).max())
    else:
        v.append(np.abs(P[0] - kw["base"] - sol.track * kw["track_direction"]).max())
        lo, hi = kw["track_bounds"]
        v += [lo - sol.track, sol.track - hi]
    for k in shape.fixed:
        v.append(np.abs(P[k] - kw["fixed"][k]).max())
    if shape.target == "equal":
        v.append(np.abs(P[-1] - kw["target"]).max())
    for i in shape.free:
        if hs is not None and len(hs[1]):
            v.append(np.max(hs[0] @ P[i] - hs[1]))
        if local is not None:
            v.append(np.linalg.norm(P[i] - local[0][i]) - local[1][i])
            v.append(np.max(local[2][i] @ P[i] - local[3][i]))
    assert P.shape == (shape.n_nodes, d)
    return float(max(v))


SHAPES = []
for dim, target, base, fixed, nh, obs in itertools.product(
    (2, 3), ("equal", "soft", "free"), ("fixed", "track"), (False, True), (0, 3), (False, True)
):
    if nh and obs:
        continue  # keeps the test short: each alone, and together in the mixed shapes below
    n_links = 5 if fixed else 4
    SHAPES.append((dim, target, base, (2,) if fixed else (), nh, obs, n_links))
SHAPES += [(3, "soft", "track", (2,), 2, True, 6), (2, "equal", "fixed", (3,), 2, True, 7),
           (3, "free", "fixed", (), 1, True, 2), (2, "equal", "fixed", (), 0, False, 1)]


def _shape(rng, dim, target, base, fixed, nh, obs, n_links):
    lengths = tuple(float(x) for x in rng.uniform(0.5, 1.5, size=n_links))
    return ProblemShape(dim=dim, lengths=lengths, target=target, base=base, fixed=fixed,
                        n_halfspaces=nh, obstacle_slots=obs, planes_per_node=2)


def _compare(shape, a: NodeProblem, b: DirectNodeProblem, kw, hs, local, stats=None):
    _configure(a, hs, local)
    _configure(b, hs, local)
    s1 = a.solve(**kw)
    s2 = b.solve(**kw)
    assert s2.status == s1.status, (s1.message, s2.message)
    assert s2.backend == "clarabel_direct"
    if s1.status != "optimal":
        assert s2.nodes is None
        return s1.status
    L = max(shape.lengths)
    assert _violation(shape, kw, hs, local, s2) <= FEAS_TOL * L
    scale = 1.0 + np.abs(kw["field"]).sum() * sum(shape.lengths)
    assert abs(s2.objective - s1.objective) <= OBJ_TOL * scale
    diff = np.abs(s2.nodes - s1.nodes).max() / L
    assert diff <= NODE_TOL
    np.testing.assert_allclose(s2.link_slack, shape.lengths - np.linalg.norm(
        np.diff(s2.nodes, axis=0), axis=1))
    if shape.base == "track":
        assert abs(s2.track - s1.track) <= NODE_TOL * L
    if stats is not None:
        stats.append(diff)
    return "optimal"


@pytest.mark.parametrize("spec", SHAPES, ids=lambda s: "-".join(map(str, s)))
def test_same_solutions_as_cvxpy(spec):
    rng = np.random.default_rng(zlib.crc32(repr(spec).encode()))
    shape = _shape(rng, *spec)
    a, b = NodeProblem(shape), DirectNodeProblem(shape)
    assert b.shape is shape and np.array_equal(b.lengths, a.lengths)
    indices, indptr = b.A.indices, b.A.indptr
    idx_copy, ptr_copy = indices.copy(), indptr.copy()
    builds = DirectNodeProblem.solver_builds
    seen, diffs = set(), []
    kinds = ["feasible"] * 5
    if shape.target == "equal":
        kinds.append("far_target")
    if shape.fixed:
        kinds.append("far_fixed")
    if shape.obstacle_slots:
        kinds.append("far_ball")
    for kind in kinds:
        kw, hs, local = _instance(rng, shape, kind)
        status = _compare(shape, a, b, kw, hs, local, diffs)
        seen.add((kind, status))
        if kind == "feasible":
            assert status == "optimal"
        else:
            assert status == "infeasible"
    # the pattern is fixed per shape: same arrays, same values, the solver updated in place
    assert b.A.indices is indices and b.A.indptr is indptr
    np.testing.assert_array_equal(b.A.indices, idx_copy)
    np.testing.assert_array_equal(b.A.indptr, ptr_copy)
    assert DirectNodeProblem.solver_builds == builds


def test_double_equality_and_constant_links():
    """A node held twice (fixed and the equality target) and a link between two held nodes."""
    rng = np.random.default_rng(7)
    shape = ProblemShape(dim=3, lengths=(1.0, 0.8, 0.7), target="equal", fixed=(1, 3))
    a, b = NodeProblem(shape), DirectNodeProblem(shape)
    Q = _chain(rng, shape.lengths, 3, np.zeros(3))
    kw = {"field": rng.normal(size=(4, 3)), "base": Q[0], "target": Q[3],
          "fixed": {1: Q[1], 3: Q[3]}}
    assert _compare(shape, a, b, kw, None, None) == "optimal"
    kw["fixed"] = {1: Q[1], 3: Q[3] + 0.1}  # contradicts the target
    assert _compare(shape, a, b, kw, None, None) == "infeasible"
    kw["fixed"] = {1: Q[0] + [1.5, 0, 0], 3: Q[3]}  # the held link 0-1 is too long
    assert _compare(shape, a, b, kw, None, None) == "infeasible"


def test_rebuild_matches_in_place_update():
    rng = np.random.default_rng(3)
    shape = ProblemShape(dim=3, lengths=(1.0, 0.9, 0.8, 0.7), target="soft", base="track",
                         n_halfspaces=2, obstacle_slots=True)
    b1, b2 = DirectNodeProblem(shape), DirectNodeProblem(shape)
    b2.in_place_update = False
    before = DirectNodeProblem.solver_builds
    for _ in range(5):
        kw, hs, local = _instance(rng, shape)
        _configure(b1, hs, local)
        _configure(b2, hs, local)
        s1, s2 = b1.solve(**kw), b2.solve(**kw)
        assert s1.status == s2.status == "optimal"
        assert abs(s1.objective - s2.objective) <= 1e-7 * (1 + abs(s1.objective))
        np.testing.assert_allclose(s1.nodes, s2.nodes, atol=NODE_TOL)
    assert DirectNodeProblem.solver_builds == before + 5  # only the rebuilding one


def test_interface_errors():
    shape = ProblemShape(dim=2, lengths=(1.0, 1.0), n_halfspaces=1)
    with pytest.raises(InvalidArgumentError):
        DirectNodeProblem(ProblemShape(dim=4, lengths=(1.0,)))
    with pytest.raises(InvalidArgumentError):
        DirectNodeProblem(ProblemShape(dim=2, lengths=(1.0,), target="nope"))
    b = DirectNodeProblem(shape)
    with pytest.raises(InvalidArgumentError):
        b.set_halfspaces(np.ones((2, 2)), np.ones(2))
    with pytest.raises(InvalidArgumentError):
        b.set_local(np.zeros((3, 2)), np.ones(3), np.zeros((3, 2, 2)), np.ones((3, 2)))
    sol = b.solve(np.zeros((3, 2)), np.zeros(2), np.array([1.5, 0.0]))
    assert sol.status == "optimal" and sol.backend == "clarabel_direct"
    np.testing.assert_allclose(sol.nodes[-1], [1.5, 0.0])


def test_no_cvxpy_in_source():
    tree = ast.parse((ROOT / "catenary_pin" / "nodes" / "clarabel_problem.py").read_text())
    names = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names |= {a.name for a in node.names}
        elif isinstance(node, ast.ImportFrom):
            names.add(node.module or "")
    assert not any(n.split(".")[0] == "cvxpy" or n == "backends" for n in names), names


def _median_time(problem, instances, repeat=3):
    times = []
    for _ in range(repeat):
        for kw in instances:
            t0 = time.perf_counter()
            sol = problem.solve(**kw)
            times.append(time.perf_counter() - t0)
            assert sol.status == "optimal"
    return float(np.median(times))


def test_timing_report():
    rng = np.random.default_rng(11)
    cases = {
        "planar 7-link, equality target": ProblemShape(dim=2, lengths=(1.0,) * 7),
        "S-R-S 3 nodes, equality target": ProblemShape(dim=3, lengths=(0.4, 0.4)),
    }
    print()
    for name, shape in cases.items():
        instances = [_instance(rng, shape)[0] for _ in range(30)]
        a, b = NodeProblem(shape), DirectNodeProblem(shape)
        c = DirectNodeProblem(shape)
        c.in_place_update = False
        ta, tb, tc = (_median_time(p, instances) for p in (a, b, c))
        print(f"{name}: NodeProblem {ta * 1e3:.3f} ms, DirectNodeProblem {tb * 1e3:.3f} ms "
              f"(in-place update; rebuild per solve {tc * 1e3:.3f} ms), x{ta / tb:.1f}")


@pytest.mark.parametrize("make", ["direct", "cvxpy"])
def test_violation_with_every_node_held(make):
    """A one-link stretch between two held nodes has no free node: its constraints hold
    vacuously (the held-node stage builds such problems; this once raised a numpy ValueError)."""
    shape = ProblemShape(dim=3, lengths=(1.0,), n_halfspaces=4, obstacle_slots=True)
    prob = DirectNodeProblem(shape) if make == "direct" else NodeProblem(shape)
    prob.set_halfspaces(np.array([[0.0, 0.0, 1.0]]), np.array([0.5]))
    assert prob.violation(np.array([[0.0, 0.0, 0.0], [0.0, 0.0, 1.0]])) == -np.inf
