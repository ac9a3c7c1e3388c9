"""The searches over an S-R-S arm's redundancy, shared by its strategy: continuity with
``q_prev``, the elbow circle and branches inside the limits (nearest first), configurations on
the joint-limit boundary, and the polish from every candidate.

For a held wrist every configuration lies on the elbow circle (angle ``psi`` about S-W, or the
roll of a straight arm) in one of the 8 decoding branches, so these searches are 1-D.
"""

from __future__ import annotations

import numpy as np

from catenary_pin.decode.angles import nearest_equivalent
from catenary_pin.geometry import pose_error, rot, unit
from catenary_pin.ik.refine import refine_bounded
from catenary_pin.ik.result import IKResult
from catenary_pin.nodes.constraints import stack_halfspaces
from catenary_pin.nodes.elbow import elbow_closed_form

#: A joint step larger than this (rad) between a tracking step's ``q_prev`` and the field's answer
#: is a jump, whatever the step of the path: the solver then looks for a continuous configuration
#: (elbow turn, branch).
JUMP = 0.25
#: Below :data:`JUMP`, a joint step is a jump when it exceeds what the path's step warrants:
#: ``JUMP_FLOOR + JUMP_GAIN * move``, the move being the distance from ``q_prev``'s end effector
#: to the target over the reach plus the rotation angle between them (rad). Along the ellipse
#: (4.6 mm steps, 1.3 m reach) the field's steps are at most 0.018 rad and the limit is 0.12; a
#: 0.21 rad turn of joint 1 for a 3 mm step near the shoulder's vertical is a jump.
JUMP_FLOOR = 0.05
JUMP_GAIN = 20.0


def _fibonacci_sphere(n: int) -> np.ndarray:
    """``n`` unit vectors spread evenly over the sphere (the golden-angle spiral)."""
    k = np.arange(n) + 0.5
    z = 1.0 - 2.0 * k / n
    phi = np.pi * (1.0 + 5.0**0.5) * k
    rho = np.sqrt(1.0 - z * z)
    return np.column_stack([rho * np.cos(phi), rho * np.sin(phi), z])


def _jump(angles, prev) -> float:
    return float(np.max(np.abs(np.asarray(angles) - prev)))


