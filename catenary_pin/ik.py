"""Inverse kinematics by the catenary method: node problem, admissibility loop, decoding, FK check.

``IKSolver`` is the one state object: it holds the compiled node problems of a robot (one per
problem shape), the decoders and the options; ``solve`` changes Parameter values only.

Flow of a solve:

1. Build the node targets: the end-effector point; for an S-R-S arm with an attitude, also the
   wrist point :math:`W = p + R\\,w_{ee}` (Section 2.4), which leaves the elbow as the only free
   node.
2. Solve the relaxed problem with the common field (weight ``alpha``). If a link is slack by more
   than ``eps``, add the auxiliary forces of Proposition 4 with weight ``beta``, raised by
   ``beta_step`` up to ``beta_max``, then Remark 2's pair (the paper's pseudocode). An infeasible
   relaxation is a certificate that no configuration reaches the target. With the default
   backend ``"auto"`` the relaxed problem is solved in closed form where that is exact (the
   full-pose elbow circle; a free chain through its dual, :mod:`catenary_pin.chain`), compiled
   with numba for S-R-S arms (:mod:`catenary_pin.srs_kernel`), and by Clarabel otherwise.
3. Decode the nodes to joint values in closed form; for S-R-S arms search the elbow circle and the 8
   branches for a configuration inside the joint limits, nearest to the field's choice.
4. Check with Pinocchio FK; polish with a few Gauss-Newton steps when the activity tolerance left an
   error above the tolerance (approximate robots need this). Only an FK-confirmed configuration
   inside the limits is reported as a success.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, replace
from functools import partial

import numpy as np
import pinocchio as pin

from . import result as st
from .chain import BACKEND as CHAIN_BACKEND
from .chain import TAUT, solve_chain
from .chain import admissible as chain_admissible
from .decode import (
    SRSDecoder,
    cross,
    nearest_equivalent,
    planar_angles,
    rot,
    within,
    zero_geometry,
)
from .decode_rows import decode_rows
from .errors import InvalidArgumentError
from .fields import auxiliary_forces, common_field, remark2_forces, unit
from .problem import NodeProblem, NodeSolution, ProblemShape
from .result import IKResult
from .robot import Robot
from .structure import Plane
from .validate import as_halfspaces, as_position, as_rotation, as_vector, finite_real


@dataclass(frozen=True)
class IKOptions:
    """Options of :class:`IKSolver` (all have defaults that suit the bundled robots).

    Attributes:
        field: common field :math:`c` (dim 2 in the motion plane for planar chains, dim 3 else);
            nodes are pulled along :math:`-c`. Default: planar :math:`\\theta = \\pi/2`; S-R-S
            :math:`c = (0, 0, -1)` (elbow pulled up); cart: from ``vertical``/``horizontal``.
        theta: planar shortcut, :math:`c = (\\cos\\theta, \\sin\\theta)`.
        alpha: weight of the common field.
        beta_step, beta_max: the auxiliary functional's schedule (in units of ``alpha``): the
            paper adds a constant step; here ``beta`` starts at ``beta_step`` and doubles up to
            ``beta_max``, which reaches large weights (narrow normal cones near the workspace
            boundary) in a dozen solves.
        eps: link activity tolerance (default ``1e-5`` times the longest link); the end-effector
            error before polishing is at most ``n * eps`` (the FK check and Gauss-Newton polish
            then bring it under ``position_tolerance``).
        backend: ``"auto"`` (default): ``"closed_form"`` where it is exact, else
            ``"clarabel_direct"``. ``"clarabel"`` (cvxpy + Clarabel) or ``"scs"``; each falls
            back on the other. ``"clarabel_direct"``: the same SOCP assembled for Clarabel without
            cvxpy (:mod:`catenary_pin.problem_direct`, data updated in place), falling back on
            the cvxpy problem. ``"closed_form"``: for full-pose S-R-S targets without workspace
            or obstacle constraints, the elbow in closed form (:func:`elbow_closed_form`) and the
            compiled decoding of :mod:`catenary_pin.srs_kernel`, no convex solver; other
            problems then use Clarabel through cvxpy.
        joint_limits: enforce the URDF limits (search S-R-S redundancy and branches).
        refine: polish the decoded configuration with Gauss-Newton steps under Pinocchio FK.
        position_tolerance, orientation_tolerance: success thresholds for the FK check
            (default ``1e-7 * max(1, reach)`` and ``1e-7`` rad).
        target_mode: ``"equal"`` (exact target) or ``"soft"`` (distance cost, Remark 5).
        soft_weight: weight :math:`\\gamma_N` of the soft target.
        halfspaces: workspace half-spaces ``normal . x <= offset`` (world frame) on free nodes.
        vertical: cart: weight of the vertical field, sign = concavity (+ up: the chain sags).
        horizontal: cart: ``"forward"``, ``"none"`` or ``"backward"`` horizontal field.
        horizontal_weight, centring: cart weights :math:`\\gamma_H`, :math:`\\gamma_K`.
    """

    field: tuple | None = None
    theta: float | None = None
    alpha: float = 1.0
    beta_step: float = 0.5
    beta_max: float = 1000.0
    eps: float | None = None
    backend: str = "auto"
    joint_limits: bool = True
    refine: bool = True
    position_tolerance: float | None = None
    orientation_tolerance: float = 1e-7
    target_mode: str = "equal"
    soft_weight: float = 10.0
    halfspaces: tuple = ()
    vertical: float = 1.0
    horizontal: str = "none"
    horizontal_weight: float = 0.5
    centring: float = 0.1


class IKSolver:
    """Catenary IK for one robot. Build once, call :meth:`solve` for each target.

    A solver reuses buffers and the robot's Pinocchio data: use one per thread (the batch call,
    :func:`catenary_pin.batch.solve_srs_batch`, runs its own threads safely)."""

    def __init__(self, robot: Robot, **options):
        if not isinstance(robot, Robot):
            raise InvalidArgumentError("robot",
                                       f"expected a catenary_pin Robot, got {type(robot)!r}")
        self.robot = robot
        self.options = _check_options(robot, IKOptions(**_known(options)))
        s = robot.structure
        self.kind = s.kind
        self.zero = zero_geometry(robot)
        self.lo, self.hi = robot.chain_limits()
        self.revolute = np.array([ln for ln in _revolute_mask(robot)])
        self._problems: dict[ProblemShape, NodeProblem] = {}
        self.eps = self.options.eps or 1e-5 * float(np.max(s.link_lengths))
        # An approximate structure's node lengths are right only up to its residual: widen the
        # balls by a few residuals so that reachable targets stay feasible; the FK polish then
        # removes the error (and infeasibility is a certificate only up to that margin).
        self.lengths = s.link_lengths + (4 * s.residual if s.approximate else 0.0)
        self.pos_tol = self.options.position_tolerance or 1e-7 * max(1.0, s.reach)
        self._kernel = None
        if self.kind == "srs":
            self.srs = SRSDecoder(robot)
            self._srs_field = np.array(self.options.field if self.options.field is not None
                                       else (0.0, 0.0, -1.0), dtype=float)
            total = float(self.lengths.sum())
            self._reach = (total, max(0.0, 2 * float(self.lengths.max()) - total))
            # Shoulder-wrist distances that joint 4's limits allow (|W - S| depends on it only),
            # kept 2 % inside the range.
            grid = np.linspace(max(self.lo[3], -np.pi), min(self.hi[3], np.pi), 721)
            d = [np.linalg.norm(self.srs.a + rot(self.srs.w[3], g) @ self.srs.b) for g in grid]
            span = max(d) - min(d)
            self.sw_range = (min(d) + 0.02 * span, max(d) - 0.02 * span)
            # The compiled path (exact link lengths only: an approximate structure's widened
            # balls need the general path's polish; it always applies the joint limits).
            if (self.options.backend in ("closed_form", "auto") and not robot.approximate
                    and self.options.joint_limits):
                from .srs_kernel import PoseKernel

                c = self.options.field if self.options.field is not None else (0.0, 0.0, -1.0)
                self._kernel = PoseKernel(robot, self.srs, self.lo, self.hi, c,
                                          np.clip(self.zero.q0, self.lo, self.hi))
        else:
            plane = s.plane
            uv0 = plane.to_plane(self.zero.nodes)
            if self.kind == "planar":
                self.arm_axes = self.zero.axes
            else:
                self.arm_axes = self.zero.axes[2:]
            d0 = np.diff(uv0, axis=0)
            self.phi0 = np.arctan2(d0[:, 1], d0[:, 0])
            self.signs = np.sign(self.arm_axes @ plane.normal)

    # --- problems ---------------------------------------------------------------------------
    def problem(self, shape: ProblemShape) -> NodeProblem:
        """The compiled problem of ``shape``, built on first use only."""
        p = self._problems.get(shape)
        if p is None:
            direct = self.options.backend in ("clarabel_direct", "auto")
            p = self._problems[shape] = DirectWithFallback(shape) if direct else NodeProblem(shape)
        return p

    @property
    def problems_built(self) -> int:
        return len(self._problems)

    # --- public entry point -------------------------------------------------------------------
    def solve(self, position, rotation=None, q_prev=None, field=None, local=None,
              halfspaces=None) -> IKResult:
        """Solve for the end-effector ``position`` (and ``rotation``, a 3x3 matrix, if given).

        Args:
            position: target point, world frame (planar chains also accept 2 plane coordinates).
            rotation: target attitude (S-R-S arms), or None for a position-only target.
            q_prev: previous configuration when tracking: branches and singular angles follow it.
            field: common field for this solve (overrides the option).
            local: local obstacle constraints (:class:`catenary_pin.collision.LocalConstraints`).
            halfspaces: workspace half-spaces for this solve (override the option).
        """
        t0 = time.perf_counter()
        if (rotation is not None and self.kind == "srs" and self._kernel is not None
                and local is None and halfspaces is None and not self.options.halfspaces):
            res = self._solve_pose_compiled(position, rotation, q_prev, field)
            if res is not None:
                res.solve_time = time.perf_counter() - t0
                return res
        r = self.robot
        position = as_position(position, "position", 2 if self.kind == "planar" else 3)
        if rotation is not None:
            rotation = as_rotation(rotation, "rotation")
            if self.kind == "cart":
                raise InvalidArgumentError("rotation", "the arm on a cart takes position targets "
                                           "only")
        if q_prev is not None:
            q_prev = r.check_q(q_prev, "q_prev")
        hs = self.options.halfspaces if halfspaces is None else as_halfspaces(halfspaces)
        if field is not None:
            field = as_vector(field, "field", 2 if self.kind == "planar" else 3)
        if local is not None:
            self._check_local(local)
        prev = r.chain_angles(q_prev) if q_prev is not None else None
        outside = self._outside_workspace(position, rotation, hs)
        if outside:
            res = self._fail(st.INFEASIBLE, outside, prev)
            res.solve_time = time.perf_counter() - t0
            return res
        if self.kind == "srs":
            res = self._solve_srs(position, rotation, prev, field, local, hs)
        elif self.kind == "planar":
            res = self._solve_planar(position, rotation, prev, field, local, hs)
        else:
            res = self._solve_cart(position, prev, field, local, hs)
        res.solve_time = time.perf_counter() - t0
        if not res.success and q_prev is not None:
            # A tracking run holds its last good configuration; the attempt stays inspectable.
            res.extras["attempt"] = res.q
            res.q = np.array(q_prev, dtype=float)
            res.nodes = r.nodes(res.q)
        return res

    def _check_local(self, local) -> None:
        names = ("ball_center", "ball_radius", "plane_normal", "plane_offset")
        if not all(hasattr(local, n) for n in names):
            raise InvalidArgumentError(
                "local", f"expected LocalConstraints (with {', '.join(names)}), got "
                f"{type(local).__name__}")
        m = self.robot.structure.n_nodes
        centre = np.asarray(local.ball_center, dtype=float)
        dims = (2, 3) if self.kind == "planar" else (3,)
        if centre.ndim != 2 or centre.shape[0] != m or centre.shape[1] not in dims:
            raise InvalidArgumentError(
                "local", f"constraints for {centre.shape} nodes; this robot has {m} nodes of "
                f"dimension {' or '.join(map(str, dims))}")
        for n in names:
            if not np.all(np.isfinite(np.asarray(getattr(local, n), dtype=float))):
                raise InvalidArgumentError("local", f"{n} contains NaN or infinite values")

    def _outside_workspace(self, position, rotation, hs) -> str:
        """Held nodes (the target; a full pose's wrist) outside a half-space: no solve needed."""
        if not hs:
            return ""
        p = position
        if len(p) == 2:
            p = self.robot.structure.plane.to_world(p)
        held = {"target": p}
        if self.kind == "srs" and rotation is not None:
            held["wrist point"] = self.srs.wrist_point(position, rotation)
        for what, x in held.items():
            for k, (n, o) in enumerate(hs):
                v = float(n @ x[:len(n)] - o)
                if v > self.pos_tol:
                    return (f"{what} outside the admissible workspace: half-space {k} violated by "
                            f"{v:.4g}; no configuration reaches it")
        return ""

    # --- admissibility loop -------------------------------------------------------------------
    def _admissible(self, prob: NodeProblem, common: np.ndarray, base, target, **kw):
        """Solve with ``alpha * common``; add Proposition 4's, then Remark 2's forces if needed."""
        o = self.options
        m = prob.shape.n_nodes
        if target is not None and prob.shape.target == "equal" and prob.shape.base == "fixed":
            # The relaxation accepts slack strings inside the inner region; a chain does not.
            inner = max(0.0, 2 * prob.lengths.max() - prob.lengths.sum())
            dist = float(np.linalg.norm(target - base))
            if dist < inner - self.eps:
                return NodeSolution("infeasible", None, None, np.nan, np.nan, 0.0, "geometry",
                                    f"target node {dist:.6g} from the base, inside the "
                                    f"unreachable inner region of radius {inner:.6g}"), 0.0, 0
            reach = float(prob.lengths.sum())
            if not prob.shape.fixed and not dist <= reach * (1 + 1e-12):
                return NodeSolution("infeasible", None, None, np.nan, np.nan, 0.0, "geometry",
                                    f"target node {dist:.6g} from the base, beyond the reach "
                                    f"{reach:.6g}"), 0.0, 0
        cf = o.alpha * common_field(m, common)
        backend = {"closed_form": "clarabel", "auto": "clarabel_direct"}.get(o.backend, o.backend)
        tgt = target if target is not None else base + unit(-common) * prob.lengths.sum()
        # Proposition 4's forces (built when first needed), then with Remark 2's pair.
        r2 = remark2_forces(m, base, tgt) if m >= 6 else None
        n_stages = 2 if r2 is not None and np.any(r2) else 1
        solves, sol, beta = 0, None, 0.0
        sh = prob.shape
        # A free chain between two held points: the dual's equilibrium, no convex solver. With
        # workspace or obstacle constraints, its optimum stands when it satisfies them (the
        # minimum over a larger set, reached inside the smaller one); else the solver decides.
        constrained = bool(sh.n_halfspaces or sh.obstacle_slots)
        chain = (self.options.backend in ("auto", "closed_form") and sh.target == "equal"
                 and sh.base == "fixed" and not sh.fixed and m >= 3
                 and (not constrained or hasattr(prob, "violation")))
        aux = None
        for k in range(n_stages):
            beta = 0.0 if k == 0 else o.beta_step
            while beta <= o.beta_max + 1e-12:
                if beta > 0.0 and aux is None:
                    aux = auxiliary_forces(m, base, tgt, common, prob.lengths)
                forces = aux + r2 if k == 1 else aux
                field = cf if beta == 0.0 else cf + beta * o.alpha * forces
                sol = solve_chain(field, base, target, prob.lengths) if chain else None
                if sol is not None and constrained and prob.violation(sol.nodes) > 0.0:
                    sol = None
                if sol is None:
                    sol = prob.solve(field, base, target, backend=backend, **kw)
                solves += 1
                if sol.status != "optimal":
                    return sol, beta, solves
                if np.max(sol.link_slack) <= self.eps:
                    return sol, beta, solves
                beta = o.beta_step if beta == 0.0 else 2 * beta
        return sol, beta, solves

    # --- planar chain -------------------------------------------------------------------------
    def _plane_halfspaces(self, plane, hs):
        """World half-spaces ``n . x <= o`` restricted to the plane ``x = origin + u ex + v ey``."""
        out_n, out_o = [], []
        for n, o in hs:
            n3 = np.zeros(3)
            n3[: len(n)] = n
            out_n.append([n3 @ plane.ex, n3 @ plane.ey])
            out_o.append(o - n3 @ plane.origin)
        return np.array(out_n).reshape(-1, 2), np.array(out_o)

    def _planar_last_node(self, target, rotation):
        """Remark 4: an attitude fixes the last link, hence the last-but-one node (plane coords).

        A planar chain can only turn its end effector about the plane normal: ``rotation`` must
        be the neutral attitude turned about it; returns None when it is not."""
        plane = self.robot.structure.plane
        rel = rotation @ self.zero.ee.rotation.T
        if np.linalg.norm(rel @ plane.normal - plane.normal) > self.options.orientation_tolerance:
            return None
        d0 = self.zero.nodes[-1] - self.zero.nodes[-2]
        d = rel @ d0
        return target - np.array([d @ plane.ex, d @ plane.ey])

    def _solve_planar(self, position, rotation, prev, field, local, hs) -> IKResult:
        s = self.robot.structure
        plane = s.plane
        if len(position) == 3:
            off = float((position - plane.origin) @ plane.normal)
            if abs(off) > self.pos_tol:
                return self._fail(st.INFEASIBLE, f"target is {off:.4g} off the motion plane: "
                                  "no configuration of a planar chain reaches it", prev)
            target = plane.to_plane(position)
        else:
            target = position
        common = self._planar_field(field)
        base = np.zeros(2)
        o = self.options
        m = s.n_nodes
        fixed = {}
        if rotation is not None:
            if o.target_mode != "equal" or m < 3:
                raise InvalidArgumentError("rotation", "a planar attitude needs an exact target "
                                           "and at least two links")
            last = self._planar_last_node(target, rotation)
            if last is None:
                return self._fail(st.INFEASIBLE, "attitude is not a rotation about the motion "
                                  "plane's normal: no planar configuration has it", prev)
            fixed = {m - 2: last}
        shape = ProblemShape(2, tuple(self.lengths), target=o.target_mode, fixed=tuple(fixed),
                             n_halfspaces=_slots(len(hs)), obstacle_slots=local is not None)
        prob = self.problem(shape)
        self._set_constraints(prob, local, *self._plane_halfspaces(plane, hs), plane=plane)
        sol, beta, solves = self._admissible(prob, common, base, target,
                                             soft_weight=o.soft_weight, fixed=fixed)
        res = self._from_solution(sol, beta, solves, prev)
        if res is not None:
            return res
        if o.target_mode == "equal":
            sol.nodes[-1] = target
        angles = planar_angles(sol.nodes, self.phi0, self.signs)
        nodes_w = plane.to_world(sol.nodes)
        goal = plane.to_world(sol.nodes[-1]) if o.target_mode == "soft" else plane.to_world(target)
        return self._finish(angles, prev, nodes_w, goal, rotation, sol, beta, solves)

    def _planar_field(self, field):
        o = self.options
        if field is not None:
            return field
        if o.field is not None:
            return np.asarray(o.field, dtype=float)
        theta = np.pi / 2 if o.theta is None else o.theta
        return np.array([np.cos(theta), np.sin(theta)])

    # --- arm on a cart ------------------------------------------------------------------------
    def cart_field(self, direction: np.ndarray) -> np.ndarray:
        """Vertical field (concavity) plus horizontal field along the base-to-target direction."""
        o = self.options
        w = self.zero.axes[1]
        c = o.vertical * w
        sign = {"forward": -1.0, "none": 0.0, "backward": 1.0}[o.horizontal]
        return c + sign * o.horizontal_weight * direction

    def _solve_cart(self, position, prev, field, local, hs) -> IKResult:
        s = self.robot.structure
        o = self.options
        z = self.zero
        w = z.axes[1]  # turn axis (vertical)
        v = z.axes[0]  # track direction
        base0 = z.nodes[0] - z.q0[0] * v  # node 0 at zero track displacement
        horiz = position - base0
        horiz = horiz - (horiz @ w) * w
        direction = unit(horiz) if np.linalg.norm(horiz) > 1e-9 else unit(z.nodes[-1] - z.nodes[0])
        common = field if field is not None else self.cart_field(direction)
        lengths = tuple(self.lengths)
        hs_n, hs_o = _stack_halfspaces(hs)
        # Stage 1: the 3-D relaxation with the cart free on its track chooses the cart position.
        shape1 = ProblemShape(3, lengths, target=o.target_mode, base="track",
                              n_halfspaces=_slots(len(hs)))
        p1 = self.problem(shape1)
        self._set_constraints(p1, None, hs_n, hs_o)
        sol1, beta1, solves1 = self._admissible(p1, common, base0, position,
                                                soft_weight=o.soft_weight, track_direction=v,
                                                centring=o.centring,
                                                track_bounds=(self.lo[0], self.hi[0]))
        res = self._from_solution(sol1, beta1, solves1, prev)
        if res is not None:
            return res
        node0 = sol1.nodes[0]
        goal = sol1.nodes[-1] if o.target_mode == "soft" else position
        # Stage 2: the vertical plane through the turn axis and the goal; an exactly planar problem.
        u = goal - node0
        u = u - (u @ w) * w
        if np.linalg.norm(u) < 1e-9:  # goal above the turn axis: keep the previous plane
            turn = prev[1] if prev is not None else z.q0[1]
            u = rot(w, turn - z.q0[1]) @ s.plane.ex
        u = unit(u)
        plane = Plane(node0, u, w, cross(u, w))
        target2 = plane.to_plane(goal)
        c2 = np.array([common @ u, common @ w])
        shape2 = ProblemShape(2, lengths, target=o.target_mode,
                              n_halfspaces=_slots(len(hs)), obstacle_slots=local is not None)
        p2 = self.problem(shape2)
        self._set_constraints(p2, local, *self._plane_halfspaces(plane, hs), plane=plane)
        sol, beta, solves = self._admissible(p2, c2, np.zeros(2), target2,
                                             soft_weight=o.soft_weight)
        res = self._from_solution(sol, beta, solves + solves1, prev)
        if res is not None:
            return res
        track = (node0 - base0) @ v
        turn = z.q0[1] + math.atan2(cross(s.plane.ex, u) @ w, s.plane.ex @ u)
        arm = planar_angles(sol.nodes, self.phi0, self.signs)
        angles = np.concatenate([[z.q0[0] + track, turn], arm])
        nodes_w = plane.to_world(sol.nodes)
        goal_w = plane.to_world(sol.nodes[-1]) if o.target_mode == "soft" else position
        out = self._finish(angles, prev, nodes_w, goal_w, None, sol, beta, solves + solves1)
        out.extras["plane_offset"] = float(np.max(np.abs((nodes_w - node0) @ plane.normal)))
        return out

    # --- S-R-S arms ---------------------------------------------------------------------------
    def _solve_srs(self, position, rotation, prev, field, local, hs) -> IKResult:
        o = self.options
        dec = self.srs
        S = dec.S
        common = field if field is not None else self._srs_field
        if (rotation is None and self._kernel is not None and not hs and local is None
                and o.target_mode == "equal"):
            res = self._solve_position_compiled(position, prev, field, common)
            if res is not None:
                return res
        hs_n, hs_o = _stack_halfspaces(hs)
        closed = o.backend in ("closed_form", "auto") and not hs and local is None
        if rotation is not None and closed:
            W = dec.wrist_point(position, rotation)
            sol, beta, solves = elbow_closed_form(S, W, self.lengths[:2], common, prev_elbow=(
                self.robot.nodes(self.robot.configuration(prev))[1] if prev is not None else None)
            ), 0.0, 0
        elif rotation is not None:
            W = dec.wrist_point(position, rotation)
            shape = ProblemShape(3, tuple(self.lengths[:2]), n_halfspaces=_slots(len(hs)),
                                 obstacle_slots=local is not None)
            prob = self.problem(shape)
            self._set_constraints(prob, local, hs_n, hs_o)
            sol, beta, solves = self._admissible(prob, common, S, W)
        else:
            shape = ProblemShape(3, tuple(self.lengths), target=o.target_mode,
                                 n_halfspaces=_slots(len(hs)), obstacle_slots=local is not None)
            prob = self.problem(shape)
            self._set_constraints(prob, local, hs_n, hs_o)
            sol, beta, solves = self._admissible(prob, common, S, position,
                                                 soft_weight=o.soft_weight)
        res = self._from_solution(sol, beta, solves, prev)
        final = rotation is not None or local is not None or o.target_mode != "equal"
        decode_args = None
        if res is None:
            # Held nodes are exact by definition; the solver only meets them to its tolerance.
            E = sol.nodes[1]
            W = dec.wrist_point(position, rotation) if rotation is not None else sol.nodes[2]
            tip = position if rotation is not None or o.target_mode == "equal" else sol.nodes[3]
            # Position only: a coarse turn of the elbow first; the wrist directions come next.
            turn = (True if rotation is not None else "coarse") if local is None else False
            decode_args = (E, W, tip, position, rotation, prev, sol, beta, solves, turn, hs)
            # The failure report, costly to build, only when nothing else is to be tried.
            res = self._srs_decode(*decode_args, report=final)
        if final or (res is not None and res.success):
            return res
        # Position only: the wrist's place on its sphere around the tip is redundant. When the
        # field's choice is slack or out of limits, fix the wrist on a few directions and solve the
        # one-free-node (elbow circle) problem, as for a full pose.
        shape3 = ProblemShape(3, tuple(self.lengths[:2]), n_halfspaces=_slots(len(hs)))
        prob3 = self.problem(shape3)
        self._set_constraints(prob3, None, hs_n, hs_o)
        r3 = self.lengths[2]
        dirs = [unit(S - position), unit(position - S)]
        if sol.nodes is not None:
            dirs.insert(0, unit(sol.nodes[2] - position))
        ref_axis = np.cross(dirs[-1], [0.0, 0.0, 1.0])
        if np.linalg.norm(ref_axis) < 1e-6:
            ref_axis = np.array([1.0, 0.0, 0.0])
        for ang in np.deg2rad([30, 60, 90, 120, 150]):
            for sgn in (1, -1):
                dirs.append(rot(unit(ref_axis), sgn * ang) @ dirs[-2 if len(dirs) < 3 else 1])
        # First, the wrist nearest the field's choice whose distance to the shoulder gives an
        # elbow angle inside joint 4's limits (|W - S| depends on joint 4 only).
        W0 = sol.nodes[2] if sol.nodes is not None else position + r3 * dirs[0]
        W1 = self._wrist_in_elbow_range(position, W0)
        if W1 is not None:
            dirs.insert(0, W1 - position)
        for dvec in dirs:
            W = position + r3 * unit(dvec)
            if hs and _halfspace_violation(hs, W[None]) > self.pos_tol:
                continue  # a held wrist outside the workspace
            if hs:
                sol3, beta3, solves3 = self._admissible(prob3, common, S, W)
            else:  # the same optimum in closed form: no convex solve needed
                sol3, beta3, solves3 = elbow_closed_form(S, W, self.lengths[:2], common), 0, 0
            solves += solves3
            if sol3.status != "optimal" or np.max(sol3.link_slack) > self.eps:
                continue
            out = self._srs_decode(sol3.nodes[1], W, position, position, None, prev, sol3,
                                   beta3, solves, "coarse", hs, report=False)
            if out is not None and out.success:
                out.extras["wrist_fixed"] = True
                return out
        return res if res is not None else self._srs_decode(*decode_args)

    def _solve_pose_compiled(self, position, rotation, q_prev, field) -> IKResult | None:
        """The regular full-pose case in compiled code (:mod:`catenary_pin.srs_kernel`).

        Returns None when the general path must decide: input to validate, singular geometry, no
        branch inside the limits, or an FK error above tolerance (the general path polishes)."""
        from .srs_kernel import FOUND

        k = self._kernel
        try:
            p = np.asarray(position, dtype=float)
            R = np.asarray(rotation, dtype=float)
        except (TypeError, ValueError, OverflowError):
            return None  # the general path names the bad argument
        if p.shape != (3,) or R.shape != (3, 3):
            return None
        G = L = None
        if field is not None:
            G = k.with_field(as_vector(field, "field", 3))
        if q_prev is not None:
            L = k.with_reference(self.robot.chain_angles(self.robot.check_q(q_prev, "q_prev")))
        code, psi = k.solve(p, R, G, L)
        if code != FOUND:
            return None
        out = k.out
        q = self.robot.configuration(out[:7])
        pos_err, rot_err = k.fk_error(q, p, R)
        if pos_err > self.pos_tol or rot_err > self.options.orientation_tolerance:
            return None
        nodes = np.array([self.srs.S, out[7:10], out[10:13], p])
        r1, r2 = self.lengths[0], self.lengths[1]
        slack = np.array([r1 - math.dist(nodes[0], nodes[1]), r2 - math.dist(nodes[1], nodes[2])])
        res = IKResult(
            q=q, nodes=partial(self.robot.nodes, q.copy()), success=True, status=st.SUCCESS,
            position_error=pos_err, orientation_error=rot_err, link_slack=slack,
            error_bound=len(self.lengths) * self.eps, backend="closed_form",
            elbow_rotation=psi)
        res.extras["node_solution"] = nodes
        return res

    def _solve_position_compiled(self, position, prev, field, common) -> IKResult | None:
        """A position target without the convex solver: the chain's equilibrium
        (:func:`catenary_pin.chain.equilibrium`) through the admissibility loop -- the common
        field, then Proposition 4's forces (``+u`` on the elbow, ``-u`` on the wrist, ``u`` the
        unit vector from S to the target) with ``beta`` from ``beta_step`` doubling to
        ``beta_max`` -- then the compiled decoding with a coarse elbow-circle scan. None when the
        general path must decide (not certified, inadmissible, out of the limits, unreachable)."""
        from .srs_kernel import FOUND

        k, o = self._kernel, self.options
        S, lengths = self.srs.S, self.lengths
        z = position - S
        dist = math.sqrt(float(z @ z))
        reach, inner = self._reach
        if not (1e-12 < dist <= reach * (1 + 1e-12)) or dist < inner - self.eps:
            return None  # the general path reports it
        # Proposition 4's forces for a 3-link chain: +u on the elbow, -u on the wrist.
        aux = np.zeros((4, 3))
        aux[1] = z / dist
        aux[2] = -aux[1]
        nodes, slack = np.empty((4, 3)), np.empty(3)
        code, beta, solves = chain_admissible(common, aux, S, position, lengths,
                                              float(o.alpha), float(o.beta_step),
                                              float(o.beta_max), self.eps, nodes, slack)
        if code != TAUT:
            return None  # not certified, or inadmissible: the general path says so
        L = k.L if prev is None else k.with_reference(prev)
        code, psi = k.decode(nodes[1], nodes[2], position, None, L, n_steps=1)
        if code != FOUND:
            return None
        sol = NodeSolution("optimal", nodes, slack, 0.0, np.nan, 0.0, CHAIN_BACKEND)
        return self._finish_compiled(position, None, sol, beta, solves, psi)

    def _finish_compiled(self, position, rotation, sol, beta, solves, psi) -> IKResult | None:
        """The result of the kernel's angles (in :attr:`PoseKernel.out`, inside the limits) once
        Pinocchio FK confirms them; None hands over to :meth:`_finish` (polish, reports)."""
        k = self._kernel
        q = self.robot.configuration(k.out[:7])
        pos_err, rot_err = k.fk_error(q, position, rotation if rotation is not None else _EYE3)
        if rotation is None:
            rot_err = 0.0
        if pos_err > self.pos_tol or rot_err > self.options.orientation_tolerance:
            return None
        res = IKResult(
            q=q, nodes=partial(self.robot.nodes, q.copy()), success=True, status=st.SUCCESS,
            position_error=pos_err, orientation_error=rot_err, link_slack=sol.link_slack,
            error_bound=len(self.robot.structure.link_lengths) * self.eps, beta=beta,
            solves=solves, backend=sol.backend, elbow_rotation=psi)
        res.extras["node_solution"] = sol.nodes
        return res

    def _wrist_in_elbow_range(self, tip, W0):
        """The point W with |W - tip| = r3 and |W - S| inside the range joint 4's limits allow,
        nearest to ``W0`` (None when the two spheres do not meet)."""
        S = self.srs.S
        dmin, dmax = self.sw_range
        dist = float(np.clip(np.linalg.norm(W0 - S), dmin, dmax))
        r3 = float(self.lengths[2])
        z = tip - S
        L = float(np.linalg.norm(z))
        if L < 1e-12 or L > dist + r3 or L < abs(dist - r3):
            return None
        z = z / L
        h = (dist**2 - r3**2 + L**2) / (2 * L)
        rho = np.sqrt(max(dist**2 - h**2, 0.0))
        radial = (W0 - S) - ((W0 - S) @ z) * z
        if np.linalg.norm(radial) < 1e-12:
            radial = np.cross(z, [1.0, 0.0, 0.0] if abs(z[0]) < 0.9 else [0.0, 1.0, 0.0])
        return S + h * z + rho * unit(radial)

    def _srs_decode(self, E, W, tip, position, rotation, prev, sol, beta, solves, may_turn,
                    hs=(), report=True):
        """Decode, turning the elbow into the limits if ``may_turn``; a turned elbow must stay in
        the half-spaces ``hs`` (:meth:`_srs_search` filters the turns). Without ``report``, a
        failure returns None instead of a result that says why."""
        return self._srs_decode_once(E, W, tip, position, rotation, prev, sol, beta, solves,
                                     may_turn, report, hs)

    def _srs_decode_once(self, E, W, tip, position, rotation, prev, sol, beta, solves,
                         may_turn, report=True, hs=()):
        S = self.srs.S
        nodes = np.array([S, E, W, tip])
        ref = prev if prev is not None else np.clip(self.zero.q0, self.lo, self.hi)
        code = None
        if self._kernel is not None and not hs:  # the kernel's scan ignores half-spaces
            from .srs_kernel import FOUND, LIMITS

            k = self._kernel
            steps = 0 if not may_turn else (1 if may_turn == "coarse" else 2)
            code, psi = k.decode(E, W, tip, rotation,
                                 k.L if prev is None else k.with_reference(ref), steps)
            if code == FOUND:
                out = self._finish_compiled(position, rotation, sol, beta, solves, psi)
                if out is not None:
                    return out
            best = k.out[:7].copy() if code == FOUND else None
        if code is None or code not in (FOUND, LIMITS):  # singular cases: previous-value rules
            best, psi = self._srs_search(E, W, tip, rotation, ref, may_turn, hs)
        if best is None and not report:
            return None
        if best is None:
            cands = self.srs.candidates(E, W, tip=tip, rotation=rotation, prev=ref)
            if not cands:
                return self._fail(st.INADMISSIBLE, "node solution does not decode (elbow "
                                  "triangle not closed)", prev, sol, beta, solves)
            angles = min(cands, key=lambda a: np.abs(a - ref).sum())
            out = self._finish(angles, prev, nodes, position, rotation, sol, beta, solves,
                               limits=False)
            out.success, out.status = False, st.JOINT_LIMITS
            out.message = ("no configuration inside the joint limits on the elbow circle "
                           "and the 8 decoding branches")
            return out
        out = self._finish(best, prev, None, position, rotation, sol, beta, solves)
        out.elbow_rotation = psi
        return out

    def _srs_search(self, E, W, tip, rotation, ref, may_turn: bool, hs=()):
        """Branches at the field's elbow first; then the elbow turned about S-W, nearest first.

        With obstacles the elbow must stay where the constraints put it (``may_turn`` False).
        """
        dec = self.srs
        E = dec.project_elbow(E, W)  # exactly on the circle, so that every turn decodes exactly
        axis = unit(W - dec.S)
        lo, hi = self.lo, self.hi
        check = self.options.joint_limits

        def best_at(psi):
            Ep = dec.S + rot(axis, psi) @ (E - dec.S)
            cands = dec.candidates(Ep, W, tip=tip, rotation=rotation, prev=ref)
            if not cands:
                return None
            a = np.array(cands)
            if check:
                a = nearest_equivalent(a, ref, lo, hi, self.revolute)
                a = a[np.all((a >= lo - 1e-9) & (a <= hi + 1e-9), axis=1)]
            if not len(a):
                return None
            return a[np.argmin(np.abs(a - ref).sum(axis=1))]

        a = best_at(0.0)
        if a is not None or not may_turn:
            return a, 0.0
        if check:
            # Joint 4 depends on |W - S| only: if no value of it is inside its limits, turning the
            # elbow cannot help.
            q4s = dec.elbow_angles(float(np.linalg.norm(W - dec.S)))
            q4s = [nearest_equivalent(np.array([v]), ref[3:4], lo[3:4], hi[3:4])[0] for v in q4s]
            if not any(lo[3] - 1e-9 <= v <= hi[3] + 1e-9 for v in q4s):
                return None, 0.0
        steps = (np.deg2rad(5.0),) if may_turn == "coarse" else (np.deg2rad(5.0), np.deg2rad(1.0))
        # Scan the whole circle at once, vectorised (attitude, or tip for a position target).
        d = float(np.linalg.norm(W - dec.S))
        for step in steps:
            k = int(round(np.pi / step))
            psis = step * np.repeat(np.arange(1, k + 1), 2) * np.tile([1.0, -1.0], k)
            Ez = E - dec.S
            c, s_ = np.cos(psis)[:, None], np.sin(psis)[:, None]
            Er = dec.S + Ez * c + np.cross(axis, Ez) * s_ + np.outer(1 - c[:, 0], axis) * (
                axis @ Ez)
            n = len(psis)
            Rn = None if rotation is None else np.tile(rotation, (n, 1, 1))
            a2, f2 = decode_rows(dec, Er, np.tile(W, (n, 1)), Rn, np.full(n, d), lo, hi, ref,
                             tip=None if rotation is not None else np.tile(tip, (n, 1)))
            if hs:  # a turned elbow must stay in the workspace
                normals, offsets = _stack_halfspaces(hs)
                f2 &= np.max(Er @ normals.T - offsets, axis=1) <= self.pos_tol
            if f2.any():
                i = int(np.argmax(f2))
                return a2[i], float(psis[i])
        return None, 0.0

    # --- shared tail ----------------------------------------------------------------------------
    def _set_constraints(self, prob, local, hs_n, hs_o, plane=None):
        if prob.shape.n_halfspaces:
            prob.set_halfspaces(hs_n, hs_o)
        if prob.shape.obstacle_slots:
            if local is None:
                prob.reset_constraints()
                if prob.shape.n_halfspaces:
                    prob.set_halfspaces(hs_n, hs_o)
            else:
                centre, normal = np.asarray(local.ball_center), np.asarray(local.plane_normal)
                offset = np.asarray(local.plane_offset, dtype=float)
                if plane is not None and centre.shape[-1] == 3:
                    # World-frame constraints restricted to the motion plane.
                    centre = plane.to_plane(centre)
                    offset = offset - normal @ plane.origin
                    normal = np.stack([normal @ plane.ex, normal @ plane.ey], axis=-1)
                m = prob.shape.n_nodes  # a full-pose S-R-S problem stops at the wrist
                prob.set_local(centre[:m], np.asarray(local.ball_radius)[:m], normal[:m],
                               offset[:m])

    def _from_solution(self, sol, beta, solves, prev):
        """A failed node solve as a result, or None when it has an admissible solution."""
        if sol.status == "infeasible":
            margin = 4 * self.robot.structure.residual
            approx = (f"; approximate structure: certain up to {margin:.3g}"
                      if self.robot.approximate else "")
            return self._fail(st.INFEASIBLE, "the relaxed problem is infeasible: no "
                              f"configuration reaches the target ({sol.message}){approx}", prev,
                              sol, beta, solves)
        if sol.status != "optimal":
            return self._fail(st.SOLVER_ERROR, sol.message, prev, sol, beta, solves)
        if np.max(sol.link_slack) > self.eps:
            i = int(np.argmax(sol.link_slack))
            return self._fail(
                st.INADMISSIBLE,
                f"link {i} stays slack by {sol.link_slack[i]:.3g} (> eps {self.eps:.3g}) up to "
                f"beta = {self.options.beta_max}", prev, sol, beta, solves)
        return None

    def _fail(self, status, message, prev, sol=None, beta=0.0, solves=0) -> IKResult:
        q = self.robot.configuration(prev) if prev is not None else self.robot.neutral()
        return IKResult(
            q=q, nodes=None if sol is None or sol.nodes is None else sol.nodes, success=False,
            status=status, message=message,
            link_slack=None if sol is None else sol.link_slack, beta=beta, solves=solves,
            backend="" if sol is None else sol.backend,
        )

    def _finish(self, angles, prev, nodes, position, rotation, sol, beta, solves,
                limits=True) -> IKResult:
        r = self.robot
        ref = prev if prev is not None else self.zero.q0
        if self.options.joint_limits:
            angles = nearest_equivalent(angles, ref, self.lo, self.hi, self.revolute)
            # A track bound active in the node problem comes back a rounding error outside.
            slack = 1e-7 * max(1.0, r.structure.reach)
            pr = ~self.revolute
            angles[pr] = np.where((angles[pr] > self.hi[pr]) & (angles[pr] < self.hi[pr] + slack),
                                  self.hi[pr], angles[pr])
            angles[pr] = np.where((angles[pr] < self.lo[pr]) & (angles[pr] > self.lo[pr] - slack),
                                  self.lo[pr], angles[pr])
        q = r.configuration(angles)
        pos_err, rot_err = self._fk_errors(q, position, rotation)
        refined = False
        rot_tol = self.options.orientation_tolerance
        if self.options.refine and (pos_err > self.pos_tol or rot_err > rot_tol):
            q2 = refine(r, q, position, rotation)
            e2 = self._fk_errors(q2, position, rotation)
            if e2[0] / self.pos_tol + e2[1] / self.options.orientation_tolerance < (
                pos_err / self.pos_tol + rot_err / self.options.orientation_tolerance
            ):
                q, (pos_err, rot_err), refined = q2, e2, True
        angles = r.chain_angles(q)
        n = len(r.structure.link_lengths)
        res = IKResult(
            q=q, nodes=partial(r.nodes, q.copy()), success=False, status=st.SUCCESS,
            position_error=pos_err,
            orientation_error=rot_err, link_slack=sol.link_slack, error_bound=n * self.eps,
            beta=beta, solves=solves, backend=sol.backend, refined=refined,
        )
        res.extras["node_solution"] = nodes if nodes is not None else sol.nodes
        ok_fk = pos_err <= self.pos_tol and (
            rotation is None or rot_err <= self.options.orientation_tolerance
        )
        if not ok_fk:
            res.status = st.FK_MISMATCH
            res.message = (f"Pinocchio FK does not confirm the decoded configuration: position "
                           f"error {pos_err:.3g}, orientation error {rot_err:.3g}")
        elif limits and self.options.joint_limits and not within(angles, self.lo, self.hi):
            res.status = st.JOINT_LIMITS
            bad = np.flatnonzero((angles < self.lo - 1e-9) | (angles > self.hi + 1e-9))
            res.message = "decoded configuration violates the limits of " + ", ".join(
                r.chain_names[i] for i in bad)
        res.success = res.status == st.SUCCESS
        return res

    def _fk_errors(self, q, position, rotation):
        M = self.robot.ee_pose(q)
        if len(position) == 2:
            position = self.robot.structure.plane.to_world(position)
        pos_err = float(np.linalg.norm(M.translation - position))
        if rotation is None:
            return pos_err, 0.0
        return pos_err, float(np.linalg.norm(pin.log3(M.rotation.T @ rotation)))


class DirectWithFallback:
    """:class:`~catenary_pin.problem_direct.DirectNodeProblem` (Clarabel without cvxpy), with the
    cvxpy problem of the same shape as a fallback, compiled only if the direct solve fails."""

    def __init__(self, shape: ProblemShape):
        from .problem_direct import DirectNodeProblem

        self.shape = shape
        self.direct = DirectNodeProblem(shape)
        self.lengths = self.direct.lengths
        self.fallback: NodeProblem | None = None
        self._calls: dict[str, tuple] = {}

    def _record(self, name, args):
        if name == "reset_constraints":
            self._calls.clear()
        self._calls[name] = args
        getattr(self.direct, name)(*args)

    def reset_constraints(self):
        self._record("reset_constraints", ())

    def set_halfspaces(self, normals, offsets):
        self._record("set_halfspaces", (normals, offsets))

    def set_local(self, *args):
        self._record("set_local", args)

    def violation(self, nodes) -> float:
        return self.direct.violation(nodes)

    def solve(self, *args, backend="clarabel_direct", **kw):
        sol = self.direct.solve(*args, **kw)
        if sol.status != "solver_error":
            return sol
        if self.fallback is None:
            self.fallback = NodeProblem(self.shape)
        for name in ("reset_constraints", "set_halfspaces", "set_local"):
            if name in self._calls:
                getattr(self.fallback, name)(*self._calls[name])
        sol2 = self.fallback.solve(*args, backend="clarabel", **kw)
        sol2.message = f"{sol.message}; fallback cvxpy: {sol2.message or sol2.status}"
        return sol2


def elbow_closed_form(S, W, lengths, field, prev_elbow=None):
    """The full-pose S-R-S node problem in closed form (backend ``"closed_form"``).

    With S and W held, the admissible elbows form the circle where the spheres
    :math:`|E - S| = r_1` and :math:`|W - E| = r_2` meet: centre :math:`S + h z`, radius
    :math:`\\rho`, with :math:`z = (W - S)/d`, :math:`h = (r_1^2 - r_2^2 + d^2)/(2d)`. The minimiser
    of the linear field :math:`c^\\top E` over it is :math:`S + h z - \\rho\\,c_\\perp/|c_\\perp|`,
    with :math:`c_\\perp` the part of :math:`c` orthogonal to :math:`z` (the same point the convex
    problem reaches once the auxiliary force has made it admissible). A field parallel to
    :math:`z` leaves the elbow undetermined: it keeps the previous elbow's direction.
    """
    r1, r2 = float(lengths[0]), float(lengths[1])
    z = W - S
    d = float(np.linalg.norm(z))
    if d < 1e-12 and abs(r1 - r2) <= 1e-12 * max(r1, 1.0):
        # Wrist on the shoulder with equal links: the arm folds; the field picks the elbow.
        c = np.asarray(field, dtype=float)
        u = -c / np.linalg.norm(c) if np.linalg.norm(c) > 0 else np.array([0.0, 0.0, 1.0])
        E = S + r1 * u
        return NodeSolution("optimal", np.array([S, E, W]), np.zeros(2), 0.0, float(c @ E), 0.0,
                            "closed_form")
    # A stretched or folded elbow lands a few ulps outside: on the boundary, not beyond it.
    slack = 1e-12 * (r1 + r2)
    if d < 1e-12 or d > r1 + r2 + slack or d < abs(r1 - r2) - slack:
        where = "beyond the reach" if d > r1 + r2 else "inside the unreachable inner region"
        return NodeSolution("infeasible", None, None, np.nan, np.nan, 0.0, "closed_form",
                            f"wrist {d:.6g} from the shoulder: {where} "
                            f"[{abs(r1 - r2):.6g}, {r1 + r2:.6g}]")
    z = z / d
    h = (r1**2 - r2**2 + d**2) / (2 * d)
    rho = np.sqrt(max(r1**2 - h**2, 0.0))
    c = np.asarray(field, dtype=float)
    cp_ = c - (c @ z) * z
    if np.linalg.norm(cp_) < 1e-12:
        cp_ = -(prev_elbow - S) if prev_elbow is not None else np.cross(z, [1.0, 0, 0])
        cp_ = cp_ - (cp_ @ z) * z
        if np.linalg.norm(cp_) < 1e-12:
            cp_ = np.cross(z, [0, 1.0, 0])
    E = S + h * z - rho * cp_ / np.linalg.norm(cp_)
    nodes = np.array([S, E, W])
    slack = np.array(lengths[:2]) - np.linalg.norm(np.diff(nodes, axis=0), axis=1)
    return NodeSolution("optimal", nodes, slack, 0.0, float(c @ E), 0.0, "closed_form")


def refine(robot: Robot, q: np.ndarray, position, rotation=None,
           iterations: int = 30) -> np.ndarray:
    """Polish ``q`` towards the target with Gauss-Newton steps kept inside the joint limits.

    Each step is the box-constrained least-squares problem
    :math:`\\min_{\\delta} \\|J\\delta - e\\|^2` s.t.
    :math:`q_{lo} - q \\le \\delta \\le q_{hi} - q`
    on the chain joints, solved by ProxSuite's dense QP (the box is why a QP, not a pseudo-inverse,
    is the right tool). Used when the activity tolerance or an approximate structure left an error
    above the tolerance; the catenary solution is the warm start.
    """
    from proxsuite import proxqp

    model, data = robot.model, robot.data
    fid = robot.ee_frame_id
    q = q.copy()
    if len(position) == 2:
        position = robot.structure.plane.to_world(position)
    target = pin.SE3(rotation if rotation is not None else np.eye(3), np.asarray(position))
    vidx = np.array([model.joints[j].idx_v for j in robot.structure.joints])
    lo, hi = robot.chain_limits()
    lo = np.where(np.isfinite(lo), lo, -1e20)
    hi = np.where(np.isfinite(hi), hi, 1e20)
    n = len(vidx)
    qp = proxqp.dense.QP(n, 0, 0, True)
    qp.settings.eps_abs = 1e-12
    qp.settings.verbose = False
    initialised = False
    for _ in range(iterations):
        pin.framesForwardKinematics(model, data, q)
        pin.computeJointJacobians(model, data, q)
        M = data.oMf[fid]
        if rotation is not None:
            err = pin.log6(M.actInv(target)).vector
            J = pin.getFrameJacobian(model, data, fid, pin.LOCAL)[:, vidx]
        else:
            err = target.translation - M.translation
            J = pin.getFrameJacobian(model, data, fid, pin.LOCAL_WORLD_ALIGNED)[:3, vidx]
        if np.linalg.norm(err) < 1e-14:
            break
        a = robot.chain_angles(q)
        # Levenberg-Marquardt damping, small once close: near a stretched arm J is singular.
        H = J.T @ J + min(1e-3, float(err @ err)) * np.eye(n) + 1e-12 * np.eye(n)
        g = -J.T @ err
        box_lo, box_hi = np.minimum(lo - a, 0.0), np.maximum(hi - a, 0.0)
        if initialised:
            qp.update(H, g, None, None, None, None, None, box_lo, box_hi)
        else:
            qp.init(H, g, None, None, None, None, None, box_lo, box_hi)
            initialised = True
        qp.solve()
        dv = np.zeros(model.nv)
        dv[vidx] = np.clip(qp.results.x, box_lo, box_hi)
        q = pin.integrate(model, q, dv)
    return q


def _halfspace_violation(hs, points) -> float:
    """Largest ``normal . x - offset`` over the points (world frame) and half-spaces."""
    normals, offsets = _stack_halfspaces(hs)
    return float(np.max(np.asarray(points)[:, :3] @ normals.T - offsets))


def _stack_halfspaces(hs) -> tuple[np.ndarray, np.ndarray]:
    """Normals (k, 3) (2-D normals padded with a zero) and offsets (k,) of ``(normal, offset)``
    pairs."""
    normals = np.zeros((len(hs), 3))
    for i, (n, _) in enumerate(hs):
        normals[i, :len(n)] = n
    return normals, np.array([off for _, off in hs], dtype=float)


def _revolute_mask(robot: Robot) -> list[bool]:
    from .structure import axis_lines

    lines = axis_lines(robot.model, robot.data, robot.neutral(), robot.structure.joints)
    return [ln.revolute for ln in lines]


def _slots(n: int) -> int:
    """Half-space slot count: rounded up so that a few more or less reuse one problem."""
    return 0 if n == 0 else int(4 * np.ceil(n / 4))


_OPTION_NAMES = set(IKOptions.__dataclass_fields__)
_EYE3 = np.eye(3)


def _known(options: dict) -> dict:
    unknown = set(options) - _OPTION_NAMES
    if unknown:
        raise InvalidArgumentError(
            sorted(unknown)[0], f"unknown option; valid options are {sorted(_OPTION_NAMES)}"
        )
    return options


def _check_options(robot: Robot, o: IKOptions) -> IKOptions:
    from .backends import _BACKENDS
    from .errors import UnknownBackendError

    names = sorted(_BACKENDS) + ["auto", "clarabel_direct", "closed_form"]
    if o.backend not in names:
        raise UnknownBackendError(f"unknown backend {o.backend!r}; available: {names}")
    for name in ("alpha", "beta_step", "soft_weight", "horizontal_weight"):
        v = getattr(o, name)
        if finite_real(v) is None or v <= 0:
            raise InvalidArgumentError(name, f"must be a positive finite number, got {v!r}")
    for name in ("beta_max", "centring"):
        v = getattr(o, name)
        if finite_real(v) is None or v < 0:
            raise InvalidArgumentError(name, f"must be a non-negative finite number, got {v!r}")
    for name in ("joint_limits", "refine"):
        if not isinstance(getattr(o, name), bool):
            raise InvalidArgumentError(name, f"must be True or False, got {getattr(o, name)!r}")
    ot = o.orientation_tolerance
    if finite_real(ot) is None or ot <= 0:
        raise InvalidArgumentError("orientation_tolerance",
                                   f"must be a positive finite number, got {ot!r}")
    for name in ("eps", "position_tolerance"):
        v = getattr(o, name)
        if v is not None and (finite_real(v) is None or v <= 0):
            raise InvalidArgumentError(name, f"must be a positive finite number, got {v!r}")
    if o.target_mode not in ("equal", "soft"):
        raise InvalidArgumentError("target_mode",
                                   f"must be 'equal' or 'soft', got {o.target_mode!r}")
    if o.horizontal not in ("forward", "none", "backward"):
        raise InvalidArgumentError("horizontal", "must be 'forward', 'none' or 'backward'")
    if finite_real(o.vertical) is None:
        raise InvalidArgumentError("vertical", "must be a finite number")
    dim = 2 if robot.kind == "planar" else 3
    if o.field is not None:
        o = replace(o, field=tuple(as_vector(o.field, "field", dim)))
    if o.theta is not None and finite_real(o.theta) is None:
        raise InvalidArgumentError("theta", "must be a finite angle in radians")
    return replace(o, halfspaces=tuple(as_halfspaces(o.halfspaces)))


def solve_ik(robot: Robot, position, rotation=None, q_prev=None, **options) -> IKResult:
    """One-call IK: ``solve_ik(robot, position, rotation=None, q_prev=None, **IKOptions)``.

    Solvers are cached on the robot per option set (and go with it), so repeated calls re-solve
    compiled problems.
    """
    if not isinstance(robot, Robot):
        raise InvalidArgumentError("robot", f"expected a catenary_pin Robot, got {type(robot)!r}")
    key = tuple(sorted((k, _hashable(v)) for k, v in options.items()))
    solver = robot.solvers.get(key)
    if solver is None:
        solver = robot.solvers[key] = IKSolver(robot, **options)
    return solver.solve(position, rotation, q_prev=q_prev)


def _hashable(v):
    if isinstance(v, np.ndarray):
        return tuple(v.ravel().tolist())
    if isinstance(v, (list, tuple)):
        return tuple(_hashable(x) for x in v)
    try:
        hash(v)
    except TypeError:
        return ("unhashable", type(v).__name__, repr(v))  # IKSolver will reject or accept it
    return v
