"""The planar scenario of Section 4.1 of the paper: a 7-link arm among boxes and half-planes.

The bundled ``planar7`` robot (links of 10, base at the origin, motion plane ``z = 0``) starts with
its end effector at ``(10, 45)``; the common field is :math:`(\\cos\\theta, \\sin\\theta)`,
:math:`\\theta = 5\\pi/8` (concavity towards the fourth quadrant). An operator script of moves
from ``{stand by, N, E, S, W, NE, SE, SW, NW}`` (step 0.75) drives the end effector; each step is
one convex solve (:class:`catenary_pin.IKSolver`, built once) with the local constraints
(47)-(48) of the current configuration (:func:`catenary_pin.obstacles.local_constraints`, mode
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
import sys
from pathlib import Path

import numpy as np

import catenary_pin.obstacles as col
from catenary_pin.errors import InvalidArgumentError
from catenary_pin.ik.solver import IKSolver
from catenary_pin.robots.model import load_robot
from catenary_pin.track.common import robot_info
from catenary_pin.track.result import TrackResult
from catenary_pin.track.safe_tracker import SafeTracker
from catenary_pin.track.scenario import Scenario
from catenary_pin.validate import finite_real, positive

__all__ = ["DEFAULT_MOVES", "MOVES", "default_scene", "parse_moves", "run"]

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
        raise InvalidArgumentError("moves", "give moves or moves_file, not both")
    if moves_file is not None:
        try:
            lines = Path(moves_file).read_text(encoding="utf-8").splitlines()
        except OSError as e:
            raise InvalidArgumentError("moves_file", f"cannot read {moves_file}: {e}") from None
        except UnicodeDecodeError as e:
            raise InvalidArgumentError("moves_file", f"{moves_file} is not UTF-8 text (byte "
                                       f"{e.start}: {e.reason})") from None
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
            raise InvalidArgumentError("moves", f"move {k}: unknown move {m!r} (expected one of "
                                       f"{list(MOVES)})")
        out.append(key)
    return out




HELP = "planar 7-link arm among two boxes and three half-planes (Section 4.1)"


def add_arguments(p) -> None:
    p.add_argument("--moves-file", dest="moves_file", default=None, metavar="FILE",
                   help="operator moves, one per line (N, E, S, W, NE, SE, SW, NW, stand by); "
                        "default: the built-in script")
    p.add_argument("--moves", nargs="+", default=None, metavar="MOVE",
                   help="operator moves on the command line")
    p.add_argument("--interactive", action="store_true",
                   help="read moves from standard input, one per line, until an empty line")
    p.add_argument("--step", type=float, default=0.75, help="move length (default 0.75)")


def run(moves=None, moves_file=None, interactive: bool = False, step: float = 0.75,
        theta: float = THETA, link_radius: float = 0.5, activation_distance: float = 4.0,
        safety: float = 0.1, halfspace_safety: float = 0.05, obstacles=None, halfspaces=None,
        start=START, progress: bool = False) -> TrackResult:
    """Run the scenario; one convex solve per try (see the module docstring)."""
    if interactive:
        moves = []
        for line in sys.stdin:
            if not line.strip():
                break
            moves.append(line.strip())
    seq = parse_moves(moves, moves_file)
    if finite_real(step) is None or step <= 0:
        raise InvalidArgumentError("step", f"must be a positive number, got {step!r}")
    scene_boxes, scene_hs = default_scene()
    obstacles = list(scene_boxes if obstacles is None else obstacles)
    hs = list(scene_hs if halfspaces is None else halfspaces)
    robot = load_robot("planar7")
    halfspace_safety = positive(halfspace_safety, "halfspace_safety", allow_zero=True)
    hs_in = [col.HalfSpace(h.normal, h.offset - halfspace_safety) for h in hs]
    solver = IKSolver(robot, theta=theta, halfspaces=hs_in)
    tracker = SafeTracker(solver, obstacles, hs, link_radius=link_radius,
                          activation_distance=activation_distance, safety=safety,
                          halfspace_safety=halfspace_safety)
    start = np.asarray(start, dtype=float)
    res0 = solver.solve(np.array([start[0], start[1], 0.0]))
    if not res0.success:
        raise InvalidArgumentError("start", f"start point not reachable: {res0.status} "
                                   f"({res0.message})")
    out = TrackResult("planar", robot_info(robot), model=robot,
                      options={"step": step, "theta": theta, "link_radius": link_radius,
                               "activation_distance": activation_distance, "safety": safety,
                               "halfspace_safety": halfspace_safety, "moves": len(seq)})
    q = np.array(res0.q)
    it = seq
    if progress:
        from tqdm import tqdm

        it = tqdm(seq, desc="planar", unit="step", file=sys.stderr)
    for k, move in enumerate(it):
        x = robot.nodes(q)[-1]
        goal = x + step * np.array([*MOVES[move], 0.0])
        o = tracker.step(q, goal)
        q_new = np.asarray(o.q)
        ee = robot.ee_pose(q_new).translation
        out.steps.append({
            "index": k,
            "move": move,
            "target_position": np.asarray(o.target_position).tolist(),
            "commanded_position": goal.tolist(),
            "target_rotation": None,
            "q": q_new.tolist(),
            "nodes": robot.nodes(q_new).tolist(),
            "ee_position": ee.tolist(),
            "status": o.status,
            "success": o.success,
            "solved": True,
            "message": o.message or ("" if o.reached_fraction == 1.0 else
                       f"moved {o.reached_fraction:.3g} of the step (Proposition 5)"),
            "position_error": float(np.linalg.norm(ee - o.target_position)),
            "orientation_error": None,
            "solve_time_s": o.solve_time,
            "solves": o.solves,
            "reached_fraction": o.reached_fraction,
            "min_distance": o.min_distance,
            "interpolated_min_distance": o.interpolated_min_distance,
            "halfspace_violation": o.halfspace_violation,
            "active_constraints": o.constraints,
        })
        q = q_new
    st_ = out.steps
    out.compute_summary(
        partial=sum(s["status"] == "partial" for s in st_),
        blocked=sum(s["reached_fraction"] == 0.0 for s in st_),
        min_obstacle_distance=min((s["min_distance"] for s in st_), default=math.inf),
        min_interpolated_distance=min((s["interpolated_min_distance"] for s in st_),
                                      default=math.inf),
        max_halfspace_violation=max((s["halfspace_violation"] for s in st_), default=-math.inf),
        steps_with_active_planes=sum(any(c["kind"] == "plane" for c in s["active_constraints"])
                                     for s in st_),
        problems_built=solver.problems_built,
    )
    out.extra["obstacles"] = [ob.to_dict() for ob in obstacles]
    out.extra["halfspaces"] = [{"normal": _embed_normal(h.normal), "offset": float(h.offset)}
                               for h in hs]
    out.extra["start"] = {"q": np.asarray(res0.q).tolist(), "nodes": res0.nodes.tolist()}
    return out


def _embed_normal(n) -> list[float]:
    n = np.asarray(n, dtype=float)
    return [float(n[0]), float(n[1]), float(n[2]) if len(n) > 2 else 0.0]


SCENARIO = Scenario("planar", run, HELP, add_arguments)
