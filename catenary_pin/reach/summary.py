"""The summary of a map run: the table the command line prints, and the projection of its cost
to 10^8 poses."""

from __future__ import annotations

import math

import numpy as np

from .maps import ReachMap, RunStats


def projected_hours(stats: RunStats, poses: int, target: float = 1e8) -> float:
    """Hours one worker process would spend on ``target`` poses at this run's per-chunk cost.

    :math:`T = \\text{target} \\cdot \\sum_c t_c / N`, with :math:`t_c` the compute time of chunk
    :math:`c` in its worker and :math:`N` the poses of the run: the mean cost per pose over the
    whole ball, boundary and interior in their proportions. Divide by the worker count for a
    cluster (chunks are independent).
    """
    return target * stats.cpu_seconds / max(poses, 1) / 3600.0


def summary_table(m: ReachMap) -> str:
    """The CLI's summary: poses, rate, workers, reachable fraction, projection."""
    s = m.stats
    rows = [("robot", m.robot), ("voxels", f"{len(m.centers)} at {m.resolution:g}"),
            ("orientations", "position only" if m.position_only else str(len(m.orientations))),
            ("poses", f"{m.poses}")]
    if s is not None:
        rate = m.poses / s.elapsed if s.elapsed > 0 else math.inf
        per = s.cpu_seconds / max(len(s.chunk_seconds), 1)
        rows += [("engine", s.engine), ("workers", str(s.workers)),
                 ("start-up", f"{s.startup:.2f} s"), ("solve time", f"{s.elapsed:.2f} s"),
                 ("poses/s", f"{rate:,.0f}"),
                 ("poses/s per worker", f"{m.poses / s.cpu_seconds:,.0f}"
                  if s.cpu_seconds > 0 else "-"),
                 ("chunks", f"{len(s.chunk_seconds)} of ~{m.chunk_poses} poses, "
                  f"{per:.3f} s each"),
                 ("1e8 poses, one worker", f"{projected_hours(s, m.poses):.2f} h")]
    rows += [("reachable poses", f"{100 * m.reachable_fraction:.2f} %"),
             ("voxels reachable", f"{100 * float(np.mean(m.reachability > 0)):.2f} %")]
    if m.manipulability is not None and np.isfinite(m.manipulability).any():
        rows.append(("mean manipulability", f"{np.nanmean(m.manipulability):.4g}"))
    width = max(len(a) for a, _ in rows)
    return "\n".join(f"{a:<{width}}  {b}" for a, b in rows)
