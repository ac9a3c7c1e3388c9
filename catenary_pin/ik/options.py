"""The options of :class:`~catenary_pin.IKSolver`, checked once when the solver is built.

Options shared by every robot kind come first; the planar-only (``theta``) and cart-only
(``vertical``, ``horizontal``, ``horizontal_weight``, ``centring``) knobs are grouped after them,
and a solver refuses a knob its robot kind does not read.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

from catenary_pin.errors import InvalidArgumentError
from catenary_pin.nodes.backends import get_backend
from catenary_pin.nodes.constraints import as_halfspaces
from catenary_pin.robots.model import Robot
from catenary_pin.validate import as_vector, finite_real


@dataclass(frozen=True)
class IKOptions:
    """Options of :class:`IKSolver` (all have defaults that suit the bundled robots).

    Attributes:
        field: common field :math:`c` (dim 2 in the motion plane for planar chains, dim 3 else);
            nodes are pulled along :math:`-c`. Default: planar :math:`\\theta = \\pi/2`; S-R-S
            :math:`c = (0, 0, -1)` (elbow pulled up); cart: from ``vertical``/``horizontal``.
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
        vertical: cart: weight of the vertical field, sign = concavity (+ up: the chain sags).
        horizontal: cart: ``"forward"``, ``"none"`` or ``"backward"`` horizontal field.
        horizontal_weight, centring: cart weights :math:`\\gamma_H`, :math:`\\gamma_K`.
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
    for name in ("joint_limits", "refine"):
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
        o = replace(o, field=tuple(as_vector(o.field, "field", dim)))
    if o.theta is not None and finite_real(o.theta) is None:
        raise InvalidArgumentError("theta", "must be a finite angle in radians")
    return replace(o, halfspaces=tuple(as_halfspaces(o.halfspaces)))


