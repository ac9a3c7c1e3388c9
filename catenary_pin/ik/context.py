"""What every robot kind's strategy shares: the problem cache, the admissibility loop, the finish
(limits, FK check, polish) and the failure reports.

The admissibility loop is the paper's pseudocode: solve with the common field (weight
``alpha``); while a link is slack by more than ``eps``, add Proposition 4's auxiliary forces with
weight ``beta`` (from ``beta_step``, doubling up to ``beta_max``), then Remark 2's pair. When a
link is still slack, intermediate nodes are held one by one at points chosen from the slack
pattern (:mod:`catenary_pin.nodes.split`), each stretch between held nodes with its own forces:
for a chain without workspace constraints this settles every reachable target, so
``inadmissible`` is reported only after that search (see :meth:`SolveContext.admissible`). A free
chain between two held points is solved through its dual (:mod:`catenary_pin.nodes.equilibrium`)
when the backend allows closed forms; anything it does not certify goes to the convex problem.

Fields may be node-specific (Remark 1: one row per node of ``robot.nodes(q)``), and the option
``node_constraints`` adds the paper's general linear equalities and inequalities (9)-(10) on the
nodes to every node problem; a solve succeeds only when the FK nodes satisfy them.
"""

from __future__ import annotations

from dataclasses import replace
from functools import partial

import numpy as np

from catenary_pin.decode.angles import nearest_equivalent, within
from catenary_pin.decode.zero import zero_geometry
from catenary_pin.errors import InvalidArgumentError
from catenary_pin.geometry import pose_error, unit
from catenary_pin.ik import result as st
from catenary_pin.ik.options import IKOptions
from catenary_pin.ik.refine import refine
from catenary_pin.ik.result import IKResult
from catenary_pin.nodes.backends import get_backend
from catenary_pin.nodes.constraints import (
    HalfSpace,
    count_node_constraints,
    stack_halfspaces,
    stack_node_constraints,
)
from catenary_pin.nodes.equilibrium import solve_chain, solve_held_chain
from catenary_pin.nodes.fields import (
    as_node_field,
    auxiliary_forces,
    common_field,
    pull_direction,
    remark2_forces,
    segment_forces,
)
from catenary_pin.nodes.shape import NodeProblemBackend, NodeSolution, ProblemShape
from catenary_pin.nodes.split import MARGINS, constrained_points, inside_annuli, split_point
from catenary_pin.robots.model import Robot
from catenary_pin.robots.structure import Plane
from catenary_pin.validate import embed3

#: How far beyond a limit (rad or model units) an approximate structure's decoded joint may land
#: and still be pulled back onto it before the polish.
APPROX_LIMIT_SLACK = 0.05


def slots(n: int) -> int:
    """Half-space slot count: rounded up so that a few more or less reuse one problem."""
    return 0 if n == 0 else int(4 * np.ceil(n / 4))


