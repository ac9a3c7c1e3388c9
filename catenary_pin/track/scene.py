"""A pose path through a scene file: ``python -m catenary_pin.track scene --scene FILE``.

The scene (:mod:`catenary_pin.obstacles.scene`) gives the obstacles; the path comes from
``--path FILE`` or from the scene's own ``"path"``. The first pose is solved by the
collision-free single-query solver (``IKSolver(robot, obstacles=..., link_radius=...)``: for a
full pose the exact elbow-circle search), and the arm then follows the path with the 3-D
:class:`~catenary_pin.track.SafeTracker`: between consecutive poses the targets are sampled every
``step`` metres (and at most 10 degrees of attitude), each sample one or more Proposition 5 steps
(local constraints of Section 3.2, one convex solve per try, halving the move until it is safe)
until it is reached or ``tries`` steps have been spent. Every step is checked independently by
coal: the link capsules at the new configuration (``min_distance``) and along the joint-space
motion from the previous one (``interpolated_min_distance``). A sample the arm could not reach
is a failed step (status ``partial``, with the fraction moved); the next one continues from where
the arm is.

The summary adds the clearance (smallest capsule distance over the run, at the steps and between
them), the partial steps, and how many samples were blocked.
"""

from __future__ import annotations

import math
import time
from pathlib import Path

import numpy as np
import pinocchio as pin

from catenary_pin.errors import InvalidArgumentError, UnsupportedStructureError
from catenary_pin.ik.solver import IKSolver
from catenary_pin.obstacles.scene import Pose, Scene, load_path, load_scene
from catenary_pin.robots.model import Robot
from catenary_pin.track.common import Progress, fk_errors, load, robot_info
from catenary_pin.track.result import TrackResult
from catenary_pin.track.safe_tracker import SafeTracker
from catenary_pin.track.scenario import Scenario
from catenary_pin.validate import as_int, positive

__all__ = ["densify", "run_scene", "track_scene"]

MAX_TURN = math.radians(10.0)  # attitude change per sample


def densify(poses: list[Pose], step: float, max_turn: float = MAX_TURN
            ) -> tuple[list[Pose], list[int]]:
    """The path sampled every ``step`` metres and ``max_turn`` radians of attitude (positions
    linear, attitudes along the geodesic of SO(3)); returns the samples and, for each, the index
    of the waypoint it ends the way to (a waypoint is a sample itself)."""
    out, leg = [poses[0]], [0]
    for k in range(1, len(poses)):
        a, b = poses[k - 1], poses[k]
        if (a.rotation is None) != (b.rotation is None):
            raise InvalidArgumentError(f"path[{k}]", "every pose of a path needs an attitude, or "
                                       "none does")
        dist = float(np.linalg.norm(b.position - a.position))
        w = None if a.rotation is None else pin.log3(a.rotation.T @ b.rotation)
        turn = 0.0 if w is None else float(np.linalg.norm(w))
        n = max(1, math.ceil(dist / step - 1e-9), math.ceil(turn / max_turn - 1e-9))
        for i in range(1, n + 1):
            t = i / n
            R = None if w is None else a.rotation @ pin.exp3(t * w)
            out.append(b if i == n else Pose(a.position + t * (b.position - a.position), R))
            leg.append(k)
    return out, leg


