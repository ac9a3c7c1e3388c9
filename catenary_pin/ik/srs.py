"""S-R-S 7-DOF arms (Section 2.4, Table 2): nodes S, E, W and the tip.

A full pose holds the wrist :math:`W = p + R\\,w_{ee}`, so the elbow is the only free node and its
optimum is closed form (:func:`~catenary_pin.nodes.elbow.elbow_closed_form`). A position target
leaves the chain S-E-W-tip free (the dual equilibrium, or the convex problem). Decoding searches
the 8 branches and then the elbow circle for a configuration inside the limits, nearest first;
the compiled kernel (:mod:`catenary_pin.decode.kernel`) settles the regular cases in
microseconds, and the numpy decoder handles the rest.
"""

from __future__ import annotations

import math
from functools import partial

import numpy as np

from catenary_pin.decode.kernel import FOUND, LIMITS, W_OUT, check_pose_w, solve_pose_w
from catenary_pin.decode.srs import SRSDecoder
from catenary_pin.geometry import rot
from catenary_pin.ik import result as st
from catenary_pin.ik.compile_policy import CompilePolicy
from catenary_pin.ik.context import SolveContext, slots
from catenary_pin.ik.result import IKResult
from catenary_pin.ik.srs_search import _jump
from catenary_pin.ik.srs_wrist import WRIST_TURNS, SRSHeldWrist, held_wrist_stage
from catenary_pin.nodes.elbow import elbow_closed_form
from catenary_pin.nodes.equilibrium import BACKEND as CHAIN_BACKEND
from catenary_pin.nodes.equilibrium import SLACK, TAUT
from catenary_pin.nodes.equilibrium import admissible as chain_admissible
from catenary_pin.nodes.fields import auxiliary_forces
from catenary_pin.nodes.shape import NodeSolution, ProblemShape

_EYE3 = np.eye(3)
_F64 = np.dtype(np.float64)
# The layouts the kernel takes as they are: a C-contiguous float64 vector, and a rotation in C
# (numpy's) or Fortran (Pinocchio's) order.
_P_STRIDES = (8,)
_R_STRIDES = ((24, 8), (8, 24))
_NO_FORCES = np.zeros((4, 3))  # the auxiliary forces of a common-field-only solve


