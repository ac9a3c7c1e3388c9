r"""Searched arms (Tiago, Baxter, Centauro, PR2, Romeo) among obstacles: the field's choice among
the exact solutions that are collision-free.

A part of :class:`~catenary_pin.ik.collision.CollisionSolver` (a mixin, as
:class:`~catenary_pin.ik.collision_offset.OffsetSearch`). The obstacle-free answer of a searched
arm is the field's choice among the exact solutions at samples of its searched joints
(:mod:`catenary_pin.ik.searched_six_r`); when it collides, the same solutions are ranked the same
way (the field's node potential, or with ``q_prev`` the largest joint step from it) and checked
in that order against the solver's collision model (coal's quick test with the margin on the
URDF geometry, or the capsules): the first clear one, confirmed by the solver's final check (FK,
limits, the collision model), is the answer. Full poses take the searched joint's grid (and the
torso's range), then the 8x denser grid, then the torso's 4x denser one; position targets take
the sampled attitudes of the obstacle-free search (the reference's own, the atlas' nearest, the
lattice), :data:`ATTITUDES` of them. It is a sampled
search: a miss falls back to the general search over fields and local constraints
(:class:`~catenary_pin.ik.collision_position.PositionSearch`), then is ``collision``, not a
certificate.
"""

from __future__ import annotations

import numpy as np

from catenary_pin.ik.result import IKResult
from catenary_pin.nodes.shape import NodeSolution

__all__ = ["ATTITUDES", "MAX_CHECKS", "SearchedSearch"]

#: Attitudes of a position target whose solutions are searched (the reference's first).
ATTITUDES = 48
#: Candidates checked at most, over all stages.
MAX_CHECKS = 3000


class SearchedSearch:
    """Mixin of :class:`~catenary_pin.ik.collision.CollisionSolver` for ``searched_six_r``."""

    def _searched_stages(self, p, R, ref):
        """Exact solutions (k, n), stage by stage, and the number of samples each took."""
        st = self.strategy
        torsos = None
        if st.o == 2:
            torsos = [ref[0], *st.torso_grid[np.abs(st.torso_grid - ref[0]) > 1e-12]]
        if R is not None:
            T = np.eye(4)
            T[:3, :3], T[:3, 3] = R, p
            yield st._candidates(T, ref, st.q1_grid, torsos), len(st.q1_grid) * len(torsos or [0])
            yield st._candidates(T, ref, st.q1_dense), len(st.q1_dense)
            if st.o == 2:
                finer = [d for d in st.torso_dense if np.min(np.abs(np.subtract(torsos, d)))
                         > 1e-12]
                yield st._candidates(T, ref, st.q1_grid, finer), len(st.q1_grid) * len(finer)
            return
        r = self.robot
        start = r.ee_pose(r.configuration(ref)).rotation
        for R_k in (start, *st.atlas.attitudes(p), *st.attitudes)[:ATTITUDES]:
            T = np.eye(4)
            T[:3, :3], T[:3, 3] = R_k, p
            yield (st._candidates(T, ref, st.q1_position, torsos),
                   len(st.q1_position) * len(torsos or [0]))

    def _searched_clear(self, q) -> bool:
        """The quick test of one configuration in the solver's collision model."""
        if self.rg is not None:
            return not self.rg.collides(q, self.margin)[0] and self.clear(q)
        cl, cert = self.check(q)
        return cl.distance > self.margin and (cert is None or cert.distance > self.margin)

    def _searched(self, p, R, prev, field, hs) -> tuple[IKResult | None, str]:
        st = self.strategy
        ref = prev if prev is not None else st.ref0
        common = field if field is not None else st.default_field
        checks = total = samples = 0
        for cands, n in self._searched_stages(p, R, ref):
            samples += n
            ranked = st.ranked(cands, ref, prev, common, hs) if len(cands) else cands
            total += len(ranked)
            for a in ranked:
                if checks >= MAX_CHECKS:
                    break
                checks += 1
                if not self._searched_clear(self.robot.configuration(a)):
                    continue
                out = self._searched_finish(a, p, R, prev, {"checks": checks,
                                                            "samples": samples})
                if out is not None:
                    return out, ""
        what = "samples of the searched joints" if R is not None else "attitude and joint samples"
        return None, (f"no collision-free configuration found: all {total} exact solutions "
                      f"inside the limits at {samples} {what} collide ({checks} checked; a "
                      "sampled search: not a certificate)")

    def _searched_finish(self, angles, position, rotation, prev, extras) -> IKResult | None:
        sol = NodeSolution("optimal", None, np.zeros(len(self.ctx.lengths)), 0.0, 0.0, 0.0,
                           "closed_form")
        sol.stage = "searched_collision"
        out = self.ctx.finish(np.asarray(angles, dtype=float), prev, None, position, rotation,
                              sol, 0.0, 0)
        out.extras["searched_search"] = extras
        if not out.success or self.verdict(out):
            return None
        return out
