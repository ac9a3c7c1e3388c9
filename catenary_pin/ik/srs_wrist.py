"""The held wrist of a position target on an S-R-S arm.

A position target leaves the wrist's place on its sphere around the tip redundant. When the
chain's field optimum leaves a link slack (Proposition 4's forces included), or its wrist has no
branch inside the joint limits, the wrist is held: on the point nearest the field's wrist whose
shoulder distance joint 4 allows, the field's wrist itself, towards and away from the shoulder,
turns of those, then (the general path) the whole sphere. A held wrist leaves the two-link
stretch S-E-W, which the field's elbow on its circle stretches by construction, and a full-pose
problem for the decoding. Holding the wrist is the held-node stage of the admissibility loop
(:func:`catenary_pin.ik.context.hold_nodes`) with the wrist chosen as the held node.
"""

from __future__ import annotations

import numpy as np

from catenary_pin.decode.kernel import FOUND, wrist_candidates
from catenary_pin.geometry import perpendicular, point_on_circle, sphere_circle, unit
from catenary_pin.ik.context import slots
from catenary_pin.ik.result import IKResult
from catenary_pin.ik.srs_search import SRSSearch, _fibonacci_sphere
from catenary_pin.nodes.constraints import halfspace_violation
from catenary_pin.nodes.elbow import elbow_closed_form
from catenary_pin.nodes.shape import NodeSolution, ProblemShape

# The turns of the held wrist's directions: +-30, ..., +-150 degrees (cosines, sines).
_TURN_ANGLES = np.deg2rad(np.repeat([30.0, 60.0, 90.0, 120.0, 150.0], 2) * np.tile([1.0, -1.0], 5))
WRIST_TURNS = np.column_stack([np.cos(_TURN_ANGLES), np.sin(_TURN_ANGLES)])


