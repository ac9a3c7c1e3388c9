"""Tracking scenarios of the paper's Section 4: ``python -m catenary_pin.track SCENARIO``.

``run_scenario(name, **options)`` runs one (``ellipse``, ``cart``, ``delta``; ``planar`` when its
module is installed) and returns a :class:`TrackResult`: the step dicts, the robot, the summary
numbers, with ``to_dict()`` / ``to_json()``; :func:`write_json`, :func:`write_csv` and
:func:`write_plot` write it atomically. A viewer takes the same object (``result.model`` is the
:class:`catenary_pin.Robot`).
"""

from .output import atomic_write, csv_text, format_summary, write_csv, write_json
from .plot import plot_result, write_plot
from .result import INTERPOLATED, TrackResult, json_safe
from .scenarios import (
    SCENARIOS,
    Scenario,
    available_scenarios,
    cart_shape,
    ellipse_path,
    euler_zyz,
    ik_step,
    plane_offset,
    register,
    robot_info,
    run_cart,
    run_delta,
    run_ellipse,
    run_scenario,
)

__all__ = [
    "INTERPOLATED",
    "SCENARIOS",
    "Scenario",
    "TrackResult",
    "atomic_write",
    "available_scenarios",
    "cart_shape",
    "csv_text",
    "ellipse_path",
    "euler_zyz",
    "format_summary",
    "ik_step",
    "json_safe",
    "plane_offset",
    "plot_result",
    "register",
    "robot_info",
    "run_cart",
    "run_delta",
    "run_ellipse",
    "run_scenario",
    "write_csv",
    "write_json",
    "write_plot",
]
