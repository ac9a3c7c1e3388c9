"""The holes the second adversarial pass found (issue 17), each pinned by a test.

Wrong answers or statuses, crashes and hangs, odd URDFs, the viewer's binding (tests/test_viz.py)
and concurrent use of one solver.
"""

from __future__ import annotations

import os
import re
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest

import catenary_pin as cp
from catenary_pin.track.safe_tracker import COLLISION, SafeTracker

ROOT = Path(__file__).resolve().parent.parent
PLANAR7 = (ROOT / "robots" / "planar7.urdf").read_text()


def _urdf(tmp_path, text: str, name: str = "odd.urdf") -> Path:
    path = tmp_path / name
    path.write_text(text)
    return path


ONE_DOF = """<robot name="one">
  <link name="base"/>
  <link name="l1"><inertial><mass value="1"/><origin xyz="0.5 0 0"/>
    <inertia ixx="1" iyy="1" izz="1" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <link name="tip"/>
  <joint name="j1" type="revolute"><parent link="base"/><child link="l1"/><axis xyz="0 0 1"/>
    <limit lower="{lo}" upper="{hi}" effort="1" velocity="1"/></joint>
  <joint name="t" type="fixed"><parent link="l1"/><child link="tip"/><origin xyz="1 0 0"/></joint>
</robot>"""


