"""What every robot kind's strategy shares: the problem cache, the admissibility loop, the finish
(limits, FK check, polish) and the failure reports.

The admissibility loop is the paper's pseudocode: solve with the common field (weight
``alpha``); while a link is slack by more than ``eps``, add Proposition 4's auxiliary forces with
weight ``beta`` (from ``beta_step``, doubling up to ``beta_max``), then Remark 2's pair. A free
chain between two held points is solved through its dual (:mod:`catenary_pin.nodes.equilibrium`)
when the backend allows closed forms; anything it does not certify goes to the convex problem.
"""

from __future__ import annotations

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
from catenary_pin.nodes.constraints import HalfSpace, stack_halfspaces
from catenary_pin.nodes.equilibrium import solve_chain
from catenary_pin.nodes.fields import auxiliary_forces, common_field, remark2_forces
from catenary_pin.nodes.shape import NodeProblemBackend, NodeSolution, ProblemShape
from catenary_pin.robots.model import Robot
from catenary_pin.robots.structure import Plane
from catenary_pin.validate import as_field, embed3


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
        self.options = options
        self.backend = get_backend(options.backend)
        self.zero = zero_geometry(robot)
        self.lo, self.hi = robot.chain_limits()
        self.revolute = robot.revolute
        self.problems: dict[ProblemShape, NodeProblemBackend] = {}
        self.eps = options.eps or 1e-5 * float(np.max(s.link_lengths))
        self.lengths = s.link_lengths + (4 * s.residual if s.approximate else 0.0)
        self.pos_tol = options.position_tolerance or 1e-7 * max(1.0, s.reach)
        if options.field is not None:
            as_field(options.field, "field", len(options.field))

    def check_field(self, field, dim: int) -> np.ndarray:
        """A per-solve field: a non-zero vector of the strategy's dimension."""
        return as_field(field, "field", dim)

    def problem(self, shape: ProblemShape) -> NodeProblemBackend:
        p = self.problems.get(shape)
        if p is None:
            p = self.problems[shape] = self.backend.problem(shape)
        return p

    # --- the admissibility loop --------------------------------------------------------------
    def admissible(self, prob: NodeProblemBackend, common: np.ndarray, base, target, **kw):
        """Solve with ``alpha * common``; add Proposition 4's, then Remark 2's forces if needed.

        Returns ``(solution, beta, solves)``."""
        o = self.options
        sh = prob.shape
        m = sh.n_nodes
        if target is not None and sh.target == "equal" and sh.base == "fixed":
            early = self._outside_reach(prob, base, target)
            if early is not None:
                return early, 0.0, 0
        if not np.any(common):
            raise InvalidArgumentError("field", "has no component in the arm's plane: the node "
                                       "problem has no unique optimum")
        cf = o.alpha * common_field(m, common)
        tgt = target if target is not None else base + unit(-common) * prob.lengths.sum()
        r2 = remark2_forces(m, base, tgt) if m >= 6 else None
        n_stages = 2 if r2 is not None and np.any(r2) else 1
        solves, sol, beta = 0, None, 0.0
        # With workspace or obstacle constraints, the chain's optimum stands when it satisfies
        # them (the minimum over a larger set, reached inside the smaller one).
        constrained = bool(sh.n_halfspaces or sh.obstacle_slots)
        chain = (self.backend.closed_forms and sh.target == "equal" and sh.base == "fixed"
                 and not sh.fixed and m >= 3)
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
                    sol = prob.solve(field, base, target, **kw)
                solves += 1
                if sol.status != "optimal" or np.max(sol.link_slack) <= self.eps:
                    return sol, beta, solves
                beta = o.beta_step if beta == 0.0 else 2 * beta
        return sol, beta, solves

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
        """Half-spaces (world frame; restricted to ``plane`` for a planar problem) and local
        obstacle constraints into the problem's slots."""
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
            return self.fail(
                st.INADMISSIBLE,
                f"link {i} stays slack by {sol.link_slack[i]:.3g} (> eps {self.eps:.3g}) up to "
                f"beta = {self.options.beta_max}", prev, sol, beta, solves)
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
        if not (pos_err <= self.pos_tol and (rotation is None or rot_err <= rot_tol)):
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
