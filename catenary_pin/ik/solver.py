"""Inverse kinematics by the catenary method: the :class:`IKSolver` facade.

Flow of a solve (the strategy of the robot kind does steps 1-3, :class:`~catenary_pin.ik.context.
SolveContext` the shared parts):

1. Build the node targets: the end-effector point; for an S-R-S arm with an attitude, also the
   wrist point :math:`W = p + R\\,w_{ee}` (Section 2.4), which leaves the elbow as the only free
   node.
2. Solve the relaxed problem through the admissibility loop (common field, then Proposition 4's
   and Remark 2's forces). An infeasible relaxation is a certificate that no configuration reaches
   the target. Closed forms run where they are exact (the elbow circle; a free chain through its
   dual), compiled with numba for S-R-S arms; the backend's convex problem solves the rest.
3. Decode the nodes to joint values in closed form; for S-R-S arms search the 8 branches and the
   elbow circle for a configuration inside the joint limits, nearest to the field's choice.
4. Check with Pinocchio FK; polish with a few Gauss-Newton steps when the activity tolerance left
   an error above the tolerance. Only an FK-confirmed configuration inside the limits is reported
   as a success.
"""

from __future__ import annotations

import importlib
import math
import threading
import time

import numpy as np

from catenary_pin.errors import ConcurrentUseError, InvalidArgumentError
from catenary_pin.ik import result as st
from catenary_pin.ik.context import SolveContext
from catenary_pin.ik.options import IKOptions, check_options, known_options, options_section
from catenary_pin.ik.result import IKResult
from catenary_pin.nodes.constraints import as_halfspaces
from catenary_pin.nodes.shape import NodeProblemBackend, ProblemShape
from catenary_pin.robots.model import Robot
from catenary_pin.validate import all_finite, as_position, as_rotation, embed3

_clock = time.perf_counter
#: One strategy per robot kind (``module:class`` of :mod:`catenary_pin.ik`), imported when a
#: solver of that kind is first made: ``import catenary_pin`` loads none of their kernels.
STRATEGIES = {"srs": "srs:SRSStrategy", "planar": "planar:PlanarStrategy",
              "cart": "cart:CartStrategy", "offset_srs": "offset_srs:OffsetSRSStrategy",
              "six_r": "six_r:SixRStrategy",
              "searched_six_r": "searched_six_r:SearchedSixRStrategy"}


def strategy_class(kind: str):
    """The strategy class of robot kind ``kind`` (:data:`STRATEGIES`)."""
    module, name = STRATEGIES[kind].split(":")
    return getattr(importlib.import_module(f"catenary_pin.ik.{module}"), name)


