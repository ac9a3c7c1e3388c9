"""Exceptions raised by catenary_pin.

Every error the toolkit raises on purpose derives from :class:`CatenaryError`, so that callers can
catch one type. The subclasses also derive from the matching built-in exception (``ValueError``,
``FileNotFoundError``...) so that generic handlers keep working.
"""

from __future__ import annotations


class CatenaryError(Exception):
    """Base class of every error raised by catenary_pin."""


class InvalidArgumentError(CatenaryError, ValueError):
    """An argument has the wrong type, shape or value (NaN, infinite, not a rotation...)."""

    def __init__(self, argument: str, problem: str):
        self.argument = argument
        self.problem = problem
        super().__init__(f"argument '{argument}': {problem}")


class RobotNotFoundError(CatenaryError, FileNotFoundError):
    """Neither a bundled robot, an example-robot-data robot nor an existing URDF file."""


class URDFError(CatenaryError, ValueError):
    """The URDF file exists but cannot be parsed into a serial chain."""


class UnsupportedStructureError(CatenaryError, ValueError):
    """The kinematic structure is not one the convex node problem can represent."""


class SolverError(CatenaryError, RuntimeError):
    """A convex backend failed and no fallback could solve the problem."""


class UnknownBackendError(CatenaryError, ValueError):
    """A backend name that catenary_pin does not offer."""


class ConcurrentUseError(CatenaryError, RuntimeError):
    """One solver called from two threads at once (its buffers are not shared safely)."""