class SolveContext:
    """The robot, its options and the compiled node problems (one per shape, built on first use).

    Attributes:
        eps: link activity tolerance; ``lengths``: the node-problem link lengths (an approximate
            structure's widened by a few residuals, so that reachable targets stay feasible;
            the FK polish then removes the error); ``pos_tol``: the FK check's position tolerance.
    """

    def __init__(self, robot: Robot, options: IKOptions):
        s = robot.structure
        self.robot = robot
        self.data = robot.model.createData()  # this solver's own: see Robot.fk_data
        self.options = options
        self.backend = get_backend(options.backend)
        self.zero = zero_geometry(robot)
        self.lo, self.hi = robot.chain_limits()
        self.revolute = robot.revolute
        self.problems: dict[ProblemShape, NodeProblemBackend] = {}
        self.eps = options.eps or 1e-5 * float(np.max(s.link_lengths))
        self.lengths = s.link_lengths + (4 * s.residual if s.approximate else 0.0)
        self.pos_tol = options.position_tolerance or 1e-7 * max(1.0, s.reach)
        n = s.n_nodes
        # Nodes that no solve of this robot holds: all but the fixed base and an exact target.
        first = 0 if robot.kind == "cart" else 1
        self.free_rows = tuple(range(first, n if options.target_mode == "soft" else n - 1))
        self.node_constraints = tuple(getattr(options, "node_constraints", ()) or ())
        self._installed: dict[int, tuple] = {}  # id(problem) -> its set_constraints arguments
        if options.field is not None:
            dim = 2 if robot.kind == "planar" else 3
            self.option_field = self.check_field(np.asarray(options.field, dtype=float), dim)
        else:
            self.option_field = None

    def check_field(self, field, dim: int) -> np.ndarray:
        """A per-solve field: a non-zero vector of the strategy's dimension, or (Remark 1) one row
        per node of ``robot.nodes(q)`` (:func:`~catenary_pin.nodes.fields.as_node_field`: equal
        rows on the free nodes give back the vector)."""
        return as_node_field(field, "field", dim, self.robot.structure.n_nodes, self.free_rows)

    def problem(self, shape: ProblemShape) -> NodeProblemBackend:
        """The compiled problem of ``shape`` (with the slots of the node constraints that bind
        its nodes), built on first use."""
        if self.node_constraints:
            eq, ineq = count_node_constraints(self.node_constraints, shape.n_nodes,
                                              self.robot.structure.n_nodes)
            shape = replace(shape, n_node_eq=eq, n_node_ineq=ineq)
        p = self.problems.get(shape)
        if p is None:
            p = self.problems[shape] = self.backend.problem(shape)
        return p

    # --- the admissibility loop --------------------------------------------------------------
    def admissible(self, prob: NodeProblemBackend, common: np.ndarray, base, target,
                   hint=None, hold: bool = True, **kw):
        """Solve with ``alpha * common``; add Proposition 4's, then Remark 2's forces if needed;
        then hold intermediate nodes (:func:`hold_nodes`; not without ``hold``, where the slack
        solution is returned for the caller's own choice of held node).

        ``common`` is one field vector or one row per node (Remark 1; the problem's nodes are the
        first rows of ``robot.nodes(q)``). ``hint``: node points of the previous configuration
        (problem coordinates), or a function giving them, candidates for held nodes. Returns
        ``(solution, beta, solves)``; the solution's ``stage`` names the step that settled it."""
        o = self.options
        sh = prob.shape
        m = sh.n_nodes
        if target is not None and sh.target == "equal" and sh.base == "fixed":
            early = self._outside_reach(prob, base, target)
            if early is not None:
                return early, 0.0, 0
        cf = o.alpha * common_field(m, common)
        if not np.any(cf[list(sh.free)] if np.ndim(common) == 2 else common):
            raise InvalidArgumentError("field", "has no component in the arm's plane: the node "
                                       "problem has no unique optimum")
        pull = pull_direction(common, [i for i in sh.free if i < m])
        tgt = target if target is not None else base + unit(-pull) * prob.lengths.sum()
        r2 = remark2_forces(m, base, tgt) if m >= 6 else None
        cache = {}

        def aux():
            if "aux" not in cache:
                cache["aux"] = auxiliary_forces(m, base, tgt, pull, prob.lengths)
            return cache["aux"]

        stages = [("proposition4", aux)]
        if r2 is not None and np.any(r2):
            stages.append(("remark2", lambda: aux() + r2))
        # A free chain between two held points: its dual first (it ignores constraints; with
        # them its optimum stands only when it satisfies them, checked in _beta_loop).
        chain = None
        if (self.backend.closed_forms and sh.target == "equal" and sh.base == "fixed"
                and not sh.fixed and m >= 3):
            def chain(field):
                return solve_chain(field, base, target, prob.lengths)
        if sh.base == "track":
            # The relaxed optimum chooses the cart; a slack link is then stretched with the cart
            # held there (the forces of Proposition 4 would drag a sliding base along).
            sol = prob.solve(cf, base, target, **kw)
            sol.stage = "common"
            if sol.status != "optimal" or np.max(sol.link_slack) <= self.eps:
                return sol, 0.0, 1
            out = self._hold_cart(prob, common, sol, target, hint, kw)
            if out is not None:
                return out[0], out[1], out[2] + 1
            stages = stages[:0] + [("common", lambda: np.zeros_like(cf))]
        sol, beta, solves = self._beta_loop(prob, cf, stages, base, target, chain, kw)
        if hold and sol.status == "optimal" and np.max(sol.link_slack) > self.eps and m >= 3:
            sol, beta, n = self.hold(prob, common, base, target, sol, beta, hint, **kw)
            solves += n
        return sol, beta, solves

    def hold(self, prob: NodeProblemBackend, common, base, target, sol, beta, hint=None, **kw):
        """The held-node search (:func:`hold_nodes`) for ``sol``, which :meth:`admissible`
        without ``hold`` left slack (same ``common``, ends and keywords). Returns ``(solution,
        beta, solves)``."""
        m = prob.shape.n_nodes
        cf = self.options.alpha * common_field(m, common)
        pull = pull_direction(common, [i for i in prob.shape.free if i < m])
        return hold_nodes(self, prob, cf, pull, base, target, sol, beta, hint, kw)

    def _beta_loop(self, prob, cf, stages, base, target, chain, kw):
        """The paper's pseudocode: ``cf``, then ``cf + beta * alpha * forces`` for each stage's
        forces, ``beta`` from ``beta_step`` doubling to ``beta_max``. Returns at the first
        admissible (or not optimal) solution. ``chain``: a closed form ``field -> solution or
        None`` tried before the convex problem, or None."""
        o = self.options
        sh = prob.shape
        # With workspace, obstacle or node constraints, the chain's optimum stands when it
        # satisfies them (the minimum over a larger set, reached inside the smaller one).
        constrained = bool(sh.n_halfspaces or sh.obstacle_slots or sh.n_node_eq
                           or sh.n_node_ineq)
        solves, sol, beta = 0, None, 0.0
        for k, (name, forces) in enumerate(stages):
            beta = 0.0 if k == 0 else o.beta_step
            while beta <= o.beta_max + 1e-12:
                field = cf if beta == 0.0 else cf + beta * o.alpha * forces()
                sol = chain(field) if chain is not None else None
                if sol is not None and constrained and prob.violation(sol.nodes) > 0.0:
                    sol = None
                if sol is None:
                    sol = prob.solve(field, base, target, **kw)
                solves += 1
                if sol.status != "optimal" or np.max(sol.link_slack) <= self.eps:
                    sol.stage = "common" if beta == 0.0 else name
                    return sol, beta, solves
                beta = o.beta_step if beta == 0.0 else 2 * beta
        sol.stage = stages[-1][0]
        return sol, beta, solves

    def _hold_cart(self, prob, common, sol, target, hint, kw):
        """The admissibility loop of a cart held where the relaxed optimum ``sol`` put it (a
        fixed-base problem of the same chain and constraints); None when that is infeasible
        (then the held-node search runs on the sliding cart)."""
        sh = prob.shape
        p2 = self.problem(replace(sh, base="fixed", fixed=tuple(k for k in sh.fixed if k)))
        local, hs, plane = self._installed.get(id(prob), (None, (), None))
        self.set_constraints(p2, local, hs, plane)
        kw2 = {k: v for k, v in kw.items()
               if k not in ("track_direction", "centring", "track_bounds")}
        out = self.admissible(p2, common, sol.nodes[0].copy(), target, hint, **kw2)
        if out[0].status == "infeasible":
            return None
        out[0].track = sol.track
        return out

    def _outside_reach(self, prob, base, target) -> NodeSolution | None:
        """The relaxation accepts slack strings inside the inner region; a chain does not."""
        lengths = prob.lengths
        inner = max(0.0, 2 * lengths.max() - lengths.sum())
        dist = float(np.linalg.norm(target - base))
        if dist < inner - self.eps:
            return NodeSolution("infeasible", None, None, np.nan, np.nan, 0.0, "geometry",
                                f"target node {dist:.6g} from the base, inside the "
                                f"unreachable inner region of radius {inner:.6g}")
        reach = float(lengths.sum())
        if not prob.shape.fixed and not dist <= reach * (1 + 1e-12):
            return NodeSolution("infeasible", None, None, np.nan, np.nan, 0.0, "geometry",
                                f"target node {dist:.6g} from the base, beyond the reach "
                                f"{reach:.6g}")
        return None

    # --- constraints ---------------------------------------------------------------------------
    def set_constraints(self, prob, local, hs: tuple[HalfSpace, ...], plane: Plane | None = None):
        """Half-spaces (world frame; restricted to ``plane`` for a planar problem), local
        obstacle constraints and the node constraints (option ``node_constraints``) into the
        problem's slots."""
        self._installed[id(prob)] = (local, hs, plane)
        hs_n, hs_o = stack_halfspaces(hs)
        if plane is not None:
            hs_n, hs_o = np.stack([hs_n @ plane.ex, hs_n @ plane.ey], axis=-1), hs_o - hs_n @ \
                plane.origin
        if prob.shape.obstacle_slots:
            prob.reset_constraints()
        if prob.shape.n_halfspaces:
            prob.set_halfspaces(hs_n, hs_o)
        if prob.shape.obstacle_slots and local is not None:
            centre, normal = np.asarray(local.ball_center), np.asarray(local.plane_normal)
            offset = np.asarray(local.plane_offset, dtype=float)
            if plane is not None:
                # World-frame constraints (2-D ones read as z = 0) restricted to the motion plane.
                centre, normal = embed3(centre), embed3(normal)
                centre = plane.to_plane(centre)
                offset = offset - normal @ plane.origin
                normal = np.stack([normal @ plane.ex, normal @ plane.ey], axis=-1)
            m = prob.shape.n_nodes  # a full-pose S-R-S problem stops at the wrist
            prob.set_local(centre[:m], np.asarray(local.ball_radius)[:m], normal[:m], offset[:m])
        sh = prob.shape
        if sh.n_node_eq or sh.n_node_ineq:  # after the reset above, which clears them
            frame = plane if plane is not None or sh.dim == 3 else self.robot.structure.plane
            rows = stack_node_constraints(self.node_constraints, sh.n_nodes, sh.dim,
                                          self.robot.structure.n_nodes,
                                          frame if sh.dim == 2 else None)
            prob.set_node_constraints(*rows)

    # --- results --------------------------------------------------------------------------------
    def from_solution(self, sol, beta, solves, prev) -> IKResult | None:
        """A failed node solve as a result, or None when it has an admissible solution."""
        if sol.status == "infeasible":
            margin = 4 * self.robot.structure.residual
            approx = (f"; approximate structure: certain up to {margin:.3g}"
                      if self.robot.approximate else "")
            return self.fail(st.INFEASIBLE, "the relaxed problem is infeasible: no "
                             f"configuration reaches the target ({sol.message}){approx}", prev,
                             sol, beta, solves)
        if sol.status != "optimal":
            return self.fail(st.SOLVER_ERROR, sol.message, prev, sol, beta, solves)
        if np.max(sol.link_slack) > self.eps:
            i = int(np.argmax(sol.link_slack))
            held = sorted(sol.held or ())
            return self.fail(
                st.INADMISSIBLE,
                f"link {i} stays slack by {sol.link_slack[i]:.3g} (> eps {self.eps:.3g}) after "
                f"the common field, Proposition 4 and Remark 2 up to beta = "
                f"{self.options.beta_max} and the held-node search (nodes held: {held or 'none'}"
                f"; a round with no candidate inside the constraints ends it)", prev, sol, beta,
                solves)
        return None

    def fail(self, status, message, prev, sol=None, beta=0.0, solves=0) -> IKResult:
        q = self.robot.configuration(prev) if prev is not None else self.robot.neutral()
        return IKResult(
            q=q, nodes=None if sol is None or sol.nodes is None else sol.nodes, success=False,
            status=status, message=message,
            link_slack=None if sol is None else sol.link_slack, beta=beta, solves=solves,
            backend="" if sol is None else sol.backend,
        )

    def fk_errors(self, q, position, rotation) -> tuple[float, float]:
        if len(position) == 2:
            position = self.robot.structure.plane.to_world(position)
        return pose_error(self.robot.ee_pose(q), position, rotation)

    def finish(self, angles, prev, nodes, position, rotation, sol, beta, solves) -> IKResult:
        """Angles into the limits (2 pi shifts), FK check, polish; the result says which."""
        r, o = self.robot, self.options
        ref = prev if prev is not None else self.zero.q0
        if o.joint_limits:
            angles = nearest_equivalent(angles, ref, self.lo, self.hi, self.revolute)
            # A track bound active in the node problem comes back a rounding error outside.
            slack = 1e-7 * max(1.0, r.structure.reach)
            pr = ~self.revolute
            angles[pr] = np.where((angles[pr] > self.hi[pr]) & (angles[pr] < self.hi[pr] + slack),
                                  self.hi[pr], angles[pr])
            angles[pr] = np.where((angles[pr] < self.lo[pr]) & (angles[pr] > self.lo[pr] - slack),
                                  self.lo[pr], angles[pr])
            if o.refine and r.approximate:
                # An approximate structure's widened balls put a joint at its limit a little
                # beyond it: start the polish (box-constrained) from the limit itself.
                near = (((angles > self.hi) & (angles < self.hi + APPROX_LIMIT_SLACK))
                        | ((angles < self.lo) & (angles > self.lo - APPROX_LIMIT_SLACK)))
                angles = np.where(near, np.clip(angles, self.lo, self.hi), angles)
        q = r.configuration(angles)
        pos_err, rot_err = self.fk_errors(q, position, rotation)
        refined = False
        rot_tol = o.orientation_tolerance
        if o.refine and (pos_err > self.pos_tol or rot_err > rot_tol):
            q2 = refine(r, q, position, rotation)
            e2 = self.fk_errors(q2, position, rotation)
            if e2[0] / self.pos_tol + e2[1] / rot_tol < pos_err / self.pos_tol + rot_err / rot_tol:
                q, (pos_err, rot_err), refined = q2, e2, True
        angles = r.chain_angles(q)
        res = IKResult(
            q=q, nodes=partial(r.nodes, q.copy()), success=False, status=st.SUCCESS,
            position_error=pos_err, orientation_error=rot_err, link_slack=sol.link_slack,
            error_bound=len(r.structure.link_lengths) * self.eps, beta=beta, solves=solves,
            backend=sol.backend, refined=refined,
        )
        res.extras["node_solution"] = nodes if nodes is not None else sol.nodes
        if sol.stage:
            res.extras["admissibility"] = {"stage": sol.stage, "held": dict(sol.held or {})}
        bad = self._node_constraint_failure(q, rotation) if self.node_constraints else None
        if bad is not None:
            res.status, res.message = bad
        elif not (pos_err <= self.pos_tol and (rotation is None or rot_err <= rot_tol)):
            res.status = st.FK_MISMATCH
            res.message = (f"Pinocchio FK does not confirm the decoded configuration: position "
                           f"error {pos_err:.3g}, orientation error {rot_err:.3g}")
        elif o.joint_limits and not within(angles, self.lo, self.hi):
            res.status = st.JOINT_LIMITS
            bad = np.flatnonzero((angles < self.lo - 1e-9) | (angles > self.hi + 1e-9))
            res.message = "decoded configuration violates the limits of " + ", ".join(
                r.chain_names[i] for i in bad)
        res.success = res.status == st.SUCCESS
        return res

    def _node_constraint_failure(self, q, rotation) -> tuple[str, str] | None:
        """The status and message when the FK nodes of ``q`` violate a node constraint by more
        than the error bound ``n * eps``: ``infeasible`` when it binds only nodes the target holds
        (the base, an exact target's tip, a full pose's wrist or a planar attitude's last joint),
        a certificate; otherwise ``fk_mismatch``. None when every constraint holds."""
        r = self.robot
        n = r.structure.n_nodes
        P = r.nodes(q)
        tol = max(self.pos_tol, len(r.structure.link_lengths) * self.eps)
        held = set() if r.kind == "cart" else {0}
        if self.options.target_mode == "equal":
            held.add(n - 1)
            if rotation is not None and r.kind != "cart":
                held.add(n - 2)
        for k, c in enumerate(self.node_constraints):
            v = c.violation(P)
            if v > tol:
                where = f"node constraint {k} (nodes {list(c.node)}) violated by {v:.3g}"
                if set(c.resolved(n)) <= held:
                    return st.INFEASIBLE, (f"{where} at nodes the target holds: no configuration "
                                           "reaching the target satisfies it")
                return st.FK_MISMATCH, f"Pinocchio FK nodes: {where} (> {tol:.3g})"
        return None


