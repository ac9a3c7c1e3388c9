"""Admissibility beyond Remark 2 (issue 13, item 6): every reachable target of a planar or S-R-S
chain is solved admissibly.

The chain of the issue, 7 links (1, 1, 1, 6, 1, 1, 1), breaks Proposition 4's assumption (each
link shorter than the sum of any other two): near the base the common field leaves the long link
slack, Proposition 4's forces fix some targets, Remark 2's pair others, and the held-node fallback
(:mod:`catenary_pin.nodes.split`) the rest. Targets are FK points of random in-limit
configurations, so they are reachable by construction. Each stage a result reports is checked to
be needed: the stages before it, re-run here on the bare node problem, leave a link slack.
"""

from __future__ import annotations

import json
from collections import Counter

import numpy as np
import pytest

import catenary_pin as cp
from catenary_pin.nodes.clarabel_problem import DirectNodeProblem
from catenary_pin.nodes.fields import auxiliary_forces, common_field, remark2_forces
from catenary_pin.nodes.shape import ProblemShape
from catenary_pin.nodes.split import annulus, split_point, split_radii
from catenary_pin.robots.dh import load_table, urdf_from_table

LONG_LINK = (1.0, 1.0, 1.0, 6.0, 1.0, 1.0, 1.0)


def _planar_chain(folder, lengths, name):
    table = {"name": name, "radius": 0.05, "tip": "tool", "joints": [
        {"name": f"joint{i + 1}", "type": "revolute", "a": float(a), "alpha_deg": 0, "d": 0.0,
         "lower_deg": -180, "upper_deg": 180} for i, a in enumerate(lengths)]}
    path = folder / f"{name}.dh.json"
    path.write_text(json.dumps(table))
    urdf = folder / f"{name}.urdf"
    urdf.write_text(urdf_from_table(load_table(path)))
    return cp.load_robot(str(urdf))


def _srs_chain(folder, d, name):
    """A 7-DOF S-R-S arm of Table 2 with the lengths ``d`` = (d1, d3, d5, d7)."""
    alphas = (-90, 90, -90, 90, -90, 90, 0)
    ds = (d[0], 0.0, d[1], 0.0, d[2], 0.0, d[3])
    lim = (170, 120, 170, 120, 170, 120, 175)
    table = {"name": name, "radius": 0.05, "tip": "flange", "joints": [
        {"name": f"joint{i + 1}", "type": "revolute", "a": 0.0, "alpha_deg": alphas[i],
         "d": ds[i], "lower_deg": -lim[i], "upper_deg": lim[i]} for i in range(7)]}
    path = folder / f"{name}.dh.json"
    path.write_text(json.dumps(table))
    urdf = folder / f"{name}.urdf"
    urdf.write_text(urdf_from_table(load_table(path)))
    return cp.load_robot(str(urdf))


@pytest.fixture(scope="module")
def long_link(tmp_path_factory):
    return _planar_chain(tmp_path_factory.mktemp("robots"), LONG_LINK, "longlink7")


def _targets(robot, n, seed):
    rng = np.random.default_rng(seed)
    plane = robot.structure.plane
    return [plane.to_plane(robot.ee_pose(robot.random_configuration(rng)).translation)
            for _ in range(n)]


def _slack_after(lengths, field, target, forces, beta_max=1000.0, beta_step=0.5):
    """The largest link slack of the bare loop: ``field``, then ``field + beta * forces`` with
    beta doubling from ``beta_step`` to ``beta_max``; the smallest over the betas tried."""
    m = len(lengths) + 1
    prob = DirectNodeProblem(ProblemShape(2, tuple(lengths)))
    best = np.inf
    beta = 0.0 if forces is None else beta_step
    while beta <= beta_max + 1e-12:
        f = field if forces is None else field + beta * forces
        sol = prob.solve(f, np.zeros(2), target)
        assert sol.status == "optimal"
        best = min(best, float(np.max(sol.link_slack)))
        if forces is None:
            break
        beta *= 2
    return best, m


