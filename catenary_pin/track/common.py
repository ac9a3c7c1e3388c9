"""What every scenario shares: option checks that name the option, the progress bar, the robot
argument, and the step dicts a :class:`~catenary_pin.track.result.TrackResult` holds."""

from __future__ import annotations

import math
import sys

import numpy as np

from catenary_pin.geometry import pose_error
from catenary_pin.robots.model import Robot, load_robot
from catenary_pin.validate import positive


def _rz(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def _ry(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def euler_zyz(phi: float, theta: float, psi: float) -> np.ndarray:
    """Rotation ``Rz(phi) Ry(theta) Rz(psi)`` (Z-Y-Z Euler angles, rad)."""
    return _rz(phi) @ _ry(theta) @ _rz(psi)


ELLIPSE_EULER_ZYZ = (0.0, math.pi / 2, 0.0)
"""The end-effector attitude of Section 4.2.2, as Z-Y-Z Euler angles."""


class Progress:
    """A tqdm bar on stderr (shown only after half a second), or nothing."""

    def __init__(self, total: int, enabled: bool, desc: str):
        self.bar = None
        if enabled:
            from tqdm import tqdm

            self.bar = tqdm(total=total, desc=desc, file=sys.stderr, delay=0.5, leave=False,
                            unit="step", dynamic_ncols=True)

    def update(self, ok: bool, failed: int) -> None:
        if self.bar is not None:
            if failed:
                self.bar.set_postfix(failed=failed, refresh=False)
            self.bar.update(1)

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()


def load(robot, tolerance=None) -> Robot:
    if isinstance(robot, Robot):
        return robot
    if tolerance is not None:
        tolerance = positive(tolerance, "tolerance")
    return load_robot(robot, tolerance=tolerance)


def robot_info(robot: Robot) -> dict:
    """The ``robot`` member of the JSON document."""
    prismatic = not robot.revolute.all()
    return {
        "name": robot.name,
        "urdf": str(robot.urdf),
        "ee_frame": robot.ee_frame,
        "nq": int(robot.nq),
        "kind": robot.kind,
        "reach": float(robot.reach),
        "approximate": bool(robot.approximate),
        "length_unit": "",
        "joint_unit": "rad or length" if prismatic else "rad",
    }


def fk_errors(robot: Robot, q, position, rotation) -> tuple[np.ndarray, float, float]:
    M = robot.ee_pose(q)
    pos, rot = pose_error(M, position, rotation)
    return np.asarray(M.translation, dtype=float), pos, math.nan if rotation is None else rot


def ik_step(robot: Robot, index: int, position, rotation, res) -> dict:
    """A step dict from an IKResult; errors and nodes are recomputed by Pinocchio FK.

    For scenario modules (the planar one): build ``TrackResult(name, robot_info(robot),
    model=robot)``, append ``ik_step(...)`` per sample, then call ``compute_summary(...)``.
    """
    q = np.asarray(res.q, dtype=float)
    ee, pos, rot = fk_errors(robot, q, position, rotation)
    return {
        "index": index,
        "target_position": np.asarray(position, dtype=float).tolist(),
        "target_rotation": None if rotation is None else np.asarray(rotation).tolist(),
        "q": q.tolist(),
        "nodes": robot.nodes(q).tolist(),
        "ee_position": ee.tolist(),
        "status": res.status,
        "success": bool(res.success),
        "solved": True,
        "message": res.message,
        "position_error": pos,
        "orientation_error": rot,
        "solve_time_s": float(res.solve_time),
    }
