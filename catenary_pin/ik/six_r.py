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

The solves are compiled (:mod:`catenary_pin.decode.six_r_kernel`, the same solution sets as
SixRSolver), and so is the choice: the kernel's FK gives every solution's node points, and
:func:`~catenary_pin.decode.six_r_kernel.choose` shifts the angles into the limits and takes the
least potential, so that no Pinocchio FK runs before the final check of the chosen one. A robot
whose nodes the kernel cannot follow keeps SixRSolver and the Pinocchio nodes. A single full
pose is one compiled call (:mod:`catenary_pin.decode.six_r_pose`: solve, choose, write the
Pinocchio configuration) and one Pinocchio ``forwardKinematics`` that confirms it on the
requested frame; anything unusual goes to the general path. A position target's attitude search
is one compiled call too (:func:`compiled_position`, :mod:`catenary_pin.decode.searched_pose`
with no joint searched: the same attitudes, order and choice). A chain with no closed form from
its base, but one from its tip (a spherical shoulder; axes 3-5 parallel, as in a leg's hip,
knee and ankle pitch) is solved read from its tip (:mod:`catenary_pin.decode.reversed_6r`).
"""

from __future__ import annotations

from functools import partial

import numpy as np

from catenary_pin.decode.reversed_6r import ReversedSixRSolver
from catenary_pin.decode.screw import ScrewChain
from catenary_pin.decode.searched_pose import LIMITS, NO_SOLUTION, SearchedPose
from catenary_pin.decode.six_r import SixRSolver
from catenary_pin.decode.six_r_kernel import MAX_NODES, SixRKernel, choose
from catenary_pin.decode.six_r_pose import SixRPose
from catenary_pin.errors import UnsupportedStructureError
from catenary_pin.geometry import perpendicular
from catenary_pin.ik import result as st
from catenary_pin.ik.atlas import Atlas
from catenary_pin.ik.context import SolveContext
from catenary_pin.ik.refine import refine_bounded
from catenary_pin.ik.result import IKResult
from catenary_pin.nodes.shape import NodeSolution
from catenary_pin.validate import kernel_pose

#: Tool axes and rolls of the position target's attitude search.
AXES, ROLLS = 96, 6
#: Attitudes with solutions inside the limits after which the position search stops.
ENOUGH = 2
#: Gauss-Newton steps of a repair (40 stalled on a Centauro position target that 60 reach).
REPAIR_STEPS = 80


def middle(lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """The middle of the joint limits (0 where a limit is infinite): a repair's last seed."""
    lo, hi = np.asarray(lo, dtype=float), np.asarray(hi, dtype=float)
    both = np.isfinite(lo) & np.isfinite(hi)
    return np.where(both, 0.5 * (np.where(both, lo, 0.0) + np.where(both, hi, 0.0)), 0.0)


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


def _kernel_nodes(robot) -> tuple[np.ndarray, np.ndarray] | None:
    """The chain joint carrying each node and the nodes at angles 0, or None when a node
    rides on a frame that is not a chain joint's (or there are more than the kernel holds)."""
    s = robot.structure
    joints = list(s.joints)
    if len(s.node_frames) > MAX_NODES or any(f is not None and f not in joints
                                              for f in s.node_frames):
        return None
    node_joint = np.array([len(joints) - 1 if f is None else joints.index(f)
                           for f in s.node_frames])
    return node_joint, robot.nodes(robot.configuration(np.zeros(len(joints))))


def robot_kernel(robot, solver: SixRSolver | None = None,
                 rotation_tol: float = 1e-6) -> SixRKernel | None:
    """The compiled solve of a ``six_r`` robot with its node points, or None when a node rides
    on a frame that is not a chain joint's (or there are more than the kernel holds)."""
    nodes = _kernel_nodes(robot)
    if nodes is None:
        return None
    if solver is None:
        solver = SixRSolver(ScrewChain.from_robot(robot),
                            tol=max(1e-9, robot.structure.tolerance))
    return SixRKernel(solver, (nodes[0] + 1, nodes[1]), rotation_tol)


#: The turn (rad) of a singular pose's neighbours (their solutions polish onto the pose).
SINGULAR_TURN = 1e-7


