"""Position targets, planar chains and the cart among obstacles: the part of
:class:`~catenary_pin.ik.collision.CollisionSolver` that searches by fields, local constraints
and held wrists (see :mod:`catenary_pin.ik.collision` for the method)."""

from __future__ import annotations

import math

import numpy as np

from catenary_pin.geometry import rot, unit
from catenary_pin.ik.collision_local_urdf import iterate_witness
from catenary_pin.ik.result import IKResult
from catenary_pin.nodes.constraints import stack_halfspaces
from catenary_pin.nodes.elbow import elbow_closed_form
from catenary_pin.obstacles.repair import separating_constraints

__all__ = ["PositionSearch", "fibonacci_sphere"]

WRIST_DIRECTIONS = 48  # position targets of S-R-S arms: wrists held around the target
ITERATIONS = 4  # convex iterations with the separating constraints, per starting point


def fibonacci_sphere(n: int) -> np.ndarray:
    """``n`` nearly uniform unit vectors (the golden-angle spiral)."""
    k = np.arange(n) + 0.5
    z = 1.0 - 2.0 * k / n
    phi = math.pi * (3.0 - math.sqrt(5.0)) * k
    s = np.sqrt(1.0 - z * z)
    return np.stack([s * np.cos(phi), s * np.sin(phi), z], axis=1)


