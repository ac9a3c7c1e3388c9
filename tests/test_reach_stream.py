"""Reachability maps streamed to Zarr, the generic (non-S-R-S) path, size checks before any
work, and how a run ends: Ctrl-C at several moments (in process and with 2 workers), a
``--scheduler`` that never answers or is not Dask, a scheduler killed mid-run, every worker
killed. The command line runs as a process; its exit code and stderr are what is checked.
No timing is asserted (the timeouts only keep a broken run from hanging the suite).
"""

from __future__ import annotations

import os
import signal
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

import catenary_pin as cp
from catenary_pin.reach import ReachMap, base_placement, compute_map, plan_map

ROOT = Path(__file__).resolve().parents[1]


def _partials(folder: Path) -> list[Path]:
    return [p for p in folder.iterdir() if ".partial-" in p.name]


# --- the store -------------------------------------------------------------------------------
def test_zarr_store_is_the_memory_map_and_places_bases(tmp_path):
    mem = compute_map("pa10", 0.3, 6, workers=0, manipulability=True, chunk_poses=200)
    out = tmp_path / "m.zarr"
    z = compute_map("pa10", 0.3, 6, workers=0, manipulability=True, chunk_poses=200, out=out)
    assert out.is_dir() and not _partials(tmp_path)
    import zarr

    g = zarr.open_group(str(out), mode="r")
    assert g.attrs["complete"] is True and g["q"].dtype == np.float32
    assert g["q"].chunks[0] == plan_map("pa10", 0.3, 6, chunk_poses=200).voxels_per_chunk
    loaded = ReachMap.load(out)
    assert loaded.same_map(mem) and z.same_map(mem)
    mem.save(tmp_path / "m.npz")
    npz = ReachMap.load(tmp_path / "m.npz")
    # base placement reads either file alike
    i, k = np.argwhere(mem.reachable)[0]
    T = np.eye(4)[None].repeat(1, axis=0)
    T[0, :3, :3], T[0, :3, 3] = mem.orientations[k], mem.centers[i]
    floor = np.array([[0.0, 0.0], [2.0, 2.0]])
    a, b = base_placement(loaded, T, floor), base_placement(npz, T, floor)
    np.testing.assert_array_equal(a.score, b.score)
    assert a.score[0] == 1.0


def test_incomplete_store_is_refused(tmp_path):
    from catenary_pin.reach import store

    plan = plan_map("pa10", 0.4, 2)
    w = store.create(tmp_path / "m.zarr", plan.grid.centers, plan.orientations, 2, plan.nq,
                     plan.voxels_per_chunk, False, {"robot": "pa10"})
    with pytest.raises(cp.InvalidArgumentError, match="incomplete"):
        ReachMap.load(w.path)
    store.remove_partial(w)
    assert not _partials(tmp_path)


# --- the generic path and sizes --------------------------------------------------------------
def test_planar_chain_is_mapped_through_the_solver():
    m = compute_map("planar7", 20.0, workers=0, position_only=True)
    r = cp.load_robot("planar7")
    assert 0 < m.reachable.sum() < m.reachable.size
    for i in np.flatnonzero(m.reachable[:, 0])[:20]:
        p = r.ee_pose(m.q[i, 0].astype(float)).translation
        assert np.linalg.norm(p - m.centers[i]) <= 1e-5 * r.reach


def test_offset_arm_is_mapped_with_its_ee_frame(tmp_path):
    """A Panda (an offset arm: IKSolver per pose) at its tool frame, streamed to Zarr through
    the command line; every stored configuration reaches its pose under Pinocchio FK."""
    try:
        r = cp.load_robot("panda", ee_frame="panda_hand_tcp")
    except cp.CatenaryError as e:
        pytest.skip(f"no Panda model here: {e}")
    p = subprocess.run([sys.executable, "-m", "catenary_pin.reach", "panda", "--resolution",
                        "0.5", "--orientations", "3", "--ee-frame", "panda_hand_tcp", "--out",
                        "p.zarr", "--workers", "0", "--quiet"], cwd=tmp_path,
                       capture_output=True, text=True, timeout=600)
    assert p.returncode == 0, p.stderr
    m = ReachMap.load(tmp_path / "p.zarr")
    assert 0 < m.reachable.sum() < m.reachable.size
    for i, k in np.argwhere(m.reachable):
        M = r.ee_pose(np.asarray(m.q[i, k], dtype=float))
        assert np.linalg.norm(M.translation - m.centers[i]) <= 1e-5 * max(1.0, r.reach)
        assert np.linalg.norm(M.rotation - m.orientations[k]) <= 1e-4


