"""The node problem assembled for Clarabel directly, without cvxpy.

:class:`DirectNodeProblem` has the interface of
:class:`catenary_pin.nodes.cvxpy_problem.NodeProblem` and
solves the same second-order cone program, written in Clarabel's standard form

.. math::

    \\min_x\\; q^\\top x \\quad\\text{s.t.}\\quad b - A x \\in
    \\{0\\}^{n_z} \\times \\mathbb{R}_+^{n_l} \\times \\mathcal{K}_{d+1} \\times \\dots

The variables are the nodes that are not held (a fixed base, a fixed node and an equality target
are constants and eliminated), the track coordinate ``s`` and its absolute value ``a`` (track
base) and the target distance ``t`` (soft target). A node held by two equalities (say a fixed node
that is also the equality target) and the track base stay variables, with zero cones.

The general linear rows on the nodes ((10) in the zero cone, (9) in the nonnegative one) store a
dense block over every variable node; their terms on held nodes move into ``b``.

The sparsity pattern of ``A`` (every slot, active or not, has its entries stored, zeros included)
and the cone list are fixed in ``__init__``. A solve only writes numbers: ``q`` (the field and
the weights), ``b`` (base, target, fixed points, radii, centres, offsets, track bounds) and the
values of the nonzeros of ``A`` that are parameters (half-space normals, plane normals, track
direction). The Clarabel solver is built once and updated in place with
``DefaultSolver.update`` (presolve disabled, structural zeros kept); when the installed Clarabel
refuses the update, it is rebuilt from the cached CSC structure.
"""

from __future__ import annotations

import time

import clarabel
import numpy as np
import scipy.sparse as sp

from catenary_pin.errors import InvalidArgumentError
from catenary_pin.nodes.constraints import INACTIVE_RADIUS, node_slot_violation, slot_violation
from catenary_pin.nodes.shape import NodeSolution, ProblemShape

BACKEND = "clarabel_direct"
TRACK_LIMIT = 1e6
_CONSTANT_LINK_TOL = 1e-7  # relative slack allowed on a link between two held nodes


def _settings() -> clarabel.DefaultSettings:
    s = clarabel.DefaultSettings()
    s.verbose = False
    s.presolve_enable = False  # required for in-place data updates
    s.input_sparse_dropzeros = False  # structural zeros are parameter slots
    s.tol_gap_abs = 1e-8
    s.tol_gap_rel = 1e-8
    s.tol_feas = 1e-8
    return s


class _Rows:
    """Accumulates the triplets of ``A`` and the number of rows, cone by cone."""

    def __init__(self):
        self.n = 0
        self.rows: list[int] = []
        self.cols: list[int] = []
        self.vals: list[float] = []

    def take(self, k: int) -> np.ndarray:
        r = np.arange(self.n, self.n + k)
        self.n += k
        return r

    def entry(self, row: int, col: int, val: float = 0.0) -> int:
        """Store one entry (explicit zero allowed); returns its triplet index."""
        self.rows.append(int(row))
        self.cols.append(int(col))
        self.vals.append(float(val))
        return len(self.rows) - 1

    def dense(self, rows: np.ndarray, cols: np.ndarray) -> np.ndarray:
        """Store a dense ``len(rows) x len(cols)`` block of zeros; returns its triplet indices."""
        return np.array([[self.entry(r, c) for c in cols] for r in rows], dtype=int)


class _NodeRows:
    """The node-constraint rows of :class:`DirectNodeProblem` ((10) and (9)), kept as numbers
    that a solve writes into ``A`` and ``b``."""

    shape: ProblemShape

    def _reset_node_rows(self) -> None:
        sh = self.shape
        m, d = sh.n_nodes, sh.dim
        self._node_G = {"eq": np.zeros((sh.n_node_eq, m, d)),
                        "in": np.zeros((sh.n_node_ineq, m, d))}
        self._node_g = {"eq": np.zeros(sh.n_node_eq), "in": np.ones(sh.n_node_ineq)}

    def set_node_constraints(self, G_eq, g_eq, G_in, g_in) -> None:
        """The rows of (10) and (9) (from
        :func:`~catenary_pin.nodes.constraints.stack_node_constraints`); unused slots inactive."""
        sh = self.shape
        for kind, G, g, n in (("eq", G_eq, g_eq, sh.n_node_eq), ("in", G_in, g_in, sh.n_node_ineq)):
            G = np.asarray(G, dtype=float).reshape(-1, sh.n_nodes, sh.dim)
            g = np.asarray(g, dtype=float).reshape(-1)
            if len(g) > n:
                raise InvalidArgumentError("node_constraints", f"{len(g)} {kind} rows given, the "
                                           f"problem has {n} slots")
            self._node_G[kind] = np.zeros((n, sh.n_nodes, sh.dim))
            self._node_G[kind][: len(g)] = G
            self._node_g[kind] = np.zeros(n) if kind == "eq" else np.ones(n)
            self._node_g[kind][: len(g)] = g

    def node_rows(self):
        """The node-constraint rows in use, as ``(G_eq, g_eq, G_in, g_in)``."""
        return self._node_G["eq"], self._node_g["eq"], self._node_G["in"], self._node_g["in"]