class PositionSearch:
    """Mixin of :class:`~catenary_pin.ik.collision.CollisionSolver` (it reads the solver's
    robot, strategy, chain, verdict and elbow search)."""

    # geometry="urdf", S-R-S arms: local constraints from witness points on the real links
    # (ik/collision_local_urdf.py) before the fitted capsules' ones; ``witness_first`` runs
    # them from the field's answer before the fields (the paper's local method alone: about 6x
    # slower at the median on the benchmark's hard targets, which the fields solve)
    witness_points = True
    witness_first = False

    # --- position targets, planar chains, the cart --------------------------------------------
    def _position(self, position, R, q_prev, prev, field, hs_pair, free: IKResult, why: str
                  ) -> tuple[IKResult | None, str]:
        hs_arg, hs = hs_pair
        attempts: list[tuple[IKResult, np.ndarray | None]] = [(free, field)]
        witness = self.rg is not None and self.robot.kind == "srs" and self.witness_points
        if witness and self.witness_first:
            res = iterate_witness(self, position, R, free, field, hs_arg)
            if res is not None:
                return res, ""
        fields = self._fields(free, field)
        for f in fields:
            res = self.free_solve(position, R, q_prev, f, None, hs_arg)
            if not res.success:
                continue
            if not self.verdict(res):
                res.extras["field"] = np.asarray(f, dtype=float).tolist()
                return res, ""
            attempts.append((res, f))
        attempts.sort(key=lambda a: -a[0].min_distance)
        for start, f in (attempts[:2] if witness else ()):
            res = iterate_witness(self, position, R, start, f, hs_arg)
            if res is not None:
                return res, ""
        for start, f in attempts[:2]:  # the fallback: capsules fitted to the links
            res = self._iterate(position, R, start, f, hs_arg)
            if res is not None:
                return res, ""
        if self.robot.kind == "srs":
            res = self._wrists(np.asarray(position, dtype=float), prev, q_prev, field, hs, free)
            if res is not None:
                return res, ""
        tried = (f"{len(fields) + 1} fields, {ITERATIONS} local-constraint iterations from the "
                 f"{min(2, len(attempts))} least colliding")
        if self.robot.kind == "srs":
            tried += f", the elbow circle of {WRIST_DIRECTIONS} wrist directions"
        return None, (f"no collision-free configuration found ({tried}); in the field's "
                      f"configuration {why}")

    def _fields(self, free: IKResult, field) -> list[np.ndarray]:
        """Fields that pull the arm away from what it hits (Figure 8 of the paper): orthogonal
        to the chord base-target, away from the blocking obstacle; then the default field turned
        about the chord. In the strategy's field coordinates (the motion plane for planar)."""
        r = self.robot
        nodes = np.asarray(free.nodes, dtype=float)
        cl = self.chain.clearance(self.points(nodes))
        base, tip = nodes[0], nodes[-1]
        u = unit(tip - base)
        o = self.obstacles[cl.obstacle]
        v = np.asarray(o.center, dtype=float) - base
        away = v - (v @ u) * u  # nodes are pulled along minus the field: +away pushes them off
        if r.kind == "planar":
            plane = r.structure.plane
            c0 = self.strategy.field(field)
            to2 = np.array([plane.ex, plane.ey])
            a2 = to2 @ away
            out = [np.linalg.norm(c0) * unit(a2)] if np.linalg.norm(a2) > 1e-12 else []
            ang0 = math.atan2(c0[1], c0[0])
            for k in (1, -1, 2, -2, 3, -3, 4, 5, -5, 6, -6, 7, -7, 8):
                t = ang0 + k * math.pi / 8
                out.append(np.linalg.norm(c0) * np.array([math.cos(t), math.sin(t)]))
            return out
        if r.kind == "cart":
            d = away
            c0 = (np.asarray(field, dtype=float) if field is not None else
                  self.strategy.cart_field(unit(np.array([u[0], u[1], 0.0]))))
        else:
            c0 = self._common(field)
            d = away
        out = []
        mag = float(np.linalg.norm(c0)) or 1.0
        if np.linalg.norm(d) > 1e-12:
            out.append(mag * unit(d))
        for ang in (math.pi / 2, -math.pi / 2, math.pi, math.pi / 4, -math.pi / 4,
                    3 * math.pi / 4, -3 * math.pi / 4):
            out.append(rot(u, ang) @ c0)
        return out

    def _fixed_nodes(self, R) -> tuple[int, ...]:
        m = self.robot.structure.n_nodes
        held = {0, m - 1}
        if R is not None and self.robot.kind == "planar":
            held.add(m - 2)
        return tuple(sorted(held))

    def _iterate(self, position, R, start: IKResult, field, hs_arg) -> IKResult | None:
        """Convex solves with the separating constraints of the last configuration. The field
        pulls the nodes across the separating planes (along their normals, weighted by the
        penetration): a chain pushed against a plane by the field stays slack, one pulled away
        from it hangs stretched."""
        q = start.q
        node_radii = self.radii[self.offset:]
        act = 0.1 * self.reach
        plane = getattr(self.robot.structure, "plane", None)
        # A planar chain in z = 0 (the obstacles' convention): its separating directions are
        # looked for in that plane.
        flat = (self.robot.kind == "planar" and abs(abs(plane.normal[2]) - 1.0) < 1e-12
                and abs(plane.origin[2]) < 1e-12)
        base_field = self._field_vector(field)
        for it in range(ITERATIONS):
            nodes = self.robot.nodes(q)
            lc = separating_constraints(nodes[:, :2] if flat else nodes, node_radii,
                                        self.obstacles, act, fixed=self._fixed_nodes(R),
                                        margin=0.05, push=self.push)
            pull = sum((-rec["distance"] * np.asarray(rec["witness_normal"])
                        for rec in lc.records if rec["kind"] == "separating"), np.zeros(3))
            tries = [field]
            if np.linalg.norm(pull) > 0:
                tries.insert(0, self._field_from(-np.linalg.norm(base_field) * unit(pull)))
            res = None
            for f in tries:
                res = self.free_solve(position, R, q, f, lc, hs_arg)
                if res.success:
                    break
            if res is None or not res.success:
                return None
            if not self.verdict(res):
                res.extras["local_iterations"] = it + 1
                return res
            q = res.q
        return None

    def _field_vector(self, field) -> np.ndarray:
        """The field of a solve as a world vector (the default one when None)."""
        r = self.robot
        if r.kind == "planar":
            c = self.strategy.field(field)
            plane = r.structure.plane
            return c[0] * plane.ex + c[1] * plane.ey
        if r.kind == "cart":
            return (np.asarray(field, dtype=float) if field is not None
                    else self.strategy.cart_field(r.structure.plane.ex))
        return self._common(field)

    def _field_from(self, v: np.ndarray) -> np.ndarray:
        """A world vector as the strategy's field argument (plane coordinates when planar)."""
        if self.robot.kind == "planar":
            plane = self.robot.structure.plane
            return np.array([v @ plane.ex, v @ plane.ey])
        return v

    def _wrists(self, p, prev, q_prev, field, hs, free: IKResult) -> IKResult | None:
        """S-R-S position target: the wrist held on directions around the target (nearest to
        the field's wrist first), each with the exact elbow-circle search."""
        ctx, dec = self.ctx, self.strategy.dec
        S, r3 = dec.S, float(ctx.lengths[2])
        common = self._common(field)
        W0 = np.asarray(free.nodes, dtype=float)[2]
        dirs = fibonacci_sphere(WRIST_DIRECTIONS)
        dirs = dirs[np.argsort(-(dirs @ unit(W0 - p)))]
        lo, hi = self.strategy.sw_range
        normals, offsets = stack_halfspaces(hs)
        prev_elbow = self.robot.nodes(q_prev)[1] if q_prev is not None else None
        for u in dirs:
            W = p + r3 * u
            if not lo <= float(np.linalg.norm(W - S)) <= hi:
                continue
            if hs and np.max(normals @ W - offsets) > ctx.pos_tol:
                continue
            if (self.rg is None
                    and self.chain.segment_distance(self.offset + 2, W, p)[0] <= self.margin):
                continue
            sol = elbow_closed_form(S, W, ctx.lengths[:2], common)
            if sol.status != "optimal":
                continue
            out, found, _ = self._elbow(S, W, p, None, sol, prev, prev_elbow, hs)
            if isinstance(found, str):
                continue
            if out is not None and out.success:
                out.extras["wrist_fixed"] = True
                return out
        return None
