"""Command line: ``python -m catenary_pin.track SCENARIO [options]`` (also ``catenary-track``).

The parser and :func:`main` of the command; ``catenary_pin/track/__main__.py`` calls :func:`main`.
It sits above both :mod:`catenary_pin.track` (the scenarios it runs) and
:mod:`catenary_pin.viz` (the figures and viewer it draws them with).

Prints a summary table on stdout; ``--out`` (JSON), ``--csv`` and ``--plot`` (PNG) write the run,
atomically, also when some steps failed. Exit status: 0 when every step succeeded, 1 when some
failed (stderr names how many and the first failure), 2 for bad arguments or a
:class:`catenary_pin.CatenaryError` raised on the input (message only, no traceback).

``--viz`` shows the run in meshcat (:mod:`catenary_pin.viz.viewer`): it connects to the server of
``--zmq-url`` or of the environment variable ``CATENARY_MESHCAT_URL``, else starts one, prints
the viewer's URL and plays the animation; when standard input is a terminal it then waits for
Enter (or Ctrl-C) before exiting (the server it started stops with it). ``--html FILE`` writes a
self-contained HTML page of the animation (no server needed to open it).
"""

from __future__ import annotations

import argparse
import inspect
import signal
import sys
from collections.abc import Sequence
from pathlib import Path

from catenary_pin._interrupt import release
from catenary_pin.errors import CatenaryError
from catenary_pin.track.output import format_summary, write_csv, write_json
from catenary_pin.track.registry import available_scenarios, run_scenario
from catenary_pin.track.result import TrackResult

COMMON = ("scenario", "out", "csv", "plot", "poses", "quiet", "viz", "html", "zmq_url", "host",
          "interpolate")
"""Destinations of the options every scenario shares (the rest go to the scenario)."""


class DefaultsFormatter(argparse.HelpFormatter):
    """Help with each option's default said once: appended only when the help text does not say
    it already, and never for a flag (``--no-floor``'s stored True reads as the opposite of what
    the flag does), a required option or an option without a default (no "(default: None)")."""

    def _get_help_string(self, action: argparse.Action) -> str:
        text = action.help or ""
        d = action.default
        if ("default" in text or action.required or action.nargs == 0 or d is None
                or d is argparse.SUPPRESS or isinstance(d, bool)):
            return text
        return text + " (default: %(default)s)"


def build_parser() -> argparse.ArgumentParser:
    common = argparse.ArgumentParser(add_help=False)
    g = common.add_argument_group("output (every scenario)")
    g.add_argument("--out", metavar="FILE.json", help="write the run as JSON")
    g.add_argument("--csv", metavar="FILE", help="write one CSV row per sample")
    g.add_argument("--plot", metavar="FILE.png", help="write a stroboscopic figure (PNG)")
    g.add_argument("--poses", type=int, default=16, metavar="K",
                   help="poses drawn in the figure (default 16)")
    g.add_argument("--quiet", action="store_true", help="no progress bar")
    g.add_argument("--interpolate", type=int, default=None, metavar="N",
                   help="add a joint trajectory through the successful samples, N "
                        "configurations per interval, continuous in position and velocity "
                        "(PCHIP; written to the JSON as 'interpolation')")
    g.add_argument("--viz", action="store_true",
                   help="play the run in a meshcat viewer (prints its URL)")
    g.add_argument("--zmq-url", dest="zmq_url", default=None, metavar="URL",
                   help="with --viz: meshcat server to connect to (default: "
                        "$CATENARY_MESHCAT_URL, else start one)")
    g.add_argument("--host", default="127.0.0.1", metavar="ADDRESS",
                   help="with --viz and no --zmq-url: interface the started meshcat server "
                        "listens on (default 127.0.0.1; another address opens the viewer to the "
                        "network, with a warning)")
    g.add_argument("--html", metavar="FILE.html",
                   help="write a self-contained HTML page of the animation")
    parser = argparse.ArgumentParser(
        prog=PROG,
        description="Tracking scenarios of the catenary IK paper (Section 4), on Pinocchio.",
        epilog="Exit status: 0 all steps succeeded, 1 some failed, 2 bad arguments.")
    sub = parser.add_subparsers(dest="scenario", metavar="SCENARIO", required=True)
    for sc in available_scenarios().values():
        p = sub.add_parser(sc.name, help=sc.help, description=sc.help, parents=[common],
                           formatter_class=DefaultsFormatter)
        if sc.add_arguments is not None:
            sc.add_arguments(p)
    return parser


def run(args: argparse.Namespace) -> TrackResult:
    """The scenario of parsed ``args`` (progress bar unless ``--quiet``)."""
    options = {k: v for k, v in vars(args).items() if k not in COMMON}
    params = inspect.signature(available_scenarios()[args.scenario].run).parameters
    if "progress" in params or any(p.kind is p.VAR_KEYWORD for p in params.values()):
        options["progress"] = not args.quiet
    return run_scenario(args.scenario, **options)


