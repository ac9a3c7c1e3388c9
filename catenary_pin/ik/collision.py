r"""Collision-free IK: the obstacle layer over the strategies (``IKSolver(robot, obstacles=...)``).

The robot's collision model is the chain of capsules of radius :math:`r_i` around the segments
between consecutive nodes; for an S-R-S arm these are the base column (from the robot's base to
the shoulder S), the upper arm S-E, the forearm E-W and the hand W-tip. A solve succeeds only when
every capsule is clear of every obstacle (coal's signed distance above a margin of
:math:`10^{-5}` times the reach, above coal's GJK tolerance), the configuration is inside the
limits and Pinocchio FK confirms it; ``res.min_distance`` is the clearance. The free solve runs
first: when its answer is clear it is the answer (the field's optimum). Otherwise:

* **Full-pose S-R-S target.** S, W and the tip are held, so the only freedom is the elbow circle
  and the 8 branches. :func:`~catenary_pin.obstacles.search.search_circle` scans the arm angle
  :math:`\psi` (0 = the field's optimum) outwards, jumping over arcs that coal's distance and its
  Lipschitz bound :math:`|\Delta d| \le \rho|\Delta\psi|` certify as colliding or clear, sampling
  the joint limits on the clear arcs every degree, and refines the first admissible point by
  bisection: the field-optimal point of the best arc. When tracking (``q_prev``), the arc that
  holds the previous elbow is preferred, so that a path does not jump across an obstacle. When
  nothing is admissible the status is ``collision`` and the message is the certificate: every
  elbow angle collides (with how much of the circle was certified and how much sampled at the
  resolution), naming the segment and obstacle that block most of it. A held segment that
  collides (the hand at this pose, the base column) is a certificate by itself.
* **Position targets, planar chains and the cart.** First the field (Figure 8 of the paper: a
  field orthogonal to the chord that pulls the nodes away from the blocking obstacle, and the
  default field turned about the chord), then a few convex iterations with the local constraints
  of Section 3.2 built from the colliding configuration
  (:func:`~catenary_pin.obstacles.repair.separating_constraints`: a penetrating link must cross
  to the far side of a supporting plane of its obstacle, clear links keep (45)-(48)). For an
  S-R-S arm the wrist is then held on directions around the target, nearest to the field's wrist
  first, and each wrist gets the exact elbow-circle search. ``collision`` then says which link
  was found blocking (not a certificate: the search is not exhaustive there).

``certify="urdf"`` adds the URDF's own collision geometry
(:class:`~catenary_pin.obstacles.certify.UrdfCertifier`) to the acceptance test (and to the elbow
search's samples).
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
import pinocchio as pin

from catenary_pin.errors import InvalidArgumentError
from catenary_pin.geometry import cross, rot, unit
from catenary_pin.ik import result as st
from catenary_pin.ik.context import SolveContext
from catenary_pin.ik.options import IKOptions
from catenary_pin.ik.result import IKResult
from catenary_pin.nodes.constraints import as_halfspaces as _as_hs
from catenary_pin.nodes.constraints import stack_halfspaces
from catenary_pin.nodes.elbow import elbow_closed_form
from catenary_pin.nodes.shape import NodeSolution
from catenary_pin.obstacles.capsules import CapsuleChain, Clearance
from catenary_pin.obstacles.certify import UrdfCertifier, UrdfClearance
from catenary_pin.obstacles.repair import separating_constraints
from catenary_pin.obstacles.search import CircleSearch, search_circle
from catenary_pin.robots.model import Robot

__all__ = ["CollisionSolver", "collision_base", "segment_names"]

SRS_SEGMENTS = ("base column (base-shoulder)", "upper arm (shoulder-elbow)",
                "forearm (elbow-wrist)", "hand (wrist-tip)")
RESOLUTION = math.radians(1.0)  # sampling step of the joint limits on the elbow circle
WRIST_DIRECTIONS = 48  # position targets of S-R-S arms: wrists held around the target
ITERATIONS = 4  # convex iterations with the separating constraints, per starting point

FreeSolve = Callable[..., IKResult]


def collision_base(robot: Robot) -> np.ndarray | None:
    """For an S-R-S arm, the robot's base point, where the base column up to the shoulder
    starts: the origin of the frame the first chain joint hangs from, at the neutral
    configuration (None when it is the shoulder itself, or for other kinds)."""
    if robot.kind != "srs":
        return None
    model = robot.model
    data = model.createData()
    pin.framesForwardKinematics(model, data, pin.neutral(model))
    j1 = robot.structure.joints[0]
    fid = model.getFrameId(model.names[j1])
    base = data.oMf[model.frames[fid].parentFrame].translation.copy()
    S = robot.nodes(robot.neutral())[0]
    if np.linalg.norm(base - S) <= 1e-9 * max(1.0, robot.reach):
        return None
    return base


def segment_names(robot: Robot, with_base: bool) -> list[str]:
    """Names of the capsule segments, in order (what messages and ``link_radius`` refer to)."""
    if robot.kind == "srs":
        return list(SRS_SEGMENTS if with_base else SRS_SEGMENTS[1:])
    n = robot.structure.n_nodes
    return [f"link {i} (node {i}-node {i + 1})" for i in range(n - 1)]


def _fibonacci_sphere(n: int) -> np.ndarray:
    """``n`` nearly uniform unit vectors (the golden-angle spiral)."""
    k = np.arange(n) + 0.5
    z = 1.0 - 2.0 * k / n
    phi = math.pi * (3.0 - math.sqrt(5.0)) * k
    s = np.sqrt(1.0 - z * z)
    return np.stack([s * np.cos(phi), s * np.sin(phi), z], axis=1)


class CollisionSolver:
    """The obstacle layer of one :class:`~catenary_pin.IKSolver` (see the module docstring).

    ``free_solve(position, rotation, q_prev, field, local, halfspaces)`` is the solver's
    obstacle-free solve; this layer calls it, checks, and searches when the answer collides."""

    def __init__(self, robot: Robot, ctx: SolveContext, strategy, free_solve: FreeSolve,
                 options: IKOptions):
        self.robot, self.ctx, self.strategy, self.free_solve = robot, ctx, strategy, free_solve
        self.obstacles = list(options.obstacles)
        self.base = collision_base(robot)
        self.offset = 0 if self.base is None else 1  # segment index of the first node link
        self.names = segment_names(robot, self.base is not None)
        n = len(self.names)
        radius = options.link_radius
        if isinstance(radius, tuple) and len(radius) != n:
            raise InvalidArgumentError("link_radius", f"expected one radius per segment ({n}: "
                                       f"{', '.join(self.names)}), got {len(radius)}")
        self.chain = CapsuleChain(radius, self.obstacles, n)
        self.radii = self.chain.radii
        self.reach = float(robot.structure.reach)
        # above coal's GJK tolerance (1e-6), so that another frame's coal agrees it is clear
        self.margin = 1e-5 * max(1.0, self.reach)
        self.push = 2e-3 * self.reach  # extra clearance a separating plane asks for
        self.certifier = (UrdfCertifier(robot.model, robot.urdf, self.obstacles)
                          if options.certify == "urdf" else None)
        self.blocked = ""  # a base column that collides blocks every configuration
        if self.base is not None:
            S = robot.nodes(robot.neutral())[0]
            d, k = self.chain.segment_distance(0, self.base, S)
            if d <= self.margin:
                self.blocked = (f"the {self.names[0]} collides with {self.label(k)} (signed "
                                f"distance {d:.3g}): no configuration is collision-free")

    # --- checks -------------------------------------------------------------------------------
    def label(self, k: int) -> str:
        o = self.obstacles[k]
        return f"obstacle {k} ({type(o).__name__.lower()})"

    def points(self, nodes: np.ndarray) -> np.ndarray:
        """The capsule chain's points: the base (S-R-S) and the nodes, world frame."""
        nodes = np.asarray(nodes, dtype=float)
        return nodes if self.base is None else np.vstack([self.base, nodes])

    def check(self, q: np.ndarray) -> tuple[Clearance, UrdfClearance | None]:
        """Capsule clearance of ``q`` (nodes by Pinocchio FK) and, with ``certify="urdf"``, the
        URDF geometry's."""
        cl = self.chain.clearance(self.points(self.robot.nodes(q)))
        cert = self.certifier.check(q) if self.certifier is not None else None
        return cl, cert

    def verdict(self, res: IKResult) -> str:
        """'' when ``res.q`` is collision-free, else what collides; sets ``res.min_distance``."""
        cl, cert = self.check(res.q)
        res.min_distance = cl.distance
        if cert is not None:
            res.extras["urdf_min_distance"] = cert.distance
        if cl.distance <= self.margin:
            return (f"the {self.names[cl.segment]} collides with {self.label(cl.obstacle)} "
                    f"(signed distance {cl.distance:.3g})")
        if cert is not None and cert.distance <= self.margin:
            return (f"the URDF collision geometry {cert.geometry!r} of link {cert.link!r} "
                    f"collides with {self.label(cert.obstacle)} (signed distance "
                    f"{cert.distance:.3g}) while the capsules are clear: raise link_radius")
        return ""

    # --- the entry point ----------------------------------------------------------------------
    def solve(self, position, rotation, q_prev, field, local, halfspaces) -> IKResult:
        res = self.free_solve(position, rotation, q_prev, field, local, halfspaces)
        if not res.success:
            return res  # obstacles only remove configurations: the free answer's reason stands
        if self.blocked:
            return self._fail(res, q_prev, self.blocked, res)
        why = self.verdict(res)
        if not why:
            return res
        if local is not None or self.ctx.options.target_mode != "equal":
            # the caller's own constraints, or a soft target (not reached exactly): the check
            # only, no search of ours on top
            return self._fail(res, q_prev, why, res)
        r, ctx = self.robot, self.ctx
        p = np.asarray(position, dtype=float)
        if self.robot.kind == "planar" and p.shape == (2,):
            p = r.structure.plane.to_world(p)
        R = None if rotation is None else np.asarray(rotation, dtype=float)
        prev = r.chain_angles(q_prev) if q_prev is not None else None
        # ``halfspaces`` goes to the free solves as given (None keeps the compiled paths);
        # ``hs`` is what the searches check themselves.
        hs = ctx.options.halfspaces if halfspaces is None else tuple(_as_hs(halfspaces))
        if r.kind == "srs" and R is not None:
            out, msg = self._pose(p, R, q_prev, prev, field, hs)
        else:
            out, msg = self._position(position, R, q_prev, prev, field, (halfspaces, hs), res,
                                      why)
        return out if out is not None else self._fail(res, q_prev, msg, res)

    def _fail(self, attempt: IKResult, q_prev, message: str, src: IKResult) -> IKResult:
        q = np.asarray(q_prev if q_prev is not None else attempt.q, dtype=float)
        out = IKResult(q=q.copy(), nodes=self.robot.nodes(q), success=False, status=st.COLLISION,
                       message=message, position_error=src.position_error,
                       orientation_error=src.orientation_error, link_slack=src.link_slack,
                       beta=src.beta, solves=src.solves, backend=src.backend,
                       min_distance=attempt.min_distance)
        out.extras["attempt"] = np.asarray(attempt.q, dtype=float).copy()
        return out

    # --- full pose: the exact elbow-circle search ---------------------------------------------
    def _pose(self, p, R, q_prev, prev, field, hs) -> tuple[IKResult | None, str]:
        dec, o = self.strategy.dec, self.off_names()
        S, W = dec.S, dec.wrist_point(p, R)
        d, k = self.chain.segment_distance(self.offset + 2, W, p)
        if d <= self.margin:
            return None, (f"no collision-free configuration: the {o[2]} collides with "
                          f"{self.label(k)} at this pose (signed distance {d:.3g}), whatever "
                          "the elbow")
        common = self._common(field)
        prev_elbow = self.robot.nodes(q_prev)[1] if q_prev is not None else None
        sol = elbow_closed_form(S, W, self.ctx.lengths[:2], common, prev_elbow)
        if sol.status != "optimal":
            return None, f"no collision-free configuration: {sol.message}"
        out, found, rho = self._elbow(S, W, p, R, sol, prev, prev_elbow, hs)
        if out is not None and out.success:
            return out, ""
        if out is not None:  # found, but the final check disagrees (FK, limits, clearance)
            return None, (f"no collision-free configuration: the elbow angle "
                          f"{found.psi:.6g} rad found by the search fails the final check: "
                          f"{out.message or self.verdict(out)}")
        return None, self._certificate(found, rho)

    def off_names(self) -> list[str]:
        """The names of the node links (upper arm, forearm, hand for an S-R-S arm)."""
        return self.names[self.offset:]

    def _common(self, field) -> np.ndarray:
        st_ = self.strategy
        if field is not None:
            return np.asarray(field, dtype=float)
        return np.asarray(st_.default_field, dtype=float)

    def _elbow(self, S, W, tip, R, sol: NodeSolution, prev, prev_elbow, hs
               ) -> tuple[IKResult | None, CircleSearch | None, float]:
        """The elbow-circle search for held S, W, tip (and attitude ``R``, or None: the last
        link points at ``tip``, joint 7 at its reference)."""
        ctx, dec, chain, m = self.ctx, self.strategy.dec, self.chain, self.margin
        E0 = dec.project_elbow(sol.nodes[1], W)
        z = unit(W - S)
        rel = E0 - S
        par = (rel @ z) * z
        perp = rel - par
        rho = float(np.linalg.norm(perp))
        zx = cross(z, perp)
        iu, ifo = self.offset, self.offset + 1
        up = chain.near(S, float(ctx.lengths[0] + self.radii[iu]) + 2 * m)
        fo = chain.near(W, float(ctx.lengths[1] + self.radii[ifo]) + 2 * m)

        def elbow(psi: float) -> np.ndarray:
            return S + par + math.cos(psi) * perp + math.sin(psi) * zx

        def clearance(psi: float) -> tuple[float, int, int]:
            E = elbow(psi)
            d1, k1 = chain.segment_distance(iu, S, E, up) if up else (math.inf, -1)
            d2, k2 = chain.segment_distance(ifo, E, W, fo) if fo else (math.inf, -1)
            return (d1 - m, iu, k1) if d1 <= d2 else (d2 - m, ifo, k2)

        ref = prev if prev is not None else np.clip(ctx.zero.q0, ctx.lo, ctx.hi)
        kernel = self.strategy.kernel
        L = None if kernel is None else (kernel.L if prev is None else kernel.with_reference(ref))
        normals, offsets = stack_halfspaces(hs)

        def admissible(psi: float):
            E = elbow(psi)
            if hs and np.max(normals @ E - offsets) > ctx.pos_tol:
                return None
            a = self._decode(E, W, tip, R, ref, L, z)
            if a is not None and self.certifier is not None:
                if self.certifier.check(self.robot.configuration(a)).distance <= m:
                    return None
            return a

        anchor = None
        if prev_elbow is not None and rho > 0:
            v = prev_elbow - S
            anchor = math.atan2(float(zx @ v) / rho, float(perp @ v) / rho)
        if rho <= 1e-9 * self.reach:  # stretched or folded: the circle is a point
            found = CircleSearch()
            a = admissible(0.0)
            if a is not None and clearance(0.0)[0] > 0:
                found.psi, found.value = 0.0, a
        else:
            found = search_circle(clearance, admissible, rho, RESOLUTION, tolerance=1e-7,
                                  anchor=anchor, clearance_tolerance=1e-4 * self.reach)
        if not found.found:
            return None, found, rho
        nodes = np.array([S, elbow(found.psi), W, tip])
        out = ctx.finish(found.value, prev, nodes, tip, R, sol, 0.0, 0)
        out.elbow_rotation = float(found.psi)
        out.extras["elbow_search"] = {"psi": float(found.psi), "evaluations": found.evaluations,
                                      "checks": found.checks, "anchored": found.anchored}
        why = self.verdict(out) if out.success else out.message
        if why:
            out.success, out.message = False, why
            out.status = st.COLLISION if out.status == st.SUCCESS else out.status
        return out, found, rho

    def _decode(self, E, W, tip, R, ref, L, z):
        """Joint angles inside the limits for the nodes (S, E, W, tip/attitude), or None."""
        from catenary_pin.decode.kernel import FOUND, SINGULAR

        kernel = self.strategy.kernel
        if kernel is not None:
            code, _ = kernel.decode(E, W, tip, R, L, 0)
            if code == FOUND:
                return kernel.out[:7].copy()
            if code != SINGULAR:
                return None
        return self.strategy._best_at(0.0, E, W, z, tip, R, ref)  # singular geometry: numpy

    def _certificate(self, found: CircleSearch | None, rho: float) -> str:
        if found is None:
            return "no collision-free configuration"
        blocker = found.main_blocker()
        who = ""
        if blocker is not None:
            who = (f"; blocked mostly by the {self.names[blocker[0]]} against "
                   f"{self.label(blocker[1])}")
        total = found.certified + found.stepped + found.inadmissible
        scale = 2 * math.pi / total if total > 2 * math.pi else 1.0
        lim = (f", {scale * found.inadmissible:.3g} rad clear but outside the joint limits "
               f"(sampled every {math.degrees(found.resolution):.3g} deg)"
               if found.inadmissible else "")
        what = "collides" if not found.inadmissible else "collides or leaves the joint limits"
        return (f"no collision-free configuration: every elbow angle {what} (elbow circle of "
                f"radius {rho:.4g} scanned with {found.evaluations} coal evaluations: "
                f"{scale * found.certified:.3g} rad certified colliding by the bound |dd| <= "
                f"rho |dpsi|, {scale * found.stepped:.3g} rad colliding at "
                f"{math.degrees(found.resolution):.3g} deg resolution near tangencies{lim})"
                f"{who}")

    # --- position targets, planar chains, the cart --------------------------------------------
    def _position(self, position, R, q_prev, prev, field, hs_pair, free: IKResult, why: str
                  ) -> tuple[IKResult | None, str]:
        hs_arg, hs = hs_pair
        attempts: list[tuple[IKResult, np.ndarray | None]] = [(free, field)]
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
        for start, f in attempts[:2]:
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
        dirs = _fibonacci_sphere(WRIST_DIRECTIONS)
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
            if self.chain.segment_distance(self.offset + 2, W, p)[0] <= self.margin:
                continue
            sol = elbow_closed_form(S, W, ctx.lengths[:2], common)
            if sol.status != "optimal":
                continue
            out, _, _ = self._elbow(S, W, p, None, sol, prev, prev_elbow, hs)
            if out is not None and out.success:
                out.extras["wrist_fixed"] = True
                return out
        return None
