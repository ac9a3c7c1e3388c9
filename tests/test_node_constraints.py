"""Node-specific fields (Remark 1) and general linear constraints on the nodes (eq. (9)-(10)).

Remark 1: ``field=`` takes one row per node of ``robot.nodes(q)``; rows of held nodes are ignored
and equal rows give exactly the single-field answer (closed forms and compiled paths included).
Eq. (10): :class:`~catenary_pin.nodes.constraints.NodeConstraint` rows ("node k on a plane",
"node k's x = c", couplings) in both convex problems; a solve succeeds only when the FK nodes
satisfy them.
"""

from __future__ import annotations

import numpy as np
import pytest
from conftest import robot

import catenary_pin as cp
from catenary_pin.errors import InvalidArgumentError
from catenary_pin.nodes.clarabel_problem import DirectNodeProblem
from catenary_pin.nodes.constraints import NodeConstraint, stack_node_constraints
from catenary_pin.nodes.cvxpy_problem import NodeProblem
from catenary_pin.nodes.shape import ProblemShape


def _targets(r, n, seed, rotation=False):
    rng = np.random.default_rng(seed)
    for _ in range(n):
        M = r.ee_pose(r.random_configuration(rng))
        p = M.translation if r.kind != "planar" else r.structure.plane.to_plane(M.translation)
        yield p, (M.rotation if rotation else None)


# --- Remark 1: node-specific fields -----------------------------------------------------------
@pytest.mark.parametrize("name, c, rotation", [
    ("planar7", (0.3, 1.0), False),
    ("planar7", (-0.5, 1.0), True),
    ("pa10", (0.2, -0.1, -1.0), False),
    ("pa10", (0.2, -0.1, -1.0), True),
    ("cart9", (0.1, 0.0, 1.0), False),
])
def test_equal_rows_give_exactly_the_single_field_answer(name, c, rotation):
    r = robot(name)
    solver = cp.IKSolver(r)
    c = np.asarray(c, dtype=float)
    m = r.nodes(r.neutral()).shape[0]
    same = np.tile(c, (m, 1))
    held_rows = same.copy()  # rows of nodes every solve holds (the base, the tip) are ignored
    held_rows[-1] = -3 * c
    if r.kind != "cart":
        held_rows[0] = 7 * c
    for p, R in _targets(r, 25, 4, rotation):
        a = solver.solve(p, R, field=c)
        for F in (same, held_rows):
            b = solver.solve(p, R, field=F)
            assert (a.status, a.success) == (b.status, b.success)
            np.testing.assert_array_equal(a.q, b.q)


def test_per_node_option_field_equals_the_per_solve_field():
    r = robot("planar7")
    F = np.tile([0.0, 1.0], (8, 1))
    F[2:5] = [1.0, 0.4]
    a = cp.IKSolver(r, field=F)
    b = cp.IKSolver(r)
    for p, _ in _targets(r, 10, 2):
        np.testing.assert_array_equal(a.solve(p).q, b.solve(p, field=F).q)


def _cost(F, nodes):
    return float(np.sum(F * nodes))


@pytest.mark.parametrize("name", ["planar7", "pa10"])
def test_per_node_fields_are_the_convex_optimum(name):
    """Different rows: the closed forms (the dual equilibrium) and the cvxpy problem find the same
    optimum of the node-specific cost (the compiled S-R-S path is bypassed)."""
    r = robot(name)
    if name == "planar7":
        F = np.tile([0.0, 1.0], (8, 1))
        F[1:4] = [1.0, 0.2]
        F[4:7] = [-1.0, 0.2]
    else:
        F = np.array([[0, 0, 0], [0.5, 0, -1], [-0.5, 0.2, -1], [0, 0, 0.0]])
    auto, cvx = cp.IKSolver(r), cp.IKSolver(r, backend="clarabel")
    n = 0
    for p, _ in _targets(r, 30, 9):
        a, b = auto.solve(p, field=F), cvx.solve(p, field=F)
        assert a.success == b.success
        if not a.success:
            continue
        n += 1
        na, nb = a.extras["node_solution"], b.extras["node_solution"]
        if r.kind == "planar":  # node solutions are world points; the field is in plane coordinates
            na, nb = r.structure.plane.to_plane(na), r.structure.plane.to_plane(nb)
        Fm = F[: len(na)]
        scale = r.reach * float(np.abs(F).sum())
        assert _cost(Fm, na) <= _cost(Fm, nb) + 1e-6 * scale
        np.testing.assert_allclose(na, nb, atol=1e-4 * r.reach)
    assert n >= 20


