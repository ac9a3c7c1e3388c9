"""Convex constraints on the nodes: workspace half-spaces (Section 3.1, eq. (30)-(31)) and the
general linear equalities and inequalities of eq. (9)-(10) (:class:`NodeConstraint`).

One half-space type, :class:`HalfSpace`, everywhere: options, scenarios, trackers; it applies to
every free node. A :class:`NodeConstraint` names the nodes it binds (indices into
``robot.nodes(q)``). The node problems read them stacked (:func:`stack_halfspaces`,
:func:`stack_node_constraints`) into parameter slots.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from catenary_pin.errors import InvalidArgumentError
from catenary_pin.validate import as_array, as_points, embed3, frozen

#: Ball radius of a node that no obstacle constrains (finite so that solvers accept it).
INACTIVE_RADIUS = 1e6
#: Offset of an unused plane slot: the normal is zero, so the slot reads ``0 <= 1``.
INACTIVE_OFFSET = 1.0


@dataclass(frozen=True, eq=False)
class HalfSpace:
    r"""The set :math:`\{x : n^\top x \le o\}`, with ``normal`` scaled to unit length.

    A 2-D normal describes a half-plane (the paper's (30)); applied to 3-D points it is the vertical
    half-space ``(n_x, n_y, 0)``. A 3-D normal applied to 2-D points reads them as ``(x, y, 0)``.
    """

    normal: NDArray[np.float64]
    offset: float

    def __post_init__(self) -> None:
        n = as_array(self.normal, "normal", (None,))
        if n.shape[0] not in (2, 3):
            raise InvalidArgumentError("normal", f"must have 2 or 3 components, got {n.shape[0]}")
        if isinstance(self.offset, (bool, str, bytes, bytearray)):  # float() would read "7"
            raise InvalidArgumentError("offset", f"expected a number, got "
                                       f"{type(self.offset).__name__} {self.offset!r}")
        try:
            o = float(self.offset)
        except (TypeError, ValueError, OverflowError):
            problem = f"expected a number, got {self.offset!r}"
            raise InvalidArgumentError("offset", problem) from None
        if not math.isfinite(o):
            raise InvalidArgumentError("offset", "must be finite")
        norm = float(np.linalg.norm(n))
        if norm < 1e-12:
            raise InvalidArgumentError("normal", "is (numerically) zero")
        object.__setattr__(self, "normal", frozen(n / norm))
        object.__setattr__(self, "offset", o / norm)

    @property
    def dim(self) -> int:
        return int(self.normal.shape[0])

    def values(self, points: ArrayLike) -> NDArray[np.float64] | float:
        r""":math:`n^\top p - o` for one point ``(dim,)`` or many ``(k, dim)`` (<= 0 inside)."""
        p = np.asarray(points, dtype=float)
        single = p.ndim == 1
        p2 = as_points(p[None, :] if single else p, "points")
        n = self.normal
        if p2.shape[1] != n.shape[0]:
            # Pad the shorter side with zeros: planar points sit at z = 0, half-planes are vertical.
            p2, n = embed3(p2), embed3(n)
        v = p2 @ n - self.offset
        return float(v[0]) if single else v

    def contains(self, points: ArrayLike, tol: float = 0.0) -> NDArray[np.bool_] | bool:
        r"""Whether :math:`n^\top p \le o + tol` (a bool, or a bool array for ``(k, dim)``)."""
        v = self.values(points)
        return bool(v <= tol) if isinstance(v, float) else v <= tol

    def to_dict(self) -> dict[str, Any]:
        return {"type": "halfspace", "normal": self.normal.tolist(), "offset": self.offset}

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, HalfSpace):
            return NotImplemented
        return self.to_dict() == other.to_dict()

    def __hash__(self) -> int:
        return hash(repr(self.to_dict()))


def halfplane(a: float, b: float, c: float) -> HalfSpace:
    r"""The paper's (30): :math:`\{(x, y) : a x + b y + c \le 0\}` as a normalised half-space."""
    return HalfSpace([a, b], -c)


def halfspace_from_dict(data: dict[str, Any]) -> HalfSpace:
    try:
        return HalfSpace(data["normal"], data["offset"])
    except (KeyError, TypeError):
        raise InvalidArgumentError("data", "expected {'normal': [...], 'offset': o}") from None


def halfspace_violation(nodes: ArrayLike, halfspaces: Iterable[HalfSpace]) -> float:
    r""":math:`\max_{i,j} (n_j^\top p_i - o_j)`: <= 0 when every node is in every half-space.

    Since the admissible region (30) is convex, nodes inside it keep the whole links inside
    (constraint (31)); ``-inf`` when there are no half-spaces.
    """
    P = as_points(nodes, "nodes")
    worst = -math.inf
    for h in halfspaces:
        if not isinstance(h, HalfSpace):
            raise InvalidArgumentError("halfspaces", f"expected HalfSpace, got {type(h).__name__}")
        worst = max(worst, float(np.max(h.values(P))))
    return worst



def as_halfspaces(value) -> tuple[HalfSpace, ...]:
    """Half-spaces from :class:`HalfSpace` objects or ``(normal, offset)`` pairs, each meaning
    ``normal . x <= offset``; the error names the entry that is wrong."""
    if value is None:
        return ()
    if isinstance(value, HalfSpace) or (hasattr(value, "normal") and hasattr(value, "offset")):
        raise InvalidArgumentError("halfspaces", "expected a list of half-spaces, got one "
                                   "half-space (wrap it in a list)")
    if isinstance(value, (str, bytes)) or not hasattr(value, "__iter__"):
        raise InvalidArgumentError("halfspaces", f"expected a list of (normal, offset), got "
                                   f"{type(value).__name__}")
    out = []
    for k, h in enumerate(value):
        if isinstance(h, HalfSpace):
            out.append(h)
            continue
        if hasattr(h, "normal") and hasattr(h, "offset"):
            n, o = h.normal, h.offset
        else:
            try:
                n, o = h
            except (TypeError, ValueError, OverflowError):
                raise InvalidArgumentError(f"halfspaces[{k}]",
                                           "expected (normal, offset)") from None
        try:
            out.append(HalfSpace(n, o))
        except InvalidArgumentError as e:
            raise InvalidArgumentError(f"halfspaces[{k}].{e.argument}", e.problem) from None
    return tuple(out)


def stack_halfspaces(halfspaces) -> tuple[np.ndarray, np.ndarray]:
    """Normals ``(k, 3)`` (2-D normals padded with a zero) and offsets ``(k,)``."""
    normals = np.zeros((len(halfspaces), 3))
    for i, h in enumerate(halfspaces):
        normals[i, : h.dim] = h.normal
    return normals, np.array([h.offset for h in halfspaces], dtype=float)


def slot_violation(P: np.ndarray, hs=None, local=None) -> float:
    """Largest violation by the free nodes ``P`` of the stacked half-spaces ``hs = (A, h)`` and of
    the local slots ``local = (centres, radii, normals, offsets)``; at most 0 when all hold."""
    worst = -np.inf
    if len(P) == 0:  # every node held (a one-link stretch between two held nodes)
        return worst
    if hs is not None and len(hs[1]):
        worst = max(worst, float(np.max(P @ hs[0].T - hs[1])))
    if local is not None:
        centres, radii, normals, offsets = local
        d = np.linalg.norm(P - centres, axis=1) - radii
        planes = np.einsum("nkd,nd->nk", normals, P) - offsets
        worst = max(worst, float(np.max(d)), float(np.max(planes)))
    return worst


KINDS = ("<=", ">=", "==")


@dataclass(frozen=True, eq=False)
class NodeConstraint:
    r"""One row of the paper's (9) or (10): :math:`\sum_j n_j^\top p_{k_j} \;(\le, \ge, =)\; o`.

    ``node`` is one node index ``k`` (into ``robot.nodes(q)``: 0 is the base, -1 or ``n_nodes - 1``
    the tip) with a ``normal`` of 2 or 3 components, or a tuple of indices with one normal row
    per node (a coupling constraint such as "node 2 and node 5 at the same height"). Normals are
    in the world frame (a 2-D normal reads as ``(n_x, n_y, 0)``, as for :class:`HalfSpace`); for a
    planar chain they are restricted to its motion plane. Examples::

        NodeConstraint(3, (0, 0, 1), 0.5, "==")      # node 3 at height 0.5
        NodeConstraint(2, (1, 0), 4.0, "<=")          # node 2's x at most 4
        NodeConstraint((1, 2), [(0, 0, 1), (0, 0, -1)], 0.0, "==")  # nodes 1, 2 level

    A ``">="`` row is stored as ``"<="`` with the signs flipped. Numbers are kept as given (not
    normalised): ``offset`` is in the units of the robot.
    """

    node: int | tuple[int, ...]
    normal: NDArray[np.float64]
    offset: float
    kind: str = "<="

    def __post_init__(self) -> None:
        single = not isinstance(self.node, (tuple, list, np.ndarray))
        nodes = (self.node,) if single else tuple(self.node)
        if not nodes:
            raise InvalidArgumentError("node", "names no node")
        for k in nodes:
            if isinstance(k, bool) or not isinstance(k, (int, np.integer)):
                raise InvalidArgumentError("node", f"expected node indices (int), got {k!r}")
        if len(set(int(k) for k in nodes)) != len(nodes):
            raise InvalidArgumentError("node", f"repeats a node: {nodes}")
        n = as_array(self.normal, "normal", (None,) if single else (len(nodes), None))
        n = n.reshape(len(nodes), -1)
        if n.shape[1] not in (2, 3):
            raise InvalidArgumentError("normal", f"must have 2 or 3 components, got {n.shape[1]}")
        if not np.any(n):
            raise InvalidArgumentError("normal", "is zero: the constraint binds nothing")
        if self.kind not in KINDS:
            raise InvalidArgumentError("kind", f"must be one of {KINDS}, got {self.kind!r}")
        if isinstance(self.offset, (bool, str, bytes, bytearray)):  # float() would read "7"
            raise InvalidArgumentError("offset", f"expected a number, got "
                                       f"{type(self.offset).__name__} {self.offset!r}")
        try:
            o = float(self.offset)
        except (TypeError, ValueError, OverflowError):
            raise InvalidArgumentError("offset",
                                       f"expected a number, got {self.offset!r}") from None
        if not math.isfinite(o):
            raise InvalidArgumentError("offset", "must be finite")
        if self.kind == ">=":
            n, o = -n, -o
            object.__setattr__(self, "kind", "<=")
        object.__setattr__(self, "node", tuple(int(k) for k in nodes))
        object.__setattr__(self, "normal", frozen(embed3(n)))
        object.__setattr__(self, "offset", o)

    @property
    def equality(self) -> bool:
        return self.kind == "=="

    def resolved(self, n_nodes: int) -> tuple[int, ...]:
        """The node indices with negative ones counted from the end (-1: the tip)."""
        out = tuple(k + n_nodes if k < 0 else k for k in self.node)
        bad = [k for k, r in zip(self.node, out, strict=True) if not 0 <= r < n_nodes]
        if bad:
            raise InvalidArgumentError("node_constraints", f"node {bad[0]} out of range for a "
                                       f"robot with {n_nodes} nodes")
        return out

    def residual(self, nodes: ArrayLike) -> float:
        r""":math:`\sum_j n_j^\top p_{k_j} - o` for the node points ``(n_nodes, 2 or 3)`` (a 2-D
        point reads as ``(x, y, 0)``)."""
        P = embed3(as_points(nodes, "nodes"))
        idx = self.resolved(len(P))
        return float(np.sum(self.normal * P[list(idx)]) - self.offset)

    def violation(self, nodes: ArrayLike) -> float:
        """How far ``nodes`` are outside (``|residual|`` for an equality; 0 or less: satisfied)."""
        v = self.residual(nodes)
        return abs(v) if self.equality else v

    def to_dict(self) -> dict[str, Any]:
        return {"type": "node_constraint", "node": list(self.node),
                "normal": self.normal.tolist(), "offset": self.offset, "kind": self.kind}

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, NodeConstraint):
            return NotImplemented
        return self.to_dict() == other.to_dict()

    def __hash__(self) -> int:
        return hash(repr(self.to_dict()))


