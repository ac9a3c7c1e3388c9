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

* **Offset 7-DOF arms** (Panda, xArm7): the field's choice among the exact solutions that are
  collision-free, over a grid of :math:`q_7` for a full pose and over the chain's self-motion
  and :math:`q_7` for a position target (:mod:`~catenary_pin.ik.collision_offset`,
  :mod:`~catenary_pin.ik.collision_offset_position`; a sampled
  search, so ``collision`` there is not a certificate), then for position targets the fields.

* **Searched arms** (Tiago, Baxter, Centauro, PR2, Romeo): the same choice among the exact
  solutions at samples of the searched joints (and of attitudes, for a position target)
  (:mod:`~catenary_pin.ik.collision_searched`; sampled), then the fields.

``geometry="urdf"`` (the default for a robot whose URDF has collision geometry) replaces the
capsules by that geometry (:class:`~catenary_pin.obstacles.robot_geometry.RobotGeometry`: meshes
as convex hulls, self-collision with adjacent and SRDF-disabled pairs skipped): the acceptance
test is every geometry at least ``margin`` from every obstacle and no self pair in contact
(status ``collision`` or ``self_collision`` naming the pair), and the elbow-circle search bounds
the real links' motion (:mod:`~catenary_pin.obstacles.elbow_geometry`). The fields and the local
constraints of position targets use capsules fitted around the real links (the smallest that
hold each link's geometry over sampled configurations); their answers pass the real check.

Among clear elbow angles the solver prefers clearance: from the edge of the clear arc nearest to
the field's choice it moves the fraction ``clearance`` (default 1) of the way to the arc's
middle, when that point passes the checks (else half as far, four times).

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
from catenary_pin.geometry import cross, unit
from catenary_pin.ik import result as st
from catenary_pin.ik.collision_offset import OffsetSearch
from catenary_pin.ik.collision_offset_position import OffsetPositionSearch
from catenary_pin.ik.collision_position import PositionSearch
from catenary_pin.ik.collision_searched import SearchedSearch
from catenary_pin.ik.context import SolveContext
from catenary_pin.ik.options import IKOptions
from catenary_pin.ik.result import IKResult
from catenary_pin.nodes.constraints import as_halfspaces as _as_hs
from catenary_pin.nodes.constraints import stack_halfspaces
from catenary_pin.nodes.elbow import elbow_closed_form
from catenary_pin.nodes.shape import NodeSolution
from catenary_pin.obstacles.capsules import CapsuleChain, Clearance
from catenary_pin.obstacles.certify import UrdfCertifier, UrdfClearance
from catenary_pin.obstacles.elbow_geometry import ElbowGeometry, arm_groups
from catenary_pin.obstacles.robot_geometry import (
    GeometryClearance,
    RobotGeometry,
    fitted_radii,
    joint_axis,
)
from catenary_pin.obstacles.search import CircleSearch, centre_arc, search_circle
from catenary_pin.robots.model import Robot

__all__ = ["CollisionSolver", "collision_base", "segment_names"]

SRS_SEGMENTS = ("base column (base-shoulder)", "upper arm (shoulder-elbow)",
                "forearm (elbow-wrist)", "hand (wrist-tip)")
RESOLUTION = math.radians(1.0)  # sampling step of the joint limits on the elbow circle
SELF_COLLISION = getattr(st, "SELF_COLLISION", "self_collision")  # two links in contact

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


class CollisionSolver(PositionSearch, OffsetSearch, OffsetPositionSearch, SearchedSearch):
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
        self.reach = float(robot.structure.reach)
        # above coal's GJK tolerance (1e-6), so that another frame's coal agrees it is clear
        self.margin = max(float(options.margin), 1e-5 * max(1.0, self.reach))
        self.weight = float(options.clearance)
        self.mode = options.geometry or "capsules"
        self.status = st.COLLISION  # of the last verdict that failed
        self.rg = None
        radius = options.link_radius
        if self.mode == "urdf":
            self.rg = RobotGeometry(robot, self.obstacles, srdf=options.srdf)
            radius = fitted_radii(robot, self.rg, self.base, n)
            self._groups: dict[bool, dict] = {}
        if isinstance(radius, tuple) and len(radius) != n:
            raise InvalidArgumentError("link_radius", f"expected one radius per segment ({n}: "
                                       f"{', '.join(self.names)}), got {len(radius)}")
        self.chain = CapsuleChain(radius, self.obstacles, n)
        self.radii = self.chain.radii
        self.push = 2e-3 * self.reach  # extra clearance a separating plane asks for
        self.certifier = (UrdfCertifier(robot.model, robot.urdf, self.obstacles)
                          if options.certify == "urdf" else None)
        self.blocked = ""  # a base column that collides blocks every configuration
        if self.rg is not None:
            self.blocked = self._blocked_base()
        elif self.base is not None:
            S = robot.nodes(robot.neutral())[0]
            d, k = self.chain.segment_distance(0, self.base, S)
            if d <= self.margin:
                self.blocked = (f"the {self.names[0]} collides with {self.label(k)} (signed "
                                f"distance {d:.3g}): no configuration is collision-free")

    def _blocked_base(self) -> str:
        """geometry="urdf": a geometry above the chain (the base) that is not clear."""
        rg, model = self.rg, self.robot.model
        first = self.robot.structure.joints[0]
        above = set()
        j = model.parents[first]
        while j > 0:
            above.add(j)
            j = model.parents[j]
        rg.place(self.robot.neutral())
        for g in range(rg.n_robot):
            if int(rg.joints[g]) == 0 or int(rg.joints[g]) in above:
                d, k = rg.distance(g, rg.placement(g))
                if d <= self.margin:
                    return (f"the geometry {rg.names[g]!r} of link {rg.links[g]!r} (fixed) is "
                            f"within the margin of {self.label(k)} (signed distance {d:.3g}): "
                            "no configuration is collision-free")
        return ""

    # --- checks -------------------------------------------------------------------------------
    def near(self, d: float) -> str:
        """'collides with' (d <= 0) or 'is within the margin ... of' (0 < d <= margin)."""
        return "collides with" if d <= 0 else f"is within the margin {self.margin:.3g} of"

    def label(self, k: int) -> str:
        o = self.obstacles[k]
        return f"obstacle {k} ({type(o).__name__.lower()})"

    def points(self, nodes: np.ndarray) -> np.ndarray:
        """The capsule chain's points: the base (S-R-S) and the nodes, world frame."""
        nodes = np.asarray(nodes, dtype=float)
        return nodes if self.base is None else np.vstack([self.base, nodes])

    def check(self, q: np.ndarray) -> tuple[Clearance | GeometryClearance, UrdfClearance | None]:
        """Clearance of ``q`` in the solver's model (capsules around the FK nodes, or the URDF
        geometry) and, with ``certify="urdf"``, the URDF geometry's."""
        if self.rg is not None:
            cl = self.rg.check(q)
        else:
            cl = self.chain.clearance(self.points(self.robot.nodes(q)))
        cert = self.certifier.check(q) if self.certifier is not None else None
        return cl, cert

    def verdict(self, res: IKResult) -> str:
        """'' when ``res.q`` is collision-free, else what collides (``self.status`` says
        whether with an obstacle or itself); sets ``res.min_distance``."""
        cl, cert = self.check(res.q)
        res.min_distance = cl.distance
        if cert is not None:
            res.extras["urdf_min_distance"] = cert.distance
        self.status = st.COLLISION
        if self.rg is not None:
            res.extras["self_distance"] = cl.self_distance
            if cl.distance <= self.margin:
                return (f"the collision geometry {cl.geometry!r} of link {cl.link!r} "
                        f"{self.near(cl.distance)} {self.label(cl.obstacle)} (signed "
                        f"distance {cl.distance:.3g})")
            if cl.self_distance <= 0.0:
                self.status = SELF_COLLISION
                return (f"self-collision: link {cl.self_pair[0]!r} meets link "
                        f"{cl.self_pair[1]!r} (signed distance {cl.self_distance:.3g})")
        elif cl.distance <= self.margin:
            return (f"the {self.names[cl.segment]} {self.near(cl.distance)} "
                    f"{self.label(cl.obstacle)} (signed distance {cl.distance:.3g})")
        if cert is not None and cert.distance <= self.margin:
            return (f"the URDF collision geometry {cert.geometry!r} of link {cert.link!r} "
                    f"collides with {self.label(cert.obstacle)} (signed distance "
                    f"{cert.distance:.3g}) while the capsules are clear: raise link_radius")
        return ""

    def clear(self, q: np.ndarray) -> bool:
        """The solver's acceptance test of ``q`` alone (the search's samples)."""
        if self.rg is not None:
            if not self.rg.check(q).clear(self.margin):
                return False
        if self.certifier is not None:
            return self.certifier.check(q).distance > self.margin
        return True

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
        status = self.status
        if local is not None or self.ctx.options.target_mode != "equal":
            # the caller's own constraints, or a soft target (not reached exactly): the check
            # only, no search of ours on top
            return self._fail(res, q_prev, why, res, status)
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
        elif r.kind == "offset_srs" and R is not None:
            out, msg = self._offset_pose(p, R, prev, field, hs)
        elif r.kind == "offset_srs":
            out, msg = self._offset_position(p, prev, field, hs, res)
            if out is None:  # the fields' search finds other chains (Proposition 4's forces)
                out, more = self._position(position, R, q_prev, prev, field, (halfspaces, hs),
                                           res, why)
                msg = msg if out is None else more
        elif r.kind == "searched_six_r":
            out, msg = self._searched(p, R, prev, field, hs)
            if out is None:  # the fields' search with local constraints, as for other arms
                out, more = self._position(position, R, q_prev, prev, field, (halfspaces, hs),
                                           res, why)
                msg = msg if out is None else more
        else:
            out, msg = self._position(position, R, q_prev, prev, field, (halfspaces, hs), res,
                                      why)
        return out if out is not None else self._fail(res, q_prev, msg, res, status)

    def _fail(self, attempt: IKResult, q_prev, message: str, src: IKResult,
              status: str = st.COLLISION) -> IKResult:
        q = np.asarray(q_prev if q_prev is not None else attempt.q, dtype=float)
        out = IKResult(q=q.copy(), nodes=self.robot.nodes(q), success=False, status=status,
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
        d, k = (self.chain.segment_distance(self.offset + 2, W, p) if self.rg is None
                else (math.inf, -1))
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
        if isinstance(found, str):  # a held geometry collides: the reason
            return None, found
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
        ctx, dec = self.ctx, self.strategy.dec
        E0 = dec.project_elbow(sol.nodes[1], W)
        z = unit(W - S)
        rel = E0 - S
        par = (rel @ z) * z
        perp = rel - par
        rho = float(np.linalg.norm(perp))
        zx = cross(z, perp)

        def elbow(psi: float) -> np.ndarray:
            return S + par + math.cos(psi) * perp + math.sin(psi) * zx

        ref = prev if prev is not None else np.clip(ctx.zero.q0, ctx.lo, ctx.hi)
        lip = rho
        if self.rg is None:
            clearance = self._capsule_clearance(S, W, elbow)
        else:
            eg = self._elbow_geometry(S, W, E0, tip, R, ref)
            if isinstance(eg, str):
                return None, eg, rho
            clearance, lip = eg.clearance, eg.rho

        kernel = self.strategy.kernel
        L = None if kernel is None else (kernel.L if prev is None else kernel.with_reference(ref))
        normals, offsets = stack_halfspaces(hs)

        def admissible(psi: float):
            E = elbow(psi)
            if hs and np.max(normals @ E - offsets) > ctx.pos_tol:
                return None
            a = self._decode(E, W, tip, R, ref, L, z)
            if a is not None and (self.rg is not None or self.certifier is not None):
                if not self.clear(self.robot.configuration(a)):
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
            found = search_circle(clearance, admissible, lip, RESOLUTION, tolerance=1e-7,
                                  anchor=anchor, clearance_tolerance=1e-4 * self.reach)
        if not found.found:
            return None, found, rho
        edge = float(found.psi)
        psi, value = centre_arc(edge, found.value, clearance, admissible, lip, self.weight,
                                RESOLUTION) if rho > 1e-9 * self.reach else (edge, found.value)
        nodes = np.array([S, elbow(psi), W, tip])
        out = ctx.finish(value, prev, nodes, tip, R, sol, 0.0, 0)
        out.elbow_rotation = float(psi)
        out.extras["elbow_search"] = {"psi": float(psi), "edge": edge,
                                      "evaluations": found.evaluations, "checks": found.checks,
                                      "anchored": found.anchored, "lipschitz": lip}
        if self.rg is not None:
            out.extras["elbow_search"]["certified"] = eg.certified
        why = self.verdict(out) if out.success else out.message
        if why:
            out.success, out.message = False, why
            out.status = self.status if out.status == st.SUCCESS else out.status
        return out, found, rho

    def _capsule_clearance(self, S, W, elbow):
        """The capsule chain's clearance on the elbow circle (upper arm and forearm)."""
        ctx, chain, m = self.ctx, self.chain, self.margin
        iu, ifo = self.offset, self.offset + 1
        up = chain.near(S, float(ctx.lengths[0] + self.radii[iu]) + 2 * m)
        fo = chain.near(W, float(ctx.lengths[1] + self.radii[ifo]) + 2 * m)

        def clearance(psi: float) -> tuple[float, int, int]:
            E = elbow(psi)
            d1, k1 = chain.segment_distance(iu, S, E, up) if up else (math.inf, -1)
            d2, k2 = chain.segment_distance(ifo, E, W, fo) if fo else (math.inf, -1)
            return (d1 - m, iu, k1) if d1 <= d2 else (d2 - m, ifo, k2)

        return clearance

    def _elbow_geometry(self, S, W, E0, tip, R, ref) -> ElbowGeometry | str:
        """The URDF geometry on the elbow circle of S, W (or why no elbow angle can help)."""
        full = R is not None
        groups = self._groups.get(full)
        if groups is None:
            q0 = self.robot.configuration(np.clip(self.ctx.zero.q0, self.ctx.lo, self.ctx.hi))
            groups = self._groups[full] = arm_groups(self.rg, self.robot.structure.joints,
                                                     q0, full)
        cands = self.strategy.dec.candidates(E0, W, tip=tip, rotation=R, prev=ref)
        if not cands:
            return "no configuration puts the elbow on its circle"
        a = min(cands, key=lambda c: float(np.abs(c - ref).sum()))
        q_ref = self.robot.configuration(a)
        model, data = self.robot.model, self.rg.data
        j1 = self.robot.structure.joints[0]
        pin.forwardKinematics(model, data, q_ref)
        M1 = data.oMi[j1]
        axis = (M1.translation.copy(), M1.rotation @ joint_axis(model, j1))
        eg = ElbowGeometry(self.rg, groups, q_ref, S, W, axis, self.margin)
        d, g, k = eg.fixed
        if d <= self.margin:
            rg = self.rg
            return (f"no collision-free configuration: the geometry {rg.names[g]!r} of link "
                    f"{rg.links[g]!r} is within the margin of {self.label(k)} at this pose "
                    f"(signed distance {d:.3g}), whatever the elbow")
        return eg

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
            part = (self.names[blocker[0]] if self.rg is None else
                    f"collision geometry {self.rg.names[blocker[0]]!r} of link "
                    f"{self.rg.links[blocker[0]]!r}")
            who = f"; blocked mostly by the {part} against {self.label(blocker[1])}"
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
