"""Searched joints ahead of a 6R arm: Tiago's arm, Romeo's, Baxter's.

With :math:`T = E_0(d)\\,E_1(q_1)\\,E_2 \\cdots E_7\\,M` (``E_0`` the torso, when there is one),
each value of the searched joint leaves the 6R problem
:math:`E_2 \\cdots E_7 M = E_1(q_1)^{-1} E_0(d)^{-1} T`, whose solutions are all in closed form
(:mod:`catenary_pin.decode.six_r`: Tiago's last six joints have a spherical wrist and meeting
shoulder axes), or by a 1-D search when the six axes meet in pairs
(:mod:`catenary_pin.decode.paired_6r`: Baxter). ``E_0`` may also turn (Romeo's trunk). The
full pose is a bounded 1-D search over ``q1`` (the first joint held at its reference, then at
samples of its range if no solution is found there; an 8x denser grid before giving up); the
field chooses the solution of least node potential, or ``q_prev`` the nearest (its own ``q1``
first, then outward until the step in ``q1`` alone exceeds the best answer's). Every answer of
the search is exact; the grid only decides which is preferred. Where it finds none inside the
limits, the exact solutions that leave them least, moved into them, seed a limit-bounded
Gauss-Newton repair (stage ``limit_repair``, confirmed by FK like every answer); a miss after
that is ``not_found`` (a sampled search, not a certificate). Position targets add the attitude
search of :mod:`catenary_pin.ik.six_r`, with the same repair after ``PATIENCE`` attitudes.
Where the 6R has a closed form (from either end) or its axes meet in pairs, the whole scan of a
full pose, and the attitude search of a position target, run in one compiled call
(:mod:`catenary_pin.decode.searched_pose`: the same samples, stages, keys and choice), and a
miss goes to the repair from the candidates the kernel kept, without a second search. With the
field, the samples are taken in the order of a lower bound on their node potential
(:mod:`catenary_pin.decode.potential_bound`) until it reaches the best found, here too where
each sample costs a 1-D search (Baxter).
"""

from __future__ import annotations

import numpy as np

from catenary_pin.decode.angles import nearest_equivalent
from catenary_pin.decode.paired_6r import PairedSixRSolver
from catenary_pin.decode.potential_bound import bound_rows, lower_bounds
from catenary_pin.decode.reversed_6r import ReversedSixRSolver
from catenary_pin.decode.screw import ScrewChain
from catenary_pin.decode.searched_pose import FAR, LIMITS, NO_SOLUTION, REPAIR, SearchedPose
from catenary_pin.decode.six_r import SixRSolver
from catenary_pin.decode.six_r_kernel import SixRKernel
from catenary_pin.decode.six_r_layout import MAX_NODES
from catenary_pin.errors import UnsupportedStructureError
from catenary_pin.ik import result as st
from catenary_pin.ik.atlas import Atlas
from catenary_pin.ik.context import SolveContext
from catenary_pin.ik.result import IKResult
from catenary_pin.ik.six_r import (
    ENOUGH,
    attitude_set,
    compiled_pose,
    compiled_position,
    middle,
    position_kernel,
    repair,
)
from catenary_pin.nodes.shape import NodeSolution

#: Samples of the searched joint (full pose; per attitude of a position target), and of the
#: torso's range when its reference value reaches nothing. 24 full-pose samples halve the time
#: of 48 at the same success on 100 poses of Tiago, Baxter and Romeo (the dense grid catches
#: the narrow self-motions).
Q1_SAMPLES, POSITION_Q1_SAMPLES, TORSO_SAMPLES = 24, 12, 5
#: Samples of a first joint that turns (Romeo's trunk) where the reference reaches nothing.
TURN_SAMPLES = 16
#: How much denser the searched joint's grid is made before a full pose is reported not found,
#: and the torso's (a Tiago pose reached only with the torso within 0.04 of 0.32 m).
DENSE, DENSE_TORSO = 8, 4
#: Position targets: sampled attitudes without an answer inside the limits before the repair
#: (``SearchedSixRStrategy._repair``) is tried, and the seeds it starts from. 16 rather than 48:
#: Romeo 97 -> 33 ms and Centauro 21 -> 8 ms median, 150/150 both ways (its tight limits leave
#: most attitudes without an answer; the repair settled 8 of 20 after 48 of them).
PATIENCE, REPAIR_SEEDS = 16, 3
#: Samples of the searched joint solved together when ``q_prev`` orders them, and when the
#: potential's lower bound does (Baxter: the bound leaves 3 of 24 samples, median of 30 poses).
CHUNK, BOUND_CHUNK = 6, 3