def test_per_node_fields_shape_the_arm():
    """Remark 1 / Fig. 4: pulling the middle nodes the other way bends the chain there."""
    r = robot("planar7")
    solver = cp.IKSolver(r)
    p = np.array([30.0, 20.0])
    up = solver.solve(p, field=[0.0, 1.0])
    F = np.tile([0.0, 1.0], (8, 1))
    F[3:5] = [0.0, -1.0]
    bent = solver.solve(p, field=F)
    assert up.success and bent.success
    y_up = r.structure.plane.to_plane(up.nodes)[:, 1]
    y_bent = r.structure.plane.to_plane(bent.nodes)[:, 1]
    assert y_bent[3:5].mean() > y_up[3:5].mean()  # pulled along minus the field: up


def test_bad_per_node_fields_are_refused():
    r = robot("planar7")
    solver = cp.IKSolver(r)
    with pytest.raises(InvalidArgumentError, match="field"):
        solver.solve([30.0, 20.0], field=np.ones((5, 2)))
    with pytest.raises(InvalidArgumentError, match="field"):
        solver.solve([30.0, 20.0], field=np.zeros((8, 2)))
    F = np.ones((8, 2))
    F[3, 0] = np.nan
    with pytest.raises(InvalidArgumentError, match="field"):
        solver.solve([30.0, 20.0], field=F)
    with pytest.raises(InvalidArgumentError, match="field"):
        cp.IKSolver(r, field=np.ones((3, 2)))


# --- eq. (9)-(10): linear constraints on the nodes ------------------------------------------
def test_both_problems_agree_on_node_constraints():
    cons = [NodeConstraint(2, (1, 0), 0.3, "=="), NodeConstraint(3, (0, 1), -0.2, "<="),
            NodeConstraint((1, 4), [(0, 1), (0, -1)], 0.0, "==")]
    rows = stack_node_constraints(cons, 6, 2, 6)
    shape = ProblemShape(2, (1.0,) * 5, n_node_eq=len(rows[1]), n_node_ineq=len(rows[3]))
    c = np.tile([0.3, 1.0], (6, 1))
    sols = []
    for P in (DirectNodeProblem(shape), NodeProblem(shape)):
        P.set_node_constraints(*rows)
        sol = P.solve(c, np.zeros(2), np.array([2.0, 1.0]))
        assert sol.status == "optimal" and P.violation(sol.nodes) <= 1e-7
        sols.append(sol)
    np.testing.assert_allclose(sols[0].nodes, sols[1].nodes, atol=1e-5)
    assert sols[0].nodes[2, 0] == pytest.approx(0.3, abs=1e-7)
    # A held node outside its constraint: both problems certify infeasibility.
    shape2 = ProblemShape(2, (1.0,) * 5, fixed=(2,), n_node_eq=len(rows[1]),
                          n_node_ineq=len(rows[3]))
    for P in (DirectNodeProblem(shape2), NodeProblem(shape2)):
        P.set_node_constraints(*rows)
        bad = P.solve(c, np.zeros(2), np.array([2.0, 1.0]), fixed={2: np.array([0.5, 0.5])})
        assert bad.status == "infeasible"