def _small_turn(axis, angle):
    c, s_ = np.cos(angle), np.sin(angle)
    x, y, z = axis
    K = np.array([[0, -z, y], [z, 0, -x], [-y, x, 0]])
    return np.eye(3) + s_ * K + (1 - c) * (K @ K)


class SixRStrategy:
    field_dim = 3

    def __init__(self, ctx: SolveContext):
        self.ctx = ctx
        robot = ctx.robot
        self.chain = ScrewChain.from_robot(robot)
        tol = max(1e-9, robot.structure.tolerance)
        try:
            self.solver = SixRSolver(self.chain, tol=tol)
            # Rotations are exact to 1e-12 here: the general path projects them onto SO(3).
            self.k6 = robot_kernel(robot, self.solver, rotation_tol=1e-12)
        except UnsupportedStructureError:  # read from its tip (a spherical shoulder, or
            self.solver, self.k6 = ReversedSixRSolver(self.chain, tol=tol), None  # 3-5 parallel)
        rev = isinstance(self.solver, ReversedSixRSolver)
        o = ctx.options
        # The compiled full pose (IKSolver's hook for a strategy with a ``kernel``): where the
        # general path would only shift the angles into the limits and check them by FK.
        plain = o.joint_limits and not ctx.node_constraints and not (o.refine and
                                                                    robot.approximate)
        self._slack = np.zeros(len(ctx.lengths))
        self._L = np.array([ctx.lo, ctx.hi, ctx.lo], dtype=float)
        self._F = {}
        self.default_field = (ctx.option_field if ctx.option_field is not None
                              else np.array((0.0, 0.0, -1.0)))
        self.ref0 = np.clip(ctx.zero.q0, ctx.lo, ctx.hi)
        self.rot_tol = o.orientation_tolerance
        self.error_bound = len(ctx.lengths) * ctx.eps
        # The single full pose in one compiled call (solve, choose, the configuration) and one
        # Pinocchio FK (decode.six_r_pose).
        self.kernel = None
        if plain and self.k6 is not None:
            F0 = np.broadcast_to(self.default_field, self.k6.nodes.shape[1:])
            self.kernel = SixRPose(robot, self.k6, ctx.lo, ctx.hi, self.ref0, F0)
        elif plain and rev and (nodes := _kernel_nodes(robot)) is not None:
            # read from its tip: the searched scan's kernel with no joint searched
            node_joint, home = nodes
            F0 = np.broadcast_to(self.default_field, home.shape)
            none = (np.zeros(0),) * 4
            self.kernel = SearchedPose(robot, self.chain, 0, self.solver.kernel, True, none,
                                       ctx.lo, ctx.hi, self.ref0, F0, node_joint, home)
        self._attitudes = None
        # Position targets: the attitudes' loop in one compiled call (decode.searched_pose,
        # no joint searched), where the full pose has one.
        self._start0 = None
        self.atlas = Atlas(self.chain, ctx.lo, ctx.hi)
        none = (np.zeros(0),) * 4
        self.position_kernel = position_kernel(
            self, self.chain, 0, self.solver.kernel if rev else self.k6, rev, none,
            np.zeros(0), 1 << 30)

    def held_points(self, position, rotation) -> dict[str, np.ndarray]:
        return {"target": position}

    def solve_position_compiled(self, position, q_prev, field) -> IKResult | None:
        """The position target's attitude search in one kernel call
        (:func:`~catenary_pin.decode.searched_pose.solve_position_w`: the same attitudes,
        order, stopping rule and choice as :meth:`solve`'s) and one Pinocchio FK."""
        return compiled_position(self, position, q_prev, field)

    def position_miss(self, code, position, prev) -> IKResult | None:
        """No attitude had an answer inside the limits: :meth:`solve`'s repair, straight away
        (its search would find the same nothing); None (the general path reports) where the
        repair fails too, or the input was not the kernel's to judge."""
        if code not in (LIMITS, NO_SOLUTION):
            return None
        repaired = self._repair(position, prev if prev is not None else self.ref0)
        return None if repaired is None else self._finish(repaired, position, None, prev,
                                                          "limit_repair")

    def _candidates(self, position, rotation) -> int:
        """Solves the pose into ``self.bufs`` (solutions, node points); returns how many. The
        kernel's, or (no kernel, or a rotation it declines) SixRSolver's and Pinocchio's."""
        if self.k6 is not None:
            m = self.k6.solve_into(position, rotation)
            if m >= 0:
                self.bufs = self.k6.q, self.k6.nodes
                return m
        T = np.eye(4)
        T[:3, :3], T[:3, 3] = rotation, position
        q, r = self.solver.solve(T), self.ctx.robot
        Q, N = np.zeros((16, 6)), np.zeros((16, r.structure.n_nodes, 3))
        for i, x in enumerate(q):
            Q[i], N[i] = x, r.nodes(r.configuration(x))
        self.bufs = Q, N
        return len(q)

    def _no_solution(self, position, rotation, prev, field, hs, ref) -> IKResult:
        """No closed-form solution. At an exact singularity (a straight UR wrist, q5 = 0) the
        closed form can miss solutions that exist: the pose turned by 1e-7 rad is solved and
        its solutions polished onto the pose itself. Only a target beyond the chain's reach is
        certified infeasible; anything else is ``not_found``."""
        ctx = self.ctx
        for axis in np.eye(3):
            R = rotation @ _small_turn(axis, SINGULAR_TURN)
            m = self._candidates(position, R)
            if m == 0:
                continue
            best, _, _ = self._choose(m, ref, prev, field, hs)
            if best is not None:
                res = self._finish(best, position, rotation, prev, "closed_form, polished "
                                   "from a pose turned by 1e-7 rad (singular)")
                if res.success:
                    return res
        r = ctx.robot
        base = r.nodes(r.neutral())[0]
        if np.linalg.norm(np.asarray(position) - base) > r.structure.reach * (1 + 1e-9):
            return ctx.fail(st.INFEASIBLE, "the target lies beyond the chain's reach: no "
                            "configuration reaches it", prev)
        return ctx.fail(st.NOT_FOUND, "the closed form has no solution at this pose nor at "
                        "poses turned by 1e-7 rad (not a certificate: the pose is within the "
                        "chain's reach)", prev)

    def _choose(self, m, ref, prev, field, hs):
        """The best of the ``m`` solutions inside the limits (and half-spaces), or None; its key
        (potential, or joint motion from ``prev``); how many are inside the limits."""
        ctx = self.ctx
        Q, N = self.bufs
        self._L[2] = ref
        F = self._F.get(id(field))
        if F is None or F[0] is not field:
            F = (field, np.ascontiguousarray(np.broadcast_to(field, N.shape[1:]), dtype=float))
            self._F = {id(field): F}
        best, inside, key = choose(Q, N, m, self._L, F[1], prev is not None)
        if not hs or best < 0:
            return (Q[best].copy() if best >= 0 else None), key, inside
        # Half-spaces: the kernel's shifted angles, each candidate's nodes checked
        ok = np.all((Q[:m] >= ctx.lo - 1e-9) & (Q[:m] <= ctx.hi + 1e-9), axis=-1)
        best, key = None, np.inf
        for row in np.flatnonzero(ok):
            nodes = N[row]
            if any(np.any(nodes @ h.normal > h.offset + ctx.eps) for h in hs):
                continue
            k = (float(np.max(np.abs(Q[row] - prev))) if prev is not None
                 else float(np.einsum("ij,ij->", nodes, F[1])))
            if k < key:
                best, key = Q[row].copy(), k
        return best, key, inside

    def _finish(self, angles, position, rotation, prev, stage):
        sol = NodeSolution("optimal", None, np.zeros(len(self.ctx.lengths)), 0.0, 0.0, 0.0,
                           "closed_form")
        sol.stage = stage
        return self.ctx.finish(angles, prev, None, position, rotation, sol, 0.0, 0)

    def solve_pose_compiled(self, position, rotation, q_prev, field) -> IKResult | None:
        """The regular full pose without the general path's Python: one kernel call
        (:func:`~catenary_pin.decode.six_r_pose.solve_pose_6r_w`) solves, shifts into the
        limits, chooses and writes the configuration; one Pinocchio ``forwardKinematics``
        confirms it on the requested frame (:func:`compiled_pose`)."""
        return compiled_pose(self, position, rotation, q_prev, field, "closed_form")

    def solve(self, position, rotation, prev, field, local, hs) -> IKResult:
        ctx = self.ctx
        if local is not None:
            return ctx.fail(st.SOLVER_ERROR, "local obstacle constraints are not supported on "
                            "6-DOF arms yet; use obstacles= (the capsule search)", prev)
        common = field if field is not None else self.default_field
        ref = prev if prev is not None else self.ref0
        if rotation is not None:
            m = self._candidates(position, rotation)
            if m == 0:
                return self._no_solution(position, rotation, prev, common, hs, ref)
            best, _, inside = self._choose(m, ref, prev, common, hs)
            if best is None:
                return ctx.fail(st.JOINT_LIMITS, f"none of the {m} solutions lies "
                                "inside the joint limits" + (" and the half-spaces" if hs and
                                                            inside else ""), prev)
            return self._finish(best, position, rotation, prev, "closed_form")
        if self._attitudes is None:
            self._attitudes = attitude_set()
        # The reference's own attitude first, then the atlas' nearest and the lattice, until
        # enough attitudes gave solutions inside the limits for the field to choose among; the
        # least key wins.
        start = ctx.robot.ee_pose(ctx.robot.configuration(ref)).rotation
        found, useful, best, key = 0, 0, None, np.inf
        for R in (start, *self.atlas.attitudes(position), *self._attitudes):
            m = self._candidates(position, R)
            if m:
                found += 1
                b, k, inside = self._choose(m, ref, prev, common, hs)
                if b is not None and k < key:
                    best, key = b, k
                useful += inside > 0
                if useful >= ENOUGH:
                    break
        if best is None:
            repaired = None if hs else self._repair(position, ref)
            if repaired is not None:
                return self._finish(repaired, position, None, prev, "limit_repair")
        if not found:
            tried = len(self._attitudes) + 1 + self.atlas.k
            return ctx.fail(st.NOT_FOUND, f"no attitude of {tried} sampled "
                            "reaches the target, nor a limit-bounded Gauss-Newton repair from "
                            "the reference (a sampled search: not a certificate)", prev)
        if best is None:
            return ctx.fail(st.NOT_FOUND, f"the solutions at {found} sampled attitudes "
                            "all violate the joint limits, and a limit-bounded Gauss-Newton "
                            "repair from the reference does not reach the target (a sampled "
                            "search: not a certificate)", prev)
        return self._finish(best, position, None, prev, "attitude_search")

    def _repair(self, position, ref):
        """Chain angles reaching ``position`` inside the limits by limit-bounded Gauss-Newton
        steps from the reference, then from the middle of the limits
        (:func:`~catenary_pin.ik.refine.refine_bounded`), or None.
        Near the edge of the workspace the attitudes that reach a point are a thin set the
        lattice can miss (Kinova: 5 of 1,000 random targets); the steps need no attitude."""
        return repair(self.ctx, (ref, middle(self.ctx.lo, self.ctx.hi)), position, None,
                      self.ctx.pos_tol)


