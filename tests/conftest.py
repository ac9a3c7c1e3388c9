"""Shared fixtures: robots (cached per session) and the third-party robots folder."""

from __future__ import annotations

import os
from functools import cache
from pathlib import Path

import numpy as np
import pytest

import catenary_pin as cp
from catenary_pin.ik.compile_policy import ENV as COMPILE_ENV

# The suite exercises the compiled paths from the first solve (the bootstrap's warm-up filled the
# cache); the default policy, which starts on the numpy path, is tested in test_compile_policy.py.
os.environ.setdefault(COMPILE_ENV, "eager")

ROOT = Path(__file__).resolve().parents[1]
REAL = ROOT.parent / "shared" / "real-robots"
SKIP_REAL = f"third-party robots folder {REAL} is absent (it ships beside the repository in CI)"


def real_robot(name: str) -> Path:
    path = REAL / name
    if not path.is_file():
        pytest.skip(SKIP_REAL)
    return path


@cache
def robot(name: str, tolerance: float | None = None) -> cp.Robot:
    if name.endswith(".urdf"):
        return cp.load_robot(real_robot(name), tolerance=tolerance)
    return cp.load_robot(name, tolerance=tolerance)


def fk_consistency(r: cp.Robot, mode: str, count: int, seed: int) -> tuple[int, float, float]:
    """Successes on ``count`` random in-limit FK targets (``mode`` "pose" or "position"), and
    the worst FK errors of the successes on the robot's own frame; every success is asserted
    inside the chain's limits."""
    s = cp.IKSolver(r)
    rng = np.random.default_rng(seed)
    lo, hi = r.chain_limits()
    ok, worst_p, worst_r = 0, 0.0, 0.0
    for _ in range(count):
        M = r.ee_pose(r.random_configuration(rng))
        res = s.solve(M.translation, M.rotation if mode == "pose" else None)
        if not res.success:
            continue
        ok += 1
        F = r.ee_pose(res.q)
        worst_p = max(worst_p, float(np.linalg.norm(F.translation - M.translation)))
        if mode == "pose":
            worst_r = max(worst_r, float(np.linalg.norm(F.rotation - M.rotation)))
        a = r.chain_angles(res.q)
        assert np.all(a >= lo - 1e-9) and np.all(a <= hi + 1e-9)
    return ok, worst_p, worst_r
