"""The outcome of a tracking run: :class:`TrackResult`, its summary numbers and its JSON form.

A run is a list of *step dicts* (one per sample of the path) plus a description of the robot.
Every scenario fills the same keys, so that writers, plots and viewers need not know which
scenario produced the run:

``index``, ``target_position`` ([x, y, z] or None), ``target_rotation`` (3x3 or None),
``q`` (list of ``nq`` floats), ``nodes`` (list of [x, y, z]), ``ee_position`` ([x, y, z], by
Pinocchio FK of ``q``), ``status``, ``success``, ``solved`` (False for the configurations
that were interpolated, not solved), ``message``, ``position_error``, ``orientation_error``
(NaN/None where no attitude is set), ``solve_time_s``.

Scenarios add their own keys (the cart's ``plane_offset``, the Delta's ``angles``,
``platform_position``, ``elbows``, ``base_joints``, ``attachments``).
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

__all__ = ["TrackResult", "json_safe", "joint_steps", "percentile"]

INTERPOLATED = "interpolated"
"""Status of a fast-mode step: a joint-space interpolation, not a solve (counts as a success)."""


def json_safe(value: Any) -> Any:
    """``value`` with numpy types turned into Python ones and NaN/inf floats into None."""
    if isinstance(value, dict):
        return {str(k): json_safe(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [json_safe(v) for v in value]
    if isinstance(value, np.ndarray):
        return json_safe(value.tolist())
    if isinstance(value, (bool, np.bool_)):
        return bool(value)
    if isinstance(value, (int, np.integer)):
        return int(value)
    if isinstance(value, (float, np.floating)):
        v = float(value)
        return v if math.isfinite(v) else None
    if hasattr(value, "__fspath__"):
        return str(value)
    return value


def percentile(values, q: float) -> float:
    """``q``-th percentile of ``values`` (NaN when empty)."""
    v = np.asarray([x for x in values if x is not None and math.isfinite(x)], dtype=float)
    return float(np.percentile(v, q)) if v.size else math.nan


def _max(values) -> float:
    v = [x for x in values if x is not None and math.isfinite(x)]
    return float(max(v)) if v else math.nan


def joint_steps(qs: list[np.ndarray], model=None) -> np.ndarray:
    """Largest joint change (infinity norm) between consecutive configurations.

    With a Pinocchio ``model`` the change is ``pin.difference`` (right for continuous joints
    stored as cos/sin pairs), otherwise the plain difference.
    """
    if len(qs) < 2:
        return np.zeros(0)
    if model is None:
        d = np.diff(np.asarray(qs, dtype=float), axis=0)
        return np.max(np.abs(d), axis=1)
    import pinocchio as pin

    return np.array([np.max(np.abs(pin.difference(model, a, b)))
                     for a, b in zip(qs[:-1], qs[1:], strict=True)])


@dataclass
class TrackResult:
    """A tracking run: what the CLI prints and writes, and what a viewer takes.

    Attributes:
        scenario: scenario name (``"ellipse"``, ``"cart"``, ``"delta"``...).
        robot: ``{"name", "urdf", "ee_frame", "nq"}`` plus ``kind`` and ``reach`` when known.
        steps: the step dicts (see the module docstring), in path order.
        summary: the summary numbers (see :meth:`compute_summary`, plus scenario numbers).
        options: the options the scenario ran with (JSON-safe).
        extra: further top-level JSON members (``geometry`` of the Delta, ``ellipse``...).
        model: the :class:`catenary_pin.Robot` (None for the Delta); not serialised.
        clearance: the run's clearance function of a configuration, or None.
    """

    scenario: str
    robot: dict
    steps: list[dict] = field(default_factory=list)
    summary: dict = field(default_factory=dict)
    options: dict = field(default_factory=dict)
    extra: dict = field(default_factory=dict)
    model: Any = field(default=None, repr=False, compare=False)
    #: ``q -> clearance`` as the run reports it (scenarios with obstacles), for the checks of
    #: what is derived from the run (:func:`~catenary_pin.track.interpolate.interpolate`); not
    #: serialised.
    clearance: Any = field(default=None, repr=False, compare=False)

    # --- status -----------------------------------------------------------------------------
    @property
    def n_steps(self) -> int:
        return len(self.steps)

    @property
    def failures(self) -> list[dict]:
        return [s for s in self.steps if not s["success"]]

    @property
    def ok(self) -> bool:
        """True when every step succeeded."""
        return not self.failures

    def failure_message(self) -> str:
        """One line naming how many steps failed and why the first one did ('' if none)."""
        bad = self.failures
        if not bad:
            return ""
        first = bad[0]
        msg = first.get("message") or "(no message)"
        return (f"{len(bad)} of {self.n_steps} steps failed; first failure at step "
                f"{first['index']}: {first['status']}: {msg}")

    # --- numbers ----------------------------------------------------------------------------
    def compute_summary(self, **scenario_numbers) -> dict:
        """The common summary numbers, then ``scenario_numbers``; stored in ``summary``.

        Errors are taken over the steps the solver confirmed (status ``success``); failed steps
        are counted, not averaged in. Joint steps are over consecutive samples (all of them).
        Solve times are over the steps that were solved (``solved``; not the interpolated ones).
        """
        solved = [s for s in self.steps if s.get("solved", True)]
        good = [s for s in self.steps if s["status"] == "success"]
        qs = [np.asarray(s["q"], dtype=float) for s in self.steps]
        model = self.model.model if self.model is not None else None
        js = joint_steps(qs, model)
        times = [s["solve_time_s"] for s in solved]
        out = {
            "steps": self.n_steps,
            "succeeded": sum(bool(s["success"]) for s in self.steps),
            "failed": len(self.failures),
            "max_position_error": _max(s["position_error"] for s in good),
            "max_orientation_error": _max(s["orientation_error"] for s in good),
            "max_joint_step": float(js.max()) if js.size else math.nan,
            "median_joint_step": float(np.median(js)) if js.size else math.nan,
            "solve_time_median_s": percentile(times, 50),
            "solve_time_p95_s": percentile(times, 95),
            "solve_time_total_s": float(sum(times)),
        }
        out.update(scenario_numbers)
        self.summary = out
        return out

    # --- serialisation ------------------------------------------------------------------------
    def to_dict(self) -> dict:
        """The JSON document as Python objects (finite floats only; NaN/inf become None)."""
        doc = {"scenario": self.scenario, "robot": self.robot, "options": self.options,
               "steps": self.steps, "summary": self.summary}
        for k, v in self.extra.items():
            doc.setdefault(k, v)
        return json_safe(doc)

    def to_json(self, indent: int | None = None) -> str:
        """The JSON text of :meth:`to_dict` (strict: no NaN/Infinity tokens)."""
        return json.dumps(self.to_dict(), indent=indent, allow_nan=False)