def track_scene(robot: Robot, scene: Scene, poses: list[Pose], link_radius: float,
                step: float = 0.02, tries: int = 12, name: str = "scene",
                progress: bool = False, options: dict | None = None,
                geometry: str | None = None, margin: float = 0.0) -> TrackResult:
    """Track ``poses`` among ``scene``'s obstacles (see the module docstring); the run's
    :class:`~catenary_pin.track.TrackResult`, with the obstacles in ``extra`` for the viewers."""
    if robot.kind == "planar":
        raise UnsupportedStructureError("scene tracking is for 3-D arms; the planar scenario "
                                        "tracks planar chains")
    if not poses:
        raise InvalidArgumentError("path", "no pose to track: give --path FILE or a 'path' in "
                                   "the scene file")
    if robot.kind == "cart" and any(p.rotation is not None for p in poses):
        raise InvalidArgumentError("path", "the arm on a cart takes position targets only")
    samples, leg = densify(poses, step)
    # geometry "urdf": the robot's collision geometry (single solves and the tracker's check)
    model = ({"geometry": "urdf"} if geometry == "urdf" else {"link_radius": link_radius})
    single = IKSolver(robot, obstacles=scene.obstacles, margin=margin, **model)
    t0 = time.perf_counter()
    first = single.solve(poses[0].position, poses[0].rotation)
    if not first.success:
        raise InvalidArgumentError("path", f"pose 0 has no collision-free configuration: "
                                   f"{first.status}: {first.message}")
    solver = IKSolver(robot)
    rg = single.collision.rg
    tracker = SafeTracker(solver, scene.obstacles, margin=margin, geometry=rg, resolver=single,
                          link_radius=link_radius if rg is None
                          else float(max(single.collision.radii)))
    def clearance(q) -> float:  # every capsule, the base column of an S-R-S arm included
        return single.collision.check(q)[0].distance

    out = TrackResult(name, robot_info(robot), model=robot, options=options or {},
                      clearance=clearance)
    out.robot["length_unit"] = "m"
    q = np.asarray(first.q, dtype=float)
    out.steps.append(_step(robot, 0, 0, samples[0], q, first.status, True, first.message,
                           first.solve_time, 1, 1.0,
                           clearance(q), math.inf))
    bar = Progress(len(samples), progress, name)
    failed, partial_steps = 0, 0
    try:
        for i in range(1, len(samples)):
            target = samples[i]
            status, frac, solves, elapsed, dint = "partial", 0.0, 0, 0.0, math.inf
            via = []  # the configurations the arm passed through on the way (checked motion)
            for _ in range(tries):
                o = tracker.step(q, target.position, target.rotation)
                solves += o.solves
                elapsed += o.solve_time
                if o.reached_fraction > 0:
                    dint = min(dint, o.interpolated_min_distance)
                    via.append(q.tolist())
                q = np.asarray(o.q, dtype=float)
                if o.status == "success":
                    status, frac = "success", 1.0
                    break
                partial_steps += o.reached_fraction > 0
                frac = o.reached_fraction
                if o.reached_fraction == 0.0:
                    break  # blocked: Proposition 5 found no safe motion
            ok = status == "success"
            failed += not ok
            msg = "" if ok else (f"blocked: no safe motion towards sample {i}" if frac == 0.0
                                 else f"sample {i} not reached in {tries} Proposition 5 steps")
            d = clearance(q)
            out.steps.append(_step(robot, i, leg[i], target, q, status, ok, msg, elapsed,
                                   solves, frac, d, dint))
            out.steps[-1]["via"] = via[1:]  # via[0] is the previous step's q
            bar.update(ok, failed)
    finally:
        bar.close()
    steps = out.steps
    out.compute_summary(
        min_clearance=min(s["min_distance"] for s in steps),
        min_interpolated_clearance=min((s["interpolated_min_distance"] for s in steps
                                        if s["interpolated_min_distance"] is not None),
                                       default=math.inf),
        partial_steps=partial_steps,
        blocked=sum(s["status"] != "success" for s in steps),
        waypoints=len(poses),
        wall_time_s=time.perf_counter() - t0,
    )
    out.extra["scene"] = {"name": scene.name, "names": scene.names,
                          "source": str(scene.source) if scene.source else None}
    out.extra["obstacles"] = [o.to_dict() for o in scene.obstacles]
    out.extra["link_radius"] = link_radius
    out.extra["geometry"] = single.options.geometry
    out.extra["margin"] = margin
    out.extra["waypoints"] = [p.to_dict() for p in poses]
    return out


def _step(robot, i, waypoint, target: Pose, q, status, ok, message, solve_time, solves,
          fraction, clearance, interpolated) -> dict:
    ee, pos, rot = fk_errors(robot, q, target.position, target.rotation)
    return {
        "index": i, "waypoint": waypoint,
        "target_position": target.position.tolist(),
        "target_rotation": None if target.rotation is None else target.rotation.tolist(),
        "q": q.tolist(), "nodes": robot.nodes(q).tolist(), "ee_position": ee.tolist(),
        "status": status, "success": bool(ok), "solved": True, "message": message,
        "position_error": pos, "orientation_error": rot, "solve_time_s": float(solve_time),
        "solves": solves, "reached_fraction": fraction, "min_distance": float(clearance),
        "interpolated_min_distance": interpolated,
    }


