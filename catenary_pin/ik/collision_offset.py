r"""Offset 7-DOF arms (Panda, xArm7) among obstacles: the search over the arm's redundancy.

A part of :class:`~catenary_pin.ik.collision.CollisionSolver` (a mixin, as
:class:`~catenary_pin.ik.collision_position.PositionSearch`). The obstacle-free answer is the
field's choice among exact solutions; when it collides, the same choice is made among the exact
solutions that are collision-free:

* **Full pose.** One degree of redundancy, :math:`q_7`. Every sample of a grid of :math:`q_7`
  (:data:`POSE_SAMPLES` over its range: 48, then 256) has up to 8 exact solutions in closed form
  (:meth:`~catenary_pin.decode.offset_srs.OffsetSRSDecoder.full_pose`). The solutions inside the
  limits (and half-spaces) are ranked by the field's potential :math:`f\cdot(E+W)` (with
  ``q_prev``: by the largest joint step from it) and checked in that order against the
  solver's collision model (the URDF geometry, or the capsules): the first clear one is the
  field's collision-free choice *at the grid's resolution* (a sampled search, so a miss is
  ``collision`` with the count of solutions checked, not a certificate).
* **Position target.** Four degrees of redundancy: the node chain's self-motion (the wrist on
  its sphere about the tip at another shoulder distance :math:`|W-S|`, the chain turned about
  S-T, the wrist node turned about E-T; every link length kept) and :math:`q_7`, which turns
  only the geometry beyond joint 7 (the hand and fingers) about the tip's axis. Chains of the
  field's shoulder distance come first, then the other distances nearest it; each stack is
  decoded in closed form (:meth:`~catenary_pin.decode.offset_srs.OffsetSRSDecoder.from_nodes`,
  8 branches), ranked by the potential, and checked; when what blocks a candidate turns with
  joint 7, other values of :math:`q_7` are tried (nearest the reference first).

**Clearance.** From the first clear full-pose solution the search walks along its branch
(neighbouring :math:`q_7` samples, :data:`WALK` strides of :data:`STRIDE` rad each way) while coal's
quick collision test with the margin passes, and moves the fraction ``clearance`` of the way to
the middle of that clear run (the analogue of the middle of the clear elbow arc of an S-R-S
arm). Position targets take the first clear solution. Every answer goes through the solver's
final check (FK, limits and the collision model) before it is returned.
"""

from __future__ import annotations

import math

import numpy as np

from catenary_pin.decode.angles import nearest_equivalent
from catenary_pin.decode.stacked_subproblems import rotate
from catenary_pin.geometry import point_on_circle, sphere_circle, unit
from catenary_pin.ik.result import IKResult
from catenary_pin.nodes.shape import NodeSolution

__all__ = ["OffsetSearch", "POSE_SAMPLES"]

#: q7 samples of the full-pose search over its range: a coarse grid, then a fine one.
POSE_SAMPLES = (48, 256)
#: Turns about S-T and about E-T, shoulder distances, q7 values of the position search.
TURNS, WRIST_TURNS, DISTANCES, Q7_VALUES = 36, 12, 8, 8
#: The first pass skips solutions this close in q7 (rad) to a colliding one of their branch.
SKIP = 0.13
#: Turns about S-T per decoded stack of the position search (nearest zero first).
CHUNK = 12
#: Steps each way of the walk towards clearance, and their stride in q7 (rad).
WALK, STRIDE = 3, 0.09