def write_outputs(result: TrackResult, args: argparse.Namespace) -> None:
    if args.out:
        write_json(result, args.out)
    if args.csv:
        write_csv(result, args.csv)
    if args.plot:
        from catenary_pin.viz.plot import write_plot

        write_plot(result, args.plot, poses=args.poses)
    if args.html:
        from catenary_pin.viz.viewer import export_html

        export_html(result, args.html, ghosts=args.poses)


def show_viz(result: TrackResult, args: argparse.Namespace) -> None:
    """``--viz``: play ``result`` in meshcat; wait for Enter only when stdin is a terminal."""
    from catenary_pin.viz.viewer import Viewer

    viewer = Viewer(args.zmq_url, host=args.host)
    try:
        viewer.show_result(result, ghosts=args.poses)
        print(f"meshcat viewer: {viewer.url()}", flush=True)
        if sys.stdin is not None and sys.stdin.isatty():
            try:
                input("Press Enter to quit. ")
            except (EOFError, KeyboardInterrupt):
                print()
    finally:
        viewer.close()


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; Ctrl-C ends it with status 130 and one line, SIGTERM with 143
    (temporary output files are removed on the way out)."""
    previous = sigint = None
    if _main_thread():
        release()  # the import-time guard of catenary_pin._interrupt: from here, ours
        sigint = signal.signal(signal.SIGINT, signal.default_int_handler)
        previous = signal.signal(signal.SIGTERM, _terminate)
    try:
        return _main(argv)
    except KeyboardInterrupt:
        print(f"{PROG}: interrupted", file=sys.stderr)
        return 130
    except _Terminated:
        print(f"{PROG}: terminated", file=sys.stderr)
        return 143
    finally:
        if previous is not None:
            signal.signal(signal.SIGTERM, previous)
            signal.signal(signal.SIGINT, sigint)


PROG = "python -m catenary_pin.track"


class _Terminated(BaseException):  # noqa: N818 - a signal, not an error
    """SIGTERM, raised in the main thread so that ``finally`` blocks clean up."""


def _terminate(signum, frame) -> None:
    raise _Terminated


def _main_thread() -> bool:
    import threading

    return threading.current_thread() is threading.main_thread()


def _main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)  # exits with status 2 on bad arguments
    if args.poses < 2:
        parser.error("--poses must be >= 2")
    for flag in ("out", "csv", "plot", "html"):
        path = getattr(args, flag)
        if path is not None and not Path(path).resolve().parent.is_dir():
            parser.error(f"--{flag} {path}: folder {Path(path).parent} does not exist")
    try:
        result = run(args)
    except CatenaryError as e:
        print(f"{parser.prog} {args.scenario}: error: {e}", file=sys.stderr)
        return 2
    if args.interpolate is not None:
        from catenary_pin.track.interpolate import interpolate

        try:
            traj = interpolate(result, args.interpolate)
        except CatenaryError as e:
            print(f"{parser.prog} {args.scenario}: error: {e}", file=sys.stderr)
            return 2
        result.extra["interpolation"] = traj.to_dict()
    print(format_summary(result), flush=True)
    if args.interpolate is not None:
        clear = ("" if traj.min_clearance is None else
                 f", smallest clearance {traj.min_clearance:.3e} ({traj.colliding} "
                 "configurations within the margin)")
        print(f"interpolation: {len(traj.t)} configurations ({args.interpolate} per interval), "
              f"largest deviation from the path {traj.max_path_deviation:.3e}, velocity jump at "
              f"the samples {traj.max_velocity_jump:.1e}{clear}", flush=True)
    try:
        write_outputs(result, args)
    except OSError as e:
        print(f"{parser.prog} {args.scenario}: error: cannot write output: {e}", file=sys.stderr)
        return 2
    if args.viz:
        try:
            show_viz(result, args)
        except Exception as e:  # noqa: BLE001 - no server, zmq error: say so, keep the status
            print(f"{parser.prog} {args.scenario}: error: viewer: {e}", file=sys.stderr)
            return 2
    if not result.ok:
        print(f"{parser.prog} {args.scenario}: error: {result.failure_message()}",
              file=sys.stderr)
        return 1
    if args.interpolate is not None and traj.colliding:
        print(f"{parser.prog} {args.scenario}: error: the interpolated trajectory collides: "
              f"{traj.colliding} of {len(traj.t)} configurations within the margin (smallest "
              f"clearance {traj.min_clearance:.3e}); the samples themselves are clear",
              file=sys.stderr)
        return 1
    return 0

