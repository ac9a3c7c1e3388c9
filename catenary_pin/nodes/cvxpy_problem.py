"""The node problem: a second-order cone program over the node points, built once per shape.

With nodes :math:`p_0, \\dots, p_m` (rows of ``P``), link lengths :math:`r_i` and a linear field
:math:`c_i` on each node, the relaxed catenary problem is

.. math::

    \\min_P \\; \\sum_i c_i^\\top p_i + \\gamma_N t + \\gamma_K |s|
    \\quad\\text{s.t.}\\quad \\|p_{i} - p_{i-1}\\| \\le r_i,\\;
    p_0 = b + s\\,u,\\; p_k = \\bar p_k \\,(k \\in F),\\; \\|p_m - \\bar p_m\\| \\le t,\\;
    A p_i \\le h\\,(i \\text{ free}),\\; \\|p_i - o_i\\| \\le \\rho_i,\\; N_{ij} p_i \\le n_{ij},
    \\; \\textstyle\\sum_i Q_i p_i = s,\\; \\sum_i M_i p_i \\le q.

The last two are the paper's general linear equalities (10) and inequalities (9) on the nodes
(:class:`~catenary_pin.nodes.constraints.NodeConstraint`); ``Q_i`` and ``M_i`` are Parameters too.

The common field, the node-specific fields, the auxiliary forces of Proposition 4 and the pair of
Remark 2 all add up to the one Parameter ``C`` (the stacked :math:`c_i`): each field object in
:mod:`catenary_pin.nodes.fields` contributes its numbers, and a solve only changes Parameter values.
Every constraint slot has a harmless inactive value (``0 <= 1``, a ball of radius ``1e6``), so the
number of obstacles or half-spaces in use can change between solves without a new problem: the
cvxpy problem is DPP-compliant and compiled once (``NodeProblem.builds`` counts compilations).
"""

from __future__ import annotations

import contextlib
import os
import sys
import time
import warnings

import cvxpy as cp
import numpy as np

from catenary_pin.errors import InvalidArgumentError, UnknownBackendError
from catenary_pin.nodes.constraints import INACTIVE_RADIUS, node_slot_violation, slot_violation
from catenary_pin.nodes.shape import NodeSolution, ProblemShape

# The conic solvers cvxpy drives, with the options we pass; each falls back on the other.
SOLVERS = {
    "clarabel": (cp.CLARABEL, {}),
    "scs": (cp.SCS, {"eps_abs": 1e-9, "eps_rel": 1e-9, "max_iters": 200000}),
}
_FALLBACK = {"clarabel": "scs", "scs": "clarabel"}
_INFEASIBLE = {cp.INFEASIBLE, cp.INFEASIBLE_INACCURATE}




