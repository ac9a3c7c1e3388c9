"""Section 2.5: actuator triples of :func:`catenary_pin.delta.sweep` (``n`` values per actuator
in ``[low, high]``), visited in a snake order so that consecutive triples differ by one grid
step; forward kinematics by the convex program, compared with the three-sphere solution. A
step succeeds when the program reports success and the platform is within ``tolerance`` of
the analytic position.
"""

from __future__ import annotations

import math

import numpy as np

from catenary_pin.errors import InvalidArgumentError
from catenary_pin.track.common import (
    Progress,
)
from catenary_pin.track.result import TrackResult
from catenary_pin.track.scenario import Scenario
from catenary_pin.validate import as_int, finite, positive


def _snake(angles: np.ndarray, values: np.ndarray) -> np.ndarray:
    """Reorder grid triples so that consecutive ones differ in one coordinate by one step."""
    idx = np.array([[int(np.argmin(np.abs(values - a))) for a in t] for t in angles])

    def key(ijk):
        i, j, k = ijk
        jj = j if i % 2 == 0 else -j
        kk = k if (i + j) % 2 == 0 else -k
        return (i, jj, kk)

    order = sorted(range(len(angles)), key=lambda m: key(tuple(idx[m])))
    return angles[order]


def run_delta(n: int = 5, low: float = 0.0, high: float = 0.6, tolerance: float = 1e-6,
              progress: bool = False) -> TrackResult:
    """Convex forward kinematics of the default Delta over a sweep of actuator angles.

    Args:
        n: grid values per actuator (the sweep has up to ``n**3`` triples).
        low, high: actuator angle range (rad).
        tolerance: largest accepted distance to the analytic platform position.
    """
    from catenary_pin.delta import DEFAULT_DELTA, DeltaForwardProblem, analytic_forward, sweep

    n = as_int("n", n, 1)
    low = finite(low, "low")
    high = finite(high, "high")
    if high < low:
        raise InvalidArgumentError("high", f"must be >= low ({low}), got {high}")
    tolerance = positive(tolerance, "tolerance")
    geom = DEFAULT_DELTA
    angles = _snake(sweep(geom, n, low, high), np.linspace(low, high, n))
    problem = DeltaForwardProblem(geom)
    out = TrackResult("delta", {"name": "delta", "urdf": None, "ee_frame": None, "nq": 3,
                                "kind": "delta", "length_unit": "m", "joint_unit": "rad"},
                      options={"n": n, "low": low, "high": high, "tolerance": tolerance})
    out.extra["geometry"] = {k: getattr(geom, k) for k in
                             ("base_radius", "platform_radius", "upper_arm", "lower_arm")}
    bar = Progress(len(angles), progress, "delta")
    failed = 0
    try:
        for i, a in enumerate(angles):
            res = problem.solve(a)
            try:
                ref = analytic_forward(geom, a)
            except InvalidArgumentError:
                ref = np.full(3, np.nan)
            status, message, ok = res.status, res.message, res.success
            if ok and not res.analytic_error <= tolerance:
                status, ok = "analytic_mismatch", False
                message = (f"convex platform is {res.analytic_error:.3g} m from the analytic "
                           f"one (> tolerance {tolerance:.3g})")
            failed += not ok
            out.steps.append({
                "index": i, "target_position": ref.tolist(), "target_rotation": None,
                "q": res.angles.tolist(), "nodes": res.attachments.tolist(),
                "ee_position": res.platform_position.tolist(), "status": status,
                "success": bool(ok), "solved": True, "message": message,
                "position_error": float(res.analytic_error), "orientation_error": math.nan,
                "solve_time_s": float(res.solve_time), "angles": res.angles.tolist(),
                "platform_position": res.platform_position.tolist(),
                "elbows": res.elbows.tolist(), "base_joints": res.base_joints.tolist(),
                "attachments": res.attachments.tolist(),
                "arm_tension": res.arm_tension.tolist(),
            })
            bar.update(ok, failed)
    finally:
        bar.close()
    errs = [s["position_error"] for s in out.steps if math.isfinite(s["position_error"])]
    tens = [min(s["arm_tension"]) for s in out.steps if s["success"]]
    out.compute_summary(
        max_error_vs_analytic=max(errs) if errs else math.nan,
        min_arm_tension=min(tens) if tens else math.nan,
    )
    return out


def _delta_args(p) -> None:
    p.add_argument("--n", type=int, default=5, help="grid values per actuator (default 5)")
    p.add_argument("--low", type=float, default=0.0, help="lowest actuator angle, rad")
    p.add_argument("--high", type=float, default=0.6, help="highest actuator angle, rad")
    p.add_argument("--tolerance", type=float, default=1e-6,
                   help="largest accepted error vs the analytic platform position (m)")


SCENARIO = Scenario("delta", run_delta,
                    "Delta robot: convex forward kinematics over an angle sweep (Section 2.5)",
                    _delta_args)
