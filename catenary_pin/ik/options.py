"""The options of :class:`~catenary_pin.IKSolver`, checked once when the solver is built.

Options shared by every robot kind come first; the planar-only (``theta``) and cart-only
(``vertical``, ``horizontal``, ``horizontal_weight``, ``centring``) knobs are grouped after them,
and a solver refuses a knob its robot kind does not read.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from catenary_pin.errors import InvalidArgumentError
from catenary_pin.nodes.backends import get_backend
from catenary_pin.nodes.constraints import as_halfspaces, as_node_constraints
from catenary_pin.obstacles.distance import _obstacle_list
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
        link_radius: radius of the capsules around the segments between consecutive nodes (for
            an S-R-S arm the base column, upper arm, forearm and hand), one number or one per
            segment (0: the paper's segments).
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
    link_radius: float | tuple = 0.0
    certify: str | None = None
    node_constraints: tuple = ()
    limit_boundary: bool = True


_OPTION_NAMES = set(IKOptions.__dataclass_fields__)


def known_options(options: dict) -> dict:
    unknown = set(options) - _OPTION_NAMES
    if unknown:
        raise InvalidArgumentError(
            sorted(unknown)[0], f"unknown option; valid options are {sorted(_OPTION_NAMES)}"
        )
    return options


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
    if o.certify not in (None, "urdf"):
        raise InvalidArgumentError("certify", f"must be None or 'urdf', got {o.certify!r}")
    obstacles = getattr(o.obstacles, "obstacles", o.obstacles)  # a Scene gives its shapes
    return replace(o, halfspaces=tuple(as_halfspaces(o.halfspaces)),
                   obstacles=tuple(_obstacle_list(obstacles)),
                   link_radius=_radius_option(o.link_radius))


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


