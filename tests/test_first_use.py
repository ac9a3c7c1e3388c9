"""What a new user reads first (issue 27, items 7 and 10): ``--help`` says each default once,
``repr(IKResult)`` is one short line, the package carries its licence."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import catenary_pin as cp
from catenary_pin.track.registry import available_scenarios

ROOT = Path(__file__).resolve().parent.parent


def _option_entries(help_text: str) -> dict[str, str]:
    """{option: its help, continuation lines joined} of an argparse help page."""
    entries: dict[str, str] = {}
    current = None
    for line in help_text.splitlines():
        m = re.match(r"^  (-{1,2}[\w-]+)", line)
        if m:
            current = m.group(1)
            entries[current] = line.strip()
        elif current is not None and line.startswith("      "):
            entries[current] += " " + line.strip()
        else:
            current = None
    return entries


@pytest.mark.parametrize("scenario", sorted(available_scenarios()))
def test_help_says_each_default_once(scenario):
    proc = subprocess.run([sys.executable, "-m", "catenary_pin.track", scenario, "--help"],
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    entries = _option_entries(proc.stdout)
    assert "--out" in entries and len(entries) > 8
    for option, text in entries.items():
        assert text.count("(default") <= 1, (option, text)
        assert "(default: None)" not in text, (option, text)
        assert "(default: True)" not in text and "(default: False)" not in text, (option, text)
    if scenario == "cart":
        assert "below the track plane" in entries["--no-floor"]
    if scenario == "scene":  # required, without a default
        assert "default" not in entries["--scene"]


def test_ikresult_repr_is_one_short_line():
    robot = cp.load_robot("pa10")
    solver = cp.IKSolver(robot)
    ok = solver.solve([0.4, 0.2, 0.5], np.eye(3))
    far = solver.solve([4.0, 0.2, 0.5])
    for res in (ok, far):
        text = repr(res)
        assert "\n" not in text and len(text) <= 300, text
        assert text.startswith(f"IKResult({res.status!r}, q=[")
    assert "position_error=" in repr(ok) and "message=" in repr(far)


def test_licence_file_is_bsd_3_clause():
    text = (ROOT / "LICENSE").read_text(encoding="utf-8")
    assert text.startswith("BSD 3-Clause License")
    assert "Copyright (c) 2026, the catenary_pin developers" in text
    assert 'license = "BSD-3-Clause"' in (ROOT / "pyproject.toml").read_text(encoding="utf-8")