class IKSolver:
    """Catenary IK for one robot. Build once, call :meth:`solve` for each target.

    A solver reuses buffers and the robot's Pinocchio data, so one solver serves one thread at a
    time: a call that overlaps another raises :class:`~catenary_pin.ConcurrentUseError` instead
    of returning a wrong answer. Use one solver per thread (the batch call,
    :func:`catenary_pin.solve_srs_batch`, runs its own threads safely).

    Options are keyword arguments, the fields of :class:`~catenary_pin.IKOptions` (listed
    below); an unknown name raises :class:`~catenary_pin.InvalidArgumentError` naming it.
    """

    def __init__(self, robot: Robot, **options):
        if not isinstance(robot, Robot):
            raise InvalidArgumentError("robot",
                                       f"expected a catenary_pin Robot, got {type(robot)!r}")
        self.robot = robot
        self.options = check_options(robot, IKOptions(**known_options(options)))
        self.kind = robot.kind
        self.ctx = SolveContext(robot, self.options)
        self.strategy = strategy_class(self.kind)(self.ctx)
        self._busy = threading.Lock()
        # Whether the compiled full-pose path may answer before the obstacle layer and the
        # option half-spaces (neither of which it knows).
        self._pose_kernel = (self.kind in ("srs", "offset_srs", "six_r", "searched_six_r")
                             and not self.options.obstacles and not self.options.certify
                             and not self.options.halfspaces)
        self._fast_pose = self._pose_kernel and getattr(self.strategy, "kernel", None) is not None
        self._fast_position = (self._pose_kernel
                               and getattr(self.strategy, "position_kernel", None) is not None)
        # A kernel not compiled yet: the numpy path pays for it first (ik.compile_policy).
        policy = getattr(self.strategy, "compile_policy", None)
        self._policy = policy if policy is not None and policy.pending else None
        # Obstacles: a layer that checks the free answer and searches when it collides.
        self.collision = None
        if self.options.obstacles or self.options.certify:
            from catenary_pin.ik.collision import CollisionSolver  # coal, scipy: when used

            self.collision = CollisionSolver(robot, self.ctx, self.strategy, self._solve_free,
                                             self.options)

    def __repr__(self) -> str:
        """One line: the robot, its structure, the backend and every option away from this
        robot's default (obstacles, half-spaces and node constraints by their count)."""
        default = check_options(self.robot, IKOptions())  # defaults as resolved for this robot
        parts = [f"robot={self.robot.name!r}", f"kind={self.kind!r}",
                 f"backend={self.options.backend!r}"]
        for name in IKOptions.__dataclass_fields__:
            value = getattr(self.options, name)
            if name == "backend" or _same(value, getattr(default, name)):
                continue
            if name in ("obstacles", "halfspaces", "node_constraints"):
                parts.append(f"{len(value)} {name.replace('_', ' ')}")
            elif name == "field" and np.ndim(value) == 2:
                parts.append(f"field=<{len(value)} node rows>")
            else:
                parts.append(f"{name}={value!r}")
        return f"IKSolver({', '.join(parts)})"

    # --- what the strategies hold, for tests and tools --------------------------------------
    @property
    def eps(self) -> float:
        return self.ctx.eps

    @property
    def pos_tol(self) -> float:
        return self.ctx.pos_tol

    @property
    def srs(self):
        """The S-R-S decoder (S-R-S arms only)."""
        return self.strategy.dec

    @property
    def _kernel(self):
        return getattr(self.strategy, "kernel", None)

    @_kernel.setter
    def _kernel(self, value) -> None:
        self.strategy.kernel = value
        self._fast_pose = self._pose_kernel and value is not None

    def compile_kernel(self):
        """The compiled kernel now, whatever the ``compile`` policy would wait for (a batch
        call, for instance); None where the solver has none (``compile="never"``, or no compiled
        path for this robot and these options)."""
        policy = self._policy
        if self._kernel is None and policy is not None:
            self._policy = None
            self._kernel = policy.make()
        return self._kernel

    def problem(self, shape: ProblemShape) -> NodeProblemBackend:
        """The compiled problem of ``shape``, built on first use only."""
        return self.ctx.problem(shape)

    @property
    def _problems(self) -> dict:
        return self.ctx.problems

    @property
    def problems_built(self) -> int:
        return len(self.ctx.problems)

    def cart_field(self, direction: np.ndarray) -> np.ndarray:
        """The cart's field for a base-to-target ``direction`` (cart robots only)."""
        return self.strategy.cart_field(direction)

    # --- the entry point ----------------------------------------------------------------------
    def solve(self, position, rotation=None, q_prev=None, field=None, local=None,
              halfspaces=None) -> IKResult:
        """Solve for the end-effector ``position`` (and ``rotation``, a 3x3 matrix, if given).

        Args:
            position: target point, world frame (planar chains also accept 2 plane coordinates).
            rotation: target attitude (S-R-S arms), or None for a position-only target.
            q_prev: previous configuration when tracking: branches and singular angles follow it.
            field: field for this solve (overrides the option): one vector, or one row per node
                of ``robot.nodes(q)`` (Remark 1).
            local: local obstacle constraints (:class:`catenary_pin.obstacles.LocalConstraints`).
            halfspaces: workspace half-spaces for this solve (override the option).

        With ``obstacles``, success also means that every link capsule is clear of them
        (``res.min_distance``); status ``collision`` otherwise (:mod:`catenary_pin.ik.collision`).
        """
        if not self._busy.acquire(blocking=False):
            raise ConcurrentUseError(
                "this IKSolver is already solving in another thread; use one solver per thread")
        try:
            # The regular full pose of an S-R-S arm: the compiled path, straight from here.
            if (self._fast_pose and rotation is not None and local is None
                    and halfspaces is None):
                t0 = _clock()
                res = self.strategy.solve_pose_compiled(position, rotation, q_prev, field)
                if res is not None:
                    res.solve_time = _clock() - t0
                    return res
                return self._solve(position, rotation, q_prev, field, local, halfspaces, True)
            if (self._fast_position and rotation is None and local is None
                    and halfspaces is None):  # a 6R's or searched arm's position target
                t0 = _clock()
                res = self.strategy.solve_position_compiled(position, q_prev, field)
                if res is not None:
                    res.solve_time = _clock() - t0
                    return res
            res = self._solve(position, rotation, q_prev, field, local, halfspaces)
            if self._policy is not None:
                kernel = self._policy.charge(res.solve_time)
                if kernel is not None:
                    self._policy, self._kernel = None, kernel
            return res
        finally:
            self._busy.release()

    def _solve(self, position, rotation, q_prev, field, local, halfspaces,
               tried=False) -> IKResult:
        if self.collision is None:
            return self._solve_free(position, rotation, q_prev, field, local, halfspaces, tried)
        t0 = time.perf_counter()
        res = self.collision.solve(position, rotation, q_prev, field, local, halfspaces)
        res.solve_time = time.perf_counter() - t0
        return res

    def _solve_free(self, position, rotation, q_prev, field, local, halfspaces,
                    tried=False) -> IKResult:
        """The solve without the obstacle layer; ``tried``: the compiled full-pose path has
        already declined this target."""
        t0 = time.perf_counter()
        strategy, ctx = self.strategy, self.ctx
        if (not tried and rotation is not None and getattr(strategy, "kernel", None) is not None
                and local is None and halfspaces is None and not self.options.halfspaces):
            res = strategy.solve_pose_compiled(position, rotation, q_prev, field)
            if res is not None:
                res.solve_time = time.perf_counter() - t0
                return res
        r = self.robot
        position = as_position(position, "position", 2 if self.kind == "planar" else 3)
        if rotation is not None:
            rotation = as_rotation(rotation, "rotation")
            if self.kind == "cart":
                raise InvalidArgumentError("rotation", "the arm on a cart takes position targets "
                                           "only")
        if q_prev is not None:
            q_prev = r.check_q(q_prev, "q_prev")
        hs = self.options.halfspaces if halfspaces is None else as_halfspaces(halfspaces)
        if field is not None:
            field = ctx.check_field(field, strategy.field_dim)
        if local is not None:
            self._check_local(local)
        prev = r.chain_angles(q_prev) if q_prev is not None else None
        outside = self._outside_workspace(position, rotation, hs)
        if outside:
            res = ctx.fail(st.INFEASIBLE, outside, prev)
        else:
            res = strategy.solve(position, rotation, prev, field, local, hs)
        res.solve_time = time.perf_counter() - t0
        if not res.success and q_prev is not None:
            # A tracking run holds its last good configuration; the attempt stays inspectable.
            res.extras["attempt"] = res.q
            res.q = np.array(q_prev, dtype=float)
            res.nodes = r.nodes(res.q)
        return res

    def _check_local(self, local) -> None:
        names = ("ball_center", "ball_radius", "plane_normal", "plane_offset")
        if not all(hasattr(local, n) for n in names):
            raise InvalidArgumentError(
                "local", f"expected LocalConstraints (with {', '.join(names)}), got "
                f"{type(local).__name__}")
        m = self.robot.structure.n_nodes
        centre = np.asarray(local.ball_center, dtype=float)
        dims = (2, 3) if self.kind == "planar" else (3,)
        if centre.ndim != 2 or centre.shape[0] != m or centre.shape[1] not in dims:
            raise InvalidArgumentError(
                "local", f"constraints for {centre.shape} nodes; this robot has {m} nodes of "
                f"dimension {' or '.join(map(str, dims))}")
        arrays = [centre] + [np.asarray(getattr(local, n), dtype=float) for n in names[1:]]
        # one finite sum says that every entry is (a NaN or an infinity makes its array's sum
        # NaN or infinite); otherwise, or when a sum overflows, array by array
        if math.isfinite(sum(float(a.sum()) for a in arrays)):
            return
        for n, a in zip(names, arrays, strict=True):
            if not all_finite(a):
                raise InvalidArgumentError("local", f"{n} contains NaN or infinite values")

    def _outside_workspace(self, position, rotation, hs) -> str:
        """Held nodes (the target; a full pose's wrist) outside a half-space: no solve needed."""
        if not hs:
            return ""
        for what, x in self.strategy.held_points(position, rotation).items():
            x3 = embed3(x)  # validated already: 2-D points sit at z = 0, as HalfSpace.values has
            for k, h in enumerate(hs):
                v = float(x3[: h.dim] @ h.normal) - h.offset
                if v > self.ctx.pos_tol:
                    return (f"{what} outside the admissible workspace: half-space {k} violated "
                            f"by {v:.4g}; no configuration reaches it")
        return ""