class NodeProblem:
    """A compiled cvxpy node problem of one :class:`ProblemShape`; re-solved with new numbers."""

    builds = 0  # class-wide count of compiled problems, for the no-rebuild tests

    def __init__(self, shape: ProblemShape, solver: str = "clarabel"):
        if solver not in SOLVERS:
            raise UnknownBackendError(f"unknown cvxpy solver {solver!r}; available: "
                                      f"{sorted(SOLVERS)}")
        self.solver = solver
        if shape.dim not in (2, 3):
            raise InvalidArgumentError("dim", f"must be 2 or 3, got {shape.dim}")
        if shape.target not in ("equal", "soft", "free"):
            raise InvalidArgumentError("target", f"unknown target mode {shape.target!r}")
        if shape.base not in ("fixed", "track"):
            raise InvalidArgumentError("base", f"unknown base mode {shape.base!r}")
        self.shape = shape
        m, d = shape.n_nodes, shape.dim
        self.lengths = np.asarray(shape.lengths, dtype=float)
        P = cp.Variable((m, d), name="nodes")
        self.P = P
        self.C = cp.Parameter((m, d), name="field")
        self.base = cp.Parameter(d, name="base")
        self.target = cp.Parameter(d, name="target")
        cost = cp.sum(cp.multiply(self.C, P))
        cons = [cp.norm(P[i] - P[i - 1]) <= self.lengths[i - 1] for i in range(1, m)]
        self.s = None
        if shape.base == "track":
            self.s = cp.Variable(name="track")
            self.track_dir = cp.Parameter(d, name="track_direction")
            self.centring = cp.Parameter(nonneg=True, name="centring_weight")
            self.track_lo = cp.Parameter(name="track_lower")
            self.track_hi = cp.Parameter(name="track_upper")
            cons += [P[0] == self.base + self.s * self.track_dir,
                     self.s >= self.track_lo, self.s <= self.track_hi]
            cost = cost + self.centring * cp.abs(self.s)
        else:
            cons.append(P[0] == self.base)
        self.fixed_points = {}
        for k in shape.fixed:
            par = cp.Parameter(d, name=f"fixed_{k}")
            self.fixed_points[k] = par
            cons.append(P[k] == par)
        if shape.target == "equal":
            cons.append(P[m - 1] == self.target)
        elif shape.target == "soft":
            t = cp.Variable(nonneg=True, name="target_distance")
            self.soft_weight = cp.Parameter(nonneg=True, name="target_weight")
            cons.append(cp.norm(P[m - 1] - self.target) <= t)
            cost = cost + self.soft_weight * t
        free = list(shape.free)
        self.free = free
        if shape.n_halfspaces:
            self.A = cp.Parameter((shape.n_halfspaces, d), name="halfspace_normals")
            self.h = cp.Parameter(shape.n_halfspaces, name="halfspace_offsets")
            for i in free:
                cons.append(self.A @ P[i] <= self.h)
        if shape.obstacle_slots:
            k = shape.planes_per_node
            self.ball_center = cp.Parameter((m, d), name="ball_centers")
            self.ball_radius = cp.Parameter(m, nonneg=True, name="ball_radii")
            self.plane_normal = [cp.Parameter((k, d), name=f"plane_normals_{i}") for i in range(m)]
            self.plane_offset = cp.Parameter((m, k), name="plane_offsets")
            for i in free:
                cons.append(cp.norm(P[i] - self.ball_center[i]) <= self.ball_radius[i])
                cons.append(self.plane_normal[i] @ P[i] <= self.plane_offset[i])
        # (10) and (9): rows sum_i G_i p_i (== or <=) g over all nodes (held ones included).
        self.node_G, self.node_g = {}, {}
        for kind, k in (("eq", shape.n_node_eq), ("in", shape.n_node_ineq)):
            if not k:
                continue
            G = [cp.Parameter((k, d), name=f"node_{kind}_{i}") for i in range(m)]
            g = cp.Parameter(k, name=f"node_{kind}_offsets")
            lhs = sum(G[i] @ P[i] for i in range(m))
            cons.append(lhs == g if kind == "eq" else lhs <= g)
            self.node_G[kind], self.node_g[kind] = G, g
        self.problem = cp.Problem(cp.Minimize(cost), cons)
        assert self.problem.is_dcp(dpp=True), "node problem must be DPP"
        self.reset_constraints()
        NodeProblem.builds += 1

    # --- parameters ------------------------------------------------------------------------------
    def reset_constraints(self) -> None:
        """Make every optional constraint slot inactive."""
        sh = self.shape
        m, d = sh.n_nodes, sh.dim
        if sh.n_halfspaces:
            self.A.value = np.zeros((sh.n_halfspaces, d))
            self.h.value = np.ones(sh.n_halfspaces)
        if sh.obstacle_slots:
            self.ball_center.value = np.zeros((m, d))
            self.ball_radius.value = np.full(m, INACTIVE_RADIUS)
            for par in self.plane_normal:
                par.value = np.zeros((sh.planes_per_node, d))
            self.plane_offset.value = np.ones((m, sh.planes_per_node))
        for kind, G in self.node_G.items():  # inactive: 0 == 0, 0 <= 1
            for par in G:
                par.value = np.zeros(par.shape)
            self.node_g[kind].value = np.zeros(G[0].shape[0]) if kind == "eq" else \
                np.ones(G[0].shape[0])

    def set_node_constraints(self, G_eq, g_eq, G_in, g_in) -> None:
        """The rows of (10) and (9) (from
        :func:`~catenary_pin.nodes.constraints.stack_node_constraints`); unused slots inactive."""
        for kind, G, g in (("eq", G_eq, g_eq), ("in", G_in, g_in)):
            G = np.asarray(G, dtype=float).reshape(-1, self.shape.n_nodes, self.shape.dim)
            g = np.asarray(g, dtype=float).reshape(-1)
            slots = self.node_G.get(kind)
            n = 0 if slots is None else slots[0].shape[0]
            if len(g) > n:
                raise InvalidArgumentError("node_constraints", f"{len(g)} {kind} rows given, the "
                                           f"problem has {n} slots")
            if not n:
                continue
            for i, par in enumerate(slots):
                v = np.zeros(par.shape)
                v[: len(g)] = G[:, i]
                par.value = v
            off = np.zeros(n) if kind == "eq" else np.ones(n)
            off[: len(g)] = g
            self.node_g[kind].value = off

    def node_rows(self):
        """The node-constraint rows in use, as ``(G_eq, g_eq, G_in, g_in)``."""
        out = []
        for kind in ("eq", "in"):
            if kind in self.node_G:
                out += [np.stack([p.value for p in self.node_G[kind]], axis=1),
                        self.node_g[kind].value]
            else:
                out += [np.zeros((0, self.shape.n_nodes, self.shape.dim)), np.zeros(0)]
        return out

    def set_halfspaces(self, normals: np.ndarray, offsets: np.ndarray) -> None:
        """Half-spaces ``normal . p <= offset`` on every free node (unused slots inactive)."""
        normals = np.asarray(normals, dtype=float).reshape(-1, self.shape.dim)
        offsets = np.asarray(offsets, dtype=float).reshape(-1)
        k = len(offsets)
        if k > self.shape.n_halfspaces:
            raise InvalidArgumentError(
                "halfspaces", f"{k} given, the problem has {self.shape.n_halfspaces} slots"
            )
        A = np.zeros((self.shape.n_halfspaces, self.shape.dim))
        h = np.ones(self.shape.n_halfspaces)
        A[:k], h[:k] = normals, offsets
        self.A.value, self.h.value = A, h

    def set_local(self, ball_center, ball_radius, plane_normal, plane_offset) -> None:
        """Local obstacle constraints (from :func:`catenary_pin.obstacles.local_constraints`)."""
        self.ball_center.value = np.asarray(ball_center, dtype=float)
        self.ball_radius.value = np.minimum(np.asarray(ball_radius, dtype=float), INACTIVE_RADIUS)
        pn = np.asarray(plane_normal, dtype=float)
        for i, par in enumerate(self.plane_normal):
            par.value = pn[i]
        self.plane_offset.value = np.asarray(plane_offset, dtype=float)

    def violation(self, nodes: np.ndarray) -> float:
        """Largest violation of the half-spaces and local constraints by ``nodes`` at the free
        nodes (where they apply) and of the node constraints; at most 0 when all hold."""
        sh, free = self.shape, self.free
        P = np.asarray(nodes, dtype=float)[free]
        hs = (self.A.value, self.h.value) if sh.n_halfspaces else None
        local = None
        if sh.obstacle_slots and free:
            normals = np.stack([self.plane_normal[i].value for i in free])
            local = (self.ball_center.value[free], self.ball_radius.value[free], normals,
                     self.plane_offset.value[free])
        return max(slot_violation(P, hs, local),
                   node_slot_violation(np.asarray(nodes, dtype=float), *self.node_rows()))

    # --- solve ---------------------------------------------------------------------------------
    def solve(
        self,
        field: np.ndarray,
        base: np.ndarray,
        target: np.ndarray | None = None,
        fixed: dict[int, np.ndarray] | None = None,
        soft_weight: float = 1.0,
        track_direction: np.ndarray | None = None,
        centring: float = 0.0,
        track_bounds: tuple[float, float] = (-1e6, 1e6),
    ) -> NodeSolution:
        sh = self.shape
        self.C.value = np.asarray(field, dtype=float)
        self.base.value = np.asarray(base, dtype=float)
        self.target.value = np.zeros(sh.dim) if target is None else np.asarray(target, float)
        for k, par in self.fixed_points.items():
            par.value = np.asarray(fixed[k], dtype=float)
        if sh.target == "soft":
            self.soft_weight.value = float(soft_weight)
        if sh.base == "track":
            self.track_dir.value = np.asarray(track_direction, dtype=float)
            self.centring.value = float(centring)
            lo, hi = (float(np.clip(b, -1e6, 1e6)) for b in track_bounds)
            self.track_lo.value, self.track_hi.value = lo, hi
        t0 = time.perf_counter()
        status, used, message = solve_with(self.problem, self.solver)
        dt = time.perf_counter() - t0
        if status != "optimal":
            return NodeSolution(status, None, None, np.nan, np.nan, dt, used, message)
        nodes = np.array(self.P.value)
        slack = self.lengths - np.linalg.norm(np.diff(nodes, axis=0), axis=1)
        track = float(self.s.value) if self.s is not None else 0.0
        return NodeSolution("optimal", nodes, slack, track, float(self.problem.value), dt, used,
                            message)


