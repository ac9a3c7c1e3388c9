"""Section 4.2.1 (Figures 20, 21): the 9-DOF arm on a cart moves its end effector from the start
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
base-target in the arm plane, positive when the chain lies below the chord, i.e. sags),
``mean_offset`` (mean signed distance of the nodes from the chord, positive above) and
``lean_towards_target`` (where the arm's joints are, horizontally, between the cart (0) and the
target (1): larger when the arm leans towards the target), plus the final ``cart_position``.

The horizontal field (:mod:`catenary_pin.ik.cart`) points from the cart towards the target in the
arm's plane: ``forward`` leans the arm towards the target and drags the cart towards it (at most
half way to the target's foot on the track), ``backward`` leans it away and pushes the cart back.
"""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin

from catenary_pin.errors import UnsupportedStructureError
from catenary_pin.ik import result as st
from catenary_pin.ik.solver import IKSolver
from catenary_pin.robots.model import Robot
from catenary_pin.robots.structure import axis_lines
from catenary_pin.track.common import (
    Progress,
    fk_errors,
    ik_step,
    load,
    robot_info,
)
from catenary_pin.track.result import INTERPOLATED, TrackResult
from catenary_pin.track.scenario import Scenario
from catenary_pin.validate import as_choice, as_int, as_point, positive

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
    distance of the nodes from the chord line, positive above it; ``lean_towards_target`` is the
    mean ``u`` of the joints between the first node and the tip over the tip's ``u``: 0 above
    the cart, 1 above the target (nan when the tip is above the first node).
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
    lean = float(np.mean(x[1:-1]) / x[-1]) if abs(x[-1]) > 1e-12 and len(x) > 2 else math.nan
    return {"signed_area": area, "mean_offset": mean, "lean_towards_target": lean}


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
            half-space on the free nodes; on by default). With the concavity up the chain then
            rests on the floor for part of the path, where Proposition 4's forces alone leave a
            link slack; the held-node fallback of the admissibility loop
            (:mod:`catenary_pin.nodes.split`) stretches it. ``floor=False`` lets it sag through.
    """
    horizontal = as_choice("horizontal", horizontal, ("forward", "none", "backward"))
    concavity = as_choice("concavity", concavity, ("up", "down"))
    mode = as_choice("mode", mode, ("step", "fast"))
    steps = as_int("steps", steps, 1)
    centring = positive(centring, "centring", allow_zero=True)
    horizontal_weight = positive(horizontal_weight, "horizontal_weight")
    start, target = as_point("start", start), as_point("target", target)
    r = load(robot, tolerance)
    if r.kind != "cart":
        raise UnsupportedStructureError(
            f"the cart scenario needs an arm on a cart (prismatic track, turn axis, planar arm); "
            f"robot {r.name!r} is a {r.kind} chain")
    radius = 0.1 * r.reach if soft_radius is None else positive(soft_radius, "soft_radius")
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
    bar = Progress(len(path) if mode == "step" else 2, progress, f"cart {mode}")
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
                ee, pos, _ = fk_errors(r, q, path[k], None)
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
        lean_towards_target=shape["lean_towards_target"],
        cart_position=float(final["q"][r.model.joints[track].idx_q]),
        **({"max_path_deviation": max(interp)} if interp else {}),
    )
    return out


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


SCENARIO = Scenario("cart", run_cart,
                    "arm on a cart: start to target, step or fast mode (paper Section 4.2.1)",
                    _cart_args)
