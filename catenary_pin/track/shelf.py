"""An iiwa14 reaches into a shelf over a table: ``python -m catenary_pin.track shelf``.

The scene (metres, robot base at the origin, shoulder at z = 0.36): a table top at z = 0 in front
of the robot (x from 0.45 to 1.15), and on it a shelf 0.30 deep (x from 0.60 to 0.90) and 0.70
wide (y from -0.45 to 0.25) with three horizontal boards (z = 0.10, 0.45, 0.80; 2 cm thick) and a
side wall at y = 0.26.
The tool points into the shelf (+x) the whole way. The hand starts in the upper compartment,
backs out, goes down in front of the shelf and enters the lower compartment: the straight line
between the first and the last pose runs through the middle board (the summary's
``straight_line_min_distance`` is negative), and so does the joint-space interpolation between
the two collision-free end configurations (``joint_interpolation_min_distance``).

The first pose is solved by the collision-free single-query solver (the exact elbow-circle
search), the path by the 3-D :class:`~catenary_pin.track.SafeTracker`
(:func:`~catenary_pin.track.scene.track_scene`). ``scene()`` and ``waypoints()`` give the
scene and the path; ``scenes/shelf.json`` at the repository root holds the same, as a scene file.
"""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin

from catenary_pin.errors import UnsupportedStructureError
from catenary_pin.ik.solver import IKSolver
from catenary_pin.obstacles.capsules import CapsuleChain
from catenary_pin.obstacles.scene import Pose, Scene
from catenary_pin.obstacles.shapes import Box
from catenary_pin.robots.model import Robot
from catenary_pin.track.common import load
from catenary_pin.track.result import TrackResult
from catenary_pin.track.scenario import Scenario
from catenary_pin.track.scene import geometry_args, track_scene
from catenary_pin.validate import as_int, positive

__all__ = ["run_shelf", "scene", "waypoints"]

TOOL_FORWARD = np.array([[0.0, 0.0, 1.0], [0.0, 1.0, 0.0], [-1.0, 0.0, 0.0]])  # Ry(pi/2): z -> +x
BOARDS_Z = (0.10, 0.45, 0.80)
FRONT, BACK, THICK = 0.60, 0.90, 0.01
LEFT, RIGHT = -0.45, 0.25  # the shelf's extent in y; the side wall stands at RIGHT


def scene() -> Scene:
    """The table, the three boards and the side wall."""
    cx, hx = 0.5 * (FRONT + BACK), 0.5 * (BACK - FRONT)
    cy, hy = 0.5 * (LEFT + RIGHT), 0.5 * (RIGHT - LEFT)
    obstacles = [Box([0.80, 0.0, -0.025], [0.35, 0.60, 0.025])]
    names = ["table"]
    for k, z in enumerate(BOARDS_Z):
        obstacles.append(Box([cx, cy, z], [hx, hy, THICK]))
        names.append(["bottom board", "middle board", "top board"][k])
    obstacles.append(Box([cx, RIGHT + THICK, 0.5 * (BOARDS_Z[-1] + THICK)],
                         [hx, THICK, 0.5 * (BOARDS_Z[-1] + THICK)]))
    names.append("side wall")
    return Scene(obstacles, names, "shelf", "iiwa14", 0.06, waypoints())


def waypoints(depth: float = 0.78, y: float = -0.20, out: float = 0.51) -> list[Pose]:
    """Upper compartment, backed out, down in front of the shelf, into the lower compartment;
    the tool along +x at mid-height of each compartment."""
    up = 0.5 * (BOARDS_Z[1] + BOARDS_Z[2])
    low = 0.5 * (BOARDS_Z[0] + BOARDS_Z[1])
    pts = [(depth, y, up), (out, y, up), (out, y, low), (depth, y, low)]
    return [Pose(np.array(p, dtype=float), TOOL_FORWARD.copy()) for p in pts]


def run_shelf(robot="iiwa14", link_radius: float = 0.06, step: float = 0.02, tries: int = 12,
              straight_samples: int = 40, progress: bool = False,
              geometry: str | None = None, margin: float = 0.0) -> TrackResult:
    """The shelf scenario (see the module docstring).

    Args:
        robot: an S-R-S arm (default the bundled iiwa14; the scene is sized for it).
        link_radius: capsule radius around the links (m).
        step: largest end-effector move between samples (m).
        tries: Proposition 5 steps allowed per sample.
        straight_samples: samples of the straight line and of the joint interpolation checks.
        geometry: ``"urdf"``: the robot's URDF collision geometry instead of capsules.
        margin: clearance asked for (m).
    """
    link_radius = positive(link_radius, "link_radius", allow_zero=True)
    step = positive(step, "step")
    tries = as_int("tries", tries, 1)
    straight_samples = as_int("straight_samples", straight_samples, 2)
    margin = positive(margin, "margin", allow_zero=True)
    urdf = geometry == "urdf"
    r = load(robot)
    if r.kind != "srs":
        raise UnsupportedStructureError(f"the shelf scenario holds the tool attitude: it needs "
                                        f"an S-R-S arm; robot {r.name!r} is a {r.kind} chain")
    sc = scene()
    poses = waypoints()
    opts = {"robot": str(robot) if not isinstance(robot, Robot) else r.name,
            "link_radius": link_radius, "step": step, "tries": tries,
            "geometry": "urdf" if urdf else "capsules", "margin": margin}
    out = track_scene(r, sc, poses, link_radius, step, tries, "shelf", progress, opts,
                      "urdf" if urdf else None, margin)
    model = {"geometry": "urdf"} if urdf else {"link_radius": link_radius}
    line, joint = _straight_checks(r, sc, poses[0], poses[-1], model, straight_samples)
    out.summary.update(straight_line_min_distance=line, joint_interpolation_min_distance=joint)
    return out


def _straight_checks(robot: Robot, sc: Scene, a: Pose, b: Pose, model: dict, n: int
                     ) -> tuple[float, float]:
    """The straight line's clearance (the tool point from ``a`` to ``b``, as a segment) and the
    collision model's (``model``: the solver's options) smallest clearance along the joint-space
    interpolation between the collision-free configurations of ``a`` and ``b``."""
    line = CapsuleChain(0.0, sc.obstacles, 1).segment_distance(0, a.position, b.position)[0]
    solver = IKSolver(robot, obstacles=sc.obstacles, **model)
    qa = solver.solve(a.position, a.rotation)
    qb = solver.solve(b.position, b.rotation, q_prev=qa.q)
    if not (qa.success and qb.success):
        return line, math.nan
    worst = math.inf
    for t in np.linspace(0.0, 1.0, n):
        q = pin.interpolate(robot.model, qa.q, qb.q, float(t))
        worst = min(worst, solver.collision.check(q)[0].distance)
    return line, worst


def _shelf_args(p) -> None:
    p.add_argument("--robot", default="iiwa14", metavar="NAME_OR_URDF",
                   help="S-R-S arm (the scene is sized for the bundled iiwa14)")
    p.add_argument("--link-radius", dest="link_radius", type=float, default=0.06, metavar="R",
                   help="capsule radius around the links, metres")
    p.add_argument("--step", type=float, default=0.02, metavar="M",
                   help="largest end-effector move between samples, metres")
    p.add_argument("--tries", type=int, default=12,
                   help="Proposition 5 steps allowed per sample")
    geometry_args(p)


SCENARIO = Scenario("shelf", run_shelf,
                    "iiwa14 reaches into a shelf over a table, around the boards (3-D "
                    "SafeTracker)", _shelf_args)
