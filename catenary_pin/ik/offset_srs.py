"""Offset 7-DOF arms (Panda, xArm7): the strategy over :mod:`catenary_pin.decode.offset_srs`.

*Position targets* are the paper's problem as it stands: the nodes S, E, W, T form an exact chain
(constant link lengths), so the node problem with the common field (and Proposition 4's forces,
Remark 2 and held nodes when a link stays slack) gives the stretched chain, which decodes in
closed form (8 branches; axis 7 carries the tip, so ``q7`` keeps its reference value). When no
branch lies inside the limits, the chain turns about the line S-T and its wrist node about E-T
(the self-motion that keeps every link length) until one does.

*Full poses* leave one degree of redundancy, parametrised by ``q7``: each value has up to 8
exact solutions (:meth:`~catenary_pin.decode.offset_srs.OffsetSRSDecoder.full_pose`). The field
chooses among them as it chooses the elbow of an S-R-S arm: the solution inside the limits of
least potential :math:`f\\cdot(E + W)` over a grid of ``q7`` (a cell of the grid refined once),
or, with ``q_prev`` (tracking), the solution nearest it. Every answer is exact up to rounding,
whatever the grid: the grid only decides which of the arm's solutions the field prefers.

The search is one compiled call (:mod:`catenary_pin.decode.offset_pose`): the samples are taken
in the order of a lower bound on their score (the elbow of every solution lies on the circle
where :math:`|E - S| = r_1` and :math:`|E - W| = r_2` meet about the known wrist, so the field's
least potential on it bounds every branch; with ``q_prev``, q7's own motion), and the scan stops
at the first bound no better than the best found: the full grid's answer, certified, from a
fraction of its samples. An approximate structure (xArm7's URDF rounding) is polished in
compiled code by Gauss-Newton steps on the arm's own product of exponentials; one Pinocchio FK
then confirms the answer on the requested frame.
"""

from __future__ import annotations

from functools import partial

import numpy as np

from catenary_pin.decode.angles import nearest_equivalent
from catenary_pin.decode.offset_kernel import offset_chains
from catenary_pin.decode.offset_pose import POLISH_FAILED, OffsetPose
from catenary_pin.decode.offset_srs import OffsetSRSDecoder
from catenary_pin.decode.stacked_subproblems import rotate
from catenary_pin.errors import CatenaryError
from catenary_pin.geometry import point_on_circle, sphere_circle, unit
from catenary_pin.ik import result as st
from catenary_pin.ik.context import SolveContext, slots
from catenary_pin.ik.result import IKResult
from catenary_pin.nodes.shape import NodeSolution, ProblemShape
from catenary_pin.validate import kernel_pose

#: Samples of q7 over its range (the full pose's search), and of the turn about S-T.
Q7_SAMPLES = 64
#: Zooms of the q7 scan into the cell nearest to a solution (inside the limits) when no sample
#: has one: each narrows the cell 16-fold.
ZOOMS = 6
TURN_SAMPLES, WRIST_SAMPLES, DIST_SAMPLES = 24, 8, 6