# --- the held-node fallback (module level: the search drives the context's problems) ----------
def hold_nodes(ctx: SolveContext, prob, cf, pull, base, target, sol, beta, hint, kw):
    """The fallback after Remark 2 (:mod:`catenary_pin.nodes.split`): hold an end of the slack
    link, then solve again through :meth:`SolveContext._beta_loop` with each stretch between held
    nodes getting its own Proposition 4 and Remark 2 forces; repeat while a link is slack.

    The ends of the chain count as held: the base and an exact target, or (a soft target)
    where the relaxed optimum put them. Each round tries the slack link's two end nodes on
    both sides of their circle, at the split radii of the first margin of
    :data:`~catenary_pin.nodes.split.MARGINS` that gives an admissible candidate (else the
    next margin), skipping candidates outside the workspace, obstacle or node constraints;
    (when tracking, the previous configuration's node is a candidate too, as it is when it
    fits both annuli); of the admissible candidates it keeps the one of least field energy
    (the field's choice),
    else the feasible one of least energy for the next round. Without constraints a candidate
    always exists, and the rounds end with every stretch of one or two links, which the
    construction stretches: every reachable target succeeds. With constraints, a round
    without a feasible candidate ends the search, reported ``inadmissible`` with the nodes
    held so far."""
    sh = prob.shape
    m, L = sh.n_nodes, prob.lengths
    held = {int(k): np.asarray(v, dtype=float) for k, v in (kw.get("fixed") or {}).items()}
    held[0] = np.asarray(base, dtype=float) if sh.base == "fixed" else sol.nodes[0].copy()
    held[m - 1] = (np.asarray(target, dtype=float) if sh.target == "equal"
                   else sol.nodes[m - 1].copy())
    constrained = bool(sh.n_halfspaces or sh.obstacle_slots or sh.n_node_eq
                       or sh.n_node_ineq)
    solves, best = 0, (sol, beta)
    if callable(hint):
        hint = hint()
    for _ in range(m - 2):
        j = int(np.argmax(sol.link_slack))
        a = max(h for h in held if h <= j)
        b = min(h for h in held if h >= j + 1)
        cands = []  # (slack, energy, k, X, (solution, beta, solves))
        for margin in MARGINS:
            for k in (j, j + 1):
                if not a < k < b:
                    continue
                rows = _rows_on(prob, k, held) if sh.n_node_eq or sh.n_node_ineq else None
                if rows and (rows[0] or rows[1]):  # the node's own rows: points meeting them
                    points = constrained_points(held[a], held[b], L[a:k], L[k:b], sol.nodes[k],
                                                pull, *rows, margin, ctx.pos_tol)[:3]
                else:
                    points = [split_point(held[a], held[b], L[a:k], L[k:b], sol.nodes[k],
                                          pull, margin, mirror) for mirror in (False, True)]
                if hint is not None and margin == MARGINS[0]:
                    h = np.asarray(hint[k], dtype=float)
                    fits = inside_annuli(h, held[a], held[b], L[a:k], L[k:b], ctx.eps)
                    points.insert(0, h if fits else split_point(
                        held[a], held[b], L[a:k], L[k:b], h, pull, 0.0))
                for X in points:
                    if X is None:
                        continue
                    if constrained:
                        trial = sol.nodes.copy()
                        trial[k] = X
                        if prob.violation(trial) > ctx.pos_tol:
                            continue
                    out = _solve_held(ctx, prob, cf, pull, {**held, k: X}, base, target, kw)
                    solves += out[2]
                    s2 = out[0]
                    if s2.status == "optimal":
                        cands.append((float(np.max(s2.link_slack)),
                                      float(np.sum(cf * s2.nodes)), k, X, out))
            if any(c[0] <= ctx.eps for c in cands):
                break
        if not cands:
            break
        ok = [c for c in cands if c[0] <= ctx.eps]
        _, _, k, X, (sol, beta, _) = min(ok or cands, key=lambda c: c[1])
        held[k] = X
        best = (sol, beta)
        sol.stage = "held_nodes"
        sol.held = {i: held[i].copy() for i in sorted(held) if 0 < i < m - 1}
        if ok:
            return sol, beta, solves
    return best[0], best[1], solves

