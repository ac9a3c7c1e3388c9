"""The IK layer: the :class:`IKSolver` facade, one strategy per robot kind, the shared context
(admissibility loop, finish, FK check, polish), results and the batch call."""

from catenary_pin.ik.options import IKOptions
from catenary_pin.ik.result import STATUSES, IKResult
from catenary_pin.ik.solver import IKSolver, solve_ik

__all__ = ["STATUSES", "IKOptions", "IKResult", "IKSolver", "solve_ik"]