def test_every_reachable_target_is_admissible_and_each_stage_is_needed(long_link):
    solver = cp.IKSolver(long_link)
    eps = solver.eps
    stages = Counter()
    examples = {}
    for p in _targets(long_link, 400, 3):
        res = solver.solve(p)
        assert res.success, (p, res.status, res.message)
        assert np.max(res.link_slack) <= eps
        assert res.position_error <= solver.pos_tol
        stage = res.extras["admissibility"]["stage"]
        stages[stage] += 1
        examples.setdefault(stage, []).append(p)
        if stage == "common":
            assert res.beta == 0.0
        if stage in ("proposition4", "remark2"):
            assert res.beta > 0.0
    # Each stage of the loop is taken on some targets.
    assert {"common", "proposition4", "remark2", "held_nodes"} <= set(stages), stages
    # ... and needed there: the stages before it leave a link slack (checked on the bare loop).
    L = np.array(LONG_LINK)
    m = len(L) + 1
    c = np.array([np.cos(np.pi / 2), np.sin(np.pi / 2)])
    field = common_field(m, c)
    for stage, need in (("proposition4", ["common"]), ("remark2", ["common", "proposition4"]),
                        ("held_nodes", ["common", "proposition4", "remark2"])):
        for p in examples[stage][:5]:
            aux = auxiliary_forces(m, np.zeros(2), p, c, L)
            forces = {"common": None, "proposition4": aux,
                      "remark2": aux + remark2_forces(m, np.zeros(2), p)}
            for before in need:
                slack, _ = _slack_after(L, field, p, forces[before])
                assert slack > eps, (stage, before, p, slack)


def test_held_nodes_are_reported(long_link):
    solver = cp.IKSolver(long_link)
    res = solver.solve([0.3, -0.2])  # next to the base: the long link cannot stretch by itself
    assert res.success
    info = res.extras["admissibility"]
    assert info["stage"] == "held_nodes" and info["held"]
    nodes = long_link.structure.plane.to_plane(res.nodes)
    for k, X in info["held"].items():
        np.testing.assert_allclose(nodes[k], X, atol=1e-6)  # FK puts the held nodes there


@pytest.mark.parametrize("backend", ["clarabel", "clarabel_direct"])
def test_convex_backends_hold_nodes_too(long_link, backend):
    """Without the closed forms, the convex problems solve the held-node rounds."""
    solver = cp.IKSolver(long_link, backend=backend)
    for p in _targets(long_link, 60, 11):
        res = solver.solve(p)
        assert res.success, (p, res.status, res.message)


def test_tracking_a_circle_through_the_inner_area(long_link):
    solver = cp.IKSolver(long_link)
    q = None
    for t in np.linspace(0, 2 * np.pi, 60):
        res = solver.solve([0.4 + 0.3 * np.cos(t), 0.3 * np.sin(t)], q_prev=q)
        assert res.success, (t, res.message)
        q = res.q


def test_unreachable_targets_still_certified(long_link):
    solver = cp.IKSolver(long_link)
    res = solver.solve([12.5, 0.0])
    assert res.status == "infeasible"


@pytest.mark.parametrize("lengths", [(1, 5, 1, 1, 1), (4, 1, 1, 1, 1, 1), (1, 1, 2, 7, 2, 1, 1),
                                     (3, 0.5, 0.5, 3, 0.5, 0.5, 3)])
def test_other_unbalanced_planar_chains(tmp_path, lengths):
    r = _planar_chain(tmp_path, lengths, "chain")
    solver = cp.IKSolver(r)
    for p in _targets(r, 150, 5):
        res = solver.solve(p)
        assert res.success, (lengths, p, res.status, res.message)


def test_unbalanced_srs_position_targets(tmp_path):
    """S-R-S position targets with a long upper arm (the chain S-E-W-tip is 2, 6, 1.5)."""
    r = _srs_chain(tmp_path, (1.0, 2.0, 6.0, 1.5), "srs_long")
    assert r.kind == "srs"
    solver = cp.IKSolver(r)
    rng = np.random.default_rng(2)
    for _ in range(150):
        p = r.ee_pose(r.random_configuration(rng)).translation
        res = solver.solve(p)
        assert res.success, (p, res.status, res.message)


def test_split_point_geometry():
    A, B = np.zeros(2), np.array([0.5, 0.0])
    first, second = (1.0, 1.0, 1.0), (6.0, 1.0, 1.0, 1.0)
    r1, r2 = split_radii(0.5, first, second, (0.3, 0.3), 0.5)
    (i1, o1), (i2, o2) = annulus(first), annulus(second)
    assert i1 <= r1 <= o1 and i2 <= r2 <= o2 and abs(r1 - r2) <= 0.5 <= r1 + r2
    X = split_point(A, B, first, second, np.array([0.1, 0.2]), np.array([0.0, 1.0]))
    assert X[1] > 0  # on the side of the relaxed node
    assert np.linalg.norm(X - A) == pytest.approx(r1) and np.linalg.norm(X - B) == pytest.approx(r2)
    assert split_radii(20.0, first, second, (1, 1), 0.5) is None  # the stretch cannot reach
