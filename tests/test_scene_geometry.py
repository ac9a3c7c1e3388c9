"""``track shelf --geometry urdf --margin M``: the CLI as a process, every step judged by an
independent check of the URDF cylinders, and the obstacles on the ``--plot`` picture's pixels."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np

import catenary_pin as cp
from catenary_pin.track import shelf
from tests.test_robot_geometry import Judge


def test_shelf_with_urdf_geometry_and_margin(tmp_path):
    out, png = tmp_path / "run.json", tmp_path / "run.png"
    p = subprocess.run([sys.executable, "-m", "catenary_pin.track", "shelf", "--geometry", "urdf",
                        "--margin", "0.01", "--out", str(out), "--plot", str(png)],
                       cwd=tmp_path, capture_output=True, text=True, timeout=600)
    assert p.returncode == 0, p.stdout + p.stderr
    doc = json.loads(out.read_text())
    robot = cp.load_robot("iiwa14")
    judge = Judge(robot, shelf.scene().obstacles)
    steps = doc["steps"]
    assert steps and all(s["success"] for s in steps)
    worst = min(judge.distance(np.asarray(s["q"])) for s in steps)
    assert worst >= 0.01 - 1e-9, worst
    assert doc["summary"]["min_clearance"] >= 0.01
    # the obstacles are drawn: translucent brown (tab:brown over white) fills part of the figure
    from matplotlib.image import imread

    img = imread(str(png))[..., :3]
    brown = (img[..., 0] > img[..., 2] + 0.08) & (img[..., 0] < 0.95) & (img[..., 1] < 0.85)
    assert brown.mean() > 0.02, brown.mean()
