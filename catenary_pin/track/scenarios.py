"""The tracking scenarios of the paper's Section 4, each a function returning a TrackResult.

``ellipse``
    Section 4.2.2 (Figures 22, 23): an S-R-S arm's end effector follows a closed ellipse with the
    constant attitude of Z-Y-Z Euler angles ``[0, pi/2, 0]`` (``R = Rz(0) Ry(pi/2) Rz(0)``: the
    tool axis z points along the world +x axis). The ellipse is placed from the robot's geometry
    alone: in the vertical plane (spanned by world y and z) in front of the shoulder S, centred
    at ``S + distance * reach * x`` (``distance`` 0.58 by default), with semi-axes
    ``0.20 * reach * scale`` (horizontal, along y) and ``0.15 * reach * scale`` (vertical). Sample
    ``i`` of ``N`` is at angle ``2 pi i / N``; sample ``N`` is sample 0 again, so the run has
    ``N + 1`` steps and the loop closure can be measured. ``q_prev`` is the previous sample's
    solution (sample 0 has none). ``scale`` is the ellipse size relative to the default: a large
    value (5) puts it out of reach, which makes steps fail (used by the tests).

``cart``
    Section 4.2.1 (Figures 20, 21): the 9-DOF arm on a cart moves its end effector from the start
    point ``(30, 0, 10)`` to the target ``(20, 20, 30)``. The start configuration is the solution
    the same options give for the start point, solved without ``q_prev`` (so each horizontal
    mode and concavity starts from its own natural pose, as in Figure 21). ``mode='step'`` solves
    one exact problem per step along the segment start-target (``steps`` steps); ``mode='fast'``
    solves only at the target and interpolates linearly in joint space between the start and end
    configurations; the interpolated configurations are reported by their FK (status
    ``interpolated``; their ``position_error`` is the distance to the straight segment, the
    summary's ``max_path_deviation``). With ``soft=True`` a target farther than ``soft_radius``
    from the current end effector is first solved with the soft target (Remark 5: the distance
    term in the cost, natural poses and no infeasibility far away), then exactly from there once
    the soft solution is within ``soft_radius``; a soft solution that stays farther is a failure
    (status ``partial``). The summary gives the node offsets from the vertical arm plane through
    the turn axis (FK, all steps) and two shape numbers of the final pose, which tell the
    horizontal modes apart: ``signed_area`` (area between the node polyline and the chord
    base-target in the arm plane, positive when the chain lies below the chord, i.e. sags) and
    ``mean_offset`` (mean signed distance of the nodes from the chord, positive above), plus the
    final ``cart_position``.

``delta``
    Section 2.5: actuator triples of :func:`catenary_pin.delta.sweep` (``n`` values per actuator
    in ``[low, high]``), visited in a snake order so that consecutive triples differ by one grid
    step; forward kinematics by the convex program, compared with the three-sphere solution. A
    step succeeds when the program reports success and the platform is within ``tolerance`` of
    the analytic position.

``planar``
    Section 4.1 (Figures 18, 19): see :mod:`catenary_pin.track.planar`.
"""

from __future__ import annotations

import inspect
import math
import sys
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from .. import result as st
from ..errors import InvalidArgumentError, UnsupportedStructureError
from ..ik import IKSolver
from ..robot import Robot, load_robot
from ..structure import axis_lines
from ..validate import finite_real
from .result import INTERPOLATED, TrackResult

__all__ = [
    "ELLIPSE_EULER_ZYZ",
    "SCENARIOS",
    "Scenario",
    "available_scenarios",
    "cart_shape",
    "ellipse_path",
    "euler_zyz",
    "ik_step",
    "register",
    "robot_info",
    "run_cart",
    "run_delta",
    "run_ellipse",
    "run_scenario",
]


# --- small helpers -------------------------------------------------------------------------------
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


def _int(name: str, value, minimum: int) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < minimum:
        raise InvalidArgumentError(name, f"expected an integer >= {minimum}, got {value!r}")
    return int(value)


def _float(name: str, value, positive: bool = True, allow_zero: bool = False) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float, np.number)):
        raise InvalidArgumentError(name, f"expected a number, got {value!r}")
    v = finite_real(value)
    if v is None:
        raise InvalidArgumentError(name, f"must be finite, got {value!r}")
    if positive and (v < 0 or (v == 0 and not allow_zero)):
        raise InvalidArgumentError(name, f"must be {'>= 0' if allow_zero else '> 0'}, got {v!r}")
    return v


def _choice(name: str, value, choices) -> str:
    if value not in choices:
        raise InvalidArgumentError(name, f"must be one of {', '.join(choices)}; got {value!r}")
    return value


