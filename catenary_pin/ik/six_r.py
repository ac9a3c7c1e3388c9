"""6-DOF arms (UR3/5/10, Unitree z1, Kinova j2s6s200): the strategy over
:mod:`catenary_pin.decode.six_r`.

A full pose has finitely many solutions (up to 8), all in closed form: an empty set certifies
that the pose is out of reach. The field chooses among those inside the limits as it chooses an
S-R-S arm's elbow, by least potential :math:`f \\cdot \\sum_i p_i` of the nodes (the feet of the
axes' common perpendiculars); with ``q_prev`` (tracking) the solution nearest it wins.

A position target leaves three degrees of freedom: the attitude. It is searched over a fixed
set of attitudes (a Fibonacci lattice of tool axes, each with several rolls), every one solved in
closed form; the field then chooses among the solutions found. That search is not a certificate:
a target it misses fails as ``not_found``, never as ``infeasible``.
"""

from __future__ import annotations

import numpy as np

from catenary_pin.decode.angles import nearest_equivalent
from catenary_pin.decode.screw import ScrewChain
from catenary_pin.decode.six_r import SixRSolver
from catenary_pin.geometry import perpendicular
from catenary_pin.ik import result as st
from catenary_pin.ik.context import SolveContext
from catenary_pin.ik.result import IKResult
from catenary_pin.nodes.shape import NodeSolution

#: Tool axes and rolls of the position target's attitude search.
AXES, ROLLS = 96, 6
#: Attitudes with solutions inside the limits after which the position search stops.
ENOUGH = 2


def attitude_set(axes: int = AXES, rolls: int = ROLLS) -> np.ndarray:
    """Rotations (axes * rolls, 3, 3): tool z axes on a Fibonacci sphere, each with ``rolls``
    turns about itself."""
    k = np.arange(axes) + 0.5
    z = 1 - 2 * k / axes
    phi = np.pi * (1 + 5**0.5) * k
    r = np.sqrt(1 - z**2)
    out = []
    for zz in np.stack([r * np.cos(phi), r * np.sin(phi), z], -1):
        x0 = perpendicular(zz)
        y0 = np.cross(zz, x0)
        for t in np.linspace(0, 2 * np.pi, rolls, endpoint=False):
            x = np.cos(t) * x0 + np.sin(t) * y0
            out.append(np.stack([x, np.cross(zz, x), zz], -1))
    return np.array(out)


class SixRStrategy:
    field_dim = 3

    def __init__(self, ctx: SolveContext):
        self.ctx = ctx
        robot = ctx.robot
        self.chain = ScrewChain.from_robot(robot)
        self.solver = SixRSolver(self.chain, tol=max(1e-9, robot.structure.tolerance))
        self.default_field = (ctx.option_field if ctx.option_field is not None
                              else np.array((0.0, 0.0, -1.0)))
        self.ref0 = np.clip(ctx.zero.q0, ctx.lo, ctx.hi)
        self._attitudes = None

    def held_points(self, position, rotation) -> dict[str, np.ndarray]:
        return {"target": position}

    def _candidates(self, position, rotation) -> np.ndarray:
        T = np.eye(4)
        T[:3, :3], T[:3, 3] = rotation, position
        return self.solver.solve(T)

    def _choose(self, cands, ref, prev, field, hs):
        """The best candidate inside the limits (and half-spaces), or None; and how many."""
        ctx, r = self.ctx, self.ctx.robot
        a = nearest_equivalent(cands, ref, ctx.lo, ctx.hi, ctx.revolute)
        inside = np.all((a >= ctx.lo - 1e-9) & (a <= ctx.hi + 1e-9), axis=-1)
        best, key = None, np.inf
        f = field if np.ndim(field) == 1 else None
        for row in np.flatnonzero(inside):
            nodes = r.nodes(r.configuration(a[row]))
            if hs and any(np.any(nodes @ h.normal > h.offset + ctx.eps) for h in hs):
                continue
            if prev is not None:
                k = float(np.max(np.abs(a[row] - prev)))
            elif f is not None:
                k = float(np.sum(nodes @ f))
            else:
                k = float(np.einsum("ij,ij->", nodes, field))
            if k < key:
                best, key = a[row], k
        return best, int(inside.sum())

    def _finish(self, angles, position, rotation, prev, stage):
        sol = NodeSolution("optimal", None, np.zeros(len(self.ctx.lengths)), 0.0, 0.0, 0.0,
                           "closed_form")
        sol.stage = stage
        return self.ctx.finish(angles, prev, None, position, rotation, sol, 0.0, 0)

    def solve(self, position, rotation, prev, field, local, hs) -> IKResult:
        ctx = self.ctx
        if local is not None:
            return ctx.fail(st.SOLVER_ERROR, "local obstacle constraints are not supported on "
                            "6-DOF arms yet; use obstacles= (the capsule search)", prev)
        common = field if field is not None else self.default_field
        ref = prev if prev is not None else self.ref0
        if rotation is not None:
            cands = self._candidates(position, rotation)
            if len(cands) == 0:
                return ctx.fail(st.INFEASIBLE, "the closed form has no solution: no "
                                "configuration reaches this pose", prev)
            best, inside = self._choose(cands, ref, prev, common, hs)
            if best is None:
                return ctx.fail(st.JOINT_LIMITS, f"none of the {len(cands)} solutions lies "
                                "inside the joint limits" + (" and the half-spaces" if hs and
                                                            inside else ""), prev)
            return self._finish(best, position, rotation, prev, "closed_form")
        if self._attitudes is None:
            self._attitudes = attitude_set()
        # The reference's own attitude first, then the lattice, until enough attitudes gave
        # solutions inside the limits for the field to choose among.
        start = ctx.robot.ee_pose(ctx.robot.configuration(ref)).rotation
        found, useful = [], 0
        for R in (start, *self._attitudes):
            c = self._candidates(position, R)
            if len(c):
                found.append(c)
                a = nearest_equivalent(c, ref, ctx.lo, ctx.hi, ctx.revolute)
                useful += bool(np.any(np.all((a >= ctx.lo) & (a <= ctx.hi), axis=-1)))
                if useful >= ENOUGH:
                    break
        if not found:
            return ctx.fail(st.NOT_FOUND, f"no attitude of {len(self._attitudes) + 1} sampled "
                            "reaches the target (a sampled search: not a certificate)", prev)
        best, _ = self._choose(np.concatenate(found), ref, prev, common, hs)
        if best is None:
            return ctx.fail(st.NOT_FOUND, f"the solutions at {len(found)} sampled attitudes "
                            "all violate the joint limits (a sampled search: not a "
                            "certificate)", prev)
        return self._finish(best, position, None, prev, "attitude_search")