def repair(ctx, seeds, position, rotation, tol) -> np.ndarray | None:
    """The chain angles of the first seed whose limit-bounded Gauss-Newton steps
    (:func:`~catenary_pin.ik.refine.refine_bounded`, ``REPAIR_STEPS`` of them) reach the target
    within ``tol`` inside the limits, or None: the repairs of the 6R and searched strategies."""
    r = ctx.robot
    for seed in seeds:
        q, err = refine_bounded(r, r.configuration(seed), position, rotation, REPAIR_STEPS)
        a = r.chain_angles(q)
        if err <= tol and np.all((a >= ctx.lo - 1e-9) & (a <= ctx.hi + 1e-9)):
            return a
    return None


def _set(k, ctx, q_prev, field) -> tuple[bool, np.ndarray | None]:
    """The kernel's reference (``q_prev``'s chain angles, returned) and field for the next
    solve; False for a field the general path must judge (and name, if it is bad)."""
    if q_prev is None and field is None:
        k.set()
        return True, None
    r = ctx.robot
    prev = None if q_prev is None else r.chain_angles(r.check_q(q_prev, "q_prev"))
    F = None
    if field is not None:
        try:
            F = np.broadcast_to(ctx.check_field(field, 3), k.F.shape)
        except ValueError:
            return False, None
    k.set(prev, F)
    return True, prev