def _rows_on(prob, k: int, held: dict):
    """The node-constraint rows of ``prob`` that bind node ``k`` and otherwise only held nodes,
    as ``(normal, offset)`` on ``k``'s point: ``(equalities, inequalities)``."""
    out = ([], [])
    G_eq, g_eq, G_in, g_in = prob.node_rows()
    for j, (G, g) in enumerate(((G_eq, g_eq), (G_in, g_in))):
        for r in range(len(g)):
            used = [i for i in range(G.shape[1]) if np.any(G[r, i])]
            if k not in used or any(i != k and i not in held for i in used):
                continue
            o = g[r] - sum(G[r, i] @ held[i] for i in used if i != k)
            out[j].append((G[r, k], float(o)))
    return out


def _solve_held(ctx: SolveContext, prob, cf, pull, held, base, target, kw):
    """The node problem of ``prob``'s shape with the interior nodes of ``held`` held too
    (its constraints installed again), through the admissibility loop with the forces of each
    stretch."""
    sh = prob.shape
    m = sh.n_nodes
    ends = {0} if sh.base == "fixed" else set()
    if sh.target == "equal":
        ends.add(m - 1)
    fixed = tuple(sorted(k for k in held if k not in ends))
    p2 = ctx.problem(replace(sh, fixed=fixed))
    local, hs, plane = ctx._installed.get(id(prob), (None, (), None))
    ctx.set_constraints(p2, local, hs, plane)
    kw2 = {**kw, "fixed": {k: held[k] for k in fixed}}
    L = prob.lengths
    stages = [("held_nodes", lambda: segment_forces(m, held, pull, L)),
              ("held_nodes", lambda: segment_forces(m, held, pull, L, remark2=True))]
    chain = None
    if ctx.backend.closed_forms and sh.base == "fixed":
        def chain(field):  # independent free chains between the held nodes: their duals
            return solve_held_chain(field, held, L)
    return ctx._beta_loop(p2, cf, stages, base, target, chain, kw2)