def _point(name: str, value) -> np.ndarray:
    try:
        p = np.array(value, dtype=float)
    except (TypeError, ValueError, OverflowError):
        raise InvalidArgumentError(name, f"expected 3 numbers, got {value!r}") from None
    if p.shape != (3,) or not np.all(np.isfinite(p)):
        raise InvalidArgumentError(name, f"expected 3 finite numbers, got {value!r}")
    return p


class _Progress:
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


def _load(robot, tolerance=None) -> Robot:
    if isinstance(robot, Robot):
        return robot
    if tolerance is not None:
        tolerance = _float("tolerance", tolerance)
    return load_robot(robot, tolerance=tolerance)


def _revolute(robot: Robot) -> list[bool]:
    data = robot.model.createData()
    lines = axis_lines(robot.model, data, robot.neutral(), robot.structure.joints)
    return [ln.revolute for ln in lines]


def robot_info(robot: Robot) -> dict:
    """The ``robot`` member of the JSON document."""
    prismatic = not all(_revolute(robot))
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


def _fk_errors(robot: Robot, q, position, rotation) -> tuple[np.ndarray, float, float]:
    M = robot.ee_pose(q)
    p = np.asarray(M.translation, dtype=float)
    pos = float(np.linalg.norm(p - position))
    rot = math.nan if rotation is None else float(np.linalg.norm(pin.log3(M.rotation.T @ rotation)))
    return p, pos, rot


def ik_step(robot: Robot, index: int, position, rotation, res) -> dict:
    """A step dict from an IKResult; errors and nodes are recomputed by Pinocchio FK.

    For scenario modules (the planar one): build ``TrackResult(name, robot_info(robot),
    model=robot)``, append ``ik_step(...)`` per sample, then call ``compute_summary(...)``.
    """
    q = np.asarray(res.q, dtype=float)
    ee, pos, rot = _fk_errors(robot, q, position, rotation)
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


# --- ellipse (Section 4.2.2) ---------------------------------------------------------------------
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
        robot: an S-R-S arm: bundled name, example-robot-data name, URDF path or a Robot.
        samples: samples per turn (>= 3); the run has ``samples + 1`` steps.
        scale: ellipse size relative to the default (semi-axes 0.20 and 0.15 of the reach).
        distance: centre distance in front of the shoulder, as a fraction of the reach.
        tolerance: structure tolerance passed to :func:`catenary_pin.load_robot`.
        progress: show a tqdm bar on stderr.
    """
    samples = _int("samples", samples, 3)
    scale = _float("scale", scale)
    distance = _float("distance", distance, allow_zero=True)
    r = _load(robot, tolerance)
    if r.kind != "srs":
        raise UnsupportedStructureError(
            f"the ellipse scenario needs a spherical-revolute-spherical (S-R-S) arm to hold the "
            f"end-effector attitude; robot {r.name!r} is a {r.kind} chain")
    pts, info = ellipse_path(r, samples, scale, distance)
    R = np.array(info["rotation"])
    solver = IKSolver(r)
    out = TrackResult("ellipse", robot_info(r), model=r, extra={"ellipse": info},
                      options={"robot": str(robot) if not isinstance(robot, Robot) else r.name,
                               "samples": samples, "scale": scale, "distance": distance,
                               "tolerance": tolerance})
    bar = _Progress(len(pts), progress, "ellipse")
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
        closure_orientation=float(np.linalg.norm(pin.log3(M0.rotation.T @ Mn.rotation))),
    )
    return out


# --- cart (Section 4.2.1) ----------------------------------------------------------------------
CART_START = (30.0, 0.0, 10.0)
CART_TARGET = (20.0, 20.0, 30.0)


def _arm_plane(robot: Robot, data: pin.Data, q) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Point on the turn axis, its unit direction (pointing up) and the arm plane's normal."""
    lines = axis_lines(robot.model, data, q, robot.structure.joints)
    turn, arm = lines[1], lines[2]
    w = turn.direction if turn.direction[2] >= 0 else -turn.direction
    return turn.point, w, arm.direction


def plane_offset(robot: Robot, q, data: pin.Data | None = None) -> float:
    """Largest distance of the FK nodes of ``q`` from the plane through the turn axis that is
    normal to the arm's joint axes (the cart robot's vertical motion plane)."""
    data = data or robot.model.createData()
    point, _, normal = _arm_plane(robot, data, q)
    return float(np.max(np.abs((robot.nodes(q) - point) @ normal)))