@pytest.mark.parametrize("kwargs, word", [
    ({"resolution": 0.1, "orientations": 10**12}, "orientations"),
    ({"resolution": 0.003, "orientations": 1}, "resolution"),
    ({"resolution": 0.01, "orientations": 1000}, "out"),  # too big for memory: stream it
])
def test_sizes_are_checked_before_any_work(kwargs, word):
    t = time.perf_counter()
    with pytest.raises(cp.InvalidArgumentError, match=word):
        plan_map("pa10", **kwargs)
    assert time.perf_counter() - t < 60  # no allocation of the map's arrays first


# --- how a run ends ----------------------------------------------------------------------------
def _start(args, tmp_path):
    return subprocess.Popen([sys.executable, "-m", "catenary_pin.reach", *args], cwd=tmp_path,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            start_new_session=True)


MAP = ["pa10", "--resolution", "0.05", "--orientations", "40", "--out", "m.zarr"]


class _Stderr:
    """The stderr of a process, collected by a thread (the progress bar says when the run is
    under way)."""

    def __init__(self, p):
        self.text = ""
        self.thread = threading.Thread(target=self._read, args=(p,), daemon=True)
        self.thread.start()

    def _read(self, p):
        for chunk in iter(lambda: p.stderr.read(1), ""):
            self.text += chunk

    def wait_for(self, word, timeout):
        deadline = time.monotonic() + timeout
        while word not in self.text and time.monotonic() < deadline:
            time.sleep(0.05)
        return word in self.text

    def lines(self):
        self.thread.join(timeout=30)
        return [x.strip() for x in self.text.replace("\r", "\n").splitlines() if x.strip()]


@pytest.mark.slow
@pytest.mark.parametrize("workers", ["0", "2"])
@pytest.mark.parametrize("delay", [0.0, 1.5, 4.0])
def test_ctrl_c_ends_the_run_with_one_line(tmp_path, workers, delay):
    """SIGINT to the whole process group (a terminal's Ctrl-C) ``delay`` seconds after the
    progress bar appears (the engine is up: in process, the kernels load; with workers, the
    cluster runs chunks): one line, status 130, no partial store, no process left."""
    p = _start(MAP + ["--workers", workers], tmp_path)
    err = _Stderr(p)
    assert err.wait_for("reach:", 240), err.text
    time.sleep(delay)
    if p.poll() is not None:
        pytest.skip(f"the map finished within {delay} s of its start: nothing to interrupt")
    os.killpg(p.pid, signal.SIGINT)
    p.wait(timeout=120)
    lines = err.lines()
    if p.returncode == -signal.SIGINT and (tmp_path / "m.zarr").exists():
        # the run had finished (map in place) and was exiting: death by SIGINT after cleanup
        assert ReachMap.load(tmp_path / "m.zarr").reachable.size > 0 and not _partials(tmp_path)
        assert "Traceback" not in err.text, err.text
        return
    assert p.returncode == 130, err.text
    assert "Traceback" not in err.text and "KeyboardInterrupt" not in err.text, err.text
    assert lines[-1].startswith("reach: interrupted"), err.text
    assert not _partials(tmp_path)
    if "after the map was complete" in lines[-1]:  # the Ctrl-C came after the store's move
        assert ReachMap.load(tmp_path / "m.zarr").reachable.size > 0
    else:
        assert not (tmp_path / "m.zarr").exists()
    # Every process of the run is gone (the workers included), within a few seconds.
    deadline = time.monotonic() + 20
    left = _group(p.pid)
    while left and time.monotonic() < deadline:
        time.sleep(0.2)
        left = _group(p.pid)
    assert not left, left


def test_a_ctrl_c_that_python_dropped_still_ends_the_run(tmp_path, monkeypatch, capsys):
    """Python drops a KeyboardInterrupt raised inside a garbage collector callback (it prints
    "Exception ignored"): Dask's GCDiagnosis callback once took a map's Ctrl-C that way, and
    the run ended 60 s later with "no Dask worker" and status 1. The command's handler also
    sets a flag: a run that fails after it ends as interrupted (130, one line), and the
    in-process loop stops at its next chunk."""
    from catenary_pin import _interrupt
    from catenary_pin.cli import reach as cli
    from catenary_pin.reach.cluster import ClusterLostError

    def dropped(*args, **kwargs):
        try:  # the handler's KeyboardInterrupt, dropped as in a gc callback
            _interrupt.on_sigint(signal.SIGINT, None)
        except KeyboardInterrupt:
            pass
        raise ClusterLostError("no Dask worker for 60 s: the map cannot finish")

    saved = {s: signal.getsignal(s) for s in (signal.SIGINT, signal.SIGTERM)}
    hook = sys.unraisablehook
    monkeypatch.setattr("catenary_pin.reach.engine.compute_map", dropped)
    try:
        assert cli.main(["pa10", "--resolution", "0.2", "--out", str(tmp_path / "m.zarr"),
                         "--quiet"]) == 130
        capsys.readouterr()
        # the dropped KeyboardInterrupt's "Exception ignored" report: nothing printed
        sys.unraisablehook(SimpleNamespace(exc_type=KeyboardInterrupt,
                                           exc_value=KeyboardInterrupt(), exc_traceback=None,
                                           err_msg=None, object=None))
        assert capsys.readouterr().err == ""
    finally:
        for sig, handler in saved.items():
            signal.signal(sig, handler)
        sys.unraisablehook = hook
        _interrupt.clear()
    monkeypatch.undo()
    _interrupt._pending[0] = True  # a dropped Ctrl-C: the in-process loop stops
    try:
        with pytest.raises(KeyboardInterrupt):
            compute_map("planar7", 20.0, workers=0, position_only=True)
    finally:
        _interrupt.clear()
    assert compute_map("planar7", 20.0, workers=0, position_only=True).reachable.any()