def as_node_constraints(value, n_nodes: int | None = None) -> tuple[NodeConstraint, ...]:
    """Node constraints from :class:`NodeConstraint` objects or ``(node, normal, offset[, kind])``
    tuples; with ``n_nodes`` the indices are checked against the robot."""
    if value is None:
        return ()
    if isinstance(value, NodeConstraint):
        raise InvalidArgumentError("node_constraints", "expected a list of node constraints, got "
                                   "one (wrap it in a list)")
    if isinstance(value, (str, bytes, dict)) or not hasattr(value, "__iter__"):
        raise InvalidArgumentError("node_constraints", "expected a list of NodeConstraint, got "
                                   f"{type(value).__name__}")
    out = []
    for k, c in enumerate(value):
        try:
            if not isinstance(c, NodeConstraint):
                if isinstance(c, dict):
                    c = NodeConstraint(c["node"], c["normal"], c["offset"], c.get("kind", "<="))
                else:
                    c = NodeConstraint(*c)
            if n_nodes is not None:
                c.resolved(n_nodes)
        except InvalidArgumentError as e:
            raise InvalidArgumentError(f"node_constraints[{k}].{e.argument}", e.problem) from None
        except (TypeError, ValueError, KeyError):
            raise InvalidArgumentError(f"node_constraints[{k}]", "expected NodeConstraint or "
                                       "(node, normal, offset[, kind])") from None
        out.append(c)
    return tuple(out)


