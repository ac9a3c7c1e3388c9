r"""Offset 7-DOF arms (Panda, xArm7) among obstacles: the search over the arm's redundancy.

A part of :class:`~catenary_pin.ik.collision.CollisionSolver` (a mixin, as
:class:`~catenary_pin.ik.collision_position.PositionSearch`). The obstacle-free answer is the
field's choice among exact solutions; when it collides, the same choice is made among the exact
solutions that are collision-free:

* **Full pose.** One degree of redundancy, :math:`q_7`. First a quick pass: the compiled
  decoder's field choice (one branch) at each of 48 values of :math:`q_7`, ranked by the field's
  potential :math:`f\cdot(E+W)` and checked. Then grids of :data:`POSE_SAMPLES` (48, 256, 2048
  values: clear windows can be narrow), where every sample has up to 8 exact solutions in
  closed form (:meth:`~catenary_pin.decode.offset_srs.OffsetSRSDecoder.full_pose`). The
  solutions inside the limits (and half-spaces) are ranked by the potential (with ``q_prev``:
  by the largest joint step from it) and checked in that order against the solver's collision
  model (the URDF geometry, or the capsules), those within :data:`SKIP` of a colliding one of
  their branch last: the first clear one is the field's collision-free choice *at the grid's
  resolution* (a sampled search, so a miss is ``collision`` with the count of solutions
  checked, not a certificate).
  Before the grids, a pose whose hand (the geometry on the end-effector's body, which no
  :math:`q_7` moves) is within the margin of an obstacle is refused with that certificate.
* **Position target.** The self-motion of the node chain and :math:`q_7`
  (:mod:`~catenary_pin.ik.collision_offset_position`).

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
import pinocchio as pin

from catenary_pin.decode.angles import nearest_equivalent
from catenary_pin.ik.result import IKResult
from catenary_pin.nodes.shape import NodeSolution

__all__ = ["OffsetSearch", "POSE_SAMPLES", "order_from_zero"]

#: q7 samples of the full-pose search over its range: coarse to fine (narrow clear windows).
POSE_SAMPLES = (48, 256, 2048)
#: The first pass skips solutions this close in q7 (rad) to a colliding one of their branch.
SKIP = 0.13
#: Steps each way of the walk towards clearance, and their stride in q7 (rad).
WALK, STRIDE = 3, 0.09


def order_from_zero(n: int) -> np.ndarray:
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
        # their placements relative to the end-effector frame, when that frame is on joint 7
        self._fixed_rel = []
        if moved and r.model.frames[r.ee_frame_id].parentJoint == r.structure.joints[6]:
            q0 = r.configuration(np.clip(ctx.zero.q0, ctx.lo, ctx.hi))
            self.rg.place(q0)
            ee = r.ee_pose(q0)
            self._fixed_rel = [(g, ee.inverse() * self.rg.placement(g)) for g in sorted(moved)]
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
        held = self._held_hand(p, R)
        if held:
            return None, held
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

    def _held_hand(self, p, R) -> str:
        """A full pose holds the end-effector's body: the geometry turned by joint 7 (the
        hand, link 7, the fingers at their fixed values) sits at the same place whatever q7
        when the frame is on that body. If it is within the margin of an obstacle, nothing
        reaches the pose: the certificate, else ''."""
        if self.rg is None or not self._fixed_rel:
            return ""
        target = pin.SE3(np.asarray(R, dtype=float), np.asarray(p, dtype=float))
        for g, rel in self._fixed_rel:
            d, k = self.rg.distance(g, target * rel)
            if d <= self.margin:
                return (f"no collision-free configuration: the geometry {self.rg.names[g]!r} of "
                        f"link {self.rg.links[g]!r} {self.near(d)} {self.label(k)} at this pose "
                        f"(signed distance {d:.3g}), whatever q7 (it moves with the "
                        f"end-effector frame)")
        return ""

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
        waiting: set[int] = set()
        for flat in self._passes(order, deferred):
            n, b = divmod(int(flat), 8)
            if blocked[n, b] and flat not in waiting:
                deferred.append(flat)
                waiting.add(flat)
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
