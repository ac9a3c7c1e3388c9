"""Collision-free tracking steps among obstacles (Section 3.2 and Proposition 5).

A step from a collision-free configuration :math:`q'` towards a target solves the node problem
once with the *local* constraints of :math:`q'` (:func:`catenary_pin.obstacles.local_constraints`):
each free node may move less than its links' distances to the obstacles, and each link stays on
its side of a plane through the closest obstacle's witness point. Nodes the solver holds (the end
effector; for a full-pose S-R-S arm also the wrist) are not constrained by the solver, so the
local constraints of a try are built with the held nodes already at their new places. If the
step is not safe, Proposition 5: the
target :math:`x' + \\delta (x - x')` (attitude interpolated on SO(3) by the same fraction) is tried
for :math:`\\delta = 1/2, 1/4, \\dots`; the first safe solution is the step (status ``partial``),
and when none is safe the arm holds :math:`q'` (``reached_fraction = 0``).

*Safe* is decided independently of the solver, with coal: every link capsule clear of every
obstacle, every node inside the workspace half-spaces, and the joint-space motion from
:math:`q'` (sub-sampled) clear as well. The constraints use the link radius plus ``safety`` so
that the arcs the nodes travel between the two configurations keep a positive clearance.

With ``geometry`` (a :class:`~catenary_pin.obstacles.robot_geometry.RobotGeometry`, the robot's
URDF collision geometry) *safe* means that geometry ``margin`` clear of the obstacles and free of
self-collision, at the step and along its sub-sampled motion; the capsules of ``link_radius``
then only shape the local constraints.

*Re-solving the elbow.* When every try presses into an obstacle (no fraction
:math:`\\delta` is safe), the step is not blocked at once: the collision-free solver ``resolver``
(an :class:`~catenary_pin.IKSolver` with the obstacles; by default one built from the tracker's
own model) solves the target from :math:`q'` with its elbow-circle search, which keeps the arc
of the previous elbow, and the answer is taken when its motion from :math:`q'` is safe (status
``success``, ``res.extras["resolved"]``). Only then does the arm hold :math:`q'`. By default
this is done for S-R-S arms (their elbow); ``resolver=`` a solver does it for any robot,
``resolver=False`` never.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin

import catenary_pin.obstacles as col
from catenary_pin.errors import InvalidArgumentError
from catenary_pin.ik import result as st
from catenary_pin.ik.result import IKResult
from catenary_pin.ik.solver import IKSolver
from catenary_pin.validate import as_int, as_rotation, as_vector, positive, real_number

COLLISION = "collision"  # the start configuration already collides: no safe step exists


@dataclass
class StepOutcome:
    q: np.ndarray
    result: IKResult | None
    status: str  # "success", "partial" or a failure status
    reached_fraction: float
    target_position: np.ndarray
    target_rotation: np.ndarray | None
    min_distance: float
    interpolated_min_distance: float
    halfspace_violation: float
    solve_time: float
    solves: int
    constraints: list = field(default_factory=list)
    message: str = ""

    @property
    def success(self) -> bool:
        return self.status in (st.SUCCESS, st.PARTIAL)


class SafeTracker:
    """Step a robot towards targets among convex obstacles, one convex solve per try."""

    def __init__(self, solver: IKSolver, obstacles, halfspaces=(), link_radius: float = 0.05,
                 activation_distance: float | None = None, safety: float | None = None,
                 halfspace_safety: float = 0.0, halvings: int = 6, substeps: int = 10,
                 mode: str = "planes", geometry=None, margin: float = 0.0,
                 resolver: IKSolver | None | bool = None):
        self.solver = solver
        self.robot = solver.robot
        self.obstacles = list(obstacles)
        self.halfspaces = [h if isinstance(h, col.HalfSpace) else col.HalfSpace(*h)
                           for h in halfspaces]
        # The solver sees the half-spaces moved in by ``halfspace_safety``, for the same reason.
        halfspace_safety = positive(halfspace_safety, "halfspace_safety", allow_zero=True)
        self.solver_halfspaces = [col.HalfSpace(h.normal, h.offset - halfspace_safety)
                                  for h in self.halfspaces]
        reach = self.robot.structure.reach
        self.link_radius = positive(link_radius, "link_radius", allow_zero=True)
        if activation_distance is None:
            self.activation = 0.1 * reach
        else:
            self.activation = real_number(activation_distance, "activation_distance")
            if not self.activation > 0:  # inf allowed: every obstacle active
                raise InvalidArgumentError("activation_distance",
                                           f"must be > 0, got {self.activation}")
        self.safety = (0.2 * self.link_radius if safety is None
                       else positive(safety, "safety", allow_zero=True))
        self.halvings = as_int("halvings", halvings, 0)
        self.substeps = as_int("substeps", substeps, 1)
        self.mode = mode
        self.dim = 2 if self.robot.kind == "planar" else 3
        self.geometry = geometry
        self.margin = positive(margin, "margin", allow_zero=True)
        self._resolver = resolver  # None: built on first need; False: never re-solve

    @property
    def resolver(self) -> IKSolver | None:
        """The collision-free solver that re-solves a blocked step (built on first use)."""
        if self._resolver is None and self.robot.kind != "srs":
            return None
        if self._resolver is None:
            if self.geometry is not None:
                opts = {"geometry": "urdf"}
            elif self.link_radius > 0:
                opts = {"link_radius": self.link_radius}
            else:
                opts = {"geometry": "segments"}
            self._resolver = IKSolver(self.robot, obstacles=self.obstacles, margin=self.margin,
                                      halfspaces=self.solver_halfspaces, **opts)
        return self._resolver or None

    def clearance(self, q) -> float:
        """The tracker's clearance of ``q`` (a self-collision of ``geometry`` reads as -inf); a
        safe step keeps it above ``margin``."""
        if self.geometry is not None:
            c = self.geometry.check(q)
            return c.distance if c.self_distance > 0 else -math.inf
        return col.min_distance(self.robot.nodes(q), self.link_radius, self.obstacles)[0]

    # --- held nodes -----------------------------------------------------------------------------
    def held_nodes(self, position, rotation) -> dict[int, np.ndarray]:
        """Nodes the target fixes (index -> world point)."""
        m = self.robot.structure.n_nodes
        held = {m - 1: np.asarray(position, dtype=float)}
        if self.robot.kind == "srs" and rotation is not None:
            held[2] = self.solver.srs.wrist_point(position, rotation)
        return held

    def _radii(self, nodes) -> np.ndarray:
        """Link radius + safety, less where a link is already nearer (the solver leaves a link on
        its plane to ~1e-8, which must not read as a collision at the next step)."""
        radii = np.full(len(nodes) - 1, self.link_radius + self.safety)
        for i in range(len(nodes) - 1):
            for o in self.obstacles:
                d = col.link_distance(nodes[i], nodes[i + 1], self.link_radius, o).distance
                radii[i] = min(radii[i], self.link_radius + max(0.0, d - 1e-6))
        return radii

    def _interpolated(self, q0, q1) -> float:
        best = math.inf
        model = self.robot.model
        for t in np.linspace(0.0, 1.0, self.substeps + 1)[1:-1]:
            best = min(best, self.clearance(pin.interpolate(model, q0, q1, t)))
        return best

    # --- one step -------------------------------------------------------------------------------
    def step(self, q, position, rotation=None) -> StepOutcome:
        """Move from the collision-free ``q`` towards ``position`` (and ``rotation``).

        The local constraints of each try are built from the current free nodes with the held
        nodes already at the try's values: a link between a free node and a held one then gets a
        plane through the witness of the segment to the held node's *new* position, so the held
        node is on the right side by construction and only the free node is constrained.
        """
        r = self.robot
        q = r.check_q(q, "q")
        goal = as_vector(position, "position", *((2, 3) if self.dim == 2 else (3,)))
        if goal.shape == (2,):
            goal = np.array([goal[0], goal[1], 0.0])
        if rotation is not None:
            rotation = as_rotation(rotation, "rotation")
        nodes = r.nodes(q)
        M = r.ee_pose(q)
        x0 = M.translation
        d0, link = col.min_distance(nodes, self.link_radius, self.obstacles)[:2]
        if self.geometry is not None:
            d0, link = self.clearance(q), "of the URDF geometry"
        if d0 <= 0:
            # Proposition 5 steps from a collision-free configuration; this one is not.
            return StepOutcome(q, None, COLLISION, 0.0, x0, M.rotation if rotation is not None
                               else None, d0, math.inf,
                               col.halfspace_violation(nodes, self.halfspaces), 0.0, 0, [],
                               f"the start configuration collides (link {link}, distance "
                               f"{d0:.3g}): a safe step needs a collision-free start")
        dR = None if rotation is None else pin.log3(M.rotation.T @ rotation)
        times, solves, records = 0.0, 0, []
        for delta in [1.0] + [0.5**k for k in range(1, self.halvings + 1)]:
            target = x0 + delta * (goal - x0)
            R = None if rotation is None else M.rotation @ pin.exp3(delta * dR)
            held = self.held_nodes(target, R)
            hybrid = nodes.copy()
            for j, p in held.items():
                hybrid[j] = p
            if col.halfspace_violation(np.array(list(held.values())), self.solver_halfspaces) > 0:
                continue
            if col.min_distance(hybrid, self.link_radius + 1e-9, self.obstacles)[0] <= 0:
                continue  # a link to a held node would already cross an obstacle
            lc = col.local_constraints(hybrid[:, : self.dim], self._radii(hybrid),
                                       self.obstacles, self.activation, mode=self.mode,
                                       fixed=(0, *held))
            records = lc.records
            res = self.solver.solve(target, R, q_prev=q, local=lc,
                                    halfspaces=self.solver_halfspaces)
            times += res.solve_time
            solves += 1
            if not res.success:
                continue
            dmin = self.clearance(res.q)
            viol = col.halfspace_violation(res.nodes, self.halfspaces)
            dint = self._interpolated(q, res.q)
            if dmin > self.margin and dint > self.margin and viol <= 1e-9:
                return StepOutcome(res.q, res, st.SUCCESS if delta == 1.0 else st.PARTIAL,
                                   delta, target, R, dmin, dint, viol, times, solves, records)
        out = self._resolve(q, goal, rotation, times, solves, records)
        if out is not None:
            return out
        # No safe motion towards the target (Proposition 5 with delta -> 0): hold q.
        dmin = self.clearance(q)
        viol = col.halfspace_violation(nodes, self.halfspaces)
        return StepOutcome(q, None, st.PARTIAL, 0.0, x0, M.rotation if rotation is not None
                           else None, dmin, math.inf, viol, times, solves, records)

    def _resolve(self, q, goal, rotation, times, solves, records) -> StepOutcome | None:
        """The blocked step re-solved by the collision-free solver (see the module docstring):
        its answer when the motion from ``q`` is safe, else None."""
        solver = self.resolver if self.obstacles else None
        if solver is None:
            return None
        target = goal if self.dim == 3 else goal[:2]
        res = solver.solve(target, rotation, q_prev=q)
        times += res.solve_time
        solves += 1
        if not res.success:
            return None
        dmin = self.clearance(res.q)
        viol = col.halfspace_violation(res.nodes, self.halfspaces)
        dint = self._interpolated(q, res.q)
        if dmin > self.margin and dint > self.margin and viol <= 1e-9:
            res.extras["resolved"] = True
            return StepOutcome(res.q, res, st.SUCCESS, 1.0, goal, rotation, dmin, dint, viol,
                               times, solves, records)
        return None