@pytest.mark.parametrize("backend", ["auto", "clarabel", "clarabel_direct"])
def test_planar7_node_on_a_line_and_below_a_height(backend):
    r = robot("planar7")
    cons = [NodeConstraint(3, (1, 0), 15.0, "=="), NodeConstraint(5, (0, 1), 20.0, "<=")]
    solver = cp.IKSolver(r, backend=backend, node_constraints=cons)
    free = cp.IKSolver(r, backend=backend)
    n = 0
    for p, _ in _targets(r, 40, 1):
        res = solver.solve(p)
        if res.success:
            n += 1
            P = r.nodes(res.q)
            assert abs(P[3, 0] - 15.0) <= 1e-5 * r.reach and P[5, 1] <= 20.0 + 1e-5 * r.reach
            assert res.position_error <= solver.pos_tol
        else:
            assert res.status in ("infeasible", "inadmissible", "joint_limits"), res.status
    assert n >= 25
    # The unconstrained answer does not satisfy them: the constraint is what moved the nodes.
    p = np.array([30.0, 20.0])
    P0 = r.nodes(free.solve(p).q)
    assert abs(P0[3, 0] - 15.0) > 1.0
    P1 = r.nodes(solver.solve(p).q)
    assert abs(P1[3, 0] - 15.0) < 1e-5 * r.reach


def test_coupling_constraint_and_tip_certificate():
    r = robot("planar7")
    level = cp.IKSolver(r, node_constraints=[((2, 5), [(0, 1), (0, -1)], 0.0, "==")])
    res = level.solve([30.0, 20.0])
    assert res.success
    P = r.nodes(res.q)
    assert P[2, 1] == pytest.approx(P[5, 1], abs=1e-5 * r.reach)
    # A constraint the target itself violates: a certificate, not a search.
    tip = cp.IKSolver(r, node_constraints=[(-1, (1, 0), 10.0, "<=")])
    res = tip.solve([30.0, 20.0])
    assert res.status == "infeasible" and not res.success


@pytest.mark.parametrize("rotation", [False, True])
def test_pa10_elbow_on_a_plane(rotation):
    """"Node 1 (the elbow) at height z = 0.6": the closed forms (elbow circle, dual, compiled
    kernel) are bypassed, the held-node search meets the plane exactly."""
    r = robot("pa10")
    z = 0.6
    solver = cp.IKSolver(r, node_constraints=[NodeConstraint(1, (0, 0, 1), z, "==")])
    assert solver.strategy.kernel is None
    n = 0
    for p, R in _targets(r, 30, 6, rotation):
        res = solver.solve(p, R)
        if res.success:
            n += 1
            assert abs(r.nodes(res.q)[1, 2] - z) <= 1e-5
            assert res.position_error <= solver.pos_tol
            if rotation:
                assert res.orientation_error <= 1e-7
        else:  # the elbow circle may miss the plane, or the limits forbid every point on it
            assert res.status in ("infeasible", "inadmissible", "joint_limits"), res.message
    assert n >= 10


def test_pa10_inequality_on_the_elbow_and_the_wrist():
    r = robot("pa10")
    cons = [NodeConstraint(1, (0, 0, 1), 0.7, "<="), NodeConstraint(2, (1, 0, 0), 0.0, ">=")]
    solver = cp.IKSolver(r, node_constraints=cons)
    n = 0
    for p, _ in _targets(r, 40, 8):
        if p[0] < 0.1:
            continue
        res = solver.solve(p)
        if res.success:
            n += 1
            P = r.nodes(res.q)
            assert P[1, 2] <= 0.7 + 1e-6 and P[2, 0] >= -1e-6
    assert n >= 10


def test_node_constraint_validation():
    r = robot("planar7")
    with pytest.raises(InvalidArgumentError, match="node"):
        cp.IKSolver(r, node_constraints=[NodeConstraint(12, (1, 0), 0.0)])
    with pytest.raises(InvalidArgumentError, match="kind"):
        NodeConstraint(1, (1, 0), 0.0, "<")
    with pytest.raises(InvalidArgumentError, match="normal"):
        NodeConstraint(1, (0, 0), 0.0)
    with pytest.raises(InvalidArgumentError, match="node_constraints"):
        cp.IKSolver(r, node_constraints=NodeConstraint(1, (1, 0), 0.0))
    c = NodeConstraint(2, (0, 1), 1.0, ">=")
    assert c.kind == "<=" and c.offset == -1.0  # stored as <= with the signs flipped
    assert c.violation(np.zeros((8, 3))) == pytest.approx(1.0)