def compiled_pose(strategy, position, rotation, q_prev, field, stage: str) -> IKResult | None:
    """A strategy's compiled full pose (its ``kernel``: a
    :class:`~catenary_pin.decode.six_r_pose.SixRPose` or its searched twin): the kernel solves,
    chooses and writes the configuration; one Pinocchio ``forwardKinematics`` confirms it on the
    requested frame. None where the general path must decide: input other than float64 arrays
    of the shapes (or a rotation off by more than 1e-12: the general path projects it), no
    solution inside the limits (the retries and the reports are the general path's), or an FK
    check above tolerance."""
    k, ctx = strategy.kernel, strategy.ctx
    target = kernel_pose(position, rotation) if rotation is not None else None
    if target is None:
        return None
    position, rotation = target
    ok, prev = _set(k, ctx, q_prev, field)
    if not ok:
        return None
    code = k.solve(position, rotation)
    if code < 0:
        miss = getattr(strategy, "pose_miss", None)
        return None if miss is None else miss(code, position, rotation, prev)
    pos_err, rot_err = k.check()
    if not (pos_err <= ctx.pos_tol and rot_err <= strategy.rot_tol):
        return None
    q = k.q.copy()
    return st.compiled_success(
        q=q, nodes=partial(ctx.robot.nodes, q.copy()), position_error=pos_err,
        orientation_error=rot_err, link_slack=strategy._slack.copy(),
        error_bound=strategy.error_bound, backend="closed_form",
        extras={"node_solution": None, "admissibility": {"stage": stage, "held": {}}})


