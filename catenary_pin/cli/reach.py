"""Command line: ``python -m catenary_pin.reach ROBOT --resolution R --orientations K --out F``.

The parser and :func:`main` of the command (also ``catenary-reach``);
``catenary_pin/reach/__main__.py`` calls :func:`main`. It sits above :mod:`catenary_pin.reach`
(the maps) and :mod:`catenary_pin.viz` (their pictures, :mod:`catenary_pin.viz.reach`).

Computes the reachability map of ``ROBOT`` (anything :func:`catenary_pin.load_robot` accepts)
on an embedded Dask cluster of ``--workers`` processes on 127.0.0.1 (default: one per CPU), on
the cluster at ``--scheduler tcp://HOST:PORT``, or in this process without Dask
(``--workers 0``); the map is the same bit for bit in every case. Writes the ``.npz``, and with
``--plot`` heat-map slices through the shoulder, with ``--html`` a self-contained meshcat page.
A progress bar goes to stderr, the summary table to stdout.

``--out MAP.zarr`` streams the map to a Zarr store written chunk by chunk by the workers (under
a temporary name, renamed when complete); ``--out MAP.npz`` writes a small map from memory.

Exit status: 0 done, 2 bad arguments or a :class:`catenary_pin.CatenaryError` raised on the
input, 1 a run that failed (the scheduler or every worker lost), 130 interrupted (Ctrl-C),
143 terminated: one line on stderr, no traceback, the workers stopped and no partial store.
"""

from __future__ import annotations

import argparse
import os
import signal
import sys
from collections.abc import Sequence


class _Terminated(BaseException):
    """SIGTERM, raised in the main thread so that the run cleans up as for Ctrl-C."""


def _on_term(signum, frame):
    raise _Terminated


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="python -m catenary_pin.reach",
        description="Reachability map of an S-R-S arm: voxels x orientations, each solved by "
                    "the batch kernel and confirmed by Pinocchio FK, on Dask.",
        epilog="Exit status: 0 done, 1 run failed, 2 bad arguments, 130 interrupted.",
        formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    p.add_argument("robot", metavar="ROBOT",
                   help="bundled name, example-robot-data name or URDF path")
    p.add_argument("--resolution", type=float, required=True, metavar="R",
                   help="voxel side (metres)")
    p.add_argument("--orientations", type=int, default=50, metavar="K",
                   help="orientations per voxel (super-Fibonacci over SO(3))")
    p.add_argument("--out", required=True, metavar="MAP.zarr|MAP.npz",
                   help="write the map here: a Zarr store streamed by the workers, or an .npz")
    p.add_argument("--scheduler", metavar="ADDRESS", default=None,
                   help="a running Dask scheduler (tcp://HOST:PORT) instead of the embedded "
                        "cluster")
    p.add_argument("--workers", type=int, default=None, metavar="N",
                   help="worker processes of the embedded cluster (default: CPU count); 0: in "
                        "this process without Dask")
    p.add_argument("--threads", action="store_true",
                   help="embedded cluster of threads in this process instead of processes")
    p.add_argument("--position-only", action="store_true",
                   help="position targets at the voxel centres (one per voxel)")
    p.add_argument("--tool-axis", metavar="X,Y,Z", default=None,
                   help="only orientations whose tool z axis points along X,Y,Z, spun about it")
    p.add_argument("--manipulability", action="store_true",
                   help="also the mean Yoshikawa manipulability of each voxel")
    p.add_argument("--chunk-poses", type=int, default=None, metavar="N",
                   help="poses per Dask task (default 4000)")
    p.add_argument("--ee-frame", default=None, help="end-effector frame (load_robot)")
    p.add_argument("--timeout", type=float, default=10.0, metavar="S",
                   help="seconds for the --scheduler to answer")
    p.add_argument("--worker-timeout", type=float, default=60.0, metavar="S",
                   help="seconds a run may have no Dask worker before it fails")
    p.add_argument("--tolerance", type=float, default=None,
                   help="accept a near-S-R-S structure up to this defect (load_robot)")
    p.add_argument("--plot", metavar="MAP.png", help="heat-map slices through the shoulder")
    p.add_argument("--html", metavar="MAP.html", help="voxels coloured by index, in meshcat")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    return p


