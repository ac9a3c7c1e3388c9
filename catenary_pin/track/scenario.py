"""A scenario: a function returning a TrackResult, and its command-line options."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

from catenary_pin.track.result import TrackResult


@dataclass(frozen=True)
class Scenario:
    """A scenario: ``run(**options) -> TrackResult`` and its command-line options.

    ``add_arguments(parser)`` adds the scenario's options to its argparse sub-parser; each
    option's ``dest`` must be a keyword of ``run`` (the CLI passes them through, plus
    ``progress``).
    """

    name: str
    run: Callable[..., TrackResult]
    help: str
    add_arguments: Callable | None = None