def _order(n: int) -> np.ndarray:
    """``n`` angles over a full turn, nearest zero first: 0, +d, -d, +2d, ..."""
    d = 2 * math.pi / n
    out = [0.0]
    for k in range(1, n // 2 + 1):
        out += [k * d, -k * d]
    return np.array(out[:n])


class OffsetSearch:
    """Mixin of :class:`~catenary_pin.ik.collision.CollisionSolver` for ``offset_srs`` arms."""

    # --- shared -------------------------------------------------------------------------------
    def _offset_setup(self):
        if getattr(self, "_offset_ready", False):
            return
        r, ctx = self.robot, self.ctx
        self._q7_range = ((ctx.lo[6], ctx.hi[6]) if np.isfinite(ctx.lo[6])
                          and np.isfinite(ctx.hi[6]) else (-math.pi, math.pi))
        moved = set()
        if self.rg is not None:
            j7 = r.structure.joints[6]
            parents = r.model.parents
            for g in range(self.rg.n_robot):
                j = int(self.rg.joints[g])
                while j > 0 and j != j7:
                    j = parents[j]
                if j == j7:
                    moved.add(g)
        self._q7_geoms = moved  # geometries turned by joint 7 (hand, fingers, link 7)
        self._q7_links = {self.rg.links[g] for g in moved} if self.rg is not None else set()
        self._offset_ready = True

    def _score(self, a: np.ndarray, field, prev) -> np.ndarray:
        if prev is not None:
            return np.max(np.abs(a - prev), axis=-1)
        E, W = self.strategy.dec.elbow_wrist(a)
        f = np.asarray(field, dtype=float)
        fe, fw = (f, f) if f.ndim == 1 else (f[1], f[2])
        return E @ fe + W @ fw

    def _inside(self, a: np.ndarray, ok: np.ndarray, hs) -> np.ndarray:
        ctx = self.ctx
        inside = ok & np.all(np.isfinite(a), axis=-1)
        inside &= np.all((a >= ctx.lo - 1e-9) & (a <= ctx.hi + 1e-9), axis=-1)
        if hs and inside.any():
            E, W = self.strategy.dec.elbow_wrist(a)
            for h in hs:
                inside &= ((E @ h.normal <= h.offset + ctx.eps)
                           & (W @ h.normal <= h.offset + ctx.eps))
        return inside

    def _probe(self, angles: np.ndarray) -> tuple[bool, float, bool]:
        """(clear, clearance, blocked by what joint 7 turns) of chain ``angles``."""
        q = self.robot.configuration(angles)
        if self.rg is not None:
            hit, geoms = self.rg.collides(q, self.margin)
            if hit:
                return False, -math.inf, any(g in self._q7_geoms for g in geoms)
        cl, cert = self.check(q)
        if self.rg is not None:
            clear = cl.clear(self.margin)
            d = min(cl.distance, cl.self_distance)
            if cl.distance <= self.margin:
                by7 = cl.link in self._q7_links
            else:
                by7 = bool(set(cl.self_pair) & self._q7_links)
        else:
            clear, d, by7 = cl.distance > self.margin, cl.distance, False
        if cert is not None:
            clear = clear and cert.distance > self.margin
            d = min(d, cert.distance)
        return clear, float(d), by7

    def _walk(self, rows: np.ndarray, start: int, continuous, stride: int) -> tuple[int, int]:
        """From the clear row ``start``, step along ``rows`` (one branch, in q7 order) by
        ``stride`` rows (:data:`STRIDE` rad) while the quick test passes, :data:`WALK` steps
        each way: the clear run's rows ``[lo, hi]`` give the row
        ``start + clearance * (middle - start)`` (and the number of tests made)."""
        if self.weight <= 0 or self.rg is None:
            return start, 0
        ends, tests = [start, start], 0
        for side, sgn in ((1, 1), (0, -1)):
            i = start
            for _ in range(WALK):
                j = i + sgn * stride
                if not 0 <= j < len(rows) or not continuous(rows[i], rows[j]):
                    break
                if not self._inside(rows[j][None], np.array([True]), ())[0]:
                    break
                tests += 1
                if self.rg.collides(self.robot.configuration(rows[j]), self.margin)[0]:
                    break
                i = j
            ends[side] = i
        mid = 0.5 * (ends[0] + ends[1])
        return int(round(start + min(1.0, self.weight) * (mid - start))), tests

    def _offset_finish(self, angles, position, rotation, prev, stage: str, extras: dict
                       ) -> IKResult | None:
        sol = NodeSolution("optimal", None, np.zeros(3), 0.0, 0.0, 0.0, "closed_form")
        sol.stage = stage
        out = self.ctx.finish(np.asarray(angles, dtype=float), prev, None, position, rotation,
                              sol, 0.0, 0)
        out.extras["offset_search"] = extras
        if not out.success:
            return None
        why = self.verdict(out)
        if why:
            return None
        return out

    # --- full pose ----------------------------------------------------------------------------
    def _offset_pose(self, p, R, prev, field, hs) -> tuple[IKResult | None, str]:
        self._offset_setup()
        ctx = self.ctx
        ref = prev if prev is not None else np.clip(ctx.zero.q0, ctx.lo, ctx.hi)
        checks, total, blocker = 0, 0, None
        if self.strategy.kernel is not None and not hs and prev is None:
            out, checks = self._pose_compiled(p, R, field)
            if out is not None:
                return out, ""
        for n in POSE_SAMPLES:  # a coarse grid first: decoding costs as much as the checks
            grid = np.linspace(*self._q7_range, n)
            out, c, k, blk = self._pose_grid(p, R, prev, ref, field, hs, grid)
            checks, total = checks + c, max(total, k)
            blocker = blocker if blocker is not None else blk
            if out is not None:
                return out, ""
        if not total:
            return None, (f"no collision-free configuration: none of the exact solutions at "
                          f"{POSE_SAMPLES[-1]} samples of q7 lies inside the limits")
        why = "" if blocker is None else "; the field's choice: " + self._why(blocker)
        step = (self._q7_range[1] - self._q7_range[0]) / (POSE_SAMPLES[-1] - 1)
        return None, (f"no collision-free configuration found: all {total} exact solutions "
                      f"inside the limits at {POSE_SAMPLES[-1]} samples of q7 (every "
                      f"{step:.3g} rad) collide ({checks} checks; a sampled search: not a "
                      f"certificate){why}")

    def _kernel_at(self, p, R, q7: float, ref, nearest: bool, field):
        """The compiled field's choice at one q7 (or, ``nearest``, the solution nearest
        ``ref``): angles inside the limits, or None."""
        from catenary_pin.decode.offset_kernel import offset_scan

        st_, ctx = self.strategy, self.ctx
        f = np.asarray(field, dtype=float)
        fe, fw = (tuple(f), tuple(f)) if f.ndim == 1 else (tuple(f[1]), tuple(f[2]))
        out, buf = np.zeros(7), np.empty(1)
        code, _ = offset_scan(st_._C, p, R, np.array([q7]), ctx.lo, ctx.hi,
                              np.asarray(ref, dtype=float), fe, fw, nearest, out, buf,
                              np.empty(1))
        return out if code == 0 else None

    def _pose_compiled(self, p, R, field) -> tuple[IKResult | None, int]:
        """The quick pass: the field's choice at each of :data:`POSE_SAMPLES` [0] values of q7
        (the compiled decoder, one best branch each), ranked by the potential and checked; the
        walk follows the found branch by the solution nearest it at neighbouring q7."""
        p = np.ascontiguousarray(p, dtype=float)
        R = np.ascontiguousarray(R, dtype=float)
        common = self._common(field)
        ref0 = self.strategy.ref0
        grid = np.linspace(*self._q7_range, POSE_SAMPLES[0])
        got = [(q7, a) for q7 in grid
               if (a := self._kernel_at(p, R, float(q7), ref0, False, common)) is not None]
        if not got:
            return None, 0
        rows = np.array([a for _, a in got])
        checks = 0
        for k in np.argsort(self._score(rows, common, None)):
            clear, _, _ = self._probe(rows[k])
            checks += 1
            if not clear:
                continue
            q7 = float(got[k][0])
            best = rows[k]
            if self.weight > 0 and self.rg is not None:
                ends = [q7, q7]
                for side, sgn in ((1, 1), (0, -1)):
                    cur, at = rows[k], q7
                    for _ in range(WALK):
                        nxt = at + sgn * STRIDE
                        if not self._q7_range[0] <= nxt <= self._q7_range[1]:
                            break
                        a = self._kernel_at(p, R, nxt, cur, True, common)
                        if a is None or float(np.max(np.abs(a - cur))) > 0.5 + 2 * STRIDE:
                            break
                        checks += 1
                        if self.rg.collides(self.robot.configuration(a), self.margin)[0]:
                            break
                        cur, at = a, nxt
                    ends[side] = at
                mid = q7 + min(1.0, self.weight) * (0.5 * (ends[0] + ends[1]) - q7)
                if abs(mid - q7) > 1e-12:
                    a = self._kernel_at(p, R, mid, rows[k], True, common)
                    best = a if a is not None else best
            extras = {"q7": float(best[6]), "checks": checks, "samples": len(grid),
                      "first_clear_q7": q7, "compiled": True}
            out = self._offset_finish(best, p, R, None, "q7_collision_search", extras)
            if out is None and best is not rows[k]:
                out = self._offset_finish(rows[k], p, R, None, "q7_collision_search", extras)
            if out is not None:
                return out, checks
        return None, checks

    def _pose_grid(self, p, R, prev, ref, field, hs, grid):
        """The search on one grid of q7: (result or None, checks, solutions inside, the
        field's colliding choice or None)."""
        ctx, dec = self.ctx, self.strategy.dec
        cands, ok = dec.full_pose(p, R, grid)  # (N, 8, 7)
        a = nearest_equivalent(cands, ref, ctx.lo, ctx.hi, ctx.revolute)
        inside = self._inside(a, ok, hs)
        n_in = int(inside.sum())
        if not n_in:
            return None, 0, 0, None
        score = np.where(inside, self._score(a, self._common(field), prev), np.inf)
        order = np.argsort(score, axis=None)[:n_in]
        step = float(grid[1] - grid[0])
        skip = max(1, int(round(SKIP / step)))
        stride = max(1, int(round(STRIDE / step)))
        checks, blocker = 0, None

        def continuous(x, y):
            return float(np.max(np.abs(x - y))) <= 0.5 + 2 * stride * step

        # Two passes: the first skips the solutions within SKIP rad of q7 of a colliding one
        # of the same branch (they mostly collide too), the second checks those.
        blocked = np.zeros(inside.shape, dtype=bool)
        deferred: list[int] = []
        for flat in self._passes(order, deferred):
            n, b = divmod(int(flat), 8)
            if blocked[n, b] and flat not in deferred:
                deferred.append(flat)
                continue
            clear, _, _ = self._probe(a[n, b])
            checks += 1
            if not clear:
                blocker = blocker if blocker is not None else a[n, b].copy()
                blocked[max(0, n - skip): n + skip + 1, b] = True
                continue
            best, more = self._walk(a[:, b], n, continuous, stride)
            extras = {"q7": float(grid[best]), "branch": b, "checks": checks + more,
                      "solutions": n_in, "samples": len(grid), "first_clear_q7": float(grid[n])}
            out = self._offset_finish(a[best, b], p, R, prev, "q7_collision_search", extras)
            if out is None and best != n:
                out = self._offset_finish(a[n, b], p, R, prev, "q7_collision_search", extras)
            if out is not None:
                return out, checks, n_in, blocker
        return None, checks, n_in, blocker

    @staticmethod
    def _passes(order, deferred):
        """The ranked solutions, then the ones the first pass deferred (appended meanwhile)."""
        yield from order
        i = 0
        while i < len(deferred):
            yield deferred[i]
            i += 1

    def _why(self, angles) -> str:
        res = IKResult(q=self.robot.configuration(angles), nodes=None, success=False,
                       status="", message="")
        return self.verdict(res)

    # --- position target ----------------------------------------------------------------------
    def _offset_position(self, p, prev, field, hs, free: IKResult) -> tuple[IKResult | None, str]:
        self._offset_setup()
        ctx, dec, st_ = self.ctx, self.strategy.dec, self.strategy
        ref = prev if prev is not None else np.clip(ctx.zero.q0, ctx.lo, ctx.hi)
        S = dec.S
        _, E, W, T = np.asarray(free.nodes, dtype=float)
        T = np.asarray(p, dtype=float)
        common = self._common(field)
        q7s = np.clip(ref[6] + _order(Q7_VALUES), *self._q7_range)
        q7s = q7s[np.unique(np.round(q7s, 9), return_index=True)[1]]
        q7s = q7s[np.argsort(np.abs(q7s - ref[6]), kind="stable")]
        d0 = float(np.linalg.norm(W - S))
        lo_d, hi_d = st_.sw_range
        dists = [d0] + sorted(np.linspace(lo_d, hi_d, DISTANCES), key=lambda x: abs(x - d0))
        turns, wturns = _order(TURNS), _order(WRIST_TURNS)
        axis = unit(T - S)
        checks = solutions = 0
        blocker = None
        for k, dist in enumerate(dists):
            chain = (E, W) if k == 0 else self._reshape(E, W, T, dist)
            if chain is None:
                continue
            Ec, Wc = chain
            for c in range(0, TURNS, CHUNK):
                tu = turns[c: c + CHUNK]
                Et = S + rotate(axis, tu, Ec - S)  # (CHUNK, 3)
                Wt = S + rotate(axis, tu, Wc - S)
                ET = (T - Et) / np.linalg.norm(T - Et, axis=-1, keepdims=True)
                # each turn about S-T, then the wrist about E-T: (CHUNK, WRIST_TURNS, 3)
                Wtw = Et[:, None] + rotate(ET[:, None], wturns[None], (Wt - Et)[:, None])
                Es = np.broadcast_to(Et[:, None], Wtw.shape)
                cands, ok = dec.from_nodes(Es, Wtw, T, float(ref[6]))  # (CHUNK, WRIST, 8, 7)
                a = nearest_equivalent(cands, ref, ctx.lo, ctx.hi, ctx.revolute)
                inside = self._inside(a, ok, hs)
                if not inside.any():
                    continue
                solutions += int(inside.sum())
                score = np.where(inside, self._score(a, common, prev), np.inf)
                for flat in np.argsort(score, axis=None)[: int(inside.sum())]:
                    i, j, b = np.unravel_index(int(flat), inside.shape)
                    base = a[i, j, b].copy()
                    for q7 in q7s:
                        base[6] = q7
                        clear, _, by7 = self._probe(base)
                        checks += 1
                        if clear or not by7:
                            break
                    if not clear:
                        blocker = blocker if blocker is not None else base.copy()
                        continue
                    extras = {"shoulder_wrist": float(dist), "turn": float(tu[i]),
                              "wrist_turn": float(wturns[j]), "q7": float(base[6]),
                              "branch": int(b), "checks": checks, "solutions": solutions}
                    out = self._offset_finish(base, T, None, prev,
                                              "self_motion_collision_search", extras)
                    if out is not None:
                        return out, ""
        why = "" if blocker is None else "; the field's choice: " + self._why(blocker)
        return None, (f"no collision-free configuration found: {checks} checks of {solutions} "
                      f"exact solutions of the self-motion ({TURNS} turns about S-T x "
                      f"{WRIST_TURNS} about E-T at {len(dists)} shoulder-wrist distances, "
                      f"{len(q7s)} values of q7; a sampled search: not a certificate){why}")

    def _reshape(self, E, W, T, d):
        """The chain with ``|W - S| = d`` and every link length kept (wrist and elbow moved to
        the nearest points of their circles)."""
        S, L = self.strategy.dec.S, self.ctx.lengths
        c = sphere_circle(S, T, d, float(L[2]), clamp=True)
        W2 = None if c is None else point_on_circle(*c, W - c[0])
        if W2 is None:
            return None
        c = sphere_circle(S, W2, float(L[0]), float(L[1]), clamp=True)
        E2 = None if c is None else point_on_circle(*c, E - c[0])
        return None if E2 is None else (E2, W2)
