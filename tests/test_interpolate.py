"""Joint-space interpolation between tracked samples (Section 2.1): C1, through the samples,
inside the limits, close to the path."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest

from catenary_pin import InvalidArgumentError
from catenary_pin.track import run_scenario
from catenary_pin.track.interpolate import interpolate


@pytest.fixture(scope="module")
def ellipse():
    return run_scenario("ellipse", samples=36)


def test_trajectory_passes_through_the_samples_and_is_c1(ellipse):
    traj = interpolate(ellipse, 6)
    samples = np.array([s["q"] for s in ellipse.steps])
    np.testing.assert_allclose(traj.q[::6], samples, atol=1e-12)
    assert traj.max_velocity_jump < 1e-6  # continuous velocity across every sample
    # Position continuity inside an interval: consecutive configurations are close.
    assert np.max(np.abs(np.diff(traj.q, axis=0))) <= np.max(np.abs(np.diff(samples, axis=0)))
    lo, hi = ellipse.model.chain_limits()
    assert np.all(traj.q >= lo - 1e-12) and np.all(traj.q <= hi + 1e-12)
    reach = ellipse.model.reach
    assert traj.max_path_deviation < 1e-2 * reach


def test_bad_arguments(ellipse):
    with pytest.raises(InvalidArgumentError, match="interpolate"):
        interpolate(ellipse, 0)
    with pytest.raises(InvalidArgumentError, match="no serial robot"):
        interpolate(run_scenario("delta", n=2), 3)


def test_cli_writes_the_trajectory(tmp_path):
    out = tmp_path / "run.json"
    proc = subprocess.run([sys.executable, "-m", "catenary_pin.track", "ellipse", "--samples",
                           "12", "--quiet", "--interpolate", "4", "--out", str(out)],
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    assert "interpolation: 49 configurations" in proc.stdout
    doc = json.loads(out.read_text())
    assert len(doc["interpolation"]["q"]) == 49 and doc["interpolation"]["per_interval"] == 4
