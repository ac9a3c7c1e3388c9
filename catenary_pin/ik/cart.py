"""The arm on a cart (Section 4.2.1, Table 1): a track, a vertical turn, a planar arm.

Stage 1 solves the 3-D relaxation with the first node free on its track ((19)-(22)): it picks
the cart position. Stage 2 is the exactly planar problem in the vertical plane through the turn
axis and the goal.
"""

from __future__ import annotations

import math

import numpy as np

from catenary_pin.decode.planar import planar_angles
from catenary_pin.geometry import cross, rot, unit
from catenary_pin.ik import result as st
from catenary_pin.ik.context import SolveContext, slots
from catenary_pin.ik.planar import plane_reference
from catenary_pin.ik.result import IKResult
from catenary_pin.nodes.shape import ProblemShape
from catenary_pin.robots.structure import Plane
from catenary_pin.validate import as_field


class CartStrategy:
    """Position targets of the arm on a cart; the field comes from ``vertical`` (concavity) and
    ``horizontal`` (lean towards or away from the target)."""

    field_dim = 3

    def __init__(self, ctx: SolveContext):
        self.ctx = ctx
        plane = ctx.robot.structure.plane
        self.phi0, self.signs = plane_reference(ctx, ctx.zero.axes[2:],
                                                plane.to_plane(ctx.zero.nodes))

    def held_points(self, position, rotation) -> dict[str, np.ndarray]:
        return {"target": position}

    def _beyond_reach(self, position, base0, v) -> str:
        """A certificate before any solve: the target farther from every cart position on the
        track than the arm's reach (``math.hypot`` keeps huge targets from overflowing)."""
        ctx = self.ctx
        d = position - base0
        s = float(np.clip(d @ v, ctx.lo[0], ctx.hi[0])) if np.isfinite(d @ v) else ctx.hi[0]
        gap = math.hypot(*(position - base0 - (s * v if np.isfinite(s) else 0.0)))
        reach = float(ctx.lengths.sum())
        if not np.isfinite(s) or gap > reach * (1 + 1e-9) + ctx.eps:
            return (f"target {gap:.6g} from the nearest cart position on the track, beyond the "
                    f"arm's reach {reach:.6g}: no configuration reaches it")
        return ""

    def cart_field(self, direction: np.ndarray) -> np.ndarray:
        """Vertical field (concavity) plus horizontal field along the base-to-target direction."""
        o = self.ctx.options
        c = o.vertical * self.ctx.zero.axes[1]
        sign = {"forward": -1.0, "none": 0.0, "backward": 1.0}[o.horizontal]
        return c + sign * o.horizontal_weight * direction

    def solve(self, position, rotation, prev, field, local, hs) -> IKResult:
        if field is not None:
            field = as_field(field, "field", self.field_dim)
        ctx = self.ctx
        s, o, z = ctx.robot.structure, ctx.options, ctx.zero
        w = z.axes[1]  # turn axis (vertical)
        v = z.axes[0]  # track direction
        base0 = z.nodes[0] - z.q0[0] * v  # node 0 at zero track displacement
        far = self._beyond_reach(position, base0, v)
        if far:
            return ctx.fail(st.INFEASIBLE, far, prev)
        horiz = position - base0
        horiz = horiz - (horiz @ w) * w
        direction = unit(horiz) if np.linalg.norm(horiz) > 1e-9 else unit(z.nodes[-1] - z.nodes[0])
        common = field if field is not None else self.cart_field(direction)
        lengths = tuple(ctx.lengths)
        # Stage 1: the 3-D relaxation with the cart free on its track chooses the cart position.
        p1 = ctx.problem(ProblemShape(3, lengths, target=o.target_mode, base="track",
                                      n_halfspaces=slots(len(hs))))
        ctx.set_constraints(p1, None, hs)
        sol1, beta1, solves1 = ctx.admissible(p1, common, base0, position,
                                              soft_weight=o.soft_weight, track_direction=v,
                                              centring=o.centring,
                                              track_bounds=(ctx.lo[0], ctx.hi[0]))
        res = ctx.from_solution(sol1, beta1, solves1, prev)
        if res is not None:
            return res
        node0 = sol1.nodes[0]
        goal = sol1.nodes[-1] if o.target_mode == "soft" else position
        # Stage 2: the vertical plane through the turn axis and the goal; exactly planar.
        u = goal - node0
        u = u - (u @ w) * w
        if np.linalg.norm(u) < 1e-9:  # goal above the turn axis: keep the previous plane
            turn = prev[1] if prev is not None else z.q0[1]
            u = rot(w, turn - z.q0[1]) @ s.plane.ex
        u = unit(u)
        plane = Plane(node0, u, w, cross(u, w))
        c2 = np.array([common @ u, common @ w])
        p2 = ctx.problem(ProblemShape(2, lengths, target=o.target_mode,
                                      n_halfspaces=slots(len(hs)),
                                      obstacle_slots=local is not None))
        ctx.set_constraints(p2, local, hs, plane=plane)
        sol, beta, solves = ctx.admissible(p2, c2, np.zeros(2), plane.to_plane(goal),
                                           soft_weight=o.soft_weight)
        res = ctx.from_solution(sol, beta, solves + solves1, prev)
        if res is not None:
            return res
        track = (node0 - base0) @ v
        turn = z.q0[1] + math.atan2(cross(s.plane.ex, u) @ w, s.plane.ex @ u)
        arm = planar_angles(sol.nodes, self.phi0, self.signs)
        angles = np.concatenate([[z.q0[0] + track, turn], arm])
        nodes_w = plane.to_world(sol.nodes)
        goal_w = plane.to_world(sol.nodes[-1]) if o.target_mode == "soft" else position
        out = ctx.finish(angles, prev, nodes_w, goal_w, None, sol, beta, solves + solves1)
        out.extras["plane_offset"] = float(np.max(np.abs((nodes_w - node0) @ plane.normal)))
        return out