def parse_axis(text: str | None):
    """``"x,y,z"`` to three floats (the direction is checked by the library)."""
    from catenary_pin import InvalidArgumentError

    if text is None:
        return None
    try:
        values = [float(v) for v in text.split(",")]
    except ValueError:
        raise InvalidArgumentError("tool-axis", f"expected X,Y,Z, got {text!r}") from None
    if len(values) != 3:
        raise InvalidArgumentError("tool-axis", f"expected 3 comma-separated numbers, got "
                                   f"{text!r}")
    return values


def main(argv: Sequence[str] | None = None) -> int:
    from catenary_pin._interrupt import handle_sigint, pending, release

    release()  # the import-time guard of catenary_pin._interrupt: from here, ours
    args = build_parser().parse_args(argv)
    try:
        signal.signal(signal.SIGTERM, _on_term)
        handle_sigint()
    except ValueError:  # not the main thread (called from a test's thread): leave it
        pass
    try:
        code = _run(args)
        # a Ctrl-C whose KeyboardInterrupt Python dropped (raised in a gc callback) while the
        # run then failed: it was interrupted
        return _interrupted(args) if code and pending() else code
    except KeyboardInterrupt:
        return _interrupted(args)
    except _Terminated:
        print("reach: terminated; workers stopped, no map written", file=sys.stderr)
        return 143


def _interrupted(args) -> int:
    if "zarr.core.sync" in sys.modules:  # its IO loop's pending tasks end before we do
        from catenary_pin.reach.store import drain_io

        drain_io()
    if _written(args.out):  # the Ctrl-C came after the store was complete and in place
        print(f"reach: interrupted after the map was complete; it is at {args.out}",
              file=sys.stderr)
    else:
        print("reach: interrupted; workers stopped, no map written", file=sys.stderr)
    return 130


_BEFORE: dict = {}  # the output path's signature before the run (None: absent)


def _signature(path) -> tuple | None:
    try:
        st = os.stat(path)
    except OSError:
        return None
    return st.st_ino, st.st_mtime_ns


def _written(out) -> bool:
    """Whether this run put a finished map at ``out`` (it is only moved there complete)."""
    return out is not None and _signature(out) not in (None, _BEFORE.get(os.fspath(out)))


def _run(args) -> int:
    import logging

    from catenary_pin import CatenaryError, InvalidArgumentError
    from catenary_pin.reach.cluster import ClusterLostError

    try:
        from catenary_pin.reach.engine import DEFAULT_CHUNK_POSES, compute_map, summary_table

        if args.scheduler is not None and args.workers is not None:
            raise InvalidArgumentError("workers", "the cluster at --scheduler has its own "
                                       "workers; leave --workers out")
        if args.scheduler is not None and args.threads:
            raise InvalidArgumentError("threads", "applies to the embedded cluster only")
        for name in ("timeout", "worker_timeout"):
            v = getattr(args, name)
            if not (v > 0 and v < float("inf")):
                raise InvalidArgumentError(name.replace("_", "-"), f"must be a positive number "
                                           f"of seconds, got {v!r}")
        if args.scheduler is not None or args.workers != 0:
            # Dask's client logs a lost scheduler with tracebacks (through the handlers that
            # its logging configuration installs on import); the run's error says it in one line.
            import distributed  # noqa: F401

            for h in logging.getLogger("distributed").handlers:
                h.setLevel(logging.CRITICAL + 1)
        if args.out is not None:
            _BEFORE[os.fspath(args.out)] = _signature(args.out)
        m = compute_map(args.robot, args.resolution, args.orientations,
                        position_only=args.position_only, tool_axis=parse_axis(args.tool_axis),
                        manipulability=args.manipulability, workers=args.workers,
                        scheduler=args.scheduler, processes=not args.threads,
                        chunk_poses=(DEFAULT_CHUNK_POSES if args.chunk_poses is None
                                     else args.chunk_poses),
                        progress=not args.quiet, ee_frame=args.ee_frame,
                        tolerance=args.tolerance, out=args.out, timeout=args.timeout,
                        worker_timeout=args.worker_timeout)
        if args.plot:
            from catenary_pin.viz.reach import plot_slices

            plot_slices(m, args.plot)
        if args.html:
            from catenary_pin.viz.reach import map_html

            map_html(m, args.html)
    except ClusterLostError as e:
        print(f"error: {e}", file=sys.stderr)
        return 1
    except CatenaryError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    except OSError as e:  # an output path that cannot be written
        print(f"error: {e}", file=sys.stderr)
        return 2
    print(summary_table(m))
    return 0