@contextlib.contextmanager
def _c_stdout_silenced(active: bool):
    """SCS's C code prints some failures ("could not determine problem status") to file
    descriptor 1 whatever ``verbose`` says; a library must not write to its caller's stdout."""
    if not active:
        yield
        return
    sys.stdout.flush()
    saved = os.dup(1)
    try:
        with open(os.devnull, "wb") as null:
            os.dup2(null.fileno(), 1)
            yield
    finally:
        os.dup2(saved, 1)
        os.close(saved)


def _solve_once(problem: cp.Problem, name: str) -> tuple[str, str]:
    solver, opts = SOLVERS[name]
    try:
        with warnings.catch_warnings(), _c_stdout_silenced(name == "scs"):
            warnings.simplefilter("ignore", UserWarning)  # inaccuracy is reported, not warned
            problem.solve(solver=solver, **opts)
    except cp.error.SolverError as e:
        return "solver_error", f"{name}: {e}"
    except Exception as e:  # a backend crash must not take a tracking run down
        return "solver_error", f"{name}: {type(e).__name__}: {e}"
    if problem.status == cp.OPTIMAL:
        return "optimal", ""
    if problem.status == cp.OPTIMAL_INACCURATE and problem.variables()[0].value is not None:
        # Usable: every solution is decoded and confirmed by Pinocchio FK before it counts.
        return "optimal", f"{name}: optimal_inaccurate"
    if problem.status in _INFEASIBLE:
        return "infeasible", f"{name}: {problem.status}"
    return "solver_error", f"{name}: status {problem.status}"


def solve_with(problem: cp.Problem, backend: str) -> tuple[str, str, str]:
    """Solve ``problem`` with ``backend``; on a numerical failure retry with the fallback.

    Returns ``(status, backend_used, message)`` with status ``"optimal"``, ``"infeasible"``
    (a certificate from the backend) or ``"solver_error"``.
    """
    status, message = _solve_once(problem, backend)
    if status != "solver_error":
        return status, backend, message
    fb = _FALLBACK[backend]
    status2, message2 = _solve_once(problem, fb)
    return status2, fb, f"{message}; fallback {message2 or 'succeeded'}"
