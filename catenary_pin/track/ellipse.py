"""Section 4.2.2 (Figures 22, 23): an S-R-S arm's end effector follows a closed ellipse with the
constant attitude of Z-Y-Z Euler angles ``[0, pi/2, 0]`` (``R = Rz(0) Ry(pi/2) Rz(0)``: the
tool axis z points along the world +x axis). The ellipse is placed from the robot's geometry
alone: in the vertical plane (spanned by world y and z) in front of the shoulder S, centred
at ``S + distance * reach * x`` (``distance`` 0.58 by default), with semi-axes
``0.20 * reach * scale`` (horizontal, along y) and ``0.15 * reach * scale`` (vertical). Sample
``i`` of ``N`` is at angle ``2 pi i / N``; sample ``N`` is sample 0 again, so the run has
``N + 1`` steps and the loop closure can be measured. ``q_prev`` is the previous sample's
solution (sample 0 has none). ``scale`` is the ellipse size relative to the default: a large
value (5) puts it out of reach, which makes steps fail (used by the tests).
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from catenary_pin.errors import UnsupportedStructureError
from catenary_pin.geometry import pose_error
from catenary_pin.ik.solver import IKSolver
from catenary_pin.robots.model import Robot
from catenary_pin.track.common import (
    ELLIPSE_EULER_ZYZ,
    Progress,
    euler_zyz,
    ik_step,
    load,
    robot_info,
)
from catenary_pin.track.result import TrackResult
from catenary_pin.track.scenario import Scenario
from catenary_pin.validate import as_int, positive


def ellipse_path(robot: Robot, samples: int = 240, scale: float = 1.0, distance: float = 0.58,
                 lateral: float = 0.20, vertical: float = 0.15) -> tuple[np.ndarray, dict]:
    """The ``samples + 1`` ellipse points (the last equal to the first) and their description.

    Centre ``S + distance * reach * f`` with S the shoulder node and ``f`` the horizontal
    direction of the tool axis of the Section 4.2.2 attitude (world +x); semi-axes
    ``lateral * reach * scale`` along ``up x f`` (world +y) and ``vertical * reach * scale``
    along world z.
    """
    R = euler_zyz(*ELLIPSE_EULER_ZYZ)
    up = np.array([0.0, 0.0, 1.0])
    f = R[:, 2] - (R[:, 2] @ up) * up
    f = f / np.linalg.norm(f)
    side = np.cross(up, f)
    S = robot.nodes(robot.neutral())[0]
    reach = float(robot.reach)
    centre = S + distance * reach * f
    a, b = lateral * reach * scale, vertical * reach * scale
    t = 2.0 * np.pi * np.arange(samples + 1) / samples
    pts = centre + a * np.cos(t)[:, None] * side + b * np.sin(t)[:, None] * up
    pts[-1] = pts[0]  # exactly the same target: the loop closes
    info = {"centre": centre.tolist(), "semi_axes": [a, b], "axes": [side.tolist(), up.tolist()],
            "shoulder": S.tolist(), "distance": distance, "scale": scale,
            "euler_zyz": list(ELLIPSE_EULER_ZYZ), "rotation": R.tolist()}
    return pts, info


def run_ellipse(robot="pa10", samples: int = 240, scale: float = 1.0, distance: float = 0.58,
                tolerance: float | None = None, progress: bool = False) -> TrackResult:
    """Section 4.2.2's closed ellipse with constant attitude (see the module docstring).

    Args:
        robot: an S-R-S, offset 7-DOF or 6-DOF arm: bundled name, example-robot-data name,
            URDF path or a Robot.
        samples: samples per turn (>= 3); the run has ``samples + 1`` steps.
        scale: ellipse size relative to the default (semi-axes 0.20 and 0.15 of the reach).
        distance: centre distance in front of the shoulder, as a fraction of the reach.
        tolerance: structure tolerance passed to :func:`catenary_pin.load_robot`.
        progress: show a tqdm bar on stderr.
    """
    samples = as_int("samples", samples, 3)
    scale = positive(scale, "scale")
    distance = positive(distance, "distance", allow_zero=True)
    r = load(robot, tolerance)
    if r.kind not in ("srs", "offset_srs", "six_r"):
        raise UnsupportedStructureError(
            f"the ellipse scenario needs an arm that holds the end-effector attitude (S-R-S, "
            f"offset 7-DOF or 6-DOF); robot {r.name!r} is a {r.kind} chain")
    pts, info = ellipse_path(r, samples, scale, distance)
    R = np.array(info["rotation"])
    solver = IKSolver(r)
    out = TrackResult("ellipse", robot_info(r), model=r, extra={"ellipse": info},
                      options={"robot": str(robot) if not isinstance(robot, Robot) else r.name,
                               "samples": samples, "scale": scale, "distance": distance,
                               "tolerance": tolerance})
    bar = Progress(len(pts), progress, "ellipse")
    q_prev, failed = None, 0
    try:
        for i, p in enumerate(pts):
            res = solver.solve(p, R, q_prev=q_prev)
            out.steps.append(ik_step(r, i, p, R, res))
            failed += not res.success
            q_prev = res.q
            bar.update(res.success, failed)
    finally:
        bar.close()
    first, last = out.steps[0], out.steps[-1]
    q0, qn = np.array(first["q"]), np.array(last["q"])
    M0, Mn = r.ee_pose(q0), r.ee_pose(qn)
    out.compute_summary(
        closure_joint=float(np.max(np.abs(pin.difference(r.model, q0, qn)))),
        closure_position=float(np.linalg.norm(Mn.translation - M0.translation)),
        closure_orientation=pose_error(M0, Mn.translation, Mn.rotation)[1],
    )
    return out


def _ellipse_args(p) -> None:
    p.add_argument("--robot", default="pa10", metavar="NAME_OR_URDF",
                   help="S-R-S arm: bundled name (pa10, iiwa14, dlr7), example-robot-data name or "
                        "URDF path (default pa10)")
    p.add_argument("--samples", type=int, default=240, metavar="N",
                   help="samples per turn, >= 3 (default 240); the run has N + 1 steps, the last "
                        "one back at the first target")
    p.add_argument("--scale", type=float, default=1.0,
                   help="ellipse size relative to the default (semi-axes 0.20 and 0.15 of the "
                        "reach); e.g. 5 puts it out of reach (default 1)")
    p.add_argument("--distance", type=float, default=0.58,
                   help="centre in front of the shoulder, as a fraction of the reach "
                        "(default 0.58)")
    p.add_argument("--tolerance", type=float, default=None,
                   help="structure tolerance for near-S-R-S URDFs (load_robot's tolerance)")


SCENARIO = Scenario("ellipse", run_ellipse,
                    "S-R-S arm: closed ellipse with constant attitude (paper Section 4.2.2)",
                    _ellipse_args)