# --- odd URDFs ----------------------------------------------------------------------------------
def test_one_dof_urdf_is_a_typed_error(tmp_path):
    path = _urdf(tmp_path, ONE_DOF.format(lo=-1, hi=1))
    with pytest.raises(cp.UnsupportedStructureError, match="j1"):
        cp.load_robot(path)
    proc = subprocess.run([sys.executable, "-m", "catenary_pin.track", "ellipse", "--robot",
                           str(path), "--quiet"], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2
    assert "Traceback" not in proc.stderr and len(proc.stderr.strip().splitlines()) == 1


def test_inverted_limits_are_refused_at_load(tmp_path):
    with pytest.raises(cp.URDFError, match="lower limit 1 is above the upper limit -1"):
        cp.load_robot(_urdf(tmp_path, ONE_DOF.format(lo=1, hi=-1)))


def test_mimic_joint_is_refused(tmp_path):
    # planar7 with joint 4 mimicking joint 3: a free solution would break the relation.
    names = re.findall(r'<joint name="([^"]+)" type="revolute"', PLANAR7)
    text = re.sub(rf'(<joint name="{names[3]}" type="revolute">)',
                  rf'\1<mimic joint="{names[2]}" multiplier="1" offset="0"/>', PLANAR7)
    assert "<mimic" in text
    with pytest.raises(cp.UnsupportedStructureError, match="mimic"):
        cp.load_robot(_urdf(tmp_path, text))


# --- inputs numpy would convert silently ----------------------------------------------------------
@pytest.mark.parametrize("bad", [[0.4, 0.2, 0.5j], ["0.4", "0.2", "0.5"], [True, 0.2, 0.5],
                                 "abc", [0.4, 0.2, 0.5, 0.1], np.array([0.4, 0.2, 0.5j])])
@pytest.mark.parametrize("full", [True, False])
def test_position_refuses_complex_strings_bools(bad, full):
    solver = cp.IKSolver(cp.load_robot("pa10"))
    with pytest.raises(cp.InvalidArgumentError, match="'position'"):
        solver.solve(bad, np.eye(3) if full else None)


@pytest.mark.parametrize("bad", [np.eye(3) + 1e-5j, 2 * np.eye(3), np.diag([1.0, 1.0, -1.0]),
                                 [["1", "0", "0"], ["0", "1", "0"], ["0", "0", "1"]]])
def test_rotation_refuses_complex_scaled_reflected_strings(bad):
    solver = cp.IKSolver(cp.load_robot("pa10"))
    with pytest.raises(cp.InvalidArgumentError, match="'rotation'"):
        solver.solve([0.4, 0.2, 0.5], bad)


@pytest.mark.parametrize("name", ["pa10", "planar7", "cart9"])
def test_zero_field_is_refused(name):
    r = cp.load_robot(name)
    dim = 2 if name == "planar7" else 3
    with pytest.raises(cp.InvalidArgumentError, match="'field'.*zero"):
        cp.IKSolver(r, field=(0.0,) * dim)
    p = r.ee_pose(r.random_configuration(np.random.default_rng(0))).translation
    for rotation in ([None, np.eye(3)] if name == "pa10" else [None]):
        with pytest.raises(cp.InvalidArgumentError, match="'field'.*zero"):
            cp.IKSolver(r).solve(p, rotation, field=np.zeros(dim))


@pytest.mark.parametrize("rotation", [None, np.eye(3)])
def test_absurd_q_prev_names_q_prev(rotation):
    solver = cp.IKSolver(cp.load_robot("pa10"))
    with pytest.raises(cp.InvalidArgumentError, match="'q_prev'"):
        solver.solve([0.4, 0.2, 0.5], rotation, q_prev=[1e300] * 7)


def test_far_cart_target_is_refused_before_any_solver(capfd):
    solver = cp.IKSolver(cp.load_robot("cart9"))
    t0 = time.perf_counter()
    for p in ([1e300, 0.0, 0.0], [-1e300, 1e300, 1e300], [1e3, 0.0, 5.0]):
        res = solver.solve(p)
        assert res.status == "infeasible" and "beyond the arm's reach" in res.message
    assert time.perf_counter() - t0 < 30  # not a timing target: 12.8 s per solve before
    out = capfd.readouterr()
    assert out.out == "" and out.err == ""


# --- SafeTracker inputs ---------------------------------------------------------------------
@pytest.fixture(scope="module")
def tracker():
    r = cp.load_robot("pa10")
    box = cp.Box([0.45, 0.25, 0.5], [0.04, 0.04, 0.04])
    return SafeTracker(cp.IKSolver(r), [box], link_radius=0.03)


def _start(tracker):
    r = tracker.robot
    q = r.configuration(np.array([0.0, 0.4, 0.0, 1.2, 0.0, 0.5, 0.0]))
    return q, r.ee_pose(q)


@pytest.mark.parametrize("scale", [2.0, -1.0])
def test_tracker_refuses_scaled_and_reflected_rotations(tracker, scale):
    q, M = _start(tracker)
    bad = M.rotation * 2.0 if scale == 2.0 else M.rotation @ np.diag([1.0, 1.0, -1.0])
    with pytest.raises(cp.InvalidArgumentError, match="'rotation'"):
        tracker.step(q, M.translation, bad)


@pytest.mark.parametrize("goal", ["abc", [0.1, 0.2, 0.3, 0.4], [np.nan, 0.2, 0.3]])
def test_tracker_goal_errors_name_position(tracker, goal):
    q, _ = _start(tracker)
    with pytest.raises(cp.InvalidArgumentError, match="'position'"):
        tracker.step(q, goal)


def test_tracker_start_in_collision_is_not_a_success(tracker):
    r = tracker.robot
    q, M = _start(tracker)
    inside = cp.Box(r.nodes(q)[2], [0.05, 0.05, 0.05])  # around the wrist
    t = SafeTracker(tracker.solver, [inside], link_radius=0.03)
    out = t.step(q, M.translation + [0.0, 0.0, 0.01], M.rotation)
    assert out.status == COLLISION and not out.success
    assert "start configuration collides" in out.message and out.min_distance <= 0


# --- command line: bad files, signals, stale temporary files -------------------------------------
def test_non_utf8_moves_file_is_one_line_error(tmp_path):
    bad = tmp_path / "moves.txt"
    bad.write_bytes(b"\xff\xfeN\n")
    proc = subprocess.run([sys.executable, "-m", "catenary_pin.track", "planar", "--moves-file",
                           str(bad), "--quiet"], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2 and "not UTF-8" in proc.stderr
    assert "Traceback" not in proc.stderr


@pytest.mark.parametrize("sig, code, word", [(signal.SIGINT, 130, "interrupted"),
                                             (signal.SIGTERM, 143, "terminated")])
def test_signals_end_with_one_line_and_no_temporary_file(tmp_path, sig, code, word):
    proc = subprocess.Popen([sys.executable, "-m", "catenary_pin.track", "ellipse", "--samples",
                             "200000", "--quiet", "--out", "run.json"], cwd=tmp_path,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    time.sleep(8)  # past the imports and the first solves
    proc.send_signal(sig)
    out, err = proc.communicate(timeout=120)
    assert proc.returncode == code, err
    assert err.strip().splitlines() == [f"python -m catenary_pin.track: {word}"]
    assert not [p for p in os.listdir(tmp_path) if p.endswith(".tmp")]


def test_stale_temporary_files_of_dead_writers_are_removed(tmp_path):
    from catenary_pin.track.output import atomic_write

    dead = subprocess.Popen([sys.executable, "-c", "pass"])
    dead.wait()
    stale = tmp_path / f".run.json.{dead.pid}.abc123.tmp"
    live = tmp_path / f".run.json.{os.getpid()}.def456.tmp"
    stale.write_text("left by SIGKILL")
    live.write_text("a write in progress")
    atomic_write(tmp_path / "run.json", lambda f: f.write("{}"))
    assert not stale.exists() and live.exists()
    assert (tmp_path / "run.json").read_text() == "{}"


# --- one solver, several threads --------------------------------------------------------------
def test_shared_solver_never_returns_a_wrong_answer():
    """Overlapping calls raise ConcurrentUseError; every answer returned is the one a solver of
    its own gives (the race once turned 14/2400 cart9 successes into 'infeasible')."""
    r = cp.load_robot("cart9")
    rng = np.random.default_rng(7)
    targets = [r.ee_pose(r.random_configuration(rng)).translation for _ in range(60)]
    reference = [cp.IKSolver(r).solve(p) for p in targets]
    shared = cp.IKSolver(r)
    answers, refused = {}, []
    lock = threading.Lock()

    def work(k):
        for i in range(k, len(targets), 4):
            try:
                res = shared.solve(targets[i])
            except cp.ConcurrentUseError:
                with lock:
                    refused.append(i)
                continue
            with lock:
                answers[i] = res

    threads = [threading.Thread(target=work, args=(k,)) for k in range(4)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert len(answers) + len(refused) == len(targets)
    for i, res in answers.items():
        assert res.status == reference[i].status, i
        np.testing.assert_allclose(res.q, reference[i].q, atol=1e-9)
    assert refused, "four threads on one solver never overlapped: the guard was not exercised"


def test_position_polish_never_leaves_the_workspace():
    """A position target whose answers lie on a limit is polished from clipped candidates; with
    workspace half-spaces that polish is not used (the box-constrained polish knows the limits,
    not the half-spaces), so no success puts a node outside (found by the fuzz suite: a node
    0.0041 outside)."""
    r = cp.load_robot("pa10")
    h = cp.HalfSpace([0.41679866436599106, -0.5544868861825448, 0.7202938056337229],
                     0.22689254877462278)
    p = [0.15777443103044123, -0.2531737047663118, 0.02402938134591598]
    res = cp.IKSolver(r).solve(p, halfspaces=[h])
    if res.success:
        worst = float(np.max(h.values(r.nodes(res.q))))
        assert worst <= 1e-6 * max(1.0, r.reach), worst
