"""catenary_pin: whole-arm inverse kinematics by convex programming (the catenary method).

Joints are point masses in a fictitious field; link lengths are relaxed to balls, so IK becomes a
small second-order cone program whose optimum, with suitable fields, has every link stretched.
Importing the package does not import cvxpy, coal, scipy's spatial module, matplotlib, meshcat or
Dask: they load when a name that needs them is first used (:mod:`catenary_pin._lazy`).
"""

from catenary_pin import _interrupt  # noqa: F401 - first: Ctrl-C while a command line imports
from catenary_pin._lazy import lazy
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
from catenary_pin.ik.general_batch import solve_batch
from catenary_pin.ik.options import IKOptions
from catenary_pin.ik.result import IKResult
from catenary_pin.ik.solver import IKSolver, solve_ik
from catenary_pin.nodes.backends import available_backends
from catenary_pin.nodes.constraints import HalfSpace, NodeConstraint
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
    "solve_batch",
    "solve_ik",
    "solve_srs_batch",
]
__version__ = "0.1.0"

# coal and scipy load with the obstacle shapes, on first use (catenary_pin._lazy)
__getattr__, __dir__ = lazy(__name__, {name: "catenary_pin.obstacles.shapes"
                                       for name in ("Box", "Capsule", "ConvexMesh", "Sphere")})
