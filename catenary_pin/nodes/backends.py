"""One registry of node-problem backends: name -> :class:`Backend`, used for dispatch,
validation and error messages.

A backend says two things: whether the closed forms run where they are exact (the full-pose
elbow circle, :mod:`catenary_pin.nodes.elbow`; the free chain's equilibrium,
:mod:`catenary_pin.nodes.equilibrium`; the compiled S-R-S kernel), and which convex problem solves
the rest (a factory from a :class:`~catenary_pin.nodes.shape.ProblemShape`).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

from catenary_pin.errors import UnknownBackendError
from catenary_pin.nodes.shape import NodeProblemBackend, NodeSolution, ProblemShape


@dataclass(frozen=True)
class Backend:
    name: str
    description: str
    closed_forms: bool
    problem: Callable[[ProblemShape], NodeProblemBackend]


class WithFallback:
    """A primary problem with a second one of the same shape, built only if the primary fails
    numerically (the constraint values set so far are replayed on it)."""

    def __init__(self, primary: NodeProblemBackend,
                 make_fallback: Callable[[], NodeProblemBackend]):
        self.primary = primary
        self.shape = primary.shape
        self.lengths = primary.lengths
        self.fallback: NodeProblemBackend | None = None
        self._make_fallback = make_fallback
        self._calls: dict[str, tuple] = {}

    def _record(self, name: str, args: tuple) -> None:
        if name == "reset_constraints":
            self._calls.clear()
        self._calls[name] = args
        getattr(self.primary, name)(*args)

    def reset_constraints(self) -> None:
        self._record("reset_constraints", ())

    def set_halfspaces(self, normals, offsets) -> None:
        self._record("set_halfspaces", (normals, offsets))

    def set_local(self, *args) -> None:
        self._record("set_local", args)

    def set_node_constraints(self, *args) -> None:
        self._record("set_node_constraints", args)

    def node_rows(self):
        return self.primary.node_rows()

    def violation(self, nodes) -> float:
        return self.primary.violation(nodes)

    def solve(self, *args, **kw) -> NodeSolution:
        sol = self.primary.solve(*args, **kw)
        if sol.status != "solver_error":
            return sol
        if self.fallback is None:
            self.fallback = self._make_fallback()
        for name in ("reset_constraints", "set_halfspaces", "set_local", "set_node_constraints"):
            if name in self._calls:
                getattr(self.fallback, name)(*self._calls[name])
        sol2 = self.fallback.solve(*args, **kw)
        sol2.message = f"{sol.message}; fallback: {sol2.message or sol2.status}"
        return sol2


def _cvxpy(solver: str) -> Callable[[ProblemShape], NodeProblemBackend]:
    def make(shape: ProblemShape) -> NodeProblemBackend:
        from catenary_pin.nodes.cvxpy_problem import NodeProblem  # cvxpy loads on first use

        return NodeProblem(shape, solver)

    return make


def _direct(shape: ProblemShape) -> NodeProblemBackend:
    from catenary_pin.nodes.clarabel_problem import DirectNodeProblem

    return WithFallback(DirectNodeProblem(shape), lambda: _cvxpy("clarabel")(shape))


BACKENDS: dict[str, Backend] = {b.name: b for b in (
    Backend("auto", "closed forms where exact, else Clarabel without cvxpy (default)", True,
            _direct),
    Backend("closed_form", "closed forms where exact, else cvxpy + Clarabel", True,
            _cvxpy("clarabel")),
    Backend("clarabel_direct", "the SOCP assembled for Clarabel without cvxpy, cvxpy as "
            "fallback", False, _direct),
    Backend("clarabel", "cvxpy + Clarabel (DPP, compiled once per shape), SCS as fallback",
            False, _cvxpy("clarabel")),
    Backend("scs", "cvxpy + SCS, Clarabel as fallback", False, _cvxpy("scs")),
)}


def get_backend(name) -> Backend:
    """The registered backend ``name``; :class:`UnknownBackendError` lists the valid names."""
    backend = BACKENDS.get(name) if isinstance(name, str) else None
    if backend is None:
        raise UnknownBackendError(f"unknown backend {name!r}; available: {sorted(BACKENDS)}")
    return backend


def available_backends() -> list[str]:
    return sorted(BACKENDS)
