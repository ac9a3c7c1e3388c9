"""Position targets of S-R-S arms with ``geometry="urdf"``: the paper's local method (solve,
FK, new witnesses) with the constraints of
:func:`~catenary_pin.obstacles.link_witness.link_witness_constraints`, built from coal's witness
points on the real link hulls instead of capsules fitted to them. Each iterate is accepted only
by the solver's full check (every geometry at least ``margin`` from every obstacle, no self
contact) on an FK-confirmed answer; when it fails the caller goes on with the capsule path."""

from __future__ import annotations

import numpy as np

from catenary_pin.ik.result import IKResult
from catenary_pin.obstacles.link_witness import link_witness_constraints

__all__ = ["WITNESS_ITERATIONS", "iterate_witness"]

WITNESS_ITERATIONS = 6  # solve -> FK -> witnesses rounds per starting point
STEP = 0.5  # mu of eq. (36): the fraction of a clear link's slack a step may use


def iterate_witness(solver, position, R, start: IKResult, field, hs_arg) -> IKResult | None:
    """Local-constraint iterations from ``start`` (a solver configuration) with witness-point
    planes on the real links; the first iterate that passes ``solver.verdict`` (the full
    URDF-geometry check; ``free_solve`` confirmed it by FK) is returned, else None."""
    q = start.q
    act = 0.1 * solver.reach
    fixed = solver._fixed_nodes(R)
    base_field = solver._field_vector(field)
    for it in range(WITNESS_ITERATIONS):
        points = solver.points(solver.robot.nodes(q))
        lc, wits = link_witness_constraints(solver.rg, q, points, solver.offset, fixed,
                                            solver.margin, STEP, solver.push, act)
        if not lc.records:
            return None
        pull = sum((-max(w.distance - solver.margin, -solver.reach) * w.normal
                    for w in wits if w.distance <= solver.margin), np.zeros(3))
        tries = [field]
        if np.linalg.norm(pull) > 0:
            tries.insert(0, solver._field_from(-np.linalg.norm(base_field)
                                               * pull / np.linalg.norm(pull)))
        res = None
        for f in tries:
            res = solver.free_solve(position, R, q, f, lc, hs_arg)
            if res.success:
                break
        if res is None or not res.success:
            return None
        if not solver.verdict(res):
            res.extras["local_iterations"] = it + 1
            res.extras["position_path"] = "link_witness"
            return res
        q = res.q
    return None