def run_scene(robot="iiwa14", scene=None, path=None, link_radius: float | None = None,
              step: float = 0.02, tries: int = 12, progress: bool = False,
              geometry: str | None = None, margin: float = 0.0) -> TrackResult:
    """Track a pose path through a scene file (see the module docstring).

    Args:
        robot: a 3-D arm (S-R-S or cart): bundled name, example-robot-data name, URDF path.
        scene: the scene file (JSON), or a :class:`~catenary_pin.obstacles.scene.Scene`.
        path: a pose path file (JSON); default: the scene's ``"path"``.
        link_radius: capsule radius (default: the scene's, else 0.05 m); the tracker takes one
            radius, the largest when the scene gives one per segment.
        step: largest end-effector move between samples (m).
        tries: Proposition 5 steps allowed per sample.
        geometry: ``"urdf"``: the robot's URDF collision geometry instead of capsules.
        margin: clearance asked for (m).
    """
    if scene is None:
        raise InvalidArgumentError("scene", "a scene file is needed (--scene FILE)")
    sc = scene if isinstance(scene, Scene) else load_scene(scene)
    poses = load_path(path) if path is not None else list(sc.path)
    step = positive(step, "step")
    tries = as_int("tries", tries, 1)
    r = load(robot)
    radius = link_radius if link_radius is not None else sc.link_radius
    if radius is None:
        radius = 0.05
    if isinstance(radius, (list, tuple)):  # one per segment: as many as the robot has
        from catenary_pin.ik.collision import collision_base, segment_names

        names = segment_names(r, collision_base(r) is not None)
        if len(radius) != len(names):
            raise InvalidArgumentError("link_radius", f"{len(radius)} radii for the "
                                       f"{len(names)} segments of {r.name} ({', '.join(names)})")
    radius = (float(max(radius)) if isinstance(radius, (list, tuple))
              else positive(radius, "link_radius", allow_zero=True))
    opts = {"robot": str(robot) if not isinstance(robot, Robot) else r.name,
            "scene": str(scene) if not isinstance(scene, Scene) else sc.name,
            "path": None if path is None else str(Path(path)), "link_radius": radius,
            "step": step, "tries": tries, "geometry": geometry, "margin": margin}
    return track_scene(r, sc, poses, radius, step, tries, "scene", progress, opts,
                       geometry, positive(margin, "margin", allow_zero=True))


def _scene_args(p) -> None:
    p.add_argument("--robot", default="iiwa14", metavar="NAME_OR_URDF",
                   help="3-D arm: bundled name, example-robot-data name or URDF path")
    p.add_argument("--scene", required=True, metavar="NAME_OR_FILE",
                   help="scene file (JSON: obstacles with poses, meshes by path), or a bundled "
                        "scene: workcell, shelf")
    p.add_argument("--path", default=None, metavar="NAME_OR_FILE",
                   help="pose path (JSON list of {position, rotation|rpy|quaternion}), or a "
                        "bundled one: workcell_path; default: the scene's 'path'")
    p.add_argument("--link-radius", dest="link_radius", type=float, default=None, metavar="R",
                   help="capsule radius around the links (default: the scene's, else 0.05)")
    p.add_argument("--step", type=float, default=0.02, metavar="M",
                   help="largest end-effector move between samples, metres")
    p.add_argument("--tries", type=int, default=12,
                   help="Proposition 5 steps allowed per sample")
    geometry_args(p)


def geometry_args(p) -> None:
    """``--geometry urdf`` and ``--margin M`` (the scene and shelf scenarios)."""
    p.add_argument("--geometry", choices=("urdf", "capsules"), default="capsules",
                   help="collision model: the robot's URDF collision geometry, or capsules of "
                        "--link-radius (default)")
    p.add_argument("--margin", type=float, default=0.0, metavar="M",
                   help="clearance asked for, metres (default 0)")


SCENARIO = Scenario("scene", run_scene,
                    "track a pose path through a scene file with the 3-D SafeTracker, "
                    "clearance per step", _scene_args)