def node_constraint_violation(nodes: ArrayLike, constraints) -> float:
    """The largest violation of ``constraints`` by the node points (``-inf`` when none)."""
    return max((c.violation(nodes) for c in constraints), default=-math.inf)


def stack_node_constraints(constraints, m: int, dim: int, n_robot: int, plane=None):
    """The constraints that bind only nodes ``0 .. m - 1`` of a node problem, as
    ``(G_eq (k, m, dim), g_eq, G_in (k', m, dim), g_in)``: row ``r`` reads
    ``sum_i G[r, i] . p_i (== or <=) g[r]``. ``plane`` (origin, ex, ey) restricts world normals to
    a problem in plane coordinates. Constraints on nodes past ``m`` (the tip of a full-pose
    problem, held outside it) are left to the final check on the FK nodes."""
    rows = {True: ([], []), False: ([], [])}
    for c in constraints:
        idx = c.resolved(n_robot)
        if max(idx) >= m:
            continue
        G = np.zeros((m, dim))
        g = c.offset
        for k, n in zip(idx, c.normal, strict=True):
            if plane is not None:
                G[k] += (n @ plane.ex, n @ plane.ey)
                g -= float(n @ plane.origin)
            else:
                G[k] += n[:dim] if dim == 2 else n
        rows[c.equality][0].append(G)
        rows[c.equality][1].append(g)

    def block(eq):
        G, g = rows[eq]
        return (np.array(G).reshape(len(G), m, dim), np.array(g, dtype=float))

    return (*block(True), *block(False))


def count_node_constraints(constraints, m: int, n_robot: int) -> tuple[int, int]:
    """How many equality and inequality rows :func:`stack_node_constraints` gives a problem of
    ``m`` nodes."""
    kept = [c for c in constraints if max(c.resolved(n_robot)) < m]
    return sum(c.equality for c in kept), sum(not c.equality for c in kept)


def node_slot_violation(P: np.ndarray, G_eq, g_eq, G_in, g_in) -> float:
    """Largest violation of stacked node constraints by all nodes ``P`` (held ones included: a
    held node outside its constraint makes the problem infeasible)."""
    worst = -np.inf
    if len(g_eq):
        worst = max(worst, float(np.max(np.abs(np.einsum("kid,id->k", G_eq, P) - g_eq))))
    if len(g_in):
        worst = max(worst, float(np.max(np.einsum("kid,id->k", G_in, P) - g_in)))
    return worst
