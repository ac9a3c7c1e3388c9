"""What fixes a node problem's structure (:class:`ProblemShape`), what a solve returns
(:class:`NodeSolution`), and the interface every node-problem backend implements
(:class:`NodeProblemBackend`)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import numpy as np


@dataclass(frozen=True)
class ProblemShape:
    """Everything that fixes the structure of the cvxpy problem (not its numbers).

    ``target``: ``"equal"`` (the last node is the target, Remark 5's exact mode), ``"soft"``
    (the distance to the target is a cost, (15)) or ``"free"`` (Lemma 1).
    ``base``: ``"fixed"`` or ``"track"`` (the first node slides on a line: the cart, (19)-(22)).
    ``fixed``: indices of other nodes held at given points (the wrist for a full pose, Section 2.4;
    the held nodes of the admissibility fallback).
    ``n_node_eq``, ``n_node_ineq``: rows of general linear equalities and inequalities on the
    nodes (the paper's (10) and (9), :class:`~catenary_pin.nodes.constraints.NodeConstraint`).
    """

    dim: int
    lengths: tuple[float, ...]
    target: str = "equal"
    base: str = "fixed"
    fixed: tuple[int, ...] = ()
    n_halfspaces: int = 0
    obstacle_slots: bool = False
    planes_per_node: int = 2
    n_node_eq: int = 0
    n_node_ineq: int = 0

    @property
    def n_nodes(self) -> int:
        return len(self.lengths) + 1

    @property
    def free(self) -> tuple[int, ...]:
        """Nodes the solver moves: all but a fixed base, the held nodes and an equality target."""
        held = set(self.fixed)
        if self.base == "fixed":
            held.add(0)
        if self.target == "equal":
            held.add(self.n_nodes - 1)
        return tuple(i for i in range(self.n_nodes) if i not in held)


@dataclass
class NodeSolution:
    status: str  # "optimal", "infeasible", "solver_error"
    nodes: np.ndarray | None
    link_slack: np.ndarray | None
    track: float
    objective: float
    solve_time: float
    backend: str
    message: str = ""
    #: Which step of the admissibility loop gave it: "common" (beta = 0), "proposition4",
    #: "remark2" or "held_nodes" (:mod:`catenary_pin.nodes.split`); "" outside the loop.
    stage: str = ""
    #: The intermediate nodes the held-node fallback held, with their points.
    held: dict | None = None



class NodeProblemBackend(Protocol):
    """A node problem of one shape, built once and re-solved with new numbers.

    Implemented by :class:`~catenary_pin.nodes.cvxpy_problem.NodeProblem` (cvxpy, DPP),
    :class:`~catenary_pin.nodes.clarabel_problem.DirectNodeProblem` (Clarabel without cvxpy) and
    :class:`~catenary_pin.nodes.backends.WithFallback`.
    """

    shape: ProblemShape
    lengths: np.ndarray

    def reset_constraints(self) -> None: ...

    def set_halfspaces(self, normals: np.ndarray, offsets: np.ndarray) -> None: ...

    def set_local(self, ball_center, ball_radius, plane_normal, plane_offset) -> None: ...

    def set_node_constraints(self, G_eq: np.ndarray, g_eq: np.ndarray, G_in: np.ndarray,
                             g_in: np.ndarray) -> None: ...

    def violation(self, nodes: np.ndarray) -> float: ...

    def solve(self, field: np.ndarray, base: np.ndarray, target: np.ndarray | None = None,
              **kw) -> NodeSolution: ...
