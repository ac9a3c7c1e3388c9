"""Planar chains (Section 4.1): the node problem in the motion plane's coordinates."""

from __future__ import annotations

import numpy as np

from catenary_pin.decode.planar import planar_angles
from catenary_pin.errors import InvalidArgumentError
from catenary_pin.ik import result as st
from catenary_pin.ik.context import SolveContext, slots
from catenary_pin.ik.result import IKResult
from catenary_pin.nodes.shape import ProblemShape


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
        """The solve's field, else the option's, else :math:`\theta`'s; a vector, or one row
        per node in plane coordinates (Remark 1)."""
        o = self.ctx.options
        if field is not None:
            return field
        if self.ctx.option_field is not None:
            return self.ctx.option_field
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
            field = self.ctx.check_field(field, self.field_dim)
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
        hint = None if prev is None else (  # held-node candidates when tracking
            lambda: plane.to_plane(ctx.robot.nodes(ctx.robot.configuration(prev))))
        sol, beta, solves = ctx.admissible(prob, self.field(field), np.zeros(2), target, hint,
                                           soft_weight=o.soft_weight, fixed=fixed)
        res = ctx.from_solution(sol, beta, solves, prev)
        if res is not None:
            return res
        if o.target_mode == "equal":
            sol.nodes[-1] = target
        angles = planar_angles(sol.nodes, self.phi0, self.signs)
        goal = plane.to_world(sol.nodes[-1] if o.target_mode == "soft" else target)
        out = ctx.finish(angles, prev, plane.to_world(sol.nodes), goal, rotation, sol, beta,
                         solves)
        if len(sol.nodes) == 3 and local is None and (not out.success or prev is not None):
            out = self._other_elbow(out, sol, prev, goal, rotation, beta, solves, hs)
        return out

    def _other_elbow(self, out, sol, prev, goal, rotation, beta, solves, hs) -> IKResult:
        """A two-link arm has two elbows for a target, mirror images about the base-target line.
        The mirror elbow is taken when the field's side fails (outside the limits), or, with
        ``q_prev``, when the field's side would flip the elbow (a jump of more than 0.25 rad)
        and the mirror, inside the limits and half-spaces, moves the joints less than half as
        much."""
        ctx = self.ctx
        plane = ctx.robot.structure.plane
        if out.success:
            step0 = float(np.max(np.abs(ctx.robot.chain_angles(out.q) - prev)))
            if step0 <= 0.25:
                return out
        else:
            step0 = np.inf
        b, e, t = sol.nodes
        u = (t - b) / max(np.linalg.norm(t - b), 1e-300)
        mirror = b + 2 * ((e - b) @ u) * u - (e - b)
        nodes = np.array([b, mirror, t])
        if hs and max(float(h.values(plane.to_world(mirror))) for h in hs) > ctx.pos_tol:
            return out
        alt = ctx.finish(planar_angles(nodes, self.phi0, self.signs), prev,
                         plane.to_world(nodes), goal, rotation, sol, beta, solves)
        if not alt.success:
            return out
        if prev is None:
            alt.extras["mirrored_elbow"] = True
            return alt
        step = float(np.max(np.abs(ctx.robot.chain_angles(alt.q) - prev)))
        if step >= 0.5 * step0:
            return out
        alt.extras["continuity"] = {"field_step": step0, "step": step, "mirrored_elbow": True}
        alt.message = (f"continuity: the field's elbow side would move a joint by {step0:.3g} "
                       f"rad; the mirror elbow moves it by {step:.3g}")
        return alt