def cart_shape(nodes, up, normal) -> dict:
    """Shape numbers of a cart-arm pose in its vertical plane (``up``: turn axis direction).

    In plane coordinates (u: horizontal, from the first node towards the tip; v: ``up``):
    ``signed_area`` is the area of the polygon node 0, ..., tip closed by the chord tip-node 0,
    positive when the chain lies below the chord (it sags); ``mean_offset`` is the mean signed
    distance of the nodes from the chord line, positive above it.
    """
    nodes = np.asarray(nodes, dtype=float)
    up = np.asarray(up, dtype=float) / np.linalg.norm(up)
    d = nodes - nodes[0]
    horiz = d[-1] - (d[-1] @ up) * up
    if np.linalg.norm(horiz) > 1e-12 * max(1.0, np.linalg.norm(d[-1])):
        u = horiz / np.linalg.norm(horiz)
    else:  # tip above the turn axis: any horizontal direction of the plane
        u = np.cross(np.asarray(normal, dtype=float), up)
        u = u / np.linalg.norm(u)
    x, y = d @ u, d @ up
    area = 0.5 * float(np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y))
    chord = np.array([x[-1], y[-1]])
    length = float(np.linalg.norm(chord))
    if length < 1e-12:
        mean = math.nan
    else:
        nrm = np.array([-chord[1], chord[0]]) / length
        mean = float(np.mean(np.stack([x, y], axis=1) @ nrm))
    return {"signed_area": area, "mean_offset": mean}


