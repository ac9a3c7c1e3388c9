"""The planar scenario of Section 4.1 of the paper: a 7-link arm among boxes and half-planes.

The bundled ``planar7`` robot (links of 10, base at the origin, motion plane ``z = 0``) starts with
its end effector at ``(10, 45)``; the common field is :math:`(\\cos\\theta, \\sin\\theta)`,
:math:`\\theta = 5\\pi/8` (concavity towards the fourth quadrant). An operator script of moves
from ``{stand by, N, E, S, W, NE, SE, SW, NW}`` (step 0.75) drives the end effector; each step is
one convex solve (:class:`catenary_pin.IKSolver`, built once) with the local constraints
(47)-(48) of the current configuration (:func:`catenary_pin.collision.local_constraints`, mode
``"planes"``) and the three half-planes of the admissible region.

Proposition 5 (a step that cannot be made safely): the end-effector target
:math:`x' + \\delta (x_E - x')` is tried for :math:`\\delta = 1, 1/2, 1/4, \\dots` and the first
safe solution is accepted (status ``"partial"``, ``reached_fraction = delta``). The next step
continues from where the arm *is* (the commanded path is not remembered), as in the paper's on-line
operator loop: a blocked move is simply not carried out, and the operator sees the arm stop.

A step is *safe* when the solve succeeds and the independent coal check passes: every link capsule
(radius ``link_radius``) clear of every obstacle, every node inside the half-planes, and the
joint-space motion from the previous configuration (sub-sampled) clear as well. The constraints
themselves are computed with a slightly inflated radius (``link_radius + safety``) so that the
joint-space interpolation (nodes move on arcs, not on the straight segments the convex constraints
speak of) keeps a positive clearance. The end-effector node is fixed by the target, so the
solver does not see its local constraints; they are checked on the target before solving.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np

from . import collision as col
from .ik import IKSolver
from .robot import load_robot

__all__ = [
    "DEFAULT_MOVES",
    "MOVES",
    "default_scene",
    "parse_moves",
    "plot_planar",
    "run_planar",
]

_S = 1.0 / math.sqrt(2.0)
#: Unit directions of the operator's moves (``"stand by"`` does not move).
MOVES: dict[str, tuple[float, float]] = {
    "stand by": (0.0, 0.0),
    "N": (0.0, 1.0),
    "E": (1.0, 0.0),
    "S": (0.0, -1.0),
    "W": (-1.0, 0.0),
    "NE": (_S, _S),
    "SE": (_S, -_S),
    "SW": (-_S, -_S),
    "NW": (-_S, _S),
}
_ALIASES = {"standby": "stand by", "stand-by": "stand by", "stand_by": "stand by", "-": "stand by"}

START = (10.0, 45.0)
THETA = 5.0 * np.pi / 8.0


def _script(*chunks: tuple[str, int]) -> tuple[str, ...]:
    return tuple(m for move, n in chunks for m in [move] * n)


#: The default operator script (see :func:`default_scene` for the scene it was designed for).
DEFAULT_MOVES: tuple[str, ...] = _script(
    ("stand by", 2), ("N", 6), ("E", 14), ("SE", 10), ("S", 12), ("stand by", 2),
    ("W", 14), ("SW", 8), ("W", 10), ("NW", 10), ("W", 2), ("N", 14), ("NE", 8), ("E", 8),
)


def default_scene() -> tuple[list[col.Box], list[col.HalfSpace]]:
    """Two boxes and three half-planes (admissible region: their intersection)."""
    boxes = [
        col.box_2d([30.0, 20.0], [3.0, 4.0]),
        col.box_2d([-4.0, 30.0], [3.0, 3.0]),
    ]
    halfspaces = [
        col.HalfSpace([0.0, 1.0, 0.0], 48.0),  # y <= 48 (ceiling)
        col.HalfSpace([0.0, -1.0, 0.0], 14.0),  # y >= -14 (floor)
        col.HalfSpace([1.0, -0.5, 0.0], 25.0),  # x - y/2 <= 25 (slanted right wall)
    ]
    return boxes, halfspaces


def parse_moves(moves=None, moves_file=None) -> list[str]:
    """The move list: ``moves`` (names), or ``moves_file`` (one move per line, ``#`` comments)."""
    if moves is not None and moves_file is not None:
        raise ValueError("give moves or moves_file, not both")
    if moves_file is not None:
        lines = Path(moves_file).read_text().splitlines()
        moves = [ln.split("#", 1)[0].strip() for ln in lines]
        moves = [m for m in moves if m]
    if moves is None:
        moves = list(DEFAULT_MOVES)
    out = []
    for k, m in enumerate(moves):
        name = str(m).strip()
        key = _ALIASES.get(name.lower(), name.upper() if name.lower() != "stand by" else name)
        key = "stand by" if key.lower() == "stand by" else key
        if key not in MOVES:
            raise ValueError(f"move {k}: unknown move {m!r} (expected one of {list(MOVES)})")
        out.append(key)
    return out


def _ee_ok(lc: col.LocalConstraints, target: np.ndarray, hs: list[col.HalfSpace]) -> bool:
    """The target (the end-effector node, which the solver holds fixed) meets its constraints."""
    j = lc.n_nodes - 1
    if np.linalg.norm(target - lc.ball_center[j]) > lc.ball_radius[j]:
        return False
    if np.any(lc.plane_normal[j] @ target > lc.plane_offset[j]):
        return False
    return col.halfspace_violation(target[None, :], hs) <= 1e-9


def _constraint_radii(nodes, link_radius, safety, obstacles):
    """``link_radius + safety`` per link, less where the link is already nearer than that (the
    solver leaves a link on its plane to ~1e-8, which must not read as a collision next step)."""
    P = np.asarray(nodes, dtype=float)
    radii = np.full(len(P) - 1, link_radius + safety)
    for i in range(len(P) - 1):
        for o in obstacles:
            d = col.link_distance(P[i], P[i + 1], link_radius, o).distance
            radii[i] = min(radii[i], link_radius + max(0.0, d - 1e-6))
    return radii


def _interpolated_distance(robot, q0, q1, radius, obstacles, substeps):
    best = math.inf
    for t in np.linspace(0.0, 1.0, substeps + 1)[1:-1]:
        best = min(best, col.min_distance(robot.nodes((1 - t) * q0 + t * q1), radius,
                                          obstacles)[0])
    return best


def _percentile(values, p):
    return float(np.percentile(values, p)) if len(values) else math.nan


def run_planar(
    moves=None,
    moves_file=None,
    step: float = 0.75,
    theta: float = THETA,
    link_radius: float = 0.5,
    activation_distance: float = 4.0,
    progress: bool = False,
    obstacles=None,
    halfspaces=None,
    start=START,
    safety: float = 0.1,
    halfspace_safety: float = 0.05,
    halvings: int = 6,
    substeps: int = 10,
    solver: IKSolver | None = None,
) -> dict[str, Any]:
    """Run the scenario; a JSON-ready dict (see the module docstring for the step logic).

    ``obstacles``/``halfspaces`` default to :func:`default_scene`; ``safety`` inflates the link
    radius of the local constraints (the verification uses ``link_radius`` itself) and
    ``halfspace_safety`` tightens the half-planes given to the solver; ``halvings``
    is the number of Proposition-5 retries; ``substeps`` sub-samples the joint-space motion.
    """
    seq = parse_moves(moves, moves_file)
    scene_boxes, scene_hs = default_scene()
    obstacles = list(scene_boxes if obstacles is None else obstacles)
    hs = list(scene_hs if halfspaces is None else halfspaces)
    robot = load_robot("planar7")
    # The solver and the target check see the half-planes moved in by ``halfspace_safety``: nodes
    # sliding along a boundary move on arcs between steps (1e-3 outside measured without it).
    hs_in = [col.HalfSpace(h.normal, h.offset - halfspace_safety) for h in hs]
    if solver is None:
        solver = IKSolver(robot, theta=theta, halfspaces=hs_in)
    r_con = link_radius + safety
    reach = float(robot.structure.reach)

    start = np.asarray(start, dtype=float)
    res0 = solver.solve(np.array([start[0], start[1], 0.0]))
    if not res0.success:
        raise RuntimeError(f"start configuration: {res0.status} ({res0.message})")
    q = np.array(res0.q)
    steps: list[dict[str, Any]] = []
    fractions = [1.0 / 2**k for k in range(1, halvings + 1)]

    for k, move in enumerate(seq):
        nodes = robot.nodes(q)
        x_cur = nodes[-1, :2].copy()
        x_goal = x_cur + step * np.asarray(MOVES[move])
        lc = col.local_constraints(nodes[:, :2], _constraint_radii(nodes, link_radius, safety,
                                                                   obstacles),
                                   obstacles, activation_distance, mode="planes", fixed=(0,))
        accepted = None
        times = []
        for delta in [1.0, *fractions]:
            target = x_cur + delta * (x_goal - x_cur)
            if not _ee_ok(lc, target, hs_in):
                continue
            res = solver.solve(np.array([target[0], target[1], 0.0]), q_prev=q, local=lc,
                               halfspaces=hs_in)
            times.append(res.solve_time)
            if not res.success:
                continue
            dmin = col.min_distance(res.nodes, link_radius, obstacles)[0]
            viol = col.halfspace_violation(res.nodes, hs)
            dint = _interpolated_distance(robot, q, res.q, link_radius, obstacles, substeps)
            if dmin > 0 and dint > 0 and viol <= 1e-9:
                accepted = (delta, target, res, dmin, viol, dint)
                break
        if accepted is None:
            # Proposition 5 with delta -> 0: no safe motion towards the target; the arm holds
            # its (collision-free) configuration: "partial" with reached_fraction 0 ("blocked").
            status, delta, target = "partial", 0.0, x_cur
            new_q, err = q, float(np.linalg.norm(nodes[-1, :2] - x_cur))
            dmin = col.min_distance(nodes, link_radius, obstacles)[0]
            viol = col.halfspace_violation(nodes, hs)
            dint = math.inf
        else:
            delta, target, res, dmin, viol, dint = accepted
            status = "success" if delta == 1.0 else "partial"
            new_q, err = np.array(res.q), float(res.position_error)
        steps.append({
            "move": move,
            "target_position": [float(target[0]), float(target[1]), 0.0],
            "commanded_position": [float(x_goal[0]), float(x_goal[1]), 0.0],
            "target_rotation": None,
            "q": new_q.tolist(),
            "nodes": robot.nodes(new_q).tolist(),
            "status": status,
            "position_error": err,
            "orientation_error": None,
            "solve_time_s": float(sum(times)),
            "solves": len(times),
            "reached_fraction": float(delta),
            "min_distance": float(dmin),
            "interpolated_min_distance": float(dint),
            "halfspace_violation": float(viol),
            "joint_step": float(np.max(np.abs(new_q - q))),
            "active_constraints": lc.records,
        })
        if progress:
            print(f"step {k:3d} {move:8s} {status:8s} delta={delta:.3g} "
                  f"d={dmin:.3f} t={sum(times) * 1e3:.1f} ms")
        q = new_q

    ok = [s for s in steps if s["status"] == "success"]
    times = [s["solve_time_s"] for s in steps]
    summary = {
        "steps": len(steps),
        "succeeded": len(ok),
        "partial": sum(s["status"] == "partial" for s in steps),
        "failed": sum(s["status"] == "failed" for s in steps),
        "blocked": sum(s["reached_fraction"] == 0.0 for s in steps),
        "min_obstacle_distance": min((s["min_distance"] for s in steps), default=math.inf),
        "max_halfspace_violation": max((s["halfspace_violation"] for s in steps),
                                       default=-math.inf),
        "min_interpolated_distance": min((s["interpolated_min_distance"] for s in steps),
                                         default=math.inf),
        "max_position_error": max((s["position_error"] for s in ok), default=0.0),
        "solve_time_median_s": _percentile(times, 50),
        "solve_time_p95_s": _percentile(times, 95),
        "max_joint_step": max((s["joint_step"] for s in steps), default=0.0),
        "steps_with_active_planes": sum(
            any(c["kind"] == "plane" for c in s["active_constraints"]) for s in steps),
        "problems_built": solver.problems_built,
    }
    return {
        "scenario": "planar",
        "robot": {"name": robot.name, "urdf": str(robot.urdf), "ee_frame": robot.ee_frame,
                  "nq": int(robot.nq)},
        "options": {"step": step, "theta": theta, "link_radius": link_radius,
                    "constraint_radius": r_con, "activation_distance": activation_distance,
                    "start": start.tolist(), "reach": reach},
        "start": {"q": q0_list(res0), "nodes": res0.nodes.tolist()},
        "steps": steps,
        "obstacles": [o.to_dict() for o in obstacles],
        "halfspaces": [{"normal": _embed_normal(h.normal), "offset": float(h.offset)}
                       for h in hs],
        "summary": summary,
    }


def q0_list(res) -> list[float]:
    return np.asarray(res.q, dtype=float).tolist()


def _embed_normal(n) -> list[float]:
    n = np.asarray(n, dtype=float)
    return [float(n[0]), float(n[1]), float(n[2]) if len(n) > 2 else 0.0]


def plot_planar(result: dict[str, Any], path, constraints_step: int | None = None,
                every: int = 6) -> Path:
    """Stroboscopic view (Figure 18); with ``constraints_step`` also its plane constraints
    (Figure 19, magenta) drawn on that step's starting configuration."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.patches import Polygon

    steps = result["steps"]
    poses = [np.asarray(result["start"]["nodes"])] + [np.asarray(s["nodes"]) for s in steps]
    allp = np.concatenate(poses)[:, :2]
    for o in result["obstacles"]:
        c, h = np.array(o["center"][:2]), np.abs(np.array(o["rotation"])[:2, :2]) @ np.array(
            o["half_extents"][:2])
        allp = np.vstack([allp, c - h, c + h])
    lo, hi = allp.min(axis=0) - 6, allp.max(axis=0) + 6
    fig, ax = plt.subplots(figsize=(7, 7))
    for o in result["obstacles"]:
        c, h, R = np.array(o["center"]), np.array(o["half_extents"]), np.array(o["rotation"])
        corners = [c + R @ np.array([sx * h[0], sy * h[1], 0.0])
                   for sx, sy in ((-1, -1), (1, -1), (1, 1), (-1, 1))]
        ax.add_patch(Polygon(np.array(corners)[:, :2], closed=True, color="0.6", zorder=1))
    t = np.linspace(-1, 1, 2) * 1e3
    for h in result["halfspaces"]:
        n, off = np.array(h["normal"][:2]), h["offset"]
        p0 = n * off / (n @ n)
        d = np.array([-n[1], n[0]])
        line = p0[None, :] + t[:, None] * d[None, :]
        ax.plot(line[:, 0], line[:, 1], "r-", lw=1.5, zorder=2)
    for k, P in enumerate(poses[1:-1], start=1):
        if k % every == 0:
            ax.plot(P[:, 0], P[:, 1], "-", color="0.7", lw=1, zorder=3)
    ee = np.array([P[-1, :2] for P in poses])
    ax.plot(ee[:, 0], ee[:, 1], "g-", lw=1, zorder=4)
    for P, colr in ((poses[0], "k"), (poses[-1], "b")):
        ax.plot(P[:, 0], P[:, 1], "o-", color=colr, lw=2, ms=3, zorder=5)
    if constraints_step is not None:
        P = poses[constraints_step]
        ax.plot(P[:, 0], P[:, 1], "o-", color="c", lw=2, ms=3, zorder=5)
        for rec in steps[constraints_step]["active_constraints"]:
            if rec["kind"] != "plane":
                continue
            n, off = np.array(rec["normal"][:2]), rec["offset"]
            w = np.array(rec["point_on_link"][:2])  # drawn around the witness on the link
            p0 = w - n * (n @ w - off) / (n @ n)
            d = np.array([-n[1], n[0]]) / np.linalg.norm(n)
            line = p0[None, :] + np.array([-8.0, 8.0])[:, None] * d[None, :]
            ax.plot(line[:, 0], line[:, 1], "m-", lw=1.5, zorder=6)
    ax.set_xlim(lo[0], hi[0])
    ax.set_ylim(lo[1], hi[1])
    ax.set_aspect("equal")
    s = result["summary"]
    ax.set_title(f"planar7: {s['steps']} steps, {s['partial']} partial, "
                 f"min distance {s['min_obstacle_distance']:.3f}")
    path = Path(path)
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path
