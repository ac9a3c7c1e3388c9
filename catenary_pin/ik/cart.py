"""The arm on a cart (Section 4.2.1, Table 1): a track, a vertical turn, a planar arm.

Stage 1 solves the 3-D relaxation with the first node free on its track ((19)-(22)): it picks
the cart position. Stage 2 is the exactly planar problem in the vertical plane through the turn
axis and the goal.

The field of (15)-(16) has a vertical part (weight ``vertical``, its sign the concavity) and a
horizontal part ``horizontal_weight * v_H``, on every node (the cart's included, as the sums of
(16) run over all of them). Here ``v_H`` is the horizontal unit vector **from the cart towards the
target** (``forward``), its opposite (``backward``) or zero (``none``); in the arm's vertical
plane it is that plane's horizontal axis, so ``forward`` leans the arm towards the target and
``backward`` away from it, whatever the cart position. The direction depends on where the cart
is, which the solve chooses; it is taken from the *natural* cart position (stage 1 with the
vertical field alone, the ``none`` answer) and held fixed for the solve. Past the foot of the
target on the track the direction from the cart would reverse, so in the ``forward`` mode the
cart travels from its natural position at most to that foot: the whole robot is pulled towards
the target without the cart overtaking it. (Taking ``v_H`` from the track's zero instead makes
the forward pull drag the cart to its track limit, and at the paper's target (20, 20, 30) it is
orthogonal to the arm's plane there.)
"""

from __future__ import annotations

import math
from functools import partial

import numpy as np

from catenary_pin.decode.planar import planar_angles
from catenary_pin.geometry import cross, rot, unit
from catenary_pin.ik import result as st
from catenary_pin.ik.context import SolveContext, slots
from catenary_pin.ik.planar import plane_reference
from catenary_pin.ik.result import IKResult
from catenary_pin.nodes.shape import ProblemShape
from catenary_pin.robots.structure import Plane

SIGNS = {"forward": -1.0, "none": 0.0, "backward": 1.0}  # nodes are pulled along minus the field
#: How far the forward field may drag the cart from its natural position towards the target's
#: foot on the track (a fraction of that distance; see the module docstring).
FORWARD_TRAVEL = 0.5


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
        """Vertical field (concavity) plus the horizontal field for a cart-to-target horizontal
        unit ``direction`` (see the module docstring)."""
        o = self.ctx.options
        c = o.vertical * self.ctx.zero.axes[1]
        return c + SIGNS[o.horizontal] * o.horizontal_weight * direction

    def _stage1(self, p1, position, base0, v, w, field, hint, kw):
        """Stage 1 with a given field, or with the mode's field (see the module docstring):
        the vertical field alone first, then, with a horizontal mode, the field along the
        direction from that natural cart position to the target (the forward cart bounded by
        the target's foot). Returns ``(solution, beta, solves, common)``."""
        ctx, o = self.ctx, self.ctx.options
        if field is not None:
            return (*ctx.admissible(p1, field, base0, position, hint, **kw), field)
        vertical = o.vertical * w
        sol, beta, solves = ctx.admissible(p1, vertical, base0, position, hint, **kw)
        if o.horizontal == "none" or sol.status != "optimal":
            return sol, beta, solves, vertical
        h = position - sol.nodes[0]
        h = h - (h @ w) * w
        if np.linalg.norm(h) < 1e-9 * max(1.0, ctx.robot.reach):
            return sol, beta, solves, vertical  # the target above the cart: no horizontal pull
        common = self.cart_field(unit(h))
        if o.horizontal == "forward":
            s0 = float((sol.nodes[0] - base0) @ v)
            foot = float(np.clip((position - base0) @ v, ctx.lo[0], ctx.hi[0]))
            stop = s0 + FORWARD_TRAVEL * (foot - s0)
            kw = {**kw, "track_bounds": (min(s0, stop), max(s0, stop))}
        sol2, beta2, solves2 = ctx.admissible(p1, common, base0, position, hint, **kw)
        if sol2.status != "optimal":  # keep the natural answer rather than fail
            return sol, beta, solves + solves2, vertical
        return sol2, beta2, solves + solves2, common

    def solve(self, position, rotation, prev, field, local, hs) -> IKResult:
        ctx = self.ctx
        if field is not None:
            field = ctx.check_field(field, self.field_dim)
        elif ctx.option_field is not None:
            field = ctx.option_field
        s, o, z = ctx.robot.structure, ctx.options, ctx.zero
        w = z.axes[1]  # turn axis (vertical)
        v = z.axes[0]  # track direction
        base0 = z.nodes[0] - z.q0[0] * v  # node 0 at zero track displacement
        far = self._beyond_reach(position, base0, v)
        if far:
            return ctx.fail(st.INFEASIBLE, far, prev)
        lengths = tuple(ctx.lengths)
        prev_nodes = (partial(ctx.robot.nodes, ctx.robot.configuration(prev)) if prev is not None
                      else None)  # held-node candidates when tracking, computed if needed
        # Stage 1: the 3-D relaxation with the cart free on its track chooses the cart position.
        p1 = ctx.problem(ProblemShape(3, lengths, target=o.target_mode, base="track",
                                      n_halfspaces=slots(len(hs))))
        ctx.set_constraints(p1, None, hs)
        kw1 = dict(soft_weight=o.soft_weight, track_direction=v, centring=o.centring,
                   track_bounds=(ctx.lo[0], ctx.hi[0]))
        sol1, beta1, solves1, common = self._stage1(p1, position, base0, v, w, field, prev_nodes,
                                                    kw1)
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
        if field is None:  # the horizontal part along the plane's own axis: towards the target
            common = self.cart_field(u)
        c2 = common @ np.stack([u, w], axis=1)  # one vector, or one row per node (Remark 1)
        p2 = ctx.problem(ProblemShape(2, lengths, target=o.target_mode,
                                      n_halfspaces=slots(len(hs)),
                                      obstacle_slots=local is not None))
        ctx.set_constraints(p2, local, hs, plane=plane)
        sol, beta, solves = ctx.admissible(p2, c2, np.zeros(2), plane.to_plane(goal),
                                           None if prev_nodes is None else
                                           (lambda: plane.to_plane(prev_nodes())),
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
        out.extras["cart_stage"] = {"stage": sol1.stage, "held": dict(sol1.held or {}),
                                    "track": float(track)}
        return out