class SRSStrategy(SRSHeldWrist):
    field_dim = 3

    def __init__(self, ctx: SolveContext):
        self.ctx = ctx
        o, robot = ctx.options, ctx.robot
        self.dec = SRSDecoder(robot)
        self.default_field = (ctx.option_field if ctx.option_field is not None
                              else np.array((0.0, 0.0, -1.0)))  # or one row per node (Remark 1)
        total = float(ctx.lengths.sum())
        self.reach = (total, max(0.0, 2 * float(ctx.lengths.max()) - total))
        # Shoulder-wrist distances that joint 4's limits allow (|W - S| depends on it only),
        # kept 2 % inside the range.
        grid = np.linspace(max(ctx.lo[3], -np.pi), min(ctx.hi[3], np.pi), 721)
        d = [np.linalg.norm(self.dec.a + rot(self.dec.w[3], g) @ self.dec.b) for g in grid]
        span = max(d) - min(d)
        self.sw_range = (min(d) + 0.02 * span, max(d) - 0.02 * span)
        # The distances at joint 4's limits themselves (the range's edges, where it ends).
        self.sw_extremes = tuple(float(np.linalg.norm(self.dec.a + rot(self.dec.w[3], g)
                                                      @ self.dec.b))
                                 for g in (max(ctx.lo[3], -np.pi), min(ctx.hi[3], np.pi)))
        self.error_bound = len(robot.structure.link_lengths) * ctx.eps
        self.rot_tol = o.orientation_tolerance
        self.kernel = None
        self.compile_policy = None
        # The held wrists' constants for the kernel (decode.kernel.wrist_candidates).
        self.wrist_args = (self.dec.S, float(ctx.lengths[2]), float(self.sw_range[0]),
                           float(self.sw_range[1]), WRIST_TURNS)
        # The compiled path: exact link lengths only (an approximate structure's widened balls
        # need the general path's polish); it always applies the joint limits. When it takes
        # over from the numpy path: :mod:`catenary_pin.ik.compile_policy`.
        if (ctx.backend.closed_forms and not robot.approximate and o.joint_limits
                and not ctx.node_constraints):
            self.compile_policy = CompilePolicy(o.compile, (solve_pose_w, check_pose_w),
                                                self._make_kernel)
            self.kernel = self.compile_policy.start()

    def _make_kernel(self):
        from catenary_pin.decode.kernel import PoseKernel  # numba compiles on first use

        ctx = self.ctx
        elbow_row = self.default_field if self.default_field.ndim == 1 else \
            self.default_field[1]  # a full pose's field acts on the elbow only
        return PoseKernel(ctx.robot, self.dec, ctx.lo, ctx.hi, tuple(elbow_row),
                          np.clip(ctx.zero.q0, ctx.lo, ctx.hi))

    def held_points(self, position, rotation) -> dict[str, np.ndarray]:
        held = {"target": position}
        if rotation is not None:
            held["wrist point"] = self.dec.wrist_point(position, rotation)
        return held

    # --- compiled paths -----------------------------------------------------------------------
    def solve_pose_compiled(self, position, rotation, q_prev, field) -> IKResult | None:
        """The regular full-pose case in compiled code. None when the general path must decide:
        input to validate, singular geometry, no branch inside the limits, or an FK error above
        tolerance (the general path polishes).

        One kernel call solves, decodes, measures the slacks and writes the configuration; one
        Pinocchio FK call on the kernel's own Data confirms it. Float64 C-contiguous arrays go
        straight in; anything else is converted first (the kernel itself refuses non-finite
        values and matrices that are not rotations to 1e-12, handing them to the general path,
        which names the bad argument). A column-major rotation (Pinocchio's ``SE3.rotation``)
        goes in as it is: the kernels are compiled for both layouts."""
        k, ctx = self.kernel, self.ctx
        # The strides fix the number of dimensions and the layout; the kernel checks the shape.
        if not (type(position) is np.ndarray and type(rotation) is np.ndarray
                and position.dtype is _F64 and rotation.dtype is _F64
                and position.strides == _P_STRIDES and rotation.strides in _R_STRIDES):
            try:
                p, R = np.asarray(position), np.asarray(rotation)
            except (TypeError, ValueError, OverflowError):
                return None  # the general path names the bad argument
            # Real numbers only (complex, strings and bools go to the general path, which
            # refuses them), in the shapes the kernel reads.
            if (p.shape != (3,) or R.shape != (3, 3) or p.dtype.kind not in "fiu"
                    or R.dtype.kind not in "fiu" or isinstance(position, (list, tuple))
                    and any(isinstance(x, bool) for x in position)):
                return None
            position = np.ascontiguousarray(p, dtype=float)
            rotation = np.ascontiguousarray(R, dtype=float)
        W = k.W
        prev = None
        if field is not None or q_prev is not None:
            G = L = None
            if field is not None:
                f = ctx.check_field(field, 3)
                G = k.with_field(f if f.ndim == 1 else f[1])  # a full pose: the elbow's row
            if q_prev is not None:
                prev = ctx.robot.chain_angles(ctx.robot.check_q(q_prev, "q_prev"))
                L = k.with_reference(prev)
            W = k.work(G, L)
        code, psi = solve_pose_w(position, rotation, W)
        if code != FOUND or (prev is not None and self.jumps(_jump(W[W_OUT:W_OUT + 7], prev),
                                                             prev, position, rotation)):
            return None  # the general path decides (a jump: it looks for a continuous answer)
        pos_err, rot_err = k.check(W)
        if pos_err > ctx.pos_tol or rot_err > self.rot_tol:
            return None
        q, slack, nodes = k.results(W)
        return st.compiled_success(
            q=q, nodes=partial(ctx.robot.nodes, q.copy()), position_error=pos_err,
            orientation_error=rot_err, link_slack=slack, error_bound=self.error_bound,
            backend="closed_form", elbow_rotation=psi, extras={"node_solution": nodes})

    def _solve_position_compiled(self, position, prev, common):
        """A position target without the convex solver: the chain's equilibrium through the
        admissibility loop (Proposition 4's forces), the compiled twin of
        :meth:`catenary_pin.ik.context.SolveContext.admissible`, then the compiled decoding with
        a coarse elbow-circle scan. Returns the result; or, when the nodes are admissible but
        do not decode here, ``(solution, beta, solves, limits)`` for the general path (no second
        node solve; ``limits``: no branch in the limits on the coarse scan, so no second
        decoding either); None when the general path must decide from the start."""
        k, ctx = self.kernel, self.ctx
        o, S = ctx.options, self.dec.S
        z = position - S
        dist = math.sqrt(float(z @ z))
        reach, inner = self.reach
        if not (1e-12 < dist <= reach * (1 + 1e-12)) or dist < inner - ctx.eps:
            return None  # the general path reports it
        nodes, slack = np.empty((4, 3)), np.empty(3)
        c = np.asarray(common, dtype=float)
        # The common field alone first (beta_max 0 stops the loop there): Proposition 4's forces,
        # costly to build here, only when a link is slack; the loop then starts again at beta 0.
        code, beta, solves = chain_admissible(c, _NO_FORCES, S, position, ctx.lengths,
                                              float(o.alpha), float(o.beta_step), 0.0, ctx.eps,
                                              nodes, slack)
        if code == SLACK:
            aux = auxiliary_forces(4, S, position, common, ctx.lengths)
            code, beta, solves = chain_admissible(c, aux, S, position, ctx.lengths,
                                                  float(o.alpha), float(o.beta_step),
                                                  float(o.beta_max), ctx.eps, nodes, slack)
        # Still slack at beta_max: hold a node, the wrist first (the held-node search of
        # SolveContext.admissible holds an end of the slack link; holding the wrist on its sphere
        # about the tip, inside joint 4's range, leaves a two-link stretch that the field's elbow
        # stretches by construction), compiled; the general path otherwise.
        held_first = code == SLACK
        if code != TAUT and not held_first:
            return None
        G = k.G if common is self.default_field else k.with_field(common)
        L = k.L if prev is None else k.with_reference(prev)
        code, psi, held = k.decode_position(nodes[1], nodes[2], position, G, L, held_first,
                                            self.wrist_args)
        if held_first:
            W = k.out[10:13].copy()
            out = self._wrist_found(position, prev, G, solves, psi) if code == FOUND else None
            if out is None:
                return None
            # The held wrist stands unless the continuity rule chose another answer.
            return held_wrist_stage(out, W if prev is None else None)
        sol = NodeSolution("optimal", nodes, slack, 0.0, np.nan, 0.0, CHAIN_BACKEND)
        sol.stage = "common" if beta == 0.0 else "proposition4"
        if held:
            # No branch in the limits on the coarse scan: the held-wrist search of _fixed_wrist,
            # compiled (its first candidate that decodes), as the general path would run it.
            out = self._wrist_found(position, prev, G, solves, psi)
            return out if out is not None else (sol, beta, solves, True)
        if code == LIMITS:
            # Nor any held wrist: the general path, with the admissible nodes and knowing that
            # they do not decode on the coarse scan (its own decoding would find the same).
            return sol, beta, solves, True
        if code != FOUND or (prev is not None and self.jumps(_jump(k.out[:7], prev), prev,
                                                             position, None)):
            return sol, beta, solves, False
        out = self._finish_compiled(position, None, slack, nodes, CHAIN_BACKEND, beta, solves,
                                    psi, k.q.copy())
        return out if out is not None else (sol, beta, solves, False)

    def _finish_compiled(self, position, rotation, slack, nodes, backend, beta, solves, psi,
                         q=None) -> IKResult | None:
        """The result of the kernel's angles (inside the limits; their configuration ``q`` when
        the kernel wrote it) once Pinocchio FK confirms them (``slack``, ``nodes``, ``backend``:
        of the node solution decoded); None hands over to the general finish (polish,
        reports)."""
        k, ctx = self.kernel, self.ctx
        if q is None:
            q = ctx.robot.configuration(k.out[:7])
        pos_err, rot_err = k.fk_check(q, position, rotation if rotation is not None else _EYE3)
        if rotation is None:
            rot_err = 0.0
        if pos_err > ctx.pos_tol or rot_err > self.rot_tol:
            return None
        return st.compiled_success(
            q=q, nodes=partial(ctx.robot.nodes, q.copy()), position_error=pos_err,
            orientation_error=rot_err, link_slack=slack, error_bound=self.error_bound,
            beta=beta, solves=solves, backend=backend, elbow_rotation=psi,
            extras={"node_solution": nodes})

    # --- the general path ---------------------------------------------------------------------
    def solve(self, position, rotation, prev, field, local, hs) -> IKResult:
        if field is not None:
            field = self.ctx.check_field(field, self.field_dim)
        ctx = self.ctx
        o, dec = ctx.options, self.dec
        S = dec.S
        common = field if field is not None else self.default_field
        free = not hs and local is None and not ctx.node_constraints
        settled, limits = None, False  # admissible chain nodes from the compiled path
        if (rotation is None and self.kernel is not None and free and o.target_mode == "equal"
                and np.ndim(common) == 1):
            res = self._solve_position_compiled(position, prev, common)
            if isinstance(res, IKResult):
                return res
            settled = res
        if settled is not None:
            sol, beta, solves, limits = settled
        elif rotation is not None and ctx.backend.closed_forms and free:
            W = dec.wrist_point(position, rotation)
            prev_elbow = ctx.robot.nodes(ctx.robot.configuration(prev))[1] if prev is not None \
                else None
            sol, beta, solves = elbow_closed_form(S, W, ctx.lengths[:2], common, prev_elbow), 0, 0
        elif rotation is not None:
            W = dec.wrist_point(position, rotation)
            prob = ctx.problem(ProblemShape(3, tuple(ctx.lengths[:2]), n_halfspaces=slots(len(hs)),
                                            obstacle_slots=local is not None))
            ctx.set_constraints(prob, local, hs)
            sol, beta, solves = ctx.admissible(prob, common, S, W)
        else:
            prob = ctx.problem(ProblemShape(3, tuple(ctx.lengths), target=o.target_mode,
                                            n_halfspaces=slots(len(hs)),
                                            obstacle_slots=local is not None))
            ctx.set_constraints(prob, local, hs)
            # A free chain still slack after Proposition 4 holds the wrist first (what the
            # compiled path does), then, when no held wrist decodes, the held-node search.
            wrist_first = free and o.target_mode == "equal"
            sol, beta, solves = ctx.admissible(prob, common, S, position, hold=not wrist_first,
                                               soft_weight=o.soft_weight)
            if (wrist_first and sol.status == "optimal"
                    and np.max(sol.link_slack) > ctx.eps):
                out = self._fixed_wrist(position, prev, sol, common, solves, hs, lattice=False)
                if out is not None:
                    return held_wrist_stage(out)
                sol, beta, more = ctx.hold(prob, common, S, position, sol, beta,
                                           soft_weight=o.soft_weight)
                solves += more
        res = ctx.from_solution(sol, beta, solves, prev)
        final = rotation is not None or local is not None or o.target_mode != "equal"
        decode_args = None
        if res is None:
            # Held nodes are exact by definition; the solver only meets them to its tolerance.
            E = sol.nodes[1]
            W = dec.wrist_point(position, rotation) if rotation is not None else sol.nodes[2]
            tip = position if rotation is not None or o.target_mode == "equal" else sol.nodes[3]
            # Position only: a coarse turn of the elbow first; the wrist directions come next.
            turn = ((True if rotation is not None else "coarse")
                    if local is None and not ctx.node_constraints else False)
            decode_args = (E, W, tip, position, rotation, prev, sol, beta, solves, turn, hs)
            # The failure report, costly to build, only when nothing else is to be tried.
            res = None if limits and not final else self.decode(*decode_args, report=final)
        if final or (res is not None and (res.success or res.status == st.INFEASIBLE)):
            return res  # a success, or the relaxation's certificate that nothing reaches it
        out = self._fixed_wrist(position, prev, sol, common, solves, hs)
        if out is not None:
            return out
        return res if res is not None else self.decode(*decode_args)

    # --- decoding -----------------------------------------------------------------------------
    def decode(self, E, W, tip, position, rotation, prev, sol, beta, solves, may_turn, hs=(),
               report=True) -> IKResult | None:
        """Decode, turning the elbow into the limits if ``may_turn``; a turned elbow must stay in
        the half-spaces ``hs``. Without ``report``, a failure returns None instead of a result
        that says why."""
        ctx = self.ctx
        nodes = np.array([self.dec.S, E, W, tip])
        ref = prev if prev is not None else np.clip(ctx.zero.q0, ctx.lo, ctx.hi)
        code = None
        if self.kernel is not None and not hs:  # the kernel's scan ignores half-spaces
            k = self.kernel
            steps = 0 if not may_turn else (1 if may_turn == "coarse" else 2)
            code, psi = k.decode(E, W, tip, rotation,
                                 k.L if prev is None else k.with_reference(ref), steps)
            if code == FOUND:
                out = self._finish_compiled(position, rotation, sol.link_slack, sol.nodes,
                                            sol.backend, beta, solves, psi)
                if out is not None:
                    return self._keep_continuity(out, E, W, tip, position, rotation, prev, sol,
                                                 beta, solves, may_turn, hs)
            best = k.out[:7].copy() if code == FOUND else None
        if code is None or code not in (FOUND, LIMITS):  # singular cases: previous-value rules
            best, psi = self._search(E, W, tip, rotation, ref, may_turn, hs)
        if best is None and may_turn is True and not hs and ctx.options.limit_boundary:
            best, psi = self._on_the_boundary(E, W, tip, rotation, ref)
        if best is not None:
            out = ctx.finish(best, prev, None, position, rotation, sol, beta, solves)
            out.elbow_rotation = psi
            if (not out.success and ctx.options.refine and may_turn and not hs
                    and (ctx.robot.approximate or rotation is None)):
                out = self._polish_everywhere(E, W, tip, position, rotation, prev, sol, beta,
                                              solves, ref) or out
            return self._keep_continuity(out, E, W, tip, position, rotation, prev, sol, beta,
                                         solves, may_turn, hs)
        if not report:
            return None
        cands = self.dec.candidates(E, W, tip=tip, rotation=rotation, prev=ref)
        if not cands:
            return ctx.fail(st.INADMISSIBLE, "node solution does not decode (elbow triangle "
                            "not closed)", prev, sol, beta, solves)
        angles = min(cands, key=lambda a: np.abs(a - ref).sum())
        # The polish may bring the nearest branch inside the limits: then it is a success.
        out = ctx.finish(angles, prev, nodes, position, rotation, sol, beta, solves)
        if (not out.success and ctx.options.refine and may_turn and not hs
                and (ctx.robot.approximate or rotation is None)):
            out = self._polish_everywhere(E, W, tip, position, rotation, prev, sol, beta,
                                          solves, ref) or out
        if not out.success:
            out.success, out.status = False, st.JOINT_LIMITS
            out.message = ("no configuration inside the joint limits on the elbow circle and "
                           "the 8 decoding branches")
        return out
