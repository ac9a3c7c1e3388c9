"""Convex backends, dispatched by name, with a fallback when one fails numerically."""

from __future__ import annotations

import warnings

import cvxpy as cp

from .errors import UnknownBackendError

# One entry per backend: cvxpy solver name and the options we pass.
_BACKENDS = {
    "clarabel": (cp.CLARABEL, {}),
    "scs": (cp.SCS, {"eps_abs": 1e-9, "eps_rel": 1e-9, "max_iters": 200000}),
}
FALLBACK = {"clarabel": "scs", "scs": "clarabel"}
_INFEASIBLE = {cp.INFEASIBLE, cp.INFEASIBLE_INACCURATE}


def available_backends() -> list[str]:
    installed = set(cp.installed_solvers())
    return [name for name, (solver, _) in _BACKENDS.items() if solver in installed]


def _solve_once(problem: cp.Problem, name: str) -> tuple[str, str]:
    solver, opts = _BACKENDS[name]
    try:
        with warnings.catch_warnings():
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
    if backend not in _BACKENDS:
        raise UnknownBackendError(
            f"unknown backend {backend!r}; available: {', '.join(_BACKENDS)}"
        )
    status, message = _solve_once(problem, backend)
    if status != "solver_error":
        return status, backend, message
    fb = FALLBACK[backend]
    status2, message2 = _solve_once(problem, fb)
    return status2, fb, f"{message}; fallback {message2 or 'succeeded'}"
