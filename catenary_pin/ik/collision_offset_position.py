r"""Offset 7-DOF arms among obstacles, position targets: the search over the self-motion.

A part of :class:`~catenary_pin.ik.collision.CollisionSolver` (a mixin beside
:class:`~catenary_pin.ik.collision_offset.OffsetSearch`). A position target leaves four degrees
of redundancy: the node chain's self-motion (the wrist on its sphere about the tip at another
shoulder distance :math:`|W-S|`, the chain turned about S-T, the wrist node turned about E-T;
every link length kept, so each chain is exact) and :math:`q_7`, which turns only the geometry
beyond joint 7 (the hand and fingers) about the tip's axis. Chains of the field's shoulder
distance come first, then the other distances nearest it. At each distance:

1. the chains are ranked by the field's potential :math:`f\cdot(E+W)` (with ``q_prev``: by how
   far they turn) and decoded in that order by the compiled decoder
   (:func:`~catenary_pin.decode.offset_kernel.offset_chains`: the first chain with a branch
   inside the limits, its branch nearest the reference), each candidate checked against the
   solver's collision model, the next call starting after it; a chain next to one that
   collided (the neighbouring turn about S-T) waits until the others were checked;
2. when that finds nothing, every chain is decoded in closed form with all 8 branches
   (:meth:`~catenary_pin.decode.offset_srs.OffsetSRSDecoder.from_nodes`, in stacks of
   :data:`CHUNK` turns), ranked and checked.

When what blocks a candidate turns with joint 7, other values of :math:`q_7` are tried (nearest
the reference first). A sampled search: a miss is not a certificate.
"""

from __future__ import annotations

import numpy as np

from catenary_pin.decode.angles import nearest_equivalent
from catenary_pin.decode.offset_kernel import offset_chains
from catenary_pin.decode.stacked_subproblems import rotate
from catenary_pin.geometry import point_on_circle, sphere_circle, unit
from catenary_pin.ik.collision_offset import order_from_zero
from catenary_pin.ik.result import IKResult

__all__ = ["OffsetPositionSearch"]

#: Turns about S-T and about E-T, shoulder distances, q7 values of the position search.
TURNS, WRIST_TURNS, DISTANCES, Q7_VALUES = 36, 12, 8, 8
#: Turns about S-T per decoded stack of the all-branch pass (nearest zero first).
CHUNK = 12


