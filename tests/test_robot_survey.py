"""scripts/robot_survey.py as a process: which example-robot-data robots load, as what, and their
FK targets solved (the issue-23 coverage figure of the README)."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from catenary_pin.robots.model import example_robot_data_dir

ROOT = Path(__file__).resolve().parent.parent
pytestmark = pytest.mark.skipif(example_robot_data_dir() is None,
                                reason="example-robot-data's robots are not installed")


def test_survey_of_three_robots(tmp_path):
    out = tmp_path / "survey.json"
    run = subprocess.run([sys.executable, str(ROOT / "scripts" / "robot_survey.py"), "--names",
                          "panda", "baxter", "tiago_pro", "--targets", "2", "--json", str(out)],
                         capture_output=True, text=True, timeout=600)
    assert run.returncode == 0, run.stderr[-2000:]
    doc = json.loads(out.read_text())
    rows = {(r["robot"], r["frame"]): r for r in doc["rows"]}
    # one row per arm: Baxter's two, by the frames its refusal names
    assert set(rows) == {("panda", "panda_hand_tcp"), ("baxter", "left_gripper_base_link"),
                         ("baxter", "right_gripper_base_link"),
                         ("tiago_pro", "arm_left_tool_link"), ("tiago_pro", "arm_right_tool_link")}
    panda = rows["panda", "panda_hand_tcp"]
    assert panda["kind"] == "offset_srs" and panda["pose"] == 2 and panda["position"] == 2
    assert rows["baxter", "left_gripper_base_link"]["kind"] == "searched_six_r"
    pro = rows["tiago_pro", "arm_left_tool_link"]
    assert pro["status"] == "refused" and pro["reason"].startswith("UnsupportedStructureError")
    assert doc["summary"] == {"arms_6_to_8_dof": 5, "loaded": 3, "refused": ["tiago_pro"],
                              "all_targets_solved": 3}
    assert "serial 6-8 DOF arms: 3 of 5 load" in run.stdout
