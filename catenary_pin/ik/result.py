"""Results of a solve and the statuses they can end in."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

SUCCESS = "success"
INFEASIBLE = "infeasible"  # the relaxation has no solution: no configuration reaches the target
INADMISSIBLE = "inadmissible"  # feasible, no stretched (admissible) solution in beta's range
JOINT_LIMITS = "joint_limits"  # admissible node solutions exist, none decodes inside the limits
SOLVER_ERROR = "solver_error"  # every backend failed numerically
FK_MISMATCH = "fk_mismatch"  # decoding did not reproduce the target under Pinocchio FK
PARTIAL = "partial"  # obstacles: moved only part of the way towards the target (Proposition 5)
COLLISION = "collision"  # obstacles: no collision-free configuration found (or certified none)
SELF_COLLISION = "self_collision"  # obstacles, URDF geometry: two links of the robot collide
NOT_FOUND = "not_found"  # a sampled search (6-DOF position targets) found nothing: no certificate
STATUSES = (SUCCESS, INFEASIBLE, INADMISSIBLE, JOINT_LIMITS, SOLVER_ERROR, FK_MISMATCH, PARTIAL,
            COLLISION, SELF_COLLISION, NOT_FOUND)


@dataclass
class IKResult:
    """What a solve returns. ``q`` is always a valid Pinocchio configuration: the solution when
    ``success`` is true, otherwise the best attempt (or the previous configuration)."""

    q: np.ndarray
    nodes: np.ndarray | None
    success: bool
    status: str
    message: str = ""
    position_error: float = np.inf
    orientation_error: float = np.nan
    link_slack: np.ndarray | None = None
    error_bound: float = np.nan  # n * eps: end-effector error allowed by the activity test
    solve_time: float = 0.0
    beta: float = 0.0
    solves: int = 0
    backend: str = ""
    elbow_rotation: float = 0.0  # S-R-S: angle the limit search turned the elbow by
    refined: bool = False
    reached_fraction: float = 1.0  # obstacles: delta of Proposition 5
    # obstacles: smallest signed distance of the link capsules to the obstacles (coal), NaN when
    # the solver has no obstacles
    min_distance: float = np.nan
    extras: dict = field(default_factory=dict)

    def __bool__(self) -> bool:  # pragma: no cover - convenience
        return self.success

    def __repr__(self) -> str:
        """One line: the status, ``q`` rounded, the errors, the clearance with obstacles and the
        start of the message (the fields themselves hold everything)."""
        q = np.asarray(self.q, dtype=float)
        parts = [f"{self.status!r}", "q=[" + ", ".join(f"{x:.4g}" for x in q.ravel()) + "]",
                 f"position_error={self.position_error:.2e}"]
        if not math.isnan(self.orientation_error):
            parts.append(f"orientation_error={self.orientation_error:.2e}")
        if not math.isnan(self.min_distance):
            parts.append(f"min_distance={self.min_distance:.4g}")
        parts.append(f"solve_time={self.solve_time * 1e3:.3g} ms")
        if self.message:
            m = self.message if len(self.message) <= 60 else self.message[:57] + "..."
            parts.append(f"message={m!r}")
        return f"IKResult({', '.join(parts)})"

    def __getstate__(self):
        # Pickled and copied with the node points themselves, not the robot that computes them.
        state = dict(self.__dict__)
        if callable(state.get("_nodes")):
            state["_nodes"] = state["_nodes"]()
        return state


def _get_nodes(self):
    nodes = self.__dict__.get("_nodes")
    if callable(nodes):  # computed on first read (Pinocchio FK of q): the fast path skips it
        nodes = self.__dict__["_nodes"] = nodes()
    return nodes


def _set_nodes(self, value):
    self.__dict__["_nodes"] = value


# ``nodes`` stays a dataclass field (constructor, repr, replace) and may be given as a callable.
IKResult.nodes = property(_get_nodes, _set_nodes, doc="Node points of ``q`` (n_nodes, 3), or None.")


def compiled_success(**values) -> IKResult:
    """An :class:`IKResult` of a success without the dataclass constructor (the compiled paths,
    where the constructor would be a sixth of a full-pose solve): ``values`` (``nodes`` may be a
    callable, as for the constructor) and ``success``, ``status`` and ``extras`` (empty unless
    given) in the instance; every other field reads its default from the class, as a field of
    a plain default does once the dataclass is built."""
    res = object.__new__(IKResult)
    values["_nodes"] = values.pop("nodes")
    values["success"] = True
    values["status"] = SUCCESS
    if "extras" not in values:
        values["extras"] = {}
    res.__dict__ = values
    return res
