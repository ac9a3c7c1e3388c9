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
from catenary_pin.ik.planar import fast_admissible, fast_finish, plane_reference, same_field
from catenary_pin.ik.result import IKResult
from catenary_pin.nodes import chain_stage, chain_track
from catenary_pin.nodes.chain_angles import planar_arm_angles
from catenary_pin.nodes.chain_track import track_equilibrium
from catenary_pin.nodes.equilibrium import slack_and_objective
from catenary_pin.nodes.fields import common_field
from catenary_pin.nodes.shape import NodeSolution, ProblemShape
from catenary_pin.robots.structure import Plane

UNCERTIFIED_CODE = 2  # catenary_pin.nodes.equilibrium.UNCERTIFIED
SIGNS = {"forward": -1.0, "none": 0.0, "backward": 1.0}  # nodes are pulled along minus the field
#: How far the forward field may drag the cart from its natural position towards the target's
#: foot on the track (a fraction of that distance; see the module docstring).
FORWARD_TRAVEL = 0.5


def _prev_nodes(robot, prev) -> np.ndarray:
    return robot.nodes(robot.configuration(prev))


class CartStrategy:
    """Position targets of the arm on a cart; the field comes from ``vertical`` (concavity) and
    ``horizontal`` (lean towards or away from the target)."""

    field_dim = 3

    def __init__(self, ctx: SolveContext):
        self.ctx = ctx
        plane = ctx.robot.structure.plane
        self.phi0, self.signs = plane_reference(ctx, ctx.zero.axes[2:],
                                                plane.to_plane(ctx.zero.nodes))
        v = np.asarray(ctx.zero.axes[0], dtype=float)
        q, _ = np.linalg.qr(np.column_stack([v, np.eye(3)]))
        self._across = np.ascontiguousarray(q[:, 1:3])  # an orthonormal basis across the track
        self._track_dir = np.ascontiguousarray(v)
        self._shapes: set = set()  # shapes whose convex problem is built
        self._cache: dict = {}  # what the compiled paths keep between solves
        self._shape_of: dict = {}
        self._base2 = np.zeros(2)
        self._reach = float(ctx.lengths.sum())
        self.phi0 = np.ascontiguousarray(self.phi0, dtype=float)
        self.signs = np.ascontiguousarray(self.signs, dtype=float)
        if self._fast_ok(None):
            chain_stage.warm_kernels(2)
            chain_track.warm_kernels()

    def _fast_ok(self, local) -> bool:
        """Whether the compiled paths may answer (closed forms allowed, exact target, no node
        constraints, an exact structure)."""
        ctx = self.ctx
        return (ctx.backend.closed_forms and ctx.options.target_mode == "equal"
                and not ctx.node_constraints and not ctx.robot.approximate)

    def _track_fast(self, common, base0, position, bounds, hs, shape, hint):
        """Stage 1's loop without the convex solver when the track's closed form
        (:func:`~catenary_pin.nodes.chain_track.track_equilibrium`) has every link taut and
        every free node inside the half-spaces: the optimum of the track problem, which the
        admissibility loop returns as is; with a slack link, the loop's next step (the cart held
        there, :meth:`SolveContext._hold_cart`). Returns ``(solution, beta, solves)`` or None
        (then the convex problem decides)."""
        ctx, o = self.ctx, self.ctx.options
        m = len(ctx.lengths) + 1
        cf = self._track_field(m, common)
        nodes = np.empty((m, 3))
        lo = min(max(float(bounds[0]), -1e6), 1e6)
        hi = min(max(float(bounds[1]), -1e6), 1e6)
        code, s = track_equilibrium(cf, base0, self._track_dir, self._across, position,
                                    ctx.lengths, float(o.centring), lo, hi, nodes)
        if code == UNCERTIFIED_CODE:
            return None
        if hs:  # free nodes: the cart's and the arm's, not the target
            hs_n, hs_o = self._halfspaces(hs)
            if float((nodes[:-1] @ hs_n.T - hs_o).max()) > 0.0:
                return None
        slack = np.empty(m - 1)
        slack_and_objective(cf, nodes, ctx.lengths, slack)  # l_i - |p_i - p_{i-1}|
        objective = float((cf * nodes).sum()) + float(o.centring) * abs(s)
        sol = NodeSolution("optimal", nodes, slack, float(s), objective, 0.0, "equilibrium",
                           stage="common")
        if slack.max() <= ctx.eps:
            return sol, 0.0, 1
        # A slack link: as SolveContext.admissible does for a track base, the cart is held
        # where the relaxed optimum put it and the fixed-base loop stretches the chain.
        p1 = ctx.problem(shape)
        ctx.set_constraints(p1, None, hs)
        out = ctx._hold_cart(p1, common, sol, position, hint, {"soft_weight": o.soft_weight})
        if out is None:
            return None
        return out[0], out[1], out[2] + 1

    def _track_field(self, m: int, common) -> np.ndarray:
        """``alpha`` times the common field on the ``m`` nodes, kept while the same field comes
        back (the vertical field of every solve)."""
        key = self._cache.get("track_field")
        if key is not None and same_field(common, key[0], key[1]):
            return key[2]
        cf = np.ascontiguousarray(self.ctx.options.alpha * common_field(m, common))
        self._cache["track_field"] = (common, np.array(common, dtype=float), cf)
        return cf

    def _halfspaces(self, hs):
        """World normals (3-D) and offsets of ``hs``, kept while the same objects come back."""
        key = self._cache.get("track_hs_key")
        if key is None or len(key) != len(hs) or any(a is not b for a, b in zip(key, hs,
                                                                                 strict=True)):
            n = np.zeros((len(hs), 3))
            for i, h in enumerate(hs):
                n[i, : len(h.normal)] = h.normal
            self._cache["track_hs"] = (n, np.array([h.offset for h in hs], dtype=float))
            self._cache["track_hs_key"] = key = tuple(hs)
        return self._cache["track_hs"]

    def _shape(self, stage: int, n_hs: int, local: bool) -> ProblemShape:
        """The node problem's shape of a stage (kept: built once per key)."""
        key = (stage, n_hs, local)
        shape = self._shape_of.get(key)
        if shape is None:
            o, lengths = self.ctx.options, tuple(self.ctx.lengths)
            shape = (ProblemShape(3, lengths, target=o.target_mode, base="track",
                                  n_halfspaces=slots(n_hs)) if stage == 1 else
                     ProblemShape(2, lengths, target=o.target_mode, n_halfspaces=slots(n_hs),
                                  obstacle_slots=local))
            self._shape_of[key] = shape
        return shape

    def _stage1_fast(self, position, base0, v, w, field, hs, shape, hint):
        """:meth:`_stage1` through :meth:`_track_fast`; None when one of its solves is not
        settled there (then :meth:`_stage1` runs)."""
        ctx, o = self.ctx, self.ctx.options
        bounds = (ctx.lo[0], ctx.hi[0])
        if field is not None:
            out = self._track_fast(field, base0, position, bounds, hs, shape, hint)
            return None if out is None else (*out, field)
        vertical = self._vertical(w)
        out = self._track_fast(vertical, base0, position, bounds, hs, shape, hint)
        if out is None:
            return None
        sol = out[0]
        if o.horizontal == "none":
            return (*out, vertical)
        h = position - sol.nodes[0]
        h = h - (h @ w) * w
        if np.linalg.norm(h) < 1e-9 * max(1.0, ctx.robot.reach):
            return (*out, vertical)
        common = self.cart_field(unit(h))
        if o.horizontal == "forward":
            s0 = float((sol.nodes[0] - base0) @ v)
            foot = float(np.clip((position - base0) @ v, ctx.lo[0], ctx.hi[0]))
            stop = s0 + FORWARD_TRAVEL * (foot - s0)
            bounds = (min(s0, stop), max(s0, stop))
        out2 = self._track_fast(common, base0, position, bounds, hs, shape, hint)
        if out2 is None:
            return None
        return out2[0], out2[1], out[2] + out2[2], common

    def _vertical(self, w) -> np.ndarray:
        """``vertical * w`` (the turn axis), computed once."""
        v = self._cache.get("vertical")
        if v is None or v[0] is not self.ctx.zero:  # w: the zero geometry's turn axis
            v = self._cache["vertical"] = (self.ctx.zero, self.ctx.options.vertical * w)
            v[1].flags.writeable = False
        return v[1]

    def held_points(self, position, rotation) -> dict[str, np.ndarray]:
        return {"target": position}

    def _beyond_reach(self, position, base0, v) -> str:
        """A certificate before any solve: the target farther from every cart position on the
        track than the arm's reach (``math.hypot`` keeps huge targets from overflowing)."""
        ctx = self.ctx
        d = position - base0
        dv = float(d @ v)
        # np.clip(dv, lo, hi), in scalars
        s = min(max(dv, float(ctx.lo[0])), float(ctx.hi[0])) if math.isfinite(dv) else ctx.hi[0]
        finite = math.isfinite(s)
        gap = math.hypot(*(d - s * v if finite else d))
        reach = self._reach
        if not finite or gap > reach * (1 + 1e-9) + ctx.eps:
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
        prev_nodes = (partial(_prev_nodes, ctx.robot, prev) if prev is not None
                      else None)  # held-node candidates when tracking, computed if needed
        # Stage 1: the 3-D relaxation with the cart free on its track chooses the cart position.
        fast_ok = self._fast_ok(local)
        shape1 = self._shape(1, len(hs), False)
        first = None
        if fast_ok:
            if shape1 not in self._shapes:  # built once, for the solves handed over
                ctx.problem(shape1)
                self._shapes.add(shape1)
            first = self._stage1_fast(position, base0, v, w, field, hs, shape1, prev_nodes)
        if first is not None:
            sol1, beta1, solves1, common = first
        else:
            p1 = ctx.problem(shape1)
            ctx.set_constraints(p1, None, hs)
            kw1 = dict(soft_weight=o.soft_weight, track_direction=v, centring=o.centring,
                       track_bounds=(ctx.lo[0], ctx.hi[0]))
            sol1, beta1, solves1, common = self._stage1(p1, position, base0, v, w, field,
                                                        prev_nodes, kw1)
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
        T = np.empty((3, 2))  # world -> plane coordinates
        T[:, 0], T[:, 1] = u, w
        if field is None:  # the horizontal part along the plane's own axis: towards the target
            common = self.cart_field(u)
        c2 = common @ T  # one vector, or one row per node (Remark 1)
        goal2 = plane.to_plane(goal)
        shape2 = self._shape(2, len(hs), local is not None)
        second = None
        if fast_ok:
            if shape2 not in self._shapes:
                ctx.problem(shape2)
                self._shapes.add(shape2)
            frame = (T, np.ascontiguousarray(node0, dtype=float))
            second = fast_admissible(ctx, ctx.lengths, c2, self._base2, goal2, {}, frame, hs,
                                     local, self._cache)
        if second is not None:
            sol, beta, solves = second
        else:
            p2 = ctx.problem(shape2)
            ctx.set_constraints(p2, local, hs, plane=plane)
            sol, beta, solves = ctx.admissible(p2, c2, np.zeros(2), goal2,
                                               None if prev_nodes is None else
                                               (lambda: plane.to_plane(prev_nodes())),
                                               soft_weight=o.soft_weight)
            res = ctx.from_solution(sol, beta, solves + solves1, prev)
            if res is not None:
                return res
        track = (node0 - base0) @ v
        turn = z.q0[1] + math.atan2(cross(s.plane.ex, u) @ w, s.plane.ex @ u)
        arm = (planar_arm_angles(sol.nodes, self.phi0, self.signs) if fast_ok
               else planar_angles(sol.nodes, self.phi0, self.signs))
        angles = np.empty(len(arm) + 2)
        angles[0], angles[1], angles[2:] = z.q0[0] + track, turn, arm
        nodes_w = plane.to_world(sol.nodes)
        goal_w = plane.to_world(sol.nodes[-1]) if o.target_mode == "soft" else position
        if fast_ok:
            out = fast_finish(ctx, angles, prev, nodes_w, goal_w, sol, beta, solves + solves1)
        else:
            out = ctx.finish(angles, prev, nodes_w, goal_w, None, sol, beta, solves + solves1)
        out.extras["plane_offset"] = float(np.abs((nodes_w - node0) @ plane.normal).max())
        out.extras["cart_stage"] = {"stage": sol1.stage, "held": dict(sol1.held or {}),
                                    "track": float(track)}
        return out