# help(IKSolver) and the API reference list the options where a user looks for them.
IKSolver.__doc__ = f"{IKSolver.__doc__.rstrip()}\n\n{options_section()}"


def _same(a, b) -> bool:
    try:
        return bool(a == b)
    except (TypeError, ValueError):  # arrays: never a default
        return False


def solve_ik(robot: Robot, position, rotation=None, q_prev=None, **options) -> IKResult:
    """One-call IK: ``solve_ik(robot, position, rotation=None, q_prev=None, **IKOptions)``.

    Solvers are cached on the robot per option set (and go with it), so repeated calls re-solve
    compiled problems.
    """
    if not isinstance(robot, Robot):
        raise InvalidArgumentError("robot", f"expected a catenary_pin Robot, got {type(robot)!r}")
    key = tuple(sorted((k, _hashable(v)) for k, v in options.items()))
    solver = robot.solvers.get(key)
    if solver is None:
        solver = robot.solvers[key] = IKSolver(robot, **options)
    return solver.solve(position, rotation, q_prev=q_prev)


def _hashable(v):
    if isinstance(v, np.ndarray):
        return tuple(v.ravel().tolist())
    if isinstance(v, (list, tuple)):
        return tuple(_hashable(x) for x in v)
    try:
        hash(v)
    except TypeError:
        return ("unhashable", type(v).__name__, repr(v))  # IKSolver will reject or accept it
    return v
