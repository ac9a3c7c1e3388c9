"""Joint-space interpolation between tracked samples (Section 2.1 of the paper).

The catenary solver answers one target at a time; a controller needs a trajectory. Between the
successful samples ``q_k`` (at times ``t_k = k``, one unit per sample) each joint follows the
monotone piecewise-cubic Hermite interpolant (PCHIP, Fritsch and Carlson 1980): continuous in
position and velocity, and, being monotone between samples, it never leaves the interval of two
consecutive samples, so it stays inside the joint limits those samples respect. Joints whose
Pinocchio configuration is not a plain angle (continuous joints, stored as cos/sin) are
interpolated in the tangent space, through ``pin.difference`` from the first sample.

Every interpolated configuration is then checked by Pinocchio FK against the path: the largest
distance from its end effector to the straight segment between the two samples' targets is
reported (``max_path_deviation``), as the paper's "fast" mode does.

Among obstacles the trajectory passes through every configuration the arm went through: a
sample that took several Proposition 5 steps records the intermediate ones (``via``), which
become knots between the two samples (the recorded samples alone would cut the corner the
tracker went around). Each configuration written is then checked with the run's own clearance
(:attr:`TrackResult.clearance`, the one its summary reports): ``min_clearance`` and the number
of configurations at or below ``margin`` (``colliding``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from catenary_pin.errors import InvalidArgumentError
from catenary_pin.track.result import TrackResult


@dataclass
class JointTrajectory:
    """``q`` (T, nq) at times ``t`` (T,) (sample k at t = k), with its velocities ``v`` (T, nv)."""

    t: np.ndarray
    q: np.ndarray
    v: np.ndarray
    per_interval: int
    max_path_deviation: float
    max_velocity_jump: float  # largest change of velocity across a sample (0: C1)
    min_clearance: float | None = None  # the run's clearance over every configuration
    colliding: int = 0  # configurations with a clearance at or below the run's margin

    def to_dict(self) -> dict:
        return {"per_interval": self.per_interval, "t": self.t.tolist(), "q": self.q.tolist(),
                "v": self.v.tolist(), "max_path_deviation": self.max_path_deviation,
                "max_velocity_jump": self.max_velocity_jump,
                "min_clearance": self.min_clearance, "colliding": self.colliding}


def interpolate(result: TrackResult, per_interval: int) -> JointTrajectory:
    """A C1 joint trajectory through the successful samples of ``result``, ``per_interval``
    configurations between two samples (``per_interval >= 1``)."""
    from scipy.interpolate import PchipInterpolator

    if isinstance(per_interval, bool) or not isinstance(per_interval, (int, np.integer)) \
            or per_interval < 1:
        raise InvalidArgumentError("interpolate", f"expected an integer >= 1, got "
                                   f"{per_interval!r}")
    robot = result.model
    if robot is None or not hasattr(robot, "model"):
        raise InvalidArgumentError("interpolate", f"scenario {result.scenario!r} has no serial "
                                   "robot to interpolate")
    good = [s for s in result.steps if s["success"]]
    if len(good) < 2:
        raise InvalidArgumentError("interpolate", "needs at least two successful samples")
    model = robot.model
    q0 = np.asarray(good[0]["q"], dtype=float)
    # Knots: each sample, after the configurations it passed through on its way (``via``, at
    # times spread between the previous sample and it).
    knots, times = [q0], [float(good[0]["index"])]
    for a, b in zip(good[:-1], good[1:], strict=True):
        via = (b.get("via") or []) if b["index"] == a["index"] + 1 else []
        ta, tb = float(a["index"]), float(b["index"])
        for j, qv in enumerate(via, start=1):
            knots.append(np.asarray(qv, dtype=float))
            times.append(ta + (tb - ta) * j / (len(via) + 1))
        knots.append(np.asarray(b["q"], dtype=float))
        times.append(tb)
    # Tangent coordinates from the first sample, accumulated step by step so that angles unwrap.
    d = [np.zeros(model.nv)]
    for a, b in zip(knots[:-1], knots[1:], strict=True):
        d.append(d[-1] + pin.difference(model, a, b))
    t_k = np.array([float(s["index"]) for s in good])
    t_knots = np.array(times)
    spline = PchipInterpolator(t_knots, np.array(d), axis=0)
    t = np.concatenate([np.linspace(a, b, per_interval + 1)[:-1]
                        for a, b in zip(t_knots[:-1], t_knots[1:], strict=True)]
                       + [t_knots[-1:]])
    D, V = spline(t), spline(t, 1)
    q = np.array([pin.integrate(model, q0, x) for x in D])
    # Deviation from the straight segment between the targets of the two samples around each t.
    targets = np.array([s.get("target_position") or s["ee_position"] for s in good], dtype=float)
    dev = 0.0
    for ti, qi in zip(t, q, strict=True):
        k = min(int(np.searchsorted(t_k, ti, side="right")) - 1, len(t_k) - 2)
        a, b = targets[k], targets[k + 1]
        p = robot.ee_pose(qi).translation
        u = b - a
        s_ = float(np.clip((p - a) @ u / (u @ u), 0.0, 1.0)) if u @ u > 0 else 0.0
        dev = max(dev, float(np.linalg.norm(p - (a + s_ * u))))
    inner = t_knots[1:-1]
    jump = float(np.max(np.abs(spline(inner - 1e-9, 1) - spline(inner + 1e-9, 1)))) \
        if len(inner) else 0.0
    traj = JointTrajectory(t, q, V, int(per_interval), dev, jump)
    if getattr(result, "clearance", None) is not None:
        margin = float((result.extra or {}).get("margin") or 0.0)
        c = np.array([result.clearance(qi) for qi in q])
        traj.min_clearance = float(c.min())
        traj.colliding = int(np.sum(c <= margin))
    return traj