class SRSSearch:
    """Mixed into :class:`~catenary_pin.ik.srs.SRSStrategy`, which provides ``ctx``, ``dec``
    (the :class:`~catenary_pin.decode.srs.SRSDecoder`), ``reach`` and ``default_field``."""

    def jumps(self, step: float, prev, position, rotation) -> bool:
        """Whether a largest joint step ``step`` from ``prev`` is a jump for this target: above
        :data:`JUMP`, or above what the move from ``prev``'s end-effector pose warrants."""
        if step <= JUMP_FLOOR:
            return False
        if step > JUMP:
            return True
        r = self.ctx.robot
        M = r.ee_pose(r.configuration(prev))
        pos_err, rot_err = pose_error(M, np.asarray(position, dtype=float), rotation)
        return step > JUMP_FLOOR + JUMP_GAIN * (pos_err / max(self.reach[0], 1e-9) + rot_err)

    # --- continuity -------------------------------------------------------------------------
    def _keep_continuity(self, out, E, W, tip, position, rotation, prev, sol, beta, solves,
                         may_turn, hs) -> IKResult:
        """With ``q_prev``, the field's answer stands unless it jumps (:meth:`jumps`: a joint
        moves by more than the path's step warrants) while another elbow angle or branch inside
        the limits moves the joints less (the least joint motion): then continuity wins, and
        ``extras["continuity"]`` says so.

        The search is exact in the sense of the redundancy: for a held wrist every configuration
        lies on the elbow circle (angle ``psi`` about S-W) in one of the 8 branches; a position
        target also tries the previous wrist direction."""
        if prev is None or not out.success or not may_turn:
            return out
        angles = self.ctx.robot.chain_angles(out.q)
        step0 = _jump(angles, prev)
        if not self.jumps(step0, prev, position, rotation):
            return out
        best = self._continuous(E, W, tip, rotation, prev, hs)
        if rotation is None:  # the previous wrist direction, on the sphere around the tip
            W_prev = self.ctx.robot.nodes(self.ctx.robot.configuration(prev))[2]
            Wp = position + self.ctx.lengths[2] * unit(W_prev - position)
            f = self.default_field if np.ndim(self.default_field) == 1 else \
                self.default_field[1]  # the elbow's row of a node-specific field
            sol_p = elbow_closed_form(self.dec.S, Wp, self.ctx.lengths[:2], f,
                                      self.ctx.robot.nodes(self.ctx.robot.configuration(prev))[1])
            if sol_p.status == "optimal":
                alt = self._continuous(sol_p.nodes[1], Wp, tip, None, prev, hs)
                if alt is not None and (best is None or alt[2] < best[2]):
                    best = alt
        if best is None or best[2] >= step0:
            return out
        a, psi, step = best
        res = self.ctx.finish(a, prev, None, position, rotation, sol, beta, solves)
        if not res.success:
            return out
        res.elbow_rotation = psi
        res.extras["continuity"] = {"field_step": step0, "step": step, "elbow_turn": psi}
        res.message = (f"continuity: the field's elbow would move a joint by {step0:.3g} rad; "
                       f"the elbow turned by {psi:.3g} rad moves it by {step:.3g}")
        return res

    def _continuous(self, E, W, tip, rotation, prev, hs):
        """``(angles, psi, step)`` of the in-limit configuration on the elbow circle nearest to
        ``prev`` (largest joint motion smallest; 2 degree scan, then 0.1 degree around the best),
        or None when no turn decodes inside the limits."""
        dec = self.dec
        E = dec.project_elbow(E, W)
        axis = unit(W - dec.S)
        normals, offsets = stack_halfspaces(hs)

        def at(psi):
            if hs:
                Ep = dec.S + rot(axis, psi) @ (E - dec.S)
                if np.max(normals @ Ep - offsets) > self.ctx.pos_tol:
                    return None
            a = self._best_at(psi, E, W, axis, tip, rotation, prev)
            return None if a is None else (a, psi, _jump(a, prev))

        best = None
        for grid in (np.deg2rad(np.arange(-180.0, 180.0, 2.0)), None):
            if grid is None:
                if best is None:
                    return None
                grid = best[1] + np.deg2rad(np.arange(-2.0, 2.01, 0.1))
            for psi in grid:
                c = at(float(psi))
                if c is not None and (best is None or (c[2], abs(c[1])) < (best[2], abs(best[1]))):
                    best = c
        # Near a shoulder or wrist singularity the step changes fast with psi: a bounded 1-D
        # minimisation around the best grid point finishes the job.
        from scipy.optimize import minimize_scalar

        h = np.deg2rad(0.1)
        found = minimize_scalar(lambda s: (at(s) or (None, None, 1e9))[2],
                                bounds=(best[1] - h, best[1] + h), method="bounded",
                                options={"xatol": 1e-9})
        c = at(float(found.x))
        return c if c is not None and c[2] < best[2] else best

    def _on_the_boundary(self, E, W, tip, rotation, ref):
        """Several joints at their limits leave a single elbow angle, which a scan in steps
        misses: minimise the largest limit violation over the elbow circle (a 10 degree grid, 1
        degree around its three best points, then a bounded 1-D search) and take the
        configuration when it is inside to 1e-6 rad, clipped into the limits: the FK check (and
        the polish) then decide."""
        from scipy.optimize import minimize_scalar

        ctx, dec = self.ctx, self.dec
        E = dec.project_elbow(E, W)
        axis = unit(W - dec.S)
        lo, hi = ctx.lo, ctx.hi

        def worst(psi):
            Ep = dec.S + rot(axis, psi) @ (E - dec.S)
            cands = dec.candidates(Ep, W, tip=tip, rotation=rotation, prev=ref, roll=psi)
            if not cands:
                return np.inf, None
            a = nearest_equivalent(np.array(cands), ref, lo, hi, ctx.revolute)
            v = np.max(np.maximum(lo - a, a - hi), axis=1)
            i = int(np.argmin(v))
            return float(v[i]), a[i]

        # A 10 degree pass first: a target out of the limits by far (most of those the compiled
        # scan rejected) stops here; the 0.5 degree pass runs only around near-feasible angles.
        coarse = np.deg2rad(np.arange(-180.0, 180.0, 10.0))
        cs = np.array([worst(float(p))[0] for p in coarse])
        near = coarse[np.argsort(cs)[:3]]
        near = near[np.sort(cs)[:3] <= 0.1]
        if not len(near):
            return None, 0.0
        grid = np.unique(np.concatenate([c + np.deg2rad(np.arange(-10.0, 10.01, 1.0))
                                         for c in near]))
        scores = np.array([worst(float(p))[0] for p in grid])
        # Every local minimum of the grid, best first: the feasible point is sharp, and its
        # neighbours need not be the best grid points.
        left = np.concatenate([[np.inf], scores[:-1]])
        right = np.concatenate([scores[1:], [np.inf]])
        minima = np.flatnonzero((scores <= left) & (scores <= right) & np.isfinite(scores))
        order = minima[np.argsort(scores[minima])][:12]
        h = np.deg2rad(1.0)
        for j in order:
            if scores[j] > 0.02:  # ~1 degree from a feasible angle at most
                break
            found = minimize_scalar(lambda s: worst(s)[0], bounds=(grid[j] - h, grid[j] + h),
                                    method="bounded", options={"xatol": 1e-12, "maxiter": 80})
            v, a = worst(float(found.x))
            if a is not None and v <= 1e-6:  # clipped, then FK (and the polish) decide
                return np.clip(a, lo, hi), float(found.x)
        return None, 0.0

    def _polish_everywhere(self, E, W, tip, position, rotation, prev, sol, beta, solves,
                           ref, max_tries: int = 160) -> IKResult | None:
        """Polish from every branch on the elbow circle (10 degree steps, nearest to the field's
        elbow first), clipped into the limits, until one is FK-confirmed: for a near-S-R-S robot
        whose nearest branch polished into a local minimum (often at a joint limit), and for a
        position target whose answers all lie on a joint limit (the box-constrained polish of a
        redundant arm slides along it to the target). A near-S-R-S full pose that none of these
        polishes reaches goes on to :meth:`_polish_exactly`."""
        out = self._polish_from_circle(E, W, tip, position, rotation, prev, sol, beta, solves,
                                       ref, max_tries)
        if out is None and rotation is not None and self.ctx.robot.approximate:
            out = self._polish_exactly(E, W, tip, position, rotation, prev, sol, beta, solves,
                                       ref)
        return out

    def _polish_from_circle(self, E, W, tip, position, rotation, prev, sol, beta, solves,
                            ref, max_tries) -> IKResult | None:
        ctx, dec = self.ctx, self.dec
        E = dec.project_elbow(E, W)
        axis = unit(W - dec.S)
        tries = 0
        for k in range(19):
            for psi in ((0.0,) if k == 0 else (k * np.pi / 18, -k * np.pi / 18)):
                Ep = dec.S + rot(axis, psi) @ (E - dec.S)
                cands = dec.candidates(Ep, W, tip=tip, rotation=rotation, prev=ref, roll=psi)
                cands.sort(key=lambda a: np.abs(a - ref).sum())
                for a in cands:
                    a = np.clip(nearest_equivalent(a, ref, ctx.lo, ctx.hi, ctx.revolute),
                                ctx.lo, ctx.hi)
                    out = ctx.finish(a, prev, None, position, rotation, sol, beta, solves)
                    tries += 1
                    if out.success:
                        out.elbow_rotation = psi
                        out.extras["polished_from"] = {"elbow_turn": psi, "tries": tries}
                        return out
                    if tries >= max_tries:
                        return None
        return None

    def _polish_exactly(self, E, W, tip, position, rotation, prev, sol, beta, solves, ref,
                        screen: int = 6, keep: int = 8, iterations: int = 40):
        """The last resort of a near-S-R-S full pose: every branch on the elbow circle (10
        degree steps), clipped into the limits, polished by :func:`refine_bounded` (exact
        box-constrained Gauss-Newton steps): ``screen`` steps from each start, then the ``keep``
        best distinct ones on to ``iterations``, each FK-confirmed by ``ctx.finish``.

        Joint 4 at its limit is the case: the six other joints then have finitely many
        solutions, found at a few elbow angles only (often half a turn from the field's elbow,
        past :meth:`_polish_from_circle`'s budget), and the nearly free elbow turn leaves the
        Jacobian nearly singular, where :func:`~catenary_pin.ik.refine.refine` stalls 1e-7-1e-4
        from the target. Only reached when every other search failed."""
        ctx, dec, robot = self.ctx, self.dec, self.ctx.robot
        E = dec.project_elbow(E, W)
        axis = unit(W - dec.S)
        pos_tol, rot_tol = ctx.pos_tol, ctx.options.orientation_tolerance
        starts = []
        for psi in np.deg2rad(np.arange(-180.0, 180.0, 10.0)):
            Ep = dec.S + rot(axis, psi) @ (E - dec.S)
            cands = dec.candidates(Ep, W, tip=tip, rotation=rotation, prev=ref, roll=psi)
            if cands:
                a = np.clip(nearest_equivalent(np.array(cands), ref, ctx.lo, ctx.hi,
                                               ctx.revolute), ctx.lo, ctx.hi)
                starts += [(x, float(psi)) for x in a]
        if not starts:
            return None
        # One start per distinct configuration (a straight arm decodes alike at every turn).
        A = np.array([x for x, _ in starts])
        _, first = np.unique(np.round(A, 9), axis=0, return_index=True)
        starts = [starts[i] for i in np.sort(first)]

        def confirm(q, psi, tries):
            out = ctx.finish(robot.chain_angles(q), prev, None, position, rotation, sol, beta,
                             solves)
            if out.success:
                out.elbow_rotation = psi
                out.extras["polished_from"] = {"elbow_turn": psi, "tries": tries,
                                               "exact_steps": True}
            return out if out.success else None

        screened = []
        for a, psi in starts:
            q, _ = refine_bounded(robot, robot.configuration(a), position, rotation, screen)
            pe, oe = ctx.fk_errors(q, position, rotation)
            if pe <= pos_tol and oe <= rot_tol:
                out = confirm(q, psi, len(screened) + 1)
                if out is not None:
                    return out
            screened.append((pe / pos_tol + oe / rot_tol, q, psi))
        screened.sort(key=lambda s: s[0])
        done = np.empty((0, len(ctx.lo)))
        for _, q, psi in screened:
            a = robot.chain_angles(q)
            if len(done) and np.min(np.max(np.abs(done - a), axis=1)) < 1e-3:
                continue  # the same basin as a start already polished
            done = np.vstack([done, a])
            q2, _ = refine_bounded(robot, q, position, rotation, iterations)
            out = confirm(q2, psi, len(starts) + len(done))
            if out is not None:
                return out
            if len(done) >= keep:
                break
        return None

    def _best_at(self, psi, E, W, axis, tip, rotation, ref):
        """The in-limit branch nearest to ``ref`` with the elbow turned by ``psi`` about S-W."""
        ctx, dec = self.ctx, self.dec
        Ep = dec.S + rot(axis, psi) @ (E - dec.S)
        # A straight arm (E on S-W) does not move with psi: its roll does.
        cands = dec.candidates(Ep, W, tip=tip, rotation=rotation, prev=ref, roll=psi)
        if not cands:
            return None
        a = np.array(cands)
        if ctx.options.joint_limits:
            a = nearest_equivalent(a, ref, ctx.lo, ctx.hi, ctx.revolute)
            a = a[np.all((a >= ctx.lo - 1e-9) & (a <= ctx.hi + 1e-9), axis=1)]
        if not len(a):
            return None
        return a[np.argmin(np.abs(a - ref).sum(axis=1))]

    def _search(self, E, W, tip, rotation, ref, may_turn, hs=()):
        """Branches at the field's elbow first; then the elbow turned about S-W, nearest first
        (5 degree steps, then 1 degree). With obstacles the elbow must stay where the constraints
        put it (``may_turn`` False)."""
        ctx, dec = self.ctx, self.dec
        E = dec.project_elbow(E, W)  # exactly on the circle, so that every turn decodes exactly
        axis = unit(W - dec.S)
        a = self._best_at(0.0, E, W, axis, tip, rotation, ref)
        if a is not None or not may_turn:
            return a, 0.0
        lo, hi = ctx.lo, ctx.hi
        if ctx.options.joint_limits:
            # Joint 4 depends on |W - S| only: if no value of it is inside its limits, turning
            # the elbow cannot help.
            q4s = dec.elbow_angles(float(np.linalg.norm(W - dec.S)))
            q4s = [nearest_equivalent(np.array([v]), ref[3:4], lo[3:4], hi[3:4])[0] for v in q4s]
            if not any(lo[3] - 1e-9 <= v <= hi[3] + 1e-9 for v in q4s):
                return None, 0.0
        steps = (5.0,) if may_turn == "coarse" else (5.0, 1.0)
        normals, offsets = stack_halfspaces(hs)
        for step in np.deg2rad(steps):
            k = int(round(np.pi / step))
            for psi in step * np.repeat(np.arange(1, k + 1), 2) * np.tile([1.0, -1.0], k):
                if hs:  # a turned elbow must stay in the workspace
                    Ep = dec.S + rot(axis, psi) @ (E - dec.S)
                    if np.max(normals @ Ep - offsets) > ctx.pos_tol:
                        continue
                a = self._best_at(float(psi), E, W, axis, tip, rotation, ref)
                if a is not None:
                    return a, float(psi)
        return None, 0.0
