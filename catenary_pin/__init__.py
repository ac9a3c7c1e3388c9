"""catenary_pin: whole-arm inverse kinematics by convex programming (the catenary method).

Joints are point masses in a fictitious field; link lengths are relaxed to balls, so IK becomes a
small second-order cone program whose optimum, with suitable fields, has every link stretched.
Importing the package does not import meshcat: the viewer loads only when asked for.
"""

from catenary_pin import _interrupt  # noqa: F401 - first: Ctrl-C while a command line imports
from catenary_pin.errors import (
    CatenaryError,
    ConcurrentUseError,
    InvalidArgumentError,
    RobotNotFoundError,
    SolverError,
    UnknownBackendError,
    UnsupportedStructureError,
    URDFError,
)
from catenary_pin.ik.batch import BatchResult, solve_srs_batch
from catenary_pin.ik.options import IKOptions
from catenary_pin.ik.result import IKResult
from catenary_pin.ik.solver import IKSolver, solve_ik
from catenary_pin.nodes.backends import available_backends
from catenary_pin.nodes.constraints import HalfSpace, NodeConstraint
from catenary_pin.obstacles.shapes import Box, Capsule, ConvexMesh, Sphere
from catenary_pin.robots.model import BUNDLED, Robot, load_robot

__all__ = [
    "BUNDLED",
    "BatchResult",
    "Box",
    "Capsule",
    "CatenaryError",
    "ConcurrentUseError",
    "ConvexMesh",
    "HalfSpace",
    "IKOptions",
    "IKResult",
    "IKSolver",
    "InvalidArgumentError",
    "NodeConstraint",
    "Robot",
    "RobotNotFoundError",
    "SolverError",
    "Sphere",
    "URDFError",
    "UnknownBackendError",
    "UnsupportedStructureError",
    "available_backends",
    "load_robot",
    "solve_ik",
    "solve_srs_batch",
]
__version__ = "0.1.0"