class OffsetPositionSearch:
    """Mixin of :class:`~catenary_pin.ik.collision.CollisionSolver`: position targets of
    ``offset_srs`` arms (it reads the solver's strategy, checks and
    :class:`~catenary_pin.ik.collision_offset.OffsetSearch`'s helpers)."""

    def _offset_position(self, p, prev, field, hs, free: IKResult) -> tuple[IKResult | None, str]:
        self._offset_setup()
        ctx, dec, st_ = self.ctx, self.strategy.dec, self.strategy
        ref = prev if prev is not None else np.clip(ctx.zero.q0, ctx.lo, ctx.hi)
        S = dec.S
        _, E, W, T = np.asarray(free.nodes, dtype=float)
        T = np.ascontiguousarray(p, dtype=float)
        common = self._common(field)
        q7s = np.clip(ref[6] + order_from_zero(Q7_VALUES), *self._q7_range)
        q7s = q7s[np.unique(np.round(q7s, 9), return_index=True)[1]]
        q7s = q7s[np.argsort(np.abs(q7s - ref[6]), kind="stable")]
        d0 = float(np.linalg.norm(W - S))
        lo_d, hi_d = st_.sw_range
        dists = [d0] + sorted(np.linspace(lo_d, hi_d, DISTANCES), key=lambda x: abs(x - d0))
        turns, wturns = order_from_zero(TURNS), order_from_zero(WRIST_TURNS)
        axis = unit(T - S)
        stacks: list = []

        def chains():
            """The stacks of chains per shoulder distance, built when first needed."""
            yield from list(stacks)
            for k in range(len(stacks) + len(skipped), len(dists)):
                dist = dists[k]
                chain = (E, W) if k == 0 else self._reshape(E, W, T, dist)
                if chain is None:
                    skipped.append(k)
                    continue
                Ec, Wc = chain
                Et = S + rotate(axis, turns, Ec - S)  # (TURNS, 3)
                Wt = S + rotate(axis, turns, Wc - S)
                ET = (T - Et) / np.linalg.norm(T - Et, axis=-1, keepdims=True)
                # each turn about S-T, then the wrist about E-T: (TURNS, WRIST_TURNS, 3)
                Wtw = Et[:, None] + rotate(ET[:, None], wturns[None], (Wt - Et)[:, None])
                stacks.append((float(dist), Et, Wtw))
                yield stacks[-1]

        skipped: list = []
        self._pos_checks, blocker = 0, None
        # pass 1: the compiled decoder, one branch per chain, the chains ranked; a chain whose
        # neighbour on the turn about S-T (same wrist turn) collided is deferred to the end
        step = np.rint(turns / (2 * np.pi / TURNS)).astype(int) % TURNS  # angular positions
        deferred = []
        for dist, Et, Wtw in chains():
            Es = np.ascontiguousarray(np.broadcast_to(Et[:, None], Wtw.shape).reshape(-1, 3))
            Ws = np.ascontiguousarray(Wtw.reshape(-1, 3))
            keep = np.ones(len(Es), dtype=bool)
            for h in hs:
                keep &= ((Es @ h.normal <= h.offset + ctx.eps)
                         & (Ws @ h.normal <= h.offset + ctx.eps))
            if prev is None:
                f = np.asarray(common, dtype=float)
                fe, fw = (f, f) if f.ndim == 1 else (f[1], f[2])
                score = Es @ fe + Ws @ fw
            else:  # tracking: the chains nearest the field's first
                score = (np.abs(turns)[:, None] + np.abs(wturns)[None]).reshape(-1)
            idx = np.flatnonzero(keep)
            idx = idx[np.argsort(score[idx], kind="stable")]
            Es, Ws = np.ascontiguousarray(Es[idx]), np.ascontiguousarray(Ws[idx])
            start, out7 = 0, np.zeros(7)
            hit = np.zeros((TURNS, WRIST_TURNS), dtype=bool)  # by angular position
            while start < len(Es):
                b, code = offset_chains(self.strategy._C, Es[start:], Ws[start:], T,
                                        float(ref[6]), ctx.lo, ctx.hi, ref, out7)
                if code != 0:
                    break
                base = out7.copy()
                start += int(b) + 1
                i, j = divmod(int(idx[start - 1]), WRIST_TURNS)
                at = step[i]
                if hit[(at - 1) % TURNS, j] or hit[(at + 1) % TURNS, j]:
                    deferred.append((dist, i, j, base))
                    continue
                got = self._chain_result(base, q7s, T, prev, dist, turns[i], wturns[j])
                if got is not None:
                    return got, ""
                hit[at, j] = True
                blocker = blocker if blocker is not None else base.copy()
        for dist, i, j, base in deferred:
            got = self._chain_result(base, q7s, T, prev, dist, turns[i], wturns[j])
            if got is not None:
                return got, ""
        # pass 2: every branch of every chain, in stacks of CHUNK turns
        solutions = 0
        for dist, Et, Wtw in chains():
            for c in range(0, TURNS, CHUNK):
                Wc = Wtw[c: c + CHUNK]
                Es = np.broadcast_to(Et[c: c + CHUNK, None], Wc.shape)
                cands, ok = dec.from_nodes(Es, Wc, T, float(ref[6]))  # (CHUNK, WRIST, 8, 7)
                a = nearest_equivalent(cands, ref, ctx.lo, ctx.hi, ctx.revolute)
                inside = self._inside(a, ok, hs)
                if not inside.any():
                    continue
                solutions += int(inside.sum())
                score = np.where(inside, self._score(a, common, prev), np.inf)
                for flat in np.argsort(score, axis=None)[: int(inside.sum())]:
                    i, j, b = np.unravel_index(int(flat), inside.shape)
                    base = a[i, j, b].copy()
                    if not self._try_q7(base, q7s):
                        blocker = blocker if blocker is not None else base.copy()
                        continue
                    extras = {"shoulder_wrist": dist, "turn": float(turns[c + i]),
                              "wrist_turn": float(wturns[j]), "q7": float(base[6]),
                              "branch": int(b), "checks": self._pos_checks,
                              "solutions": solutions}
                    res = self._offset_finish(base, T, None, prev,
                                              "self_motion_collision_search", extras)
                    if res is not None:
                        return res, ""
        checks = self._pos_checks
        why = "" if blocker is None else "; the field's choice: " + self._why(blocker)
        return None, (f"no collision-free configuration found: {checks} checks of {solutions} "
                      f"exact solutions of the self-motion ({TURNS} turns about S-T x "
                      f"{WRIST_TURNS} about E-T at {len(dists)} shoulder-wrist distances, "
                      f"{len(q7s)} values of q7; a sampled search: not a certificate){why}")

    def _chain_result(self, base, q7s, T, prev, dist, turn, wturn) -> IKResult | None:
        """The compiled pass's candidate ``base``, checked (and turned by q7), finished."""
        if not self._try_q7(base, q7s):
            return None
        extras = {"shoulder_wrist": dist, "turn": float(turn), "wrist_turn": float(wturn),
                  "q7": float(base[6]), "checks": self._pos_checks, "compiled": True}
        return self._offset_finish(base, T, None, prev, "self_motion_collision_search", extras)

    def _try_q7(self, base: np.ndarray, q7s) -> bool:
        """Check ``base`` (joints 1-6 of a chain); while what blocks it turns with joint 7, with
        the other values ``q7s``. ``base[6]`` is left at the clear value."""
        for q7 in q7s:
            base[6] = q7
            clear, _, by7 = self._probe(base)
            self._pos_checks += 1
            if clear or not by7:
                return clear
        return False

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
