"""Writing a :class:`~catenary_pin.track.result.TrackResult`: summary table, JSON, CSV.

Files are written atomically: into a temporary file in the destination folder, then moved over
the destination with :func:`os.replace`, so a reader never sees half a file and an interrupted
run leaves the previous file in place.
"""

from __future__ import annotations

import contextlib
import csv
import glob
import io
import math
import os
import tempfile
from collections.abc import Callable
from pathlib import Path

from catenary_pin.track.result import TrackResult

__all__ = ["atomic_write", "csv_text", "format_summary", "write_csv", "write_json"]


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def atomic_write(path: str | os.PathLike, write: Callable[[io.IOBase], None],
                 binary: bool = False) -> Path:
    """Call ``write(file)`` on a temporary file next to ``path``, then rename it to ``path``."""
    path = Path(path)
    folder = path.parent if str(path.parent) else Path(".")
    _remove_stale(folder, path.name)
    fd, tmp = tempfile.mkstemp(dir=folder, prefix=f".{path.name}.{os.getpid()}.", suffix=".tmp")
    try:
        mode = "wb" if binary else "w"
        kw = {} if binary else {"encoding": "utf-8", "newline": ""}
        with os.fdopen(fd, mode, **kw) as f:
            write(f)
            f.flush()
            os.fsync(f.fileno())
        os.chmod(tmp, 0o666 & ~_umask())  # mkstemp makes 0600 files; use the usual mode
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise
    return path


def _remove_stale(folder: Path, name: str) -> None:
    """Temporary files of earlier writes of ``name`` whose process is gone (SIGKILL leaves them:
    no handler runs); a live writer's file is left alone."""
    for tmp in folder.glob(f".{glob.escape(name)}.*.tmp"):
        pid = tmp.name[len(name) + 2:].split(".", 1)[0]
        if pid.isdigit() and not _alive(int(pid)):
            with contextlib.suppress(OSError):
                tmp.unlink()


def _alive(pid: int) -> bool:
    if pid == os.getpid():
        return True
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def write_json(result: TrackResult, path: str | os.PathLike, indent: int | None = 1) -> Path:
    text = result.to_json(indent=indent)
    return atomic_write(path, lambda f: f.write(text + "\n"))


def _cell(v) -> str:
    if v is None:
        return ""
    if isinstance(v, float):
        return repr(v) if math.isfinite(v) else ""
    return str(v)


def csv_text(result: TrackResult) -> str:
    """One header row, then one row per step: index, status, target xyz, errors, time, q."""
    nq = int(result.robot.get("nq") or (len(result.steps[0]["q"]) if result.steps else 0))
    header = ["index", "status", "target_x", "target_y", "target_z", "position_error",
              "orientation_error", "solve_time_s"] + [f"q_{i}" for i in range(nq)]
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(header)
    for s in result.steps:
        t = s.get("target_position") or [None, None, None]
        q = list(s["q"]) + [None] * (nq - len(s["q"]))
        w.writerow([_cell(x) for x in [s["index"], s["status"], *t, s["position_error"],
                                       s["orientation_error"], s["solve_time_s"], *q[:nq]]])
    return buf.getvalue()


def write_csv(result: TrackResult, path: str | os.PathLike) -> Path:
    text = csv_text(result)
    return atomic_write(path, lambda f: f.write(text))


# --- summary table ------------------------------------------------------------------------------
_LABELS = {
    "steps": ("steps", ""),
    "succeeded": ("succeeded", ""),
    "failed": ("failed", ""),
    "max_position_error": ("max position error (successful steps)", "len"),
    "max_orientation_error": ("max orientation error (successful steps)", "rad"),
    "max_joint_step": ("max joint step between samples", "joint"),
    "median_joint_step": ("median joint step between samples", "joint"),
    "solve_time_median_s": ("solve time, median", "ms"),
    "solve_time_p95_s": ("solve time, 95th percentile", "ms"),
    "solve_time_total_s": ("solve time, total", "s"),
    "closure_joint": ("loop closure |q_N - q_0| (max joint)", "joint"),
    "closure_position": ("loop closure |p_N - p_0| (EE, FK)", "len"),
    "closure_orientation": ("loop closure, EE orientation", "rad"),
    "max_plane_offset": ("max node offset from the arm plane", "len"),
    "max_plane_offset_relative": ("  same, relative to the reach", ""),
    "signed_area": ("shape: signed area chain/chord (final)", "len2"),
    "mean_offset": ("shape: mean node offset from chord (final)", "len"),
    "cart_position": ("cart position on its track (final)", "len"),
    "max_path_deviation": ("fast mode: max EE deviation from segment", "len"),
    "max_error_vs_analytic": ("max |convex - analytic| platform", "len"),
    "min_arm_tension": ("min lower-arm tension (unit weight)", ""),
}


def _fmt(value, unit: str, length_unit: str, joint_unit: str) -> str:
    if value is None or (isinstance(value, float) and not math.isfinite(value)):
        return "n/a"
    if isinstance(value, bool):
        return str(value)
    if isinstance(value, int):
        return str(value)
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(f"{float(v):.4g}" for v in value) + "]"
    if not isinstance(value, float):
        return str(value)
    if unit == "ms":
        return f"{1e3 * value:.2f} ms"
    if unit == "s":
        return f"{value:.3f} s"
    if unit == "rad":
        return f"{value:.3e} rad"
    if unit == "joint":
        return f"{value:.3e} {joint_unit}"
    if unit == "len":
        return f"{value:.3e} {length_unit}".rstrip()
    if unit == "len2":
        return f"{value:.4g} {length_unit}^2" if length_unit else f"{value:.4g}"
    return f"{value:.4g}"


def format_summary(result: TrackResult) -> str:
    """The summary table printed on stdout."""
    r = result.robot
    unit = r.get("length_unit", "")
    junit = r.get("joint_unit", "rad")
    head = f"catenary_pin.track {result.scenario}: robot {r.get('name')}"
    if r.get("kind"):
        head += f" ({r['kind']}, nq={r.get('nq')}"
        head += f", end effector {r['ee_frame']!r})" if r.get("ee_frame") else ")"
    rows = []
    for key, value in result.summary.items():
        label, u = _LABELS.get(key, (key.replace("_", " "), ""))
        rows.append((label, _fmt(value, u, unit, junit)))
    width = max(len(a) for a, _ in rows) if rows else 0
    lines = [head]
    if r.get("kind") == "delta":
        lines.append("errors: convex platform position vs the three-sphere (analytic) solution")
    else:
        lines.append("errors: Pinocchio FK of the reported configuration vs the target")
    lines.append("-" * max(len(head), width + 20))
    lines += [f"{a:<{width}}  {b}" for a, b in rows]
    return "\n".join(lines)