class SRSHeldWrist(SRSSearch):
    """Mixed into :class:`~catenary_pin.ik.srs.SRSStrategy`, which provides, besides
    :class:`~catenary_pin.ik.srs_search.SRSSearch`'s needs, ``kernel``, ``sw_range``,
    ``sw_extremes``, ``wrist_args`` (the constants of
    :func:`~catenary_pin.decode.kernel.wrist_candidates` after the tip, the field's wrist and
    its flag), :meth:`decode` and :meth:`_finish_compiled`."""

    def _fixed_wrist(self, position, prev, sol, common, solves, hs,
                     lattice: bool = True) -> IKResult | None:
        """Position only: the wrist's place on its sphere around the tip is redundant. When the
        field's choice is slack or out of limits, hold the wrist on a few directions and solve
        the one-free-node (elbow circle) problem, as for a full pose; then, with ``lattice``,
        on the whole sphere."""
        ctx, S = self.ctx, self.dec.S
        prob3 = None
        if hs or ctx.node_constraints:
            prob3 = ctx.problem(ProblemShape(3, tuple(ctx.lengths[:2]),
                                             n_halfspaces=slots(len(hs))))
            ctx.set_constraints(prob3, None, hs)
        r3 = ctx.lengths[2]
        W0 = sol.nodes[2] if sol.nodes is not None else position + r3 * unit(S - position)
        wrists = self._wrist_candidates(position, W0, sol.nodes is not None)
        # The compiled search skips, in one call, the wrists whose elbow circle has no branch
        # inside the limits (what the loop below would find one decode at a time).
        k = self.kernel if not hs and not ctx.node_constraints else None
        if k is not None:
            G = k.with_field(common if np.ndim(common) == 1 else common[1])
            L = k.L if prev is None else k.with_reference(prev)
        i = 0
        while i < len(wrists):
            if k is not None:
                j, code, psi = k.first_wrist(wrists[i:], position, G, L, n_steps=1)
                if j < 0:
                    break
                i += j
                if code == FOUND:  # what the loop's closed form and decoding would give
                    out = self._wrist_found(position, prev, G, solves, psi)
                    if out is not None:
                        return out
            W = wrists[i]
            i += 1
            if hs and halfspace_violation(W[None], hs) > ctx.pos_tol:
                continue  # a held wrist outside the workspace
            if hs or ctx.node_constraints:
                sol3, beta3, solves3 = ctx.admissible(prob3, common, S, W)
            else:  # the same optimum in closed form: no convex solve needed
                sol3, beta3, solves3 = elbow_closed_form(S, W, ctx.lengths[:2], common), 0, 0
            solves += solves3
            if sol3.status != "optimal" or np.max(sol3.link_slack) > ctx.eps:
                continue
            out = self.decode(sol3.nodes[1], W, position, position, None, prev, sol3, beta3,
                              solves, "coarse", hs, report=False)
            if out is not None and out.success:
                out.extras["wrist_fixed"] = True
                return out
        if hs or not lattice:
            return None
        # Then the whole sphere of wrist places around the tip (a Fibonacci lattice, nearest to
        # the field's choice first), each with the full elbow-circle search: a joint at its limit
        # (the shoulder's elevation, say) can leave only a small patch of wrist places.
        lattice = _fibonacci_sphere(256 if self.kernel is not None else 64)
        wrists = [position + r3 * d for d in lattice[np.argsort(-(lattice @ unit(W0 - position)))]]
        # Last, the wrist at an extreme shoulder-wrist distance (joint 4 at a limit, the inner or
        # outer edge of the workspace).
        wrists += [self._wrist_in_elbow_range(position, W0, (d, d)) for d in self.sw_extremes]
        for W in wrists:
            if W is None:
                continue
            sol3 = elbow_closed_form(S, W, ctx.lengths[:2], common)
            if sol3.status != "optimal":
                continue
            out = self.decode(sol3.nodes[1], W, position, position, None, prev, sol3, 0.0,
                              solves, True, hs, report=False)
            if out is not None and out.success:
                out.extras["wrist_fixed"] = True
                return out
        return None

    def _wrist_found(self, position, prev, G, solves, psi) -> IKResult | None:
        """The result of the wrist that the kernel's held-wrist search found (its angles, elbow,
        wrist, slacks, node points and configuration in the kernel's ``out``), once Pinocchio FK
        confirms it; None otherwise."""
        k = self.kernel
        o = k.out[7:27].copy()
        E, W, slack, nodes3 = o[0:3], o[3:6], o[6:8], o[8:17].reshape(3, 3)
        out = self._finish_compiled(position, None, slack, nodes3, "closed_form", 0.0, solves,
                                    psi, k.q.copy())
        if out is None:
            return None
        if prev is not None:  # the solution the continuity rule would start from
            sol3 = NodeSolution("optimal", nodes3, slack, 0.0, float(G[15] @ E), 0.0,
                                "closed_form")
            out = self._keep_continuity(out, E, W, position, position, None, prev, sol3, 0.0,
                                        solves, "coarse", ())
        out.extras["wrist_fixed"] = True
        return out

    def _wrist_candidates(self, tip, W0, field_wrist: bool) -> np.ndarray:
        """The held wrists a position target tries, in order
        (:func:`~catenary_pin.decode.kernel.wrist_candidates`): the wrist nearest the field's
        ``W0`` with an elbow angle inside joint 4's limits (|W - S| depends on joint 4 only),
        ``W0`` itself, towards and away from the shoulder, then that turned by +-30 ... 150
        degrees."""
        return wrist_candidates(np.asarray(tip, dtype=float), np.asarray(W0, dtype=float),
                                bool(field_wrist), *self.wrist_args)

    def _wrist_in_elbow_range(self, tip, W0, sw_range=None):
        """The point W with |W - tip| = r3 and |W - S| inside the range joint 4's limits allow
        (or ``sw_range``), nearest to ``W0`` (None when the two spheres do not meet)."""
        S = self.dec.S
        dmin, dmax = self.sw_range if sw_range is None else sw_range
        dist = float(np.clip(np.linalg.norm(W0 - S), dmin, dmax))
        circle = sphere_circle(S, tip, dist, float(self.ctx.lengths[2]))
        if circle is None:
            return None
        on = point_on_circle(*circle, W0 - S)
        return on if on is not None else circle[0] + circle[2] * perpendicular(circle[1])


def held_wrist_stage(out: IKResult, W=None) -> IKResult:
    """Report a held wrist ``W`` as the admissibility loop's held-node stage (node 2 of S, E, W,
    tip; by default where Pinocchio FK puts it)."""
    W = np.array(out.nodes[2]) if W is None else W
    out.extras["admissibility"] = {"stage": "held_nodes", "held": {2: W}}
    return out
