"""The free chain's node problem through its dual (catenary_pin.nodes.equilibrium) against Clarabel.

On random chains, fields and targets (including the auxiliary forces of the admissibility loop):
the equilibrium is feasible to round-off, its objective is no worse than Clarabel's beyond what
Clarabel's own constraint violation buys, and both agree on whether the optimum is admissible
(every link taut within eps)."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import robot

from catenary_pin.nodes import equilibrium as chain
from catenary_pin.nodes.clarabel_problem import DirectNodeProblem, ProblemShape
from catenary_pin.nodes.fields import auxiliary_forces, common_field, remark2_forces


def _cases(name, n, seed):
    r = robot(name)
    L = r.link_lengths
    planar = r.kind == "planar"
    plane = r.structure.plane
    rng = np.random.default_rng(seed)
    base = r.nodes(r.neutral())[0]
    if planar:
        base = plane.to_plane(base[None])[0]
    m = len(L) + 1
    for _ in range(n):
        p = r.ee_pose(r.random_configuration(rng)).translation.copy()
        if planar:
            p = plane.to_plane(p[None])[0]
        c = rng.normal(size=len(base))
        aux = auxiliary_forces(m, base, p, c, L) + remark2_forces(m, base, p)
        for beta in (0.0, 0.5, 2.0, 8.0):
            yield L, base, p, common_field(m, c) + beta * aux


@pytest.mark.parametrize("name", ["pa10", "dlr7", "planar7"])
def test_equilibrium_is_the_optimum(name):
    counts = {chain.TAUT: 0, chain.SLACK: 0, chain.UNCERTIFIED: 0}
    prob = None
    for L, base, p, field in _cases(name, 150, 1):
        prob = prob or DirectNodeProblem(ProblemShape(len(base), tuple(L)))
        ref = prob.solve(field, base, p)
        nodes = np.empty((len(L) + 1, len(base)))
        code, j, slack, _ = chain.equilibrium(field, base, p, L, nodes)
        counts[code] += 1
        if code == chain.UNCERTIFIED:
            continue
        lengths = np.linalg.norm(np.diff(nodes, axis=0), axis=1)
        scale = L.sum()
        assert np.all(lengths <= L + 1e-9 * scale)  # feasible
        np.testing.assert_array_equal(nodes[0], base)
        np.testing.assert_array_equal(nodes[-1], p)
        if code == chain.TAUT:
            np.testing.assert_allclose(lengths, L, atol=1e-9 * scale)
        else:
            assert slack == pytest.approx(L[j] - lengths[j], abs=1e-12 * scale)
        # No worse than Clarabel's answer, up to what its constraint violation is worth.
        ours = np.sum(field[1:-1] * nodes[1:-1])
        theirs = np.sum(field[1:-1] * ref.nodes[1:-1])
        violation = max(0.0, float(np.max(-ref.link_slack)))
        assert ours <= theirs + 1e-7 * scale * max(1.0, np.abs(field).max()) + 100 * violation
        eps = 1e-5 * L.max()
        assert (code == chain.TAUT or slack <= eps) == (ref.link_slack.max() <= eps)
    print(name, counts)
    assert counts[chain.UNCERTIFIED] <= 0.01 * sum(counts.values())
    assert counts[chain.TAUT] and counts[chain.SLACK]


def test_out_of_reach_is_not_certified():
    L = np.array([1.0, 1.0, 1.0])
    field = common_field(4, np.array([0.0, 0.0, -1.0]))
    far = np.array([3.5, 0.0, 0.0])
    code, *_ = chain.equilibrium(field, np.zeros(3), far, L, np.empty((4, 3)))
    assert code == chain.UNCERTIFIED
    assert chain.solve_chain(field, np.zeros(3), far, L) is None


def test_hanging_two_links_closed_form():
    """Two unit links between points 1.2 apart at one height, pulled down: a symmetric V whose
    depth is 0.8 by Pythagoras."""
    L = np.array([1.0, 1.0])
    field = common_field(3, np.array([0.0, 1.0]))  # pulls along -y
    sol = chain.solve_chain(field, np.array([0.0, 0.0]), np.array([1.2, 0.0]), L)
    assert sol is not None and sol.backend == "equilibrium"
    np.testing.assert_allclose(sol.nodes[1], [0.6, -0.8], atol=1e-12)
    np.testing.assert_allclose(sol.link_slack, 0.0, atol=1e-12)