def run_cart(robot="cart9", horizontal: str = "none", concavity: str = "down", mode: str = "step",
             steps: int = 50, centring: float = 0.1, horizontal_weight: float = 0.5,
             soft: bool = False, soft_radius: float | None = None, start=CART_START,
             target=CART_TARGET, tolerance: float | None = None, floor: bool = True,
             progress: bool = False) -> TrackResult:
    """Section 4.2.1's arm on a cart from ``start`` to ``target`` (see the module docstring).

    Args:
        robot: a cart robot (bundled ``cart9`` by default).
        horizontal: horizontal field, ``forward``, ``none`` or ``backward``.
        concavity: ``up`` (vertical weight +1: the chain sags) or ``down`` (-1: it arches).
        mode: ``step`` (one solve per step) or ``fast`` (one solve, joint interpolation).
        steps: number of steps from start to target (the run has ``steps + 1`` entries).
        centring, horizontal_weight: the cart weights gamma_K and gamma_H.
        soft: solve far targets with the soft target first (Remark 5).
        soft_radius: distance under which targets are exact (default 0.1 * reach).
        start, target: end-effector start point and target.
        floor: keep every node above the track's plane, the paper's (18) ``z_i >= 0`` (a
            half-space on the free nodes; on by default). With the concavity up and no
            horizontal field the chain then lies on the floor, slack, for part of the path,
            which is reported as inadmissible; ``floor=False`` lets it sag through.
    """
    horizontal = _choice("horizontal", horizontal, ("forward", "none", "backward"))
    concavity = _choice("concavity", concavity, ("up", "down"))
    mode = _choice("mode", mode, ("step", "fast"))
    steps = _int("steps", steps, 1)
    centring = _float("centring", centring, allow_zero=True)
    horizontal_weight = _float("horizontal_weight", horizontal_weight)
    start, target = _point("start", start), _point("target", target)
    r = _load(robot, tolerance)
    if r.kind != "cart":
        raise UnsupportedStructureError(
            f"the cart scenario needs an arm on a cart (prismatic track, turn axis, planar arm); "
            f"robot {r.name!r} is a {r.kind} chain")
    radius = 0.1 * r.reach if soft_radius is None else _float("soft_radius", soft_radius)
    opts = {"vertical": 1.0 if concavity == "up" else -1.0, "horizontal": horizontal,
            "horizontal_weight": horizontal_weight, "centring": centring}
    if floor:
        up = r.structure.turn_axis
        opts["halfspaces"] = (((-up).tolist(), 0.0),)  # -up . x <= 0: above the track
    solver = IKSolver(r, **opts)
    soft_solver = IKSolver(r, target_mode="soft", **opts) if soft else None

    def solve(p, q_prev):
        far = q_prev is None or np.linalg.norm(r.ee_pose(q_prev).translation - p) > radius
        if soft_solver is None or not far:
            return solver.solve(p, q_prev=q_prev)
        rs = soft_solver.solve(p, q_prev=q_prev)
        if not rs.success:
            return rs
        gap = float(np.linalg.norm(r.ee_pose(rs.q).translation - p))
        if gap <= radius:
            re = solver.solve(p, q_prev=rs.q)
            re.solve_time += rs.solve_time
            return re
        rs.success, rs.status = False, st.PARTIAL
        rs.message = (f"the soft solution stops {gap:.4g} from the target, farther than "
                      f"soft_radius {radius:.4g}: the target looks out of reach")
        return rs

    path = start + np.linspace(0.0, 1.0, steps + 1)[:, None] * (target - start)
    out = TrackResult("cart", robot_info(r), model=r, options={
        "robot": str(robot) if not isinstance(robot, Robot) else r.name, "mode": mode,
        "horizontal": horizontal, "concavity": concavity, "steps": steps, "centring": centring,
        "horizontal_weight": horizontal_weight, "soft": soft, "soft_radius": radius,
        "start": start.tolist(), "target": target.tolist(), "tolerance": tolerance})
    out.extra["start_configuration"] = (
        f"the solution of the same options for the end effector at {start.tolist()}, "
        "solved without q_prev")
    bar = _Progress(len(path) if mode == "step" else 2, progress, f"cart {mode}")
    failed = 0
    try:
        if mode == "step":
            q_prev = None
            for k, p in enumerate(path):
                res = solve(p, q_prev)
                out.steps.append(ik_step(r, k, p, None, res))
                failed += not res.success
                q_prev = res.q
                bar.update(res.success, failed)
        else:
            first = solve(path[0], None)
            failed += not first.success
            bar.update(first.success, failed)
            last = solve(path[-1], first.q)
            failed += not last.success
            bar.update(last.success, failed)
            out.steps.append(ik_step(r, 0, path[0], None, first))
            q0, qn = np.asarray(first.q), np.asarray(last.q)
            for k in range(1, steps):
                q = pin.interpolate(r.model, q0, qn, k / steps)
                ee, pos, _ = _fk_errors(r, q, path[k], None)
                ok = first.success and last.success
                out.steps.append({
                    "index": k, "target_position": path[k].tolist(), "target_rotation": None,
                    "q": q.tolist(), "nodes": r.nodes(q).tolist(), "ee_position": ee.tolist(),
                    "status": INTERPOLATED if ok else (last.status if first.success
                                                      else first.status),
                    "success": bool(ok), "solved": False,
                    "message": ("joint-space interpolation between the start and end "
                                "configurations" if ok else "fast mode: an end solve failed: "
                                + (last.message if first.success else first.message)),
                    "position_error": pos, "orientation_error": math.nan, "solve_time_s": 0.0,
                })
            out.steps.append(ik_step(r, steps, path[-1], None, last))
    finally:
        bar.close()
    data = r.model.createData()
    for s in out.steps:
        s["plane_offset"] = plane_offset(r, np.asarray(s["q"]), data)
    final = out.steps[-1]
    _, up, normal = _arm_plane(r, data, np.asarray(final["q"]))
    shape = cart_shape(final["nodes"], up, normal)
    max_off = max(s["plane_offset"] for s in out.steps)
    interp = [s["position_error"] for s in out.steps if s["status"] == INTERPOLATED]
    track = r.structure.joints[0]
    out.compute_summary(
        max_plane_offset=max_off,
        max_plane_offset_relative=max_off / r.reach,
        signed_area=shape["signed_area"],
        mean_offset=shape["mean_offset"],
        cart_position=float(final["q"][r.model.joints[track].idx_q]),
        **({"max_path_deviation": max(interp)} if interp else {}),
    )
    return out


# --- Delta (Section 2.5) -------------------------------------------------------------------------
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
    from ..delta import DEFAULT_DELTA, DeltaForwardProblem, analytic_forward, sweep

    n = _int("n", n, 1)
    low = _float("low", low, positive=False)
    high = _float("high", high, positive=False)
    if high < low:
        raise InvalidArgumentError("high", f"must be >= low ({low}), got {high}")
    tolerance = _float("tolerance", tolerance)
    geom = DEFAULT_DELTA
    angles = _snake(sweep(geom, n, low, high), np.linspace(low, high, n))
    problem = DeltaForwardProblem(geom)
    out = TrackResult("delta", {"name": "delta", "urdf": None, "ee_frame": None, "nq": 3,
                                "kind": "delta", "length_unit": "m", "joint_unit": "rad"},
                      options={"n": n, "low": low, "high": high, "tolerance": tolerance})
    out.extra["geometry"] = {k: getattr(geom, k) for k in
                             ("base_radius", "platform_radius", "upper_arm", "lower_arm")}
    bar = _Progress(len(angles), progress, "delta")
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