def _group(pgid: int) -> list[str]:
    """Command lines of the live processes of the process group ``pgid``."""
    out = []
    for d in Path("/proc").iterdir():
        if not d.name.isdigit():
            continue
        try:
            stat = (d / "stat").read_text()
            fields = stat[stat.rindex(")") + 2:].split()
            if int(fields[2]) == pgid and fields[0] != "Z":
                out.append((d / "cmdline").read_bytes().replace(b"\0", b" ").decode()[:120])
        except (OSError, ValueError):
            continue
    return out


def _listener(reply: bytes | None):
    """A TCP listener on 127.0.0.1 that accepts and says nothing, or sends ``reply``."""
    s = socket.socket()
    s.bind(("127.0.0.1", 0))
    s.listen()
    held = []

    def serve():
        while True:
            try:
                c, _ = s.accept()
            except OSError:
                return
            held.append(c)
            if reply is not None:
                c.sendall(reply)

    threading.Thread(target=serve, daemon=True).start()
    return s, f"tcp://127.0.0.1:{s.getsockname()[1]}"


@pytest.mark.parametrize("reply, word", [
    (None, "did not answer"),
    (b"HTTP/1.1 200 OK\r\nContent-Length: 0\r\n\r\n", "not a Dask scheduler"),
    (b"SSH-2.0-OpenSSH_9.2\r\n", "not a Dask scheduler"),
])
def test_scheduler_that_is_not_dask_is_refused(tmp_path, reply, word):
    s, addr = _listener(reply)
    try:
        t = time.perf_counter()
        p = _start(["pa10", "--resolution", "0.4", "--orientations", "2", "--out", "m.zarr",
                    "--scheduler", addr, "--timeout", "3", "--quiet"], tmp_path)
        out, err = p.communicate(timeout=200)
        assert p.returncode == 2, err
        lines = err.strip().splitlines()
        assert len(lines) == 1 and lines[0].startswith("error:") and word in lines[0], err
        assert time.perf_counter() - t < 150
    finally:
        s.close()
    assert not (tmp_path / "m.zarr").exists() and not _partials(tmp_path)


def _dask(name, *args):
    exe = Path(sys.executable).with_name("dask")
    cmd = [str(exe), name] if exe.is_file() else [sys.executable, "-m",
                                                  f"distributed.cli.dask_{name}"]
    return subprocess.Popen(cmd + list(args), stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL, start_new_session=True,
                            env={**os.environ, "PYTHONPATH": str(ROOT)})


@pytest.mark.slow
@pytest.mark.parametrize("kill", ["scheduler", "workers"])
def test_lost_scheduler_or_workers_end_the_run_with_one_line(tmp_path, kill):
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    addr = f"tcp://127.0.0.1:{port}"
    procs = [_dask("scheduler", "--host", "127.0.0.1", "--port", str(port), "--no-dashboard")]
    try:
        time.sleep(4)
        procs += [_dask("worker", addr, "--nthreads", "1", "--host", "127.0.0.1",
                        "--no-dashboard") for _ in range(2)]
        from distributed import Client

        with Client(addr, timeout="60s") as c:
            c.wait_for_workers(2, timeout=120)
        p = _start(MAP + ["--quiet", "--scheduler", addr, "--worker-timeout", "5", "--timeout",
                          "20"], tmp_path)
        time.sleep(8)
        if p.poll() is not None:
            pytest.skip("the map finished before anything could be killed")
        for q in (procs[:1] if kill == "scheduler" else procs[1:]):
            os.killpg(q.pid, signal.SIGKILL)
        out, err = p.communicate(timeout=240)
        assert p.returncode == 1, err
        lines = err.strip().splitlines()
        assert "Traceback" not in err, err
        assert lines[-1].startswith("error:"), err
        assert not (tmp_path / "m.zarr").exists() and not _partials(tmp_path)
    finally:
        for q in procs:
            try:
                os.killpg(q.pid, signal.SIGKILL)
            except ProcessLookupError:
                pass
            q.wait(timeout=30)
