"""Tracking scenarios of the paper's Section 4: ``python -m catenary_pin.track SCENARIO``.

``run_scenario(name, **options)`` runs one (``ellipse``, ``cart``, ``delta``, ``planar``) and
returns a :class:`TrackResult`: the step dicts, the robot, the summary numbers, with
``to_dict()`` / ``to_json()``; :func:`write_json` and :func:`write_csv` write it atomically
(figures and viewer pages: :mod:`catenary_pin.viz`). One module per scenario; the registry
(:mod:`catenary_pin.track.registry`) lists them. :class:`SafeTracker` is the obstacle-aware step
of Section 3.2 that the planar scenario runs.
"""

from catenary_pin.track.cart import cart_shape, plane_offset, run_cart
from catenary_pin.track.common import euler_zyz, ik_step, robot_info
from catenary_pin.track.delta import run_delta
from catenary_pin.track.ellipse import ellipse_path, run_ellipse
from catenary_pin.track.output import atomic_write, csv_text, format_summary, write_csv, write_json
from catenary_pin.track.registry import SCENARIOS, available_scenarios, register, run_scenario
from catenary_pin.track.result import INTERPOLATED, TrackResult, json_safe
from catenary_pin.track.safe_tracker import SafeTracker, StepOutcome
from catenary_pin.track.scenario import Scenario

__all__ = [
    "INTERPOLATED",
    "SCENARIOS",
    "SafeTracker",
    "Scenario",
    "StepOutcome",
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
    "register",
    "robot_info",
    "run_cart",
    "run_delta",
    "run_ellipse",
    "run_scenario",
    "write_csv",
    "write_json",
]