class SearchedSixRStrategy:
    field_dim = 3

    def __init__(self, ctx: SolveContext):
        self.ctx = ctx
        robot = ctx.robot
        full = ScrewChain.from_robot(robot)
        self.o = o = full.n - 6
        self.full = full
        sub = ScrewChain(full.axes[o:], full.points[o:], full.revolute[o:], full.tip,
                         full.joints[o:])
        tol = max(1e-9, robot.structure.tolerance)
        try:
            self.solver = SixRSolver(sub, tol=tol)
            self.k6 = SixRKernel(self.solver, rotation_tol=1e-9)  # compiled, the same solutions
        except UnsupportedStructureError:  # a closed form from the tip (Centauro's shoulder),
            self.k6 = None                   # or axes meeting in pairs (Baxter): a search
            try:
                self.solver = ReversedSixRSolver(sub, tol=tol)
            except UnsupportedStructureError:
                self.solver = PairedSixRSolver(sub, tol=tol)
        self.default_field = (ctx.option_field if ctx.option_field is not None
                              else np.array((0.0, 0.0, -1.0)))
        self.ref0 = np.clip(ctx.zero.q0, ctx.lo, ctx.hi)
        j = o - 1
        lo, hi = ctx.lo[j], ctx.hi[j]
        lo, hi = (lo, hi) if np.isfinite(lo) and np.isfinite(hi) else (-np.pi, np.pi)
        self.q1_grid = np.linspace(lo, hi, Q1_SAMPLES)
        self.q1_dense = np.linspace(lo, hi, DENSE * Q1_SAMPLES)
        self.q1_position = np.linspace(lo, hi, POSITION_Q1_SAMPLES)
        if o == 2:
            lo0, hi0 = ctx.lo[0], ctx.hi[0]
            lo0, hi0 = (lo0, hi0) if np.isfinite(lo0) and np.isfinite(hi0) else (-np.pi, np.pi)
            k = TURN_SAMPLES if full.revolute[0] else TORSO_SAMPLES
            self.torso_grid = np.linspace(lo0, hi0, k)
            self.torso_dense = np.linspace(lo0, hi0, DENSE_TORSO * (k - 1) + 1)
        joints = list(robot.structure.joints)
        self._node_joint = np.array([len(joints) - 1 if f is None else joints.index(f)
                                     for f in robot.structure.node_frames])
        self._node_home = robot.nodes(robot.configuration(np.zeros(len(joints))))
        self._attitudes = None
        self._bound_rows = None
        self.rot_tol = ctx.options.orientation_tolerance
        self._slack = np.zeros(len(ctx.lengths))
        self.error_bound = len(ctx.lengths) * ctx.eps
        self.kernel = self._compiled_scan()
        self._start0 = None
        self.atlas = Atlas(full, ctx.lo, ctx.hi)
        self.position_kernel = None
        if self.kernel is not None:
            rev = isinstance(self.solver, ReversedSixRSolver)
            k6 = (self.solver.kernel if rev else self.solver if self.k6 is None else self.k6)
            self.position_kernel = position_kernel(
                self, self.full, self.o, k6, rev, (np.zeros(0),) * 4, self.q1_position,
                PATIENCE)

    def _compiled_scan(self) -> SearchedPose | None:
        """The full pose's scan (every stage of :meth:`_full`) in one compiled call, where the
        general path would only rank the exact solutions: a closed-form 6R (from either end),
        the limits on, no node constraints."""
        ctx, o = self.ctx, self.ctx.options
        k6, rev = self.k6, isinstance(self.solver, ReversedSixRSolver)
        if rev:
            k6 = self.solver.kernel
        elif isinstance(self.solver, PairedSixRSolver):
            k6 = self.solver
        n_post = int(np.sum(self._node_joint >= self.o))
        if (k6 is None or not o.joint_limits or ctx.node_constraints or n_post > MAX_NODES
                or (o.refine and ctx.robot.approximate)):
            return None
        field = np.broadcast_to(self.default_field, (len(self._node_joint), 3))
        grids = (self.q1_grid, self.q1_dense, *((self.torso_grid, self.torso_dense)
                                                 if self.o == 2 else ((), ())))
        return SearchedPose(ctx.robot, self.full, self.o, k6, rev, grids, ctx.lo,
                            ctx.hi, self.ref0, field, self._node_joint, self._node_home)

    def solve_position_compiled(self, position, q_prev, field) -> IKResult | None:
        """A position target's attitude search in one kernel call
        (:func:`~catenary_pin.decode.searched_pose.solve_position_w`: the same attitudes,
        samples, stopping rules and choice as :meth:`solve`'s) and one Pinocchio FK."""
        return compiled_position(self, position, q_prev, field)

    def _near_found(self, position, rotation) -> list[np.ndarray]:
        """The kernel's candidates that leave the limits least, those that reach the target
        (by the chain's FK to 1e-9): the repair's seeds, as :meth:`_repair` takes them."""
        a = self.kernel.nearest() if rotation is not None else self.position_kernel.nearest()
        if not len(a):
            return []
        T = self.full.fk_many(a)
        err = np.max(np.abs(T[:, :3, 3] - position), axis=1)
        if rotation is not None:
            err = np.maximum(err, np.max(np.abs(T[:, :3, :3] - rotation).reshape(len(a), -1),
                                         axis=1))
        return [a[err <= 1e-9]]

    def pose_miss(self, code, position, rotation, prev) -> IKResult | None:
        """The scan's stages found nothing inside the limits: :meth:`solve`'s repair from the
        candidates that leave them least, straight away; None (the general path decides and
        reports) where it fails, or the kernel declined."""
        if code not in (LIMITS, NO_SOLUTION):
            return None
        ref = prev if prev is not None else self.ref0
        repaired = self._repair(self._near_found(position, rotation), position, ref, rotation)
        return None if repaired is None else self._finish(repaired, position, rotation, prev,
                                                          "limit_repair")

    def position_miss(self, code, position, prev) -> IKResult | None:
        """``PATIENCE`` attitudes without an answer inside the limits: :meth:`solve`'s repair
        from the candidates that leave them least, straight away; None (the general path goes
        on with the attitudes) where it fails."""
        if code != REPAIR:
            return None
        ref = prev if prev is not None else self.ref0
        repaired = self._repair(self._near_found(position, None), position, ref)
        return None if repaired is None else self._finish(repaired, position, None, prev,
                                                          "limit_repair")

    def solve_pose_compiled(self, position, rotation, q_prev, field) -> IKResult | None:
        """The full pose's scan in one kernel call
        (:func:`~catenary_pin.decode.searched_pose.solve_searched_w`: the same samples, stages,
        keys and choice as :meth:`_full`) and one Pinocchio FK; a miss is repaired
        (:meth:`pose_miss`); None where the general path decides
        (:func:`~catenary_pin.ik.six_r.compiled_pose`)."""
        return compiled_pose(self, position, rotation, q_prev, field, "q1_search")

    def held_points(self, position, rotation) -> dict[str, np.ndarray]:
        return {"target": position}

    def _candidates(self, T, ref, q1s, torsos=None):
        """Solutions (k, n) of the full pose ``T`` at the searched values."""
        o = self.o
        torsos = [ref[0]] if torsos is None and o == 2 else (torsos if o == 2 else [None])
        out = []
        for d in torsos:
            a = np.zeros((len(q1s), self.full.n))
            a[:, o - 1] = q1s
            if d is not None:
                a[:, 0] = d
            G = self.full.placements(a, o)[:, -1]
            Tsub = np.linalg.solve(G, T)  # G^-1 T, one per sample
            many = self.solver.solve_many(Tsub, unique=False) if self.k6 is None else None
            for k in range(len(q1s)):
                if many is not None:
                    sols = many[k]
                else:
                    m = self.k6.solve_into(np.ascontiguousarray(Tsub[k, :3, 3]),
                                           np.ascontiguousarray(Tsub[k, :3, :3]))
                    sols = self.k6.q[:m].copy() if m >= 0 else self.solver.solve(Tsub[k])
                if len(sols):
                    row = np.empty((len(sols), self.full.n))
                    row[:, :o] = a[k, :o]
                    row[:, o:] = sols
                    out.append(row)
        return np.concatenate(out) if out else np.empty((0, self.full.n))

    def ranked(self, cands, ref, prev, field, hs) -> np.ndarray:
        """The candidates inside the limits (and ``hs``), shifted next to ``ref``, best first:
        the least node potential of ``field``, or with ``prev`` the least largest joint step."""
        ctx = self.ctx
        a = nearest_equivalent(cands, ref, ctx.lo, ctx.hi, ctx.revolute)
        a = a[np.all((a >= ctx.lo - 1e-9) & (a <= ctx.hi + 1e-9), axis=-1)]
        if not len(a):
            return a
        if prev is not None and not hs:  # no node needed
            return a[np.argsort(np.max(np.abs(a - prev), axis=1), kind="stable")]
        nodes = self._nodes(a)  # (k, n_nodes, 3)
        keep = np.ones(len(a), dtype=bool)
        for h in hs or ():
            keep &= ~np.any(nodes @ h.normal > h.offset + ctx.eps, axis=1)
        a, nodes = a[keep], nodes[keep]
        key = (np.max(np.abs(a - prev), axis=1) if prev is not None else
               np.sum(nodes @ field, axis=1) if np.ndim(field) == 1 else
               np.einsum("kij,ij->k", nodes, field))
        return a[np.argsort(key, kind="stable")]

    def _choose(self, cands, ref, prev, field, hs):
        a = self.ranked(cands, ref, prev, field, hs)
        return a[0] if len(a) else None

    @property
    def attitudes(self) -> np.ndarray:
        """The sampled attitudes of position targets, built on first use."""
        if self._attitudes is None:
            self._attitudes = attitude_set()
        return self._attitudes

    def _nodes(self, a: np.ndarray) -> np.ndarray:
        """Node points (k, n_nodes, 3) of chain angles (k, n), as
        :meth:`catenary_pin.robots.model.Robot.nodes` gives them, by the product of
        exponentials: a node carried by chain joint ``c`` (or the tip) moves by ``E_1 ... E_c``
        from its place at angles 0."""
        M = self.full.placements(a)[:, self._node_joint]  # (k, n_nodes, 4, 4)
        return np.einsum("knij,nj->kni", M[..., :3, :3], self._node_home) + M[..., :3, 3]

    def _full(self, T, ref, prev, field, hs, q1s):
        if prev is not None and not hs:
            c, best = self._nearest_first(T, ref, prev, q1s)
        elif isinstance(self.solver, PairedSixRSolver):  # a sample costs a 1-D search
            c, best = self._by_bound(T, ref, field, hs, q1s)
        else:
            c = self._candidates(T, ref, q1s)
            best = self._choose(c, ref, prev, field, hs) if len(c) else None
        tried = [ref[0]] if self.o == 2 else []
        for grid in ((self.torso_grid, self.torso_dense) if self.o == 2 else ()):
            if best is not None:  # the torso over its range (Tiago's slide), then finer
                break
            torsos = [d for d in grid if np.min(np.abs(np.subtract(tried, d))) > 1e-12]
            tried += torsos
            c = np.concatenate([c, self._candidates(T, ref, q1s, torsos)])
            best = self._choose(c, ref, prev, field, hs) if len(c) else None
        if best is None:  # a self-motion within less than a grid step: a denser grid
            c = np.concatenate([c, self._candidates(T, ref, self.q1_dense)])
            best = self._choose(c, ref, prev, field, hs) if len(c) else None
        if best is None and self.o == 2:  # and a narrow window in both (about 40 ms)
            torsos = [d for d in self.torso_dense if abs(d - ref[0]) > 1e-12]
            c = np.concatenate([c, self._candidates(T, ref, self.q1_dense, torsos)])
            best = self._choose(c, ref, prev, field, hs) if len(c) else None
        return best, c

    def _bounds(self, T, ref, q1s, field) -> np.ndarray:
        """Lower bounds on the node potential of ``field`` at each sample ``q1s`` (the torso
        at ``ref``): :func:`~catenary_pin.decode.potential_bound.lower_bound`."""
        o, full = self.o, self.full
        if self._bound_rows is None:
            post = self._node_joint >= o
            self._bound_rows = bound_rows(full.axes, full.points, self.ctx.lo, self.ctx.hi, o,
                                          self._node_joint[post], self._node_home[post],
                                          full.tip[:3, 3], FAR)
        a = np.zeros((len(q1s), full.n))
        a[:, o - 1] = q1s
        if o == 2:
            a[:, 0] = ref[0]
        G = full.placements(a, o)[:, -1]
        F = np.broadcast_to(field, (len(self._node_joint), 3))
        pre, post = self._node_joint < o, self._node_joint >= o
        const = np.einsum("kij,ij->k", self._nodes(a)[:, pre], F[pre])  # exact at the sample
        Tw = T @ np.linalg.inv(full.tip)
        out = np.empty(len(q1s))
        lower_bounds(np.ascontiguousarray(G[:, :3, :3].reshape(-1, 9)),
                     np.ascontiguousarray(G[:, :3, 3]), Tw[:3, :3].ravel().copy(),
                     Tw[:3, 3].copy(), np.ascontiguousarray(F[post]).ravel(),
                     self._bound_rows.ravel(), int(np.sum(post)), out)
        return const + out

    def _by_bound(self, T, ref, field, hs, q1s):
        """The first stage with the field where each sample costs a search: the samples in
        the order of their potential's lower bound, a few at a time, until the bound reaches
        the best potential found (no sample left can beat it); where none is found, every
        sample, so that the repair has the same seeds."""
        lbs = self._bounds(T, ref, q1s, field)
        order = np.argsort(lbs, kind="stable")
        found, best, key, done = [], None, np.inf, np.zeros(len(q1s), dtype=bool)
        for i in range(0, len(order), BOUND_CHUNK):
            idx = [j for j in order[i:i + BOUND_CHUNK] if lbs[j] < key]
            if not idx:
                break
            done[idx] = True
            c = self._candidates(T, ref, q1s[idx])
            if len(c):
                found.append(c)
                b = self._choose(c, ref, None, field, hs)
                if b is not None:
                    k = float(np.sum(self._nodes(b[None])[0] * np.broadcast_to(
                        field, self._node_home.shape)))
                    best, key = (b, k) if k < key else (best, key)
        if best is None and not np.all(done):
            found.append(self._candidates(T, ref, q1s[~done]))
        return (np.concatenate(found) if found else np.empty((0, self.full.n))), best

    def _nearest_first(self, T, ref, prev, q1s):
        """With ``q_prev``: its searched joint's value, then the samples nearest it, a chunk at
        a time, until the next chunk's own step in that joint is no smaller than the best
        answer's largest joint step (which bounds it from below); every sample when none is
        found."""
        j = self.o - 1
        # q_prev's own value first: the self-motion through q_prev moves least from it
        here = np.clip(prev[j], self.ctx.lo[j], self.ctx.hi[j])
        order = np.concatenate([[here], q1s[np.argsort(np.abs(q1s - here), kind="stable")]])
        found, best, key = [], None, np.inf
        for i in range(0, len(order), CHUNK):
            if abs(order[i] - prev[j]) >= key:
                break
            c = self._candidates(T, ref, order[i:i + CHUNK])
            if len(c):
                found.append(c)
                b = self._choose(c, ref, prev, None, None)
                if b is not None and np.max(np.abs(b - prev)) < key:
                    best, key = b, float(np.max(np.abs(b - prev)))
        return (np.concatenate(found) if found else np.empty((0, self.full.n))), best

    def _finish(self, angles, position, rotation, prev, stage):
        sol = NodeSolution("optimal", None, np.zeros(len(self.ctx.lengths)), 0.0, 0.0, 0.0,
                           "closed_form")
        sol.stage = stage
        return self.ctx.finish(angles, prev, None, position, rotation, sol, 0.0, 0)

    def solve(self, position, rotation, prev, field, local, hs) -> IKResult:
        ctx = self.ctx
        if local is not None:
            return ctx.fail(st.SOLVER_ERROR, "local obstacle constraints are not supported on "
                            "this arm yet; use obstacles= (the capsule search)", prev)
        common = field if field is not None else self.default_field
        ref = prev if prev is not None else self.ref0
        if rotation is not None:
            T = np.eye(4)
            T[:3, :3], T[:3, 3] = rotation, position
            best, c = self._full(T, ref, prev, common, hs, self.q1_grid)
            if best is None:
                repaired = None if hs else self._repair([c], position, ref, rotation)
                if repaired is not None:
                    return self._finish(repaired, position, rotation, prev, "limit_repair")
                status = st.JOINT_LIMITS if len(c) else st.NOT_FOUND
                return ctx.fail(status, f"{len(c)} solutions at {len(self.q1_dense)} samples "
                                "of the searched joint, none inside the joint limits, nor a "
                                "limit-bounded Gauss-Newton repair of the nearest (a sampled "
                                "search: not a certificate)", prev)
            return self._finish(best, position, rotation, prev, "q1_search")
        start = ctx.robot.ee_pose(ctx.robot.configuration(ref)).rotation
        q1s = self.q1_position
        torsos = None
        if self.o == 2:  # the torso at its reference, then over its range
            torsos = [ref[0], *np.linspace(ctx.lo[0], ctx.hi[0], 3)]
        found, useful = [], 0
        for k, R in enumerate((start, *self.atlas.attitudes(position), *self.attitudes)):
            T = np.eye(4)
            T[:3, :3], T[:3, 3] = R, position
            c = self._candidates(T, ref, q1s, torsos)
            if len(c):
                found.append(c)
                if self._choose(c, ref, ref, common, hs) is not None:
                    useful += 1
            if useful >= ENOUGH or (useful and k + 1 >= PATIENCE):
                break
            if k + 1 == PATIENCE and not hs:
                repaired = self._repair(found, position, ref)
                if repaired is not None:
                    return self._finish(repaired, position, None, prev, "limit_repair")
        best = self._choose(np.concatenate(found), ref, prev, common, hs) if found else None
        if best is None:
            repaired = None if hs else self._repair(found, position, ref)
            if repaired is not None:
                return self._finish(repaired, position, None, prev, "limit_repair")
            return ctx.fail(st.NOT_FOUND, "no sampled attitude and value of the searched joint "
                            "reaches the target inside the limits, nor a limit-bounded "
                            "Gauss-Newton repair of the nearest (a sampled search: not a "
                            "certificate)", prev)
        return self._finish(best, position, None, prev, "attitude_search")

    def _repair(self, found, position, ref, rotation=None):
        """Chain angles reaching the target inside the limits, from the exact solutions the
        search found that leave the limits least (moved into them) and the reference:
        limit-bounded Gauss-Newton steps (:func:`~catenary_pin.ik.refine.refine_bounded`); the
        field's choice is not made here. ``None`` when none reaches it."""
        ctx = self.ctx
        seeds = [ref]
        tol = ctx.pos_tol if rotation is None else min(ctx.pos_tol, self.ctx.options
                                                       .orientation_tolerance)
        found = [f for f in found if len(f)]
        if found:
            a = nearest_equivalent(np.concatenate(found), ref, ctx.lo, ctx.hi, ctx.revolute)
            out = np.sum(np.maximum(ctx.lo - a, 0) + np.maximum(a - ctx.hi, 0), axis=1)
            seeds = [*np.clip(a[np.argsort(out)[:REPAIR_SEEDS]], ctx.lo, ctx.hi), ref]
        # targets behind the arm (Centauro: 3 of 1,100): the middle of the limits, and the
        # reference turned by the searched joint over its range
        seeds.append(middle(ctx.lo, ctx.hi))
        j = self.o - 1
        for v in self.q1_position[::3]:
            seeds.append(np.array(ref, dtype=float))
            seeds[-1][j] = v
        return repair(ctx, seeds, position, rotation, tol)
