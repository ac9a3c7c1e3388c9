"""Planar chains (Section 4.1): the node problem in the motion plane's coordinates."""

from __future__ import annotations

import numpy as np

from catenary_pin.decode.planar import planar_angles
from catenary_pin.errors import InvalidArgumentError
from catenary_pin.ik import result as st
from catenary_pin.ik.context import SolveContext, slots
from catenary_pin.ik.result import IKResult
from catenary_pin.nodes.shape import ProblemShape
from catenary_pin.validate import as_field


def plane_reference(ctx: SolveContext, arm_axes: np.ndarray, uv0: np.ndarray):
    """Link directions at the neutral configuration and the axis signs about the plane normal:
    the references of :func:`~catenary_pin.decode.planar.planar_angles`."""
    d0 = np.diff(uv0, axis=0)
    return np.arctan2(d0[:, 1], d0[:, 0]), np.sign(arm_axes @ ctx.robot.structure.plane.normal)


class PlanarStrategy:
    """Targets in the plane (2 plane coordinates, or a 3-D point on it), with an optional attitude
    about the plane normal (Remark 4: it holds the last-but-one node)."""

    field_dim = 2

    def __init__(self, ctx: SolveContext):
        self.ctx = ctx
        plane = ctx.robot.structure.plane
        self.phi0, self.signs = plane_reference(ctx, ctx.zero.axes, plane.to_plane(ctx.zero.nodes))

    def held_points(self, position, rotation) -> dict[str, np.ndarray]:
        p = position if len(position) == 3 else self.ctx.robot.structure.plane.to_world(position)
        return {"target": p}

    def field(self, field) -> np.ndarray:
        o = self.ctx.options
        if field is not None:
            return field
        if o.field is not None:
            return np.asarray(o.field, dtype=float)
        theta = np.pi / 2 if o.theta is None else o.theta
        return np.array([np.cos(theta), np.sin(theta)])

    def _last_node(self, target, rotation):
        """Remark 4: an attitude fixes the last link, hence the last-but-one node (plane coords).

        A planar chain can only turn its end effector about the plane normal: ``rotation`` must
        be the neutral attitude turned about it; returns None when it is not."""
        ctx = self.ctx
        plane = ctx.robot.structure.plane
        rel = rotation @ ctx.zero.ee.rotation.T
        if np.linalg.norm(rel @ plane.normal - plane.normal) > ctx.options.orientation_tolerance:
            return None
        d = rel @ (ctx.zero.nodes[-1] - ctx.zero.nodes[-2])
        return target - np.array([d @ plane.ex, d @ plane.ey])

    def solve(self, position, rotation, prev, field, local, hs) -> IKResult:
        if field is not None:
            field = as_field(field, "field", self.field_dim)
        ctx = self.ctx
        s = ctx.robot.structure
        plane = s.plane
        o = ctx.options
        if len(position) == 3:
            off = float((position - plane.origin) @ plane.normal)
            if abs(off) > ctx.pos_tol:
                return ctx.fail(st.INFEASIBLE, f"target is {off:.4g} off the motion plane: "
                                "no configuration of a planar chain reaches it", prev)
            target = plane.to_plane(position)
        else:
            target = position
        m = s.n_nodes
        fixed = {}
        if rotation is not None:
            if o.target_mode != "equal" or m < 3:
                raise InvalidArgumentError("rotation", "a planar attitude needs an exact target "
                                           "and at least two links")
            last = self._last_node(target, rotation)
            if last is None:
                return ctx.fail(st.INFEASIBLE, "attitude is not a rotation about the motion "
                                "plane's normal: no planar configuration has it", prev)
            fixed = {m - 2: last}
        shape = ProblemShape(2, tuple(ctx.lengths), target=o.target_mode, fixed=tuple(fixed),
                             n_halfspaces=slots(len(hs)), obstacle_slots=local is not None)
        prob = ctx.problem(shape)
        ctx.set_constraints(prob, local, hs, plane=plane)
        sol, beta, solves = ctx.admissible(prob, self.field(field), np.zeros(2), target,
                                           soft_weight=o.soft_weight, fixed=fixed)
        res = ctx.from_solution(sol, beta, solves, prev)
        if res is not None:
            return res
        if o.target_mode == "equal":
            sol.nodes[-1] = target
        angles = planar_angles(sol.nodes, self.phi0, self.signs)
        goal = plane.to_world(sol.nodes[-1] if o.target_mode == "soft" else target)
        return ctx.finish(angles, prev, plane.to_world(sol.nodes), goal, rotation, sol, beta,
                          solves)
