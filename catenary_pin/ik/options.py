"""The options of :class:`~catenary_pin.IKSolver`, checked once when the solver is built.

Options shared by every robot kind come first; the planar-only (``theta``) and cart-only
(``vertical``, ``horizontal``, ``horizontal_weight``, ``centring``) knobs are grouped after them,
and a solver refuses a knob its robot kind does not read.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, replace

import numpy as np

from catenary_pin.errors import InvalidArgumentError
from catenary_pin.ik.compile_policy import check_mode
from catenary_pin.nodes.backends import get_backend
from catenary_pin.nodes.constraints import as_halfspaces, as_node_constraints
from catenary_pin.robots.model import Robot
from catenary_pin.validate import as_vector, finite_real


@dataclass(frozen=True)
class IKOptions:
    """Options of :class:`IKSolver` (all have defaults that suit the bundled robots).

    Attributes:
        field: common field :math:`c` (dim 2 in the motion plane for planar chains, dim 3 else);
            nodes are pulled along :math:`-c`. Default: planar :math:`\\theta = \\pi/2`; S-R-S
            :math:`c = (0, 0, -1)` (elbow pulled up); cart: from ``vertical``/``horizontal``.
            Node-specific fields (Remark 1): one row per node of ``robot.nodes(q)``; rows of
            held nodes are ignored, equal rows give the common field's answer.
        theta: planar shortcut, :math:`c = (\\cos\\theta, \\sin\\theta)`.
        alpha: weight of the common field.
        beta_step, beta_max: the auxiliary functional's schedule (in units of ``alpha``): the
            paper adds a constant step; here ``beta`` starts at ``beta_step`` and doubles up to
            ``beta_max``, which reaches large weights (narrow normal cones near the workspace
            boundary) in a dozen solves.
        eps: link activity tolerance (default ``1e-5`` times the longest link); the end-effector
            error before polishing is at most ``n * eps`` (the FK check and Gauss-Newton polish
            then bring it under ``position_tolerance``).
        backend: a name of :data:`catenary_pin.nodes.backends.BACKENDS` (``"auto"``, the
            default: closed forms where exact, else Clarabel without cvxpy).
        joint_limits: enforce the URDF limits (search S-R-S redundancy and branches).
        refine: polish the decoded configuration with Gauss-Newton steps under Pinocchio FK.
        position_tolerance, orientation_tolerance: success thresholds for the FK check
            (default ``1e-7 * max(1, reach)`` and ``1e-7`` rad).
        target_mode: ``"equal"`` (exact target) or ``"soft"`` (distance cost, Remark 5).
        soft_weight: weight :math:`\\gamma_N` of the soft target.
        halfspaces: workspace half-spaces ``normal . x <= offset`` (world frame) on free nodes.
        node_constraints: the paper's general linear equalities (10) and inequalities (9) on
            named nodes (:class:`~catenary_pin.nodes.constraints.NodeConstraint`, or
            ``(node, normal, offset[, kind])`` tuples); a solve then succeeds only when the FK
            nodes satisfy them.
        vertical: cart: weight of the vertical field, sign = concavity (+ up: the chain sags).
        horizontal: cart: ``"forward"``, ``"none"`` or ``"backward"`` horizontal field.
        horizontal_weight, centring: cart weights :math:`\\gamma_H`, :math:`\\gamma_K`.
        limit_boundary: S-R-S full pose: when the elbow-circle scan finds no configuration inside
            the limits, also search the limits' boundary (several joints exactly at their limits
            leave a single elbow angle, which a scan misses); it costs tens of milliseconds on
            such a failure, so the batch call turns it off.
        obstacles: convex obstacles (:class:`~catenary_pin.Box`, ``Sphere``, ``Capsule``,
            ``ConvexMesh``, or a :class:`~catenary_pin.obstacles.scene.Scene`): a solve then
            succeeds only when every link capsule is clear of them
            (:mod:`catenary_pin.ik.collision`).
        geometry: the robot's collision model among ``obstacles``: ``"urdf"`` (its URDF's
            collision geometry, meshes as convex hulls, with self-collision:
            :mod:`catenary_pin.obstacles.robot_geometry`), ``"capsules"`` (capsules of
            ``link_radius`` around the node segments) or ``"segments"`` (the paper's bare
            segments, radius 0, only when asked for). None (default): ``"capsules"`` when
            ``link_radius`` is given, else ``"urdf"`` when the URDF has collision geometry; a
            robot without any needs an explicit ``link_radius``.
        link_radius: radius of the capsules around the segments between consecutive nodes (for
            an S-R-S arm the base column, upper arm, forearm and hand), one number or one per
            segment; 0 is refused unless ``geometry="segments"``.
        margin: clearance asked for (model units): a success keeps every link at least this far
            from every obstacle, in every geometry mode.
        srdf: an SRDF whose ``<disable_collisions>`` pairs the self-collision check skips
            (``geometry="urdf"``; by default the SRDF shipped beside the URDF, if any).
        clearance: in [0, 1]: when the field's answer collides, how far the elbow goes from the
            edge of the clear arc nearest to the field's choice (0) towards the arc's middle (1).
        compile: when the compiled kernel takes over from its numpy twin (same answers):
            ``"auto"`` at once if this machine's cache holds it, else once the numpy path has
            spent about the compile's time; ``"eager"`` from the first solve; ``"never"``; None
            (default): ``CATENARY_PIN_COMPILE``, else ``"auto"``
            (:mod:`catenary_pin.ik.compile_policy`).
        certify: ``"urdf"`` checks the final configuration also with the URDF's own collision
            geometry (Pinocchio ``GeometryModel`` and coal) against the obstacles; None: no.
    """

    field: tuple | None = None
    theta: float | None = None
    alpha: float = 1.0
    beta_step: float = 0.5
    beta_max: float = 1000.0
    eps: float | None = None
    backend: str = "auto"
    joint_limits: bool = True
    refine: bool = True
    position_tolerance: float | None = None
    orientation_tolerance: float = 1e-7
    target_mode: str = "equal"
    soft_weight: float = 10.0
    halfspaces: tuple = ()
    vertical: float = 1.0
    horizontal: str = "none"
    horizontal_weight: float = 0.5
    centring: float = 0.1
    obstacles: tuple = ()
    link_radius: float | tuple | None = None
    certify: str | None = None
    geometry: str | None = None
    margin: float = 0.0
    srdf: str | None = None
    clearance: float = 1.0
    node_constraints: tuple = ()
    limit_boundary: bool = True
    compile: str | None = None


def options_section() -> str:
    """The options as the ``Keyword Args:`` section of :class:`~catenary_pin.IKSolver`'s
    docstring: the ``Attributes:`` entries above, so that ``help(IKSolver)`` lists every option
    from the one text that documents them."""
    _, found, entries = (IKOptions.__doc__ or "").partition("\n    Attributes:\n")
    return "    Keyword Args:\n" + entries.rstrip() + "\n" if found else ""


_OPTION_NAMES = set(IKOptions.__dataclass_fields__)


def known_options(options: dict) -> dict:
    unknown = set(options) - _OPTION_NAMES
    if unknown:
        raise InvalidArgumentError(
            sorted(unknown)[0], f"unknown option; valid options are {sorted(_OPTION_NAMES)}"
        )
    return options


def _obstacles(obstacles) -> tuple:
    """The obstacles option checked; none given: no coal import."""
    if isinstance(obstacles, (tuple, list)) and not obstacles:
        return ()
    from catenary_pin.obstacles.distance import _obstacle_list

    return tuple(_obstacle_list(obstacles))


def check_options(robot: Robot, o: IKOptions) -> IKOptions:
    get_backend(o.backend)
    for name in ("alpha", "beta_step", "soft_weight", "horizontal_weight"):
        v = getattr(o, name)
        if finite_real(v) is None or v <= 0:
            raise InvalidArgumentError(name, f"must be a positive finite number, got {v!r}")
    for name in ("beta_max", "centring"):
        v = getattr(o, name)
        if finite_real(v) is None or v < 0:
            raise InvalidArgumentError(name, f"must be a non-negative finite number, got {v!r}")
    for name in ("joint_limits", "refine", "limit_boundary"):
        if not isinstance(getattr(o, name), bool):
            raise InvalidArgumentError(name, f"must be True or False, got {getattr(o, name)!r}")
    ot = o.orientation_tolerance
    if finite_real(ot) is None or ot <= 0:
        raise InvalidArgumentError("orientation_tolerance",
                                   f"must be a positive finite number, got {ot!r}")
    for name in ("eps", "position_tolerance"):
        v = getattr(o, name)
        if v is not None and (finite_real(v) is None or v <= 0):
            raise InvalidArgumentError(name, f"must be a positive finite number, got {v!r}")
    if o.target_mode not in ("equal", "soft"):
        raise InvalidArgumentError("target_mode",
                                   f"must be 'equal' or 'soft', got {o.target_mode!r}")
    if o.horizontal not in ("forward", "none", "backward"):
        raise InvalidArgumentError("horizontal", "must be 'forward', 'none' or 'backward'")
    if finite_real(o.vertical) is None:
        raise InvalidArgumentError("vertical", "must be a finite number")
    dim = 2 if robot.kind == "planar" else 3
    if o.field is not None:
        try:
            per_node = np.ndim(o.field) == 2  # Remark 1: one row per node of robot.nodes(q)
        except ValueError:  # ragged: as_vector names the problem
            per_node = False
        if per_node:
            rows = np.asarray(o.field, dtype=object)
            o = replace(o, field=tuple(tuple(as_vector(r, "field", dim)) for r in rows))
        else:
            o = replace(o, field=tuple(as_vector(o.field, "field", dim)))
    o = replace(o, node_constraints=as_node_constraints(o.node_constraints,
                                                        robot.structure.n_nodes))
    if o.theta is not None and finite_real(o.theta) is None:
        raise InvalidArgumentError("theta", "must be a finite angle in radians")
    o = replace(o, compile=check_mode(o.compile))
    if o.certify not in (None, "urdf"):
        raise InvalidArgumentError("certify", f"must be None or 'urdf', got {o.certify!r}")
    obstacles = getattr(o.obstacles, "obstacles", o.obstacles)  # a Scene gives its shapes
    o = replace(o, halfspaces=tuple(as_halfspaces(o.halfspaces)),
                obstacles=_obstacles(obstacles))
    return _geometry_options(robot, o)


def _geometry_options(robot: Robot, o: IKOptions) -> IKOptions:
    """``geometry``, ``link_radius``, ``margin``, ``srdf``, ``clearance``: checked and resolved
    (``geometry`` None becomes the mode the obstacles are checked in)."""
    from catenary_pin.obstacles.robot_geometry import has_collision_geometry

    m = finite_real(o.margin)
    if m is None or m < 0:
        raise InvalidArgumentError("margin", f"must be a number >= 0, got {o.margin!r}")
    w = finite_real(o.clearance)
    if w is None or not 0.0 <= w <= 1.0:
        raise InvalidArgumentError("clearance", f"must be a number in [0, 1], got "
                                   f"{o.clearance!r}")
    if o.srdf is not None and not isinstance(o.srdf, (str, os.PathLike)):
        raise InvalidArgumentError("srdf", f"expected a path, got {type(o.srdf).__name__}")
    if o.srdf is not None and not os.path.isfile(o.srdf):
        raise InvalidArgumentError("srdf", f"no such file: {o.srdf}")
    if o.geometry not in (None, "urdf", "capsules", "segments"):
        raise InvalidArgumentError("geometry", f"must be 'urdf', 'capsules', 'segments' or "
                                   f"None, got {o.geometry!r}")
    radius = None if o.link_radius is None else _radius_option(o.link_radius)
    geometry = o.geometry
    if not o.obstacles and geometry is None:
        return replace(o, link_radius=0.0 if radius is None else radius, margin=m,
                       clearance=w)
    zero = radius is not None and max(np.atleast_1d(radius)) == 0.0  # no capsule at all
    if geometry is None:
        if radius is not None:
            geometry = "capsules"
        elif has_collision_geometry(robot.urdf):
            geometry = "urdf"
        else:
            raise InvalidArgumentError(
                "link_radius", f"{robot.urdf.name} has no collision geometry: give the capsules "
                "around the links a radius (link_radius=R), or geometry='segments' for bare "
                "segments")
    if geometry == "capsules" and (radius is None or zero):
        raise InvalidArgumentError(
            "link_radius", "capsules need a radius > 0 (a zero radius only checks the axis "
            "segments: ask for it with geometry='segments')")
    if geometry == "segments":
        if radius is not None and not zero:
            raise InvalidArgumentError("link_radius", "geometry='segments' has radius 0; use "
                                       "geometry='capsules' for a radius")
        radius = 0.0
    if geometry == "urdf":
        if radius is not None:
            raise InvalidArgumentError("link_radius", "geometry='urdf' uses the URDF's collision "
                                       "geometry, not capsules: leave link_radius out")
        radius = 0.0
    return replace(o, geometry=geometry, link_radius=radius, margin=m, clearance=w)


def _radius_option(value) -> float | tuple:
    """A number >= 0 or a sequence of them (their count is checked against the robot's segments
    by :class:`~catenary_pin.ik.collision.CollisionSolver`)."""
    if isinstance(value, (list, tuple, np.ndarray)):
        out = tuple(finite_real(v) for v in np.asarray(value, dtype=object).ravel())
        if not out or any(v is None or v < 0 for v in out):
            raise InvalidArgumentError("link_radius", f"expected numbers >= 0, got {value!r}")
        return out
    v = finite_real(value)
    if v is None or v < 0:
        raise InvalidArgumentError("link_radius", f"expected a number >= 0 or one per segment, "
                                   f"got {value!r}")
    return v