class OffsetSRSStrategy:
    field_dim = 3

    def __init__(self, ctx: SolveContext):
        self.ctx = ctx
        self.dec = OffsetSRSDecoder(ctx.robot)
        self.default_field = (ctx.option_field if ctx.option_field is not None
                              else np.array((0.0, 0.0, -1.0)))
        lo, hi = ctx.lo[6], ctx.hi[6]
        lo, hi = (lo, hi) if np.isfinite(lo) and np.isfinite(hi) else (-np.pi, np.pi)
        self.q7_grid = np.linspace(lo, hi, Q7_SAMPLES)
        self.ref0 = np.clip(ctx.zero.q0, ctx.lo, ctx.hi)
        d = self.dec
        self._C = np.ascontiguousarray(np.vstack([d.h, d.S, d.E0, d.W0, d.tip0, d.P[6], d.y3,
                                                  d.y6, d.M_R]))
        self._out = np.zeros(7)
        self._turns = np.array([(w, t) for w in _turn_order(WRIST_SAMPLES, include_zero=True)
                                for t in _turn_order(TURN_SAMPLES, include_zero=True)]).T
        self._slack = np.zeros(3)
        o = ctx.options
        # The compiled entry (IKSolver's fast full pose): exact structures, limits applied.
        # The compiled full pose (decode.offset_pose); an approximate structure's answers are
        # polished there on the arm's own product of exponentials (the general path's polish
        # otherwise, where that one fails).
        approx = ctx.robot.approximate
        self.pose = OffsetPose(ctx.robot, self._C, ctx.lo, ctx.hi, self.ref0,
                               self.default_field, self.q7_grid, d.P, d.z.q0, approx)
        self.rot_tol = o.orientation_tolerance
        # The compiled entry (IKSolver's fast full pose): limits applied, exact structures or
        # polished ones.
        self.kernel = (self.pose if o.joint_limits and not ctx.node_constraints and
                       o.target_mode == "equal" and (not approx or o.refine) else None)
        # The shoulder-wrist distances joint 4's limits allow, kept 2 % inside the range.
        d = self.dec
        g = np.linspace(max(ctx.lo[3], -np.pi), min(ctx.hi[3], np.pi), 721)
        sw = np.linalg.norm(d.E0 - d.S + rotate(d.h[3], g, d.W0 - d.E0), axis=-1)
        span = sw.max() - sw.min()
        self.sw_range = (sw.min() + 0.02 * span, sw.max() - 0.02 * span)

    def _reshaped(self, E, W, T, d):
        """The chain with ``|W - S| = d``, ``|W - T|`` and the elbow's lengths kept: the wrist
        on the circle of its two spheres nearest ``W``, the elbow likewise nearest ``E``."""
        S, L = self.dec.S, self.ctx.lengths
        c = sphere_circle(S, T, d, float(L[2]), clamp=True)
        W2 = None if c is None else point_on_circle(*c, W - c[0])
        if W2 is None:
            return None
        c = sphere_circle(S, W2, float(L[0]), float(L[1]), clamp=True)
        E2 = None if c is None else point_on_circle(*c, E - c[0])
        return None if E2 is None else (E2, W2)

    def _decode(self, Es, Ws, T, q7, ref):
        """The first chain of the stacks ``Es``, ``Ws`` that decodes inside the limits (its
        branch nearest ``ref``, compiled): ``(angles, chain index)``, or None."""
        ctx = self.ctx
        b, code = offset_chains(self._C, np.ascontiguousarray(Es), np.ascontiguousarray(Ws),
                                np.ascontiguousarray(T, dtype=float), q7, ctx.lo, ctx.hi, ref,
                                self._out)
        return (self._out.copy(), b) if code == 0 else None

    def _turned(self, E, W, T, q7, ref, hs):
        """The first chain of turns about S-T and E-T (nearest zero first) that decodes inside
        the limits and half-spaces: ``(angles, description)``, or None."""
        ctx, dec = self.ctx, self.dec
        axis = unit(T - dec.S)
        wr, tu = self._turns
        Et = dec.S + rotate(axis, tu, E - dec.S)
        Wt = dec.S + rotate(axis, tu, W - dec.S)
        Wt = Et + rotate(_units(T - Et), wr, Wt - Et)
        keep = np.ones(len(tu), dtype=bool)
        for h in hs:
            keep &= (Et @ h.normal <= h.offset + ctx.eps) & (Wt @ h.normal <= h.offset + ctx.eps)
        idx = np.flatnonzero(keep)
        got = self._decode(Et[idx], Wt[idx], T, q7, ref)
        if got is None:
            return None
        k = idx[got[1]]
        return got[0], f"turned {tu[k]:.3f} rad about S-T, {wr[k]:.3f} about E-T"

    def held_points(self, position, rotation) -> dict[str, np.ndarray]:
        return {"target": position}

    # --- choosing among exact candidates -----------------------------------------------------
    def _pick(self, cands, ok, field, ref, prev, hs):
        """Index of the best candidate row of ``cands`` (k, 7), the rows shifted into the
        limits, and the number inside; None when no row is inside the limits and half-spaces."""
        ctx = self.ctx
        a = nearest_equivalent(cands, ref, ctx.lo, ctx.hi, ctx.revolute)
        inside = ok & np.all((a >= ctx.lo - 1e-9) & (a <= ctx.hi + 1e-9), axis=-1)
        inside &= np.all(np.isfinite(a), axis=-1)
        if hs and inside.any():
            E, W = self.dec.elbow_wrist(a)
            for h in hs:
                inside &= (E @ h.normal <= h.offset + ctx.eps) & (W @ h.normal <= h.offset
                                                                   + ctx.eps)
        if not inside.any():
            return None, a
        if prev is not None:
            score = np.max(np.abs(a - prev), axis=-1)
        else:
            E, W = self.dec.elbow_wrist(a)
            f = field if np.ndim(field) == 1 else field[1]
            g = field if np.ndim(field) == 1 else field[2]
            score = E @ f + W @ g
        score = np.where(inside, score, np.inf)
        return int(np.argmin(score)), a

    def _result(self, angles, position, rotation, prev, stage, solves=0, sol=None):
        ctx = self.ctx
        if sol is None:
            sol = NodeSolution("optimal", None, np.zeros(3), 0.0, 0.0, 0.0, "closed_form")
        sol.stage = stage
        return ctx.finish(angles, prev, None, position, rotation, sol, 0.0, solves)

    # --- the two target kinds ----------------------------------------------------------------
    def solve(self, position, rotation, prev, field, local, hs) -> IKResult:
        ctx = self.ctx
        if local is not None:
            return ctx.fail(st.SOLVER_ERROR, "local obstacle constraints are not supported on "
                            "offset 7-DOF arms yet; use obstacles= (the capsule search)", prev)
        common = field if field is not None else self.default_field
        if rotation is not None:
            return self._full_pose(position, rotation, prev, common, hs)
        return self._position(position, prev, common, hs)

    def solve_pose_compiled(self, position, rotation, q_prev, field) -> IKResult | None:
        """The regular full pose straight from the solver's entry: one compiled call
        (:func:`~catenary_pin.decode.offset_pose.offset_pose_w`: the input checked, the q7
        search, the Pinocchio configuration), then one Pinocchio ``forwardKinematics`` on the
        strategy's own Data confirms it on the requested frame. None hands over to the general
        path (which validates the input and names a bad argument, and reports failures)."""
        k, ctx = self.pose, self.ctx
        target = kernel_pose(position, rotation) if rotation is not None else None
        if target is None:
            return None
        position, rotation = target
        if q_prev is None and field is None:
            k.set()
        else:
            r = ctx.robot
            try:
                prev = None if q_prev is None else r.chain_angles(r.check_q(q_prev, "q_prev"))
                f = None if field is None else ctx.check_field(field, 3)
            except CatenaryError:
                return None
            k.set(prev, f)
        if k.solve(position, rotation, ZOOMS) != 0:
            return None
        pos_err, rot_err = k.check()
        if not (pos_err <= ctx.pos_tol and rot_err <= self.rot_tol):
            return None
        q = k.q.copy()
        return st.compiled_success(
            q=q, nodes=partial(ctx.robot.nodes, q.copy()), position_error=pos_err,
            orientation_error=rot_err, link_slack=self._slack.copy(), error_bound=3 * ctx.eps,
            backend="closed_form", extras={"q7": float(k.out[6])})

    def _full_pose_compiled(self, position, rotation, prev, field):
        """The q7 search in compiled code (no half-spaces): the chosen angles, or the failure's
        code (1: no solution at any sample, 2: none inside the limits)."""
        k = self.pose
        k.set(prev, None if field is self.default_field else field)
        code = k.solve(np.ascontiguousarray(position, dtype=float),
                       np.ascontiguousarray(rotation, dtype=float), ZOOMS)
        if code == 0 or code == POLISH_FAILED:  # not polished: ctx.finish polishes
            return k.out.copy()
        # The general path has checked the input: a target the kernel declines (not finite,
        # not a rotation to 1e-9) is reported as not found, never solved.
        return code if code > 0 else 1

    def _full_pose(self, position, rotation, prev, field, hs) -> IKResult:
        if not hs:
            got = self._full_pose_compiled(position, rotation, prev, field)
            if isinstance(got, np.ndarray):
                res = self._result(got, position, rotation, prev, "q7_search")
                res.extras["q7"] = float(got[6])
                return res
            if got == 1:
                return self.ctx.fail(st.NOT_FOUND, f"no solution at any of {Q7_SAMPLES} "
                                     "samples of q7: the pose is out of reach, or reached only "
                                     "between samples (a sampled search: not a certificate)",
                                     prev)
            return self.ctx.fail(st.JOINT_LIMITS, f"none of the exact solutions at {Q7_SAMPLES} "
                                 "samples of q7 lies inside the joint limits (a sampled "
                                 "search: not a certificate)", prev)
        dec, ref = self.dec, (prev if prev is not None else self.ref0)
        grid = self.q7_grid
        if prev is not None:  # tracking: q7 near its previous value first (continuity)
            near = np.clip(prev[6] + np.linspace(-0.1, 0.1, 21), grid[0], grid[-1])
            grid = np.concatenate([near, grid])
        cands, ok = dec.full_pose(position, rotation, grid)
        best, a = self._pick(cands.reshape(-1, 7), ok.reshape(-1), field, ref, prev, hs)
        if best is None:
            if not ok.any():
                return self.ctx.fail(st.INFEASIBLE, "no solution for any q7 sample: the pose "
                                     "is out of reach", prev)
            return self.ctx.fail(st.JOINT_LIMITS, f"none of the exact solutions at {len(grid)} "
                                 "samples of q7 lies inside the joint limits", prev)
        # One refinement of the best cell.
        n = best // 8
        step = self.q7_grid[1] - self.q7_grid[0] if prev is None else 0.01
        fine = np.clip(grid[n] + np.linspace(-step, step, 17), grid[0], grid[-1])
        c2, ok2 = dec.full_pose(position, rotation, fine)
        b2, a2 = self._pick(c2.reshape(-1, 7), ok2.reshape(-1), field, ref, prev, hs)
        angles = a2[b2] if b2 is not None else a[best]
        res = self._result(angles, position, rotation, prev, "q7_search")
        res.extras["q7"] = float(angles[6])
        return res

    def _position(self, position, prev, field, hs) -> IKResult:
        ctx, dec = self.ctx, self.dec
        o = ctx.options
        prob = ctx.problem(ProblemShape(3, tuple(ctx.lengths), target=o.target_mode,
                                        n_halfspaces=slots(len(hs))))
        ctx.set_constraints(prob, None, hs)
        sol, beta, solves = ctx.admissible(prob, field, dec.S, position,
                                           soft_weight=o.soft_weight)
        res = ctx.from_solution(sol, beta, solves, prev)
        if res is not None:
            return res
        _, E, W, T = sol.nodes
        ref = prev if prev is not None else self.ref0
        q7 = float(ref[6])
        got = self._decode(E[None], W[None], T, q7, ref)
        angles = None if got is None else got[0]
        stage = sol.stage
        if angles is None:
            # The chain's self-motion, nearest the field's chain first: the wrist moved along
            # its sphere about the tip to other shoulder distances |W - S| inside joint 4's
            # range (the elbow to the point of its circle nearest the field's), then each such
            # chain turned about S-T and its wrist node about E-T. Every link length is kept.
            d0 = float(np.linalg.norm(W - dec.S))
            lo_d, hi_d = self.sw_range
            dists = sorted(np.linspace(lo_d, hi_d, DIST_SAMPLES), key=lambda x: abs(x - d0))
            for d in [d0, *dists]:
                chain = (E, W) if d == d0 else self._reshaped(E, W, T, d)
                if chain is None:
                    continue
                found = self._turned(*chain, T, q7, ref, hs)
                if found is not None:
                    angles, how = found
                    stage = f"{stage}, wrist at |W - S| = {d:.4g}, {how}"
                    break
        if angles is None:
            return ctx.fail(st.JOINT_LIMITS, "the node chain decodes inside the joint limits at "
                            f"no turn about S-T and E-T ({TURN_SAMPLES} x {WRIST_SAMPLES} "
                            f"samples) at {DIST_SAMPLES + 1} shoulder-wrist distances and no "
                            "branch (a sampled search: not a certificate)", prev, sol, beta,
                            solves)
        sol.stage = stage
        return ctx.finish(angles, prev, None, position, None, sol, beta, solves)


def _units(v):
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


def _turn_order(n: int, include_zero: bool = False) -> list[float]:
    """``n`` turns over a full circle, nearest zero first: (0,) +d, -d, +2d, ..."""
    d = 2 * np.pi / n
    out = [0.0]
    for k in range(1, n // 2 + 1):
        out += [k * d, -k * d]
    return out[:n] if include_zero else out[1:n]
