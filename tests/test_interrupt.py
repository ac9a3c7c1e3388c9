"""Ctrl-C in ``python -m catenary_pin.track`` at any moment (issue 27, item 2): while the package
is still importing, while the scenario runs, as a process. Each ends with one line on stderr and
status 130, no traceback, and no output file (final or temporary) left behind."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import threading
import time

import pytest

from catenary_pin._interrupt import command_name

LINE = "python -m catenary_pin.track: interrupted"


def _start(tmp_path) -> tuple[subprocess.Popen, list[str]]:
    proc = subprocess.Popen(
        [sys.executable, "-m", "catenary_pin.track", "ellipse", "--samples", "200000",
         "--out", "run.json", "--csv", "run.csv"],
        cwd=tmp_path, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    chunks: list[str] = []

    def read():  # stderr as it comes (the progress bar says when the run has started)
        while True:
            c = proc.stderr.read(1)
            if not c:
                return
            chunks.append(c)

    threading.Thread(target=read, daemon=True).start()
    return proc, chunks


def _check(tmp_path, proc, chunks) -> None:
    proc.stdout.read()
    proc.wait(timeout=300)
    time.sleep(0.2)  # the reader's last characters
    err = "".join(chunks)
    lines = [ln for ln in err.replace("\r", "\n").splitlines()
             if ln.strip() and "%|" not in ln]  # the progress bar's redraws aside
    # Status 130, or death by SIGINT once the one line is out (the issue allows both: a second
    # KeyboardInterrupt during the interpreter's shutdown, on a loaded machine).
    assert proc.returncode in (130, -signal.SIGINT), err
    assert lines == [LINE], err
    assert "Traceback" not in err
    assert os.listdir(tmp_path) == [], "an output or temporary file was left behind"


@pytest.mark.parametrize("seconds", [0.3, 1.5, 6.0])
def test_ctrl_c_at_a_moment(tmp_path, seconds):
    """At 0.3 s the package is importing numpy and Pinocchio; at 1.5 s and 6 s it is importing
    or running, depending on the machine's load: either way one line and status 130."""
    proc, chunks = _start(tmp_path)
    time.sleep(seconds)
    proc.send_signal(signal.SIGINT)
    _check(tmp_path, proc, chunks)


def test_ctrl_c_while_the_run_goes(tmp_path):
    """Sent once the progress bar has drawn its first steps: inside the solves."""
    proc, chunks = _start(tmp_path)
    deadline = time.monotonic() + 300
    while "%|" not in "".join(chunks):
        assert proc.poll() is None, "".join(chunks)
        assert time.monotonic() < deadline, "no progress bar in 300 s"
        time.sleep(0.05)
    time.sleep(0.5)
    proc.send_signal(signal.SIGINT)
    _check(tmp_path, proc, chunks)


@pytest.mark.parametrize("argv, expected", [
    (["python", "-m", "catenary_pin.track", "ellipse"], LINE.split(":")[0]),
    (["python", "-X", "dev", "-mcatenary_pin.track"], LINE.split(":")[0]),
    (["python", "-m", "catenary_pin.reach"], "reach"),  # guarded too, until its main runs
    (["python", "-m", "catenary_pin.viz.server"], None),  # not a guarded command
    (["python", "script.py", "-m", "catenary_pin.track"], None),
    (["python", "-c", "import catenary_pin"], None),
])
def test_the_import_guard_is_for_the_command_only(argv, expected):
    """Imported as a library (a script, ``-c``, another command), the package leaves the
    signal handlers alone."""
    assert command_name(argv) == expected


@pytest.mark.parametrize("seconds", [0.3, 1.5])
def test_reach_ctrl_c_while_importing(tmp_path, seconds):
    """``python -m catenary_pin.reach`` interrupted while the package imports (or just after):
    one line, status 130, no traceback and no map."""
    out = tmp_path / "map.npz"
    proc = subprocess.Popen([sys.executable, "-m", "catenary_pin.reach", "pa10", "--resolution",
                             "0.1", "--orientations", "10", "--out", str(out)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            cwd=tmp_path)
    time.sleep(seconds)
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 130, err
    lines = [line for line in err.strip().splitlines() if line.strip()]
    # On a fast machine the map may have started: its progress bar may precede the one line.
    assert "Traceback" not in err and lines and "interrupted" in lines[-1], err
    assert all("%|" in line for line in lines[:-1]), err
    assert not out.exists()
