"""The scenarios ``python -m catenary_pin.track`` runs, by name.

Each scenario module defines ``SCENARIO``; this module lists them once, so that importing the
registry finds every scenario (no module registers itself, and none imports the registry).
"""

from __future__ import annotations

import inspect

from catenary_pin.errors import InvalidArgumentError
from catenary_pin.track import cart, delta, ellipse, planar, scene, shelf
from catenary_pin.track.result import TrackResult
from catenary_pin.track.scenario import Scenario

SCENARIOS: dict[str, Scenario] = {
    m.SCENARIO.name: m.SCENARIO for m in (ellipse, cart, delta, planar, shelf, scene)}


def register(scenario: Scenario) -> Scenario:
    """Add a scenario of your own (it then runs from :func:`run_scenario` and the CLI)."""
    SCENARIOS[scenario.name] = scenario
    return scenario


def available_scenarios() -> dict[str, Scenario]:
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
