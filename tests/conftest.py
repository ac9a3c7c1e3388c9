"""Shared fixtures: robots (cached per session) and the third-party robots folder."""

from __future__ import annotations

import os
from functools import cache
from pathlib import Path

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