class DirectNodeProblem(_NodeRows):
    """The node SOCP of one :class:`ProblemShape`, assembled for Clarabel; re-solved in place."""

    builds = 0  # class-wide count of assembled patterns
    solver_builds = 0  # class-wide count of Clarabel solver constructions

    def __init__(self, shape: ProblemShape):
        if shape.dim not in (2, 3):
            raise InvalidArgumentError("dim", f"must be 2 or 3, got {shape.dim}")
        if shape.target not in ("equal", "soft", "free"):
            raise InvalidArgumentError("target", f"unknown target mode {shape.target!r}")
        if shape.base not in ("fixed", "track"):
            raise InvalidArgumentError("base", f"unknown base mode {shape.base!r}")
        self.shape = shape
        self.lengths = np.asarray(shape.lengths, dtype=float)
        self.in_place_update = True  # False: rebuild the Clarabel solver at every solve
        m, d = shape.n_nodes, shape.dim
        track = shape.base == "track"
        for k in shape.fixed:
            if not 0 <= k < m:
                raise InvalidArgumentError("fixed", f"node {k} out of range 0..{m - 1}")

        # Equality sources of each node: "base", ("fixed", k), "target".
        sources: list[list] = [[] for _ in range(m)]
        sources[0].append("base")
        for k in dict.fromkeys(shape.fixed):
            sources[k].append(("fixed", k))
        if shape.target == "equal":
            sources[m - 1].append("target")
        self._held = {}  # node -> its one source (a constant, eliminated)
        var_nodes = []
        for i in range(m):
            if (i == 0 and track) or len(sources[i]) != 1:
                var_nodes.append(i)
            else:
                self._held[i] = sources[i][0]
        self._col = {i: np.arange(j * d, (j + 1) * d) for j, i in enumerate(var_nodes)}
        self._var_nodes = var_nodes
        n = len(var_nodes) * d
        self._s = self._a = self._t = None
        if track:
            self._s, self._a = n, n + 1
            n += 2
        if shape.target == "soft":
            self._t = n
            n += 1
        self.n_variables = n
        self.free = list(shape.free)

        R = _Rows()
        b_static: list[tuple[np.ndarray, np.ndarray]] = []  # (rows, values) fixed once
        # Each entry: (rows, node, sign) meaning b[rows] += sign * constant point of node.
        self._b_const: list[tuple[np.ndarray, int, float]] = []
        cones: list = []

        def point(rows: np.ndarray, node: int, sign: float) -> None:
            """``sign * P_node`` enters ``b - A x``: A -= sign on its columns, or b += const."""
            if node in self._col:
                for r, c in zip(rows, self._col[node], strict=True):
                    R.entry(r, c, -sign)
            else:
                self._b_const.append((rows, node, sign))

        # --- zero cones ----------------------------------------------------------------------
        nz0 = R.n
        self._eq_rows: list[tuple[np.ndarray, object]] = []  # P_i == source value
        self._track_dir_idx = None
        for i in var_nodes:
            for src in sources[i]:
                rows = R.take(d)
                point(rows, i, -1.0)  # b - A x = value - P_i
                if src == "base" and track:
                    self._track_dir_idx = np.array(
                        [R.entry(r, self._s, 0.0) for r in rows], dtype=int
                    )  # + s u on the right: A entry -u
                self._eq_rows.append((rows, src))
        # (10): sum_i G_i p_i == g, a dense block over the variable nodes.
        var_cols = np.concatenate([self._col[i] for i in var_nodes]) if var_nodes else \
            np.zeros(0, dtype=int)
        self._node_eq_rows = R.take(shape.n_node_eq)
        self._node_eq_idx = R.dense(self._node_eq_rows, var_cols)
        if R.n > nz0:
            cones.append(clarabel.ZeroConeT(R.n - nz0))

        # --- nonnegative cones ---------------------------------------------------------------
        nl0 = R.n
        if track:
            self._track_rows = R.take(2)  # s <= hi, -s <= -lo
            R.entry(self._track_rows[0], self._s, 1.0)
            R.entry(self._track_rows[1], self._s, -1.0)
            rows = R.take(2)  # s - a <= 0, -s - a <= 0
            R.entry(rows[0], self._s, 1.0)
            R.entry(rows[0], self._a, -1.0)
            R.entry(rows[1], self._s, -1.0)
            R.entry(rows[1], self._a, -1.0)
        self._hs = []  # (rows, triplet indices k x d) per free node
        if shape.n_halfspaces:
            for i in self.free:
                rows = R.take(shape.n_halfspaces)
                self._hs.append((rows, R.dense(rows, self._col[i])))
        self._planes = []  # (node, rows, triplet indices) per free node
        if shape.obstacle_slots:
            for i in self.free:
                rows = R.take(shape.planes_per_node)
                self._planes.append((i, rows, R.dense(rows, self._col[i])))
        # (9): sum_i G_i p_i <= g.
        self._node_in_rows = R.take(shape.n_node_ineq)
        self._node_in_idx = R.dense(self._node_in_rows, var_cols)
        if R.n > nl0:
            cones.append(clarabel.NonnegativeConeT(R.n - nl0))

        # --- second-order cones --------------------------------------------------------------
        self._constant_links = []  # links between two held nodes: checked, not solved
        for i in range(1, m):
            if i not in self._col and i - 1 not in self._col:
                self._constant_links.append(i)
                continue
            head = R.take(1)
            b_static.append((head, np.array([self.lengths[i - 1]])))
            tail = R.take(d)  # P_{i-1} - P_i
            point(tail, i - 1, 1.0)
            point(tail, i, -1.0)
            cones.append(clarabel.SecondOrderConeT(d + 1))
        self._soft_rows = None
        if shape.target == "soft":
            head = R.take(1)
            R.entry(head[0], self._t, -1.0)
            tail = R.take(d)  # target - P_{m-1}
            point(tail, m - 1, -1.0)
            self._soft_rows = tail
            cones.append(clarabel.SecondOrderConeT(d + 1))
        self._balls = []  # (node, head row, tail rows)
        if shape.obstacle_slots:
            for i in self.free:
                head = R.take(1)
                tail = R.take(d)  # centre - P_i
                point(tail, i, -1.0)
                self._balls.append((i, head[0], tail))
                cones.append(clarabel.SecondOrderConeT(d + 1))
        self.cones = cones
        self.n_rows = R.n

        # --- CSC structure, built once -------------------------------------------------------
        rows = np.asarray(R.rows, dtype=np.int64)
        cols = np.asarray(R.cols, dtype=np.int64)
        order = np.lexsort((rows, cols))
        self._triplet_vals = np.asarray(R.vals, dtype=float)
        self._pos = np.empty(len(order), dtype=np.int64)  # triplet -> CSC data position
        self._pos[order] = np.arange(len(order))
        indptr = np.zeros(n + 1, dtype=np.int64)
        np.cumsum(np.bincount(cols, minlength=n), out=indptr[1:])
        self.A = sp.csc_matrix(
            (self._triplet_vals[order].copy(), rows[order].copy(), indptr), shape=(R.n, n)
        )
        assert self.A.has_sorted_indices and self.A.nnz == len(order)
        self._P = sp.csc_matrix((n, n))
        self._b_static = np.zeros(R.n)
        for r, v in b_static:
            self._b_static[r] = v
        if self._track_dir_idx is not None:
            self._track_dir_pos = self._pos[self._track_dir_idx]
        self._hs_pos = [(r, self._pos[idx.ravel()]) for r, idx in self._hs]
        self._plane_pos = [(i, r, self._pos[idx.ravel()]) for i, r, idx in self._planes]
        self._node_eq_pos = self._pos[self._node_eq_idx.ravel()]
        self._node_in_pos = self._pos[self._node_in_idx.ravel()]

        self.reset_constraints()
        self._solver = None
        if n:
            # Representative numbers for Clarabel's equilibration, which a data update keeps:
            # unit parameter rows and a unit field (a zero row would be scaled up by 1e4).
            self._fill_A_representative()
            self._solver = self._new_solver(np.ones(n), self._b_static.copy())
        DirectNodeProblem.builds += 1

    # --- parameters ------------------------------------------------------------------------------
    def reset_constraints(self) -> None:
        """Make every optional constraint slot inactive."""
        sh = self.shape
        m, d = sh.n_nodes, sh.dim
        self._hs_A = np.zeros((sh.n_halfspaces, d))
        self._hs_h = np.ones(sh.n_halfspaces)
        self._ball_center = np.zeros((m, d))
        self._ball_radius = np.full(m, INACTIVE_RADIUS)
        self._plane_normal = np.zeros((m, sh.planes_per_node, d))
        self._plane_offset = np.ones((m, sh.planes_per_node))
        self._reset_node_rows()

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
        self._hs_A, self._hs_h = A, h

    def set_local(self, ball_center, ball_radius, plane_normal, plane_offset) -> None:
        """Local obstacle constraints (from :func:`catenary_pin.obstacles.local_constraints`)."""
        sh = self.shape
        if not sh.obstacle_slots:
            raise InvalidArgumentError("set_local", "the problem shape has no obstacle slots")
        m, d, k = sh.n_nodes, sh.dim, sh.planes_per_node
        self._ball_center = np.asarray(ball_center, dtype=float).reshape(m, d)
        radius = np.asarray(ball_radius, dtype=float).reshape(m)
        self._ball_radius = np.minimum(radius, INACTIVE_RADIUS)
        self._plane_normal = np.asarray(plane_normal, dtype=float).reshape(m, k, d)
        self._plane_offset = np.asarray(plane_offset, dtype=float).reshape(m, k)

    def violation(self, nodes: np.ndarray) -> float:
        """Largest violation of the half-spaces and local constraints by ``nodes`` at the free
        nodes (where they apply) and of the node constraints; at most 0 when all hold."""
        free = list(self.free)
        P = np.asarray(nodes, dtype=float)[free]
        hs = (self._hs_A, self._hs_h) if self.shape.n_halfspaces else None
        local = None
        if self.shape.obstacle_slots:
            local = (self._ball_center[free], self._ball_radius[free], self._plane_normal[free],
                     self._plane_offset[free])
        return max(slot_violation(P, hs, local),
                   node_slot_violation(np.asarray(nodes, dtype=float), *self.node_rows()))

    # --- assembly --------------------------------------------------------------------------------
    def _new_solver(self, q: np.ndarray, b: np.ndarray):
        DirectNodeProblem.solver_builds += 1
        return clarabel.DefaultSolver(self._P, q, self.A, b, self.cones, _settings())

    def _fill_A_representative(self) -> None:
        d = self.shape.dim
        data = self.A.data
        if self._track_dir_idx is not None:
            data[self._track_dir_pos] = -1.0 / np.sqrt(d)
        for _, pos in self._hs_pos:
            data[pos] = 1.0 / np.sqrt(d)
        for _, _, pos in self._plane_pos:
            data[pos] = 1.0 / np.sqrt(d)
        data[self._node_eq_pos] = 1.0 / np.sqrt(d)
        data[self._node_in_pos] = 1.0 / np.sqrt(d)

    def _fill_A(self, track_direction: np.ndarray | None) -> None:
        data = self.A.data  # values only: indices and indptr never change
        if self._track_dir_idx is not None:
            data[self._track_dir_pos] = -track_direction
        for _, pos in self._hs_pos:
            data[pos] = self._hs_A.ravel()
        for i, _, pos in self._plane_pos:
            data[pos] = self._plane_normal[i].ravel()
        var = self._var_nodes
        for kind, pos in (("eq", self._node_eq_pos), ("in", self._node_in_pos)):
            if len(pos):
                G = self._node_G[kind][:, var, :]
                data[pos] = G.reshape(len(self._node_g[kind]), -1).ravel()

    def _fill_b(self, const: dict, pts: dict, base, target, lo: float, hi: float) -> np.ndarray:
        b = self._b_static.copy()
        for rows, node, sign in self._b_const:
            b[rows] += sign * const[node]
        for rows, src in self._eq_rows:
            b[rows] = self._source_value(src, base, target, pts)
        if self._s is not None:
            b[self._track_rows] = hi, -lo
        if self._soft_rows is not None:
            b[self._soft_rows] += target
        for rows, _ in self._hs_pos:
            b[rows] = self._hs_h
        for i, rows, _ in self._plane_pos:
            b[rows] = self._plane_offset[i]
        for i, head, tail in self._balls:
            b[head] = self._ball_radius[i]
            b[tail] += self._ball_center[i]
        for kind, rows in (("eq", self._node_eq_rows), ("in", self._node_in_rows)):
            if len(rows):
                g = self._node_g[kind].copy()
                for i, p in const.items():  # held nodes' terms move to the right-hand side
                    g -= self._node_G[kind][:, i, :] @ p
                b[rows] = g
        return b

    def _source_value(self, src, base, target, fixed_pts):
        if src == "base":
            return base
        if src == "target":
            return target
        return fixed_pts[("fixed", src[1])]

    # --- solve -----------------------------------------------------------------------------------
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
        backend: str = "clarabel",
    ) -> NodeSolution:
        sh = self.shape
        m, d = sh.n_nodes, sh.dim
        C = np.asarray(field, dtype=float).reshape(m, d)
        base = np.asarray(base, dtype=float).reshape(d)
        target = np.zeros(d) if target is None else np.asarray(target, dtype=float).reshape(d)
        pts = {}
        for k in sh.fixed:
            if fixed is None or k not in fixed:
                raise InvalidArgumentError("fixed", f"no point given for fixed node {k}")
            pts[("fixed", k)] = np.asarray(fixed[k], dtype=float).reshape(d)
        u = None
        lo = hi = 0.0
        if sh.base == "track":
            if track_direction is None:
                raise InvalidArgumentError("track_direction", "required for a track base")
            u = np.asarray(track_direction, dtype=float).reshape(d)
            lo, hi = (float(np.clip(v, -TRACK_LIMIT, TRACK_LIMIT)) for v in track_bounds)
        const = {i: self._source_value(src, base, target, pts) for i, src in self._held.items()}

        t0 = time.perf_counter()
        for i in self._constant_links:  # both ends held: a fact, not a constraint to solve
            gap = np.linalg.norm(const[i] - const[i - 1]) - self.lengths[i - 1]
            if gap > _CONSTANT_LINK_TOL * max(1.0, self.lengths[i - 1]):
                return NodeSolution("infeasible", None, None, np.nan, np.nan,
                                    time.perf_counter() - t0, BACKEND,
                                    f"{BACKEND}: link {i} between held nodes is too short")
        if not self.n_variables and node_slot_violation(
                np.array([const[i] for i in range(m)]), *self.node_rows()) > \
                _CONSTANT_LINK_TOL * max(1.0, float(self.lengths.sum())):
            return NodeSolution("infeasible", None, None, np.nan, np.nan,
                                time.perf_counter() - t0, BACKEND,
                                f"{BACKEND}: held nodes violate a node constraint")
        message = ""
        x = np.zeros(0)
        if self.n_variables:
            q = np.zeros(self.n_variables)
            for i, cols in self._col.items():
                q[cols] = C[i]
            if self._a is not None:
                q[self._a] = float(centring)
            if self._t is not None:
                q[self._t] = float(soft_weight)
            self._fill_A(u)
            b = self._fill_b(const, pts, base, target, lo, hi)
            try:
                sol = self._run(q, b)
            except Exception as e:  # a backend crash must not take a tracking run down
                return NodeSolution("solver_error", None, None, np.nan, np.nan,
                                    time.perf_counter() - t0, BACKEND,
                                    f"{BACKEND}: {type(e).__name__}: {e}")
            status = str(sol.status)
            if status in ("PrimalInfeasible", "AlmostPrimalInfeasible"):
                return NodeSolution("infeasible", None, None, np.nan, np.nan,
                                    time.perf_counter() - t0, BACKEND, f"{BACKEND}: {status}")
            if status not in ("Solved", "AlmostSolved"):
                return NodeSolution("solver_error", None, None, np.nan, np.nan,
                                    time.perf_counter() - t0, BACKEND,
                                    f"{BACKEND}: status {status}")
            if status == "AlmostSolved":
                message = f"{BACKEND}: almost_solved"
            x = np.asarray(sol.x, dtype=float)
        dt = time.perf_counter() - t0

        nodes = np.empty((m, d))
        for i, cols in self._col.items():
            nodes[i] = x[cols]
        for i, p in const.items():
            nodes[i] = p
        slack = self.lengths - np.linalg.norm(np.diff(nodes, axis=0), axis=1)
        s = float(x[self._s]) if self._s is not None else 0.0
        objective = float(np.sum(C * nodes))
        if self._t is not None:
            objective += float(soft_weight) * float(np.linalg.norm(nodes[-1] - target))
        if self._s is not None:
            objective += float(centring) * abs(s)
        return NodeSolution("optimal", nodes, slack, s, objective, dt, BACKEND, message)

    def _run(self, q: np.ndarray, b: np.ndarray):
        solver = self._solver
        if self.in_place_update and solver is not None and solver.is_data_update_allowed():
            solver.update(q=q, b=b, A=self.A.data)
        else:
            solver = self._solver = self._new_solver(q, b)
        return solver.solve()