def compiled_position(strategy, position, q_prev, field) -> IKResult | None:
    """A strategy's compiled position target (its ``position_kernel``: a
    :class:`~catenary_pin.decode.searched_pose.SearchedPose`): the general path's attitudes
    and samples in one call, one Pinocchio FK confirming the position on the requested frame.
    None where the general path decides (input other than a float64 (3,) array, no answer
    inside the limits, a repair, an FK check above tolerance)."""
    k, ctx = strategy.position_kernel, strategy.ctx
    target = kernel_pose(position)
    if target is None:
        return None
    position = target[0]
    ok, prev = _set(k, ctx, q_prev, field)
    if not ok:
        return None
    if prev is None:  # the reference's own attitude: the general path's first
        if strategy._start0 is None:
            strategy._start0 = _attitude_of(ctx.robot, strategy.ref0)
        start = strategy._start0
    else:
        start = _attitude_of(ctx.robot, prev)
    code = k.solve_position(position, start)
    if code < 0:  # the strategy may repair without the general path's second search
        return strategy.position_miss(code, position, prev)
    pos_err, _ = k.check()
    if not pos_err <= ctx.pos_tol:
        return None
    q = k.q.copy()
    return st.compiled_success(
        q=q, nodes=partial(ctx.robot.nodes, q.copy()), position_error=pos_err,
        orientation_error=0.0, link_slack=strategy._slack.copy(),
        error_bound=strategy.error_bound, backend="closed_form",
        extras={"node_solution": None, "admissibility": {"stage": "attitude_search",
                                                         "held": {}}})


def _attitude_of(robot, angles) -> np.ndarray:
    return np.ascontiguousarray(robot.ee_pose(robot.configuration(angles)).rotation)


def position_kernel(strategy, chain, o, k6, reversed_, grids, q1_position, patience):
    """The compiled position scan of a 6R strategy (``o = 0``) or a searched one, where its
    full pose has a compiled path (the same conditions), or None."""
    nodes = _kernel_nodes(strategy.ctx.robot)
    if strategy.kernel is None or nodes is None:
        return None
    ctx = strategy.ctx
    node_joint, home = nodes
    F0 = np.broadcast_to(strategy.default_field, home.shape)
    return SearchedPose(ctx.robot, chain, o, k6, reversed_, grids, ctx.lo, ctx.hi,
                        strategy.ref0, F0, node_joint, home,
                        position=(attitude_set(), q1_position, patience, ENOUGH,
                                  strategy.atlas))