# --- registry ------------------------------------------------------------------------------------
@dataclass(frozen=True)
class Scenario:
    """A scenario: ``run(**options) -> TrackResult`` and its command-line options.

    ``add_arguments(parser)`` adds the scenario's options to its argparse sub-parser; each
    option's ``dest`` must be a keyword of ``run`` (the CLI passes them through, plus
    ``progress``).
    """

    name: str
    run: Callable[..., TrackResult]
    help: str
    add_arguments: Callable | None = None


SCENARIOS: dict[str, Scenario] = {}
_PLANAR_CHECKED = False


def register(scenario: Scenario) -> Scenario:
    SCENARIOS[scenario.name] = scenario
    return scenario


def available_scenarios() -> dict[str, Scenario]:
    """The registered scenarios (the optional planar one is looked for on the first call)."""
    global _PLANAR_CHECKED
    if not _PLANAR_CHECKED:
        _PLANAR_CHECKED = True
        _register_planar()
    return SCENARIOS


def run_scenario(name: str, **options) -> TrackResult:
    """Run scenario ``name`` with keyword ``options`` (those of its ``run`` function).

    Example: ``run_scenario("ellipse", robot="iiwa14", samples=240)``. Raises
    :class:`~catenary_pin.errors.InvalidArgumentError` for an unknown scenario or option.
    """
    sc = available_scenarios().get(name)
    if sc is None:
        raise InvalidArgumentError("scenario", f"unknown scenario {name!r}; available: "
                                   f"{', '.join(SCENARIOS)}")
    params = inspect.signature(sc.run).parameters
    if not any(p.kind is p.VAR_KEYWORD for p in params.values()):
        for k in options:
            if k not in params:
                raise InvalidArgumentError(k, f"not an option of scenario {name!r}; options: "
                                           f"{', '.join(params)}")
    return sc.run(**options)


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


def _cart_args(p) -> None:
    p.add_argument("--robot", default="cart9", metavar="NAME_OR_URDF",
                   help="arm on a cart (default cart9)")
    p.add_argument("--horizontal", default="none", choices=("forward", "none", "backward"),
                   help="horizontal field (default none)")
    p.add_argument("--concavity", default="down", choices=("up", "down"),
                   help="up: the chain sags (vertical weight +1); down: it arches (-1)")
    p.add_argument("--mode", default="step", choices=("step", "fast"),
                   help="step: one solve per step; fast: one solve at the target and joint "
                        "interpolation (default step)")
    p.add_argument("--steps", type=int, default=50, metavar="N",
                   help="steps from start to target (default 50)")
    p.add_argument("--centring", type=float, default=0.1, metavar="W",
                   help="weight of the cart's distance from its track centre (default 0.1)")
    p.add_argument("--horizontal-weight", type=float, default=0.5, dest="horizontal_weight",
                   metavar="W", help="weight of the horizontal field (default 0.5)")
    p.add_argument("--soft", action="store_true",
                   help="targets farther than --soft-radius: soft target first (Remark 5), "
                        "then exact")
    p.add_argument("--soft-radius", type=float, default=None, dest="soft_radius",
                   help="distance under which targets are exact (default 0.1 * reach)")
    p.add_argument("--start", type=float, nargs=3, default=list(CART_START),
                   metavar=("X", "Y", "Z"), help="start point (default 30 0 10)")
    p.add_argument("--target", type=float, nargs=3, default=list(CART_TARGET),
                   metavar=("X", "Y", "Z"), help="target point (default 20 20 30)")
    p.add_argument("--no-floor", dest="floor", action="store_false",
                   help="let the nodes go below the track plane (default: the paper's z_i >= 0)")


def _delta_args(p) -> None:
    p.add_argument("--n", type=int, default=5, help="grid values per actuator (default 5)")
    p.add_argument("--low", type=float, default=0.0, help="lowest actuator angle, rad")
    p.add_argument("--high", type=float, default=0.6, help="highest actuator angle, rad")
    p.add_argument("--tolerance", type=float, default=1e-6,
                   help="largest accepted error vs the analytic platform position (m)")


register(Scenario("ellipse", run_ellipse,
                  "S-R-S arm: closed ellipse with constant attitude (paper Section 4.2.2)",
                  _ellipse_args))
register(Scenario("cart", run_cart,
                  "arm on a cart: start to target, step or fast mode (paper Section 4.2.1)",
                  _cart_args))
register(Scenario("delta", run_delta,
                  "Delta robot: convex forward kinematics over an angle sweep (Section 2.5)",
                  _delta_args))


def _register_planar() -> None:
    # Imported late: the planar module builds on this one (robot_info, TrackResult).
    from . import planar

    register(Scenario("planar", planar.run, planar.HELP, planar.add_arguments))

