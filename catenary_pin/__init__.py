"""catenary_pin: whole-arm inverse kinematics by convex programming (the catenary method).

Joints are point masses in a fictitious field; link lengths are relaxed to balls, so IK becomes a
small second-order cone program whose optimum, with suitable fields, has every link stretched.
Importing the package does not import meshcat: the viewer loads only when asked for.
"""

from .errors import (
    CatenaryError,
    InvalidArgumentError,
    RobotNotFoundError,
    SolverError,
    UnknownBackendError,
    UnsupportedStructureError,
    URDFError,
)
from .ik import IKOptions, IKSolver, solve_ik
from .result import IKResult
from .robot import BUNDLED, Robot, load_robot

__all__ = [
    "BUNDLED",
    "CatenaryError",
    "IKOptions",
    "IKResult",
    "IKSolver",
    "InvalidArgumentError",
    "Robot",
    "RobotNotFoundError",
    "SolverError",
    "URDFError",
    "UnknownBackendError",
    "UnsupportedStructureError",
    "load_robot",
    "solve_ik",
]
__version__ = "0.1.0"
