"""Reachability maps: grid, orientation sets, FK-confirmed entries, npz and CLI, engines.

The maps here are coarse (a few thousand poses) so that the file runs in well under a minute on
two cores. The Dask tests start real clusters on 127.0.0.1: an embedded ``LocalCluster`` for the
bit-for-bit comparison of worker counts, and a ``dask scheduler`` with two ``dask worker``
processes (started and stopped here) for the killed-worker test. No timing is asserted.
"""

from __future__ import annotations

import contextlib
import json
import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import matplotlib
import numpy as np
import pinocchio as pin
import pytest

import catenary_pin as cp
from catenary_pin.ik.batch import FLOAT32_TOL
from catenary_pin.reach import (
    ReachMap,
    VoxelGrid,
    base_placement,
    compute_map,
    geodesic_distances,
    nearest_orientation,
    orientation_set,
    plan_map,
    run_plan,
    super_fibonacci,
)
from catenary_pin.viz import map_html, plot_slices

ROOT = Path(__file__).resolve().parents[1]
try:
    import distributed  # noqa: F401

    HAVE_DASK = True
except ImportError:  # pragma: no cover - a dependency of the package
    HAVE_DASK = False
needs_dask = pytest.mark.skipif(not HAVE_DASK, reason="dask.distributed is not importable")

COARSE = {"resolution": 0.25, "orientations": 8}


@pytest.fixture(scope="module")
def pa10() -> cp.Robot:
    return cp.load_robot("pa10")


@pytest.fixture(scope="module")
def coarse() -> ReachMap:
    """pa10 at 0.25 m, 8 orientations, with manipulability, solved in this process."""
    return compute_map("pa10", workers=0, manipulability=True, **COARSE)


def independent_fk(robot: cp.Robot):
    """FK by a Pinocchio model built afresh from the URDF (none of the library's code)."""
    model = pin.buildModelFromUrdf(str(robot.urdf))
    data = model.createData()
    fid = model.getFrameId(robot.ee_frame)

    def fk(q: np.ndarray) -> pin.SE3:
        pin.framesForwardKinematics(model, data, q)
        return data.oMf[fid]

    return fk


# --- orientations ----------------------------------------------------------------------------
@pytest.mark.parametrize("k", [20, 50, 200, 1000])
def test_super_fibonacci_is_even_deterministic_and_proper(k):
    R = orientation_set(k)
    assert R.shape == (k, 3, 3)
    np.testing.assert_allclose(np.swapaxes(R, 1, 2) @ R, np.broadcast_to(np.eye(3), R.shape),
                               atol=1e-12)
    np.testing.assert_allclose(np.linalg.det(R), 1.0, atol=1e-12)
    assert orientation_set(k).tobytes() == R.tobytes()
    q = super_fibonacci(k)
    np.testing.assert_allclose(np.linalg.norm(q, axis=1), 1.0, atol=1e-12)
    # Evenly spread: separation and covering radius of order k^(-1/3), the best rate on SO(3)
    # (k random rotations come as close as k^(-1/2) to one another).
    D = geodesic_distances(R, R)
    np.fill_diagonal(D, np.inf)
    assert D.min() >= 2.0 * k ** (-1 / 3)
    probes = orientation_set(4001)[::2] @ orientation_set(1)[0].T  # another deterministic set
    _, gap = nearest_orientation(probes, R)
    assert gap.max() <= 4.8 * k ** (-1 / 3)
    # Haar measure: E[R] = 0.
    assert np.abs(R.mean(axis=0)).max() <= 3.0 / k ** 0.5


def test_tool_axis_orientations():
    axis = np.array([1.0, -2.0, 0.5])
    R = orientation_set(12, tool_axis=axis)
    a = axis / np.linalg.norm(axis)
    np.testing.assert_allclose(R[:, :, 2], np.tile(a, (12, 1)), atol=1e-12)
    np.testing.assert_allclose(np.linalg.det(R), 1.0, atol=1e-12)
    # Spun evenly about the axis: consecutive attitudes 30 degrees apart.
    step = geodesic_distances(R[:-1], R[1:]).diagonal()
    np.testing.assert_allclose(step, 2 * np.pi / 12, atol=1e-9)
    with pytest.raises(cp.InvalidArgumentError, match="tool_axis"):
        orientation_set(4, tool_axis=(0, 0, 0))
    with pytest.raises(cp.InvalidArgumentError, match="orientations"):
        orientation_set(0)


# --- grid ------------------------------------------------------------------------------------
def test_grid_covers_the_ball_and_looks_up_points():
    c = np.array([0.1, -0.2, 0.3])
    g = VoxelGrid.around(c, 1.0, 0.2)
    assert g.index.tobytes() == VoxelGrid.around(c, 1.0, 0.2).index.tobytes()
    assert g.lookup(c[None])[0] == int(np.flatnonzero(np.all(g.index == 0, axis=1))[0])
    # Every voxel meets the ball; every point of the ball is in a voxel whose centre is within
    # half a diagonal.
    assert np.all(np.linalg.norm(g.centers - c, axis=1) <= 1.0 + 0.2 * np.sqrt(3) / 2 + 1e-12)
    rng = np.random.default_rng(0)
    d = rng.normal(size=(5000, 3))
    p = c + d / np.linalg.norm(d, axis=1, keepdims=True) * rng.uniform(0, 1, (5000, 1))
    v = g.lookup(p)
    assert np.all(v >= 0)
    assert np.all(np.abs(g.centers[v] - p) <= 0.1 + 1e-12)
    assert g.lookup([[5.0, 5.0, 5.0]])[0] == -1
    with pytest.raises(cp.InvalidArgumentError, match="resolution"):
        VoxelGrid.around(c, 1.0, -0.1)


# --- the map ---------------------------------------------------------------------------------
def test_map_entries_are_confirmed_by_independent_fk(coarse, pa10):
    m = coarse
    M, K = len(m.centers), len(m.orientations)
    assert m.reachable.shape == (M, K) and m.q.shape == (M, K, pa10.nq)
    assert m.q.dtype == np.float32
    assert 0 < m.reachable.mean() < 1
    fk = independent_fk(pa10)
    lo, hi = pa10.model.lowerPositionLimit, pa10.model.upperPositionLimit
    # The stored float32 configurations, confirmed by FK to the float32 tolerance.
    tol = FLOAT32_TOL * max(1.0, pa10.reach)
    for i, k in zip(*np.nonzero(m.reachable), strict=True):
        H = fk(m.q[i, k].astype(float))
        assert np.linalg.norm(H.translation - m.centers[i]) <= tol
        assert np.linalg.norm(pin.log3(H.rotation.T @ m.orientations[k])) <= FLOAT32_TOL
        assert np.all(m.q[i, k] >= lo - 1e-9) and np.all(m.q[i, k] <= hi + 1e-9)
    assert np.isnan(m.q[~m.reachable]).all()
    np.testing.assert_array_equal(m.reachability, m.reachable.mean(axis=1))
    # Voxels whose centre is beyond the reach from the shoulder: nothing reachable.
    S = pa10.nodes(pa10.neutral())[0]
    outside = np.linalg.norm(m.centers - S, axis=1) > pa10.reach
    assert outside.any() and np.all(m.reachability[outside] == 0)
    np.testing.assert_allclose(m.center, S, atol=1e-12)


def test_screen_changes_nothing(coarse):
    plain = compute_map("pa10", workers=0, manipulability=True, screen=False, **COARSE)
    assert plain.same_map(coarse)


def test_manipulability_is_yoshikawas(coarse, pa10):
    m = coarse
    model = pin.buildModelFromUrdf(str(pa10.urdf))
    data = model.createData()
    fid = model.getFrameId(pa10.ee_frame)
    for i in np.flatnonzero(m.reachability > 0)[::25]:
        w = []
        for k in np.flatnonzero(m.reachable[i]):
            J = pin.computeFrameJacobian(model, data, m.q[i, k], fid, pin.ReferenceFrame.LOCAL)
            w.append(np.sqrt(max(np.linalg.det(J @ J.T), 0.0)))
        np.testing.assert_allclose(m.manipulability[i], np.mean(w), rtol=1e-9, atol=1e-12)
    assert np.isnan(m.manipulability[m.reachability == 0]).all()


@pytest.mark.slow
def test_position_only_map(pa10):
    """Slow: a position target inside the reach that no configuration reaches costs
    IKSolver.solve seconds (the held wrists' lattice, each with the limit-boundary search)."""
    m = compute_map("pa10", 0.25, workers=0, position_only=True)
    assert m.orientations.shape == (0, 3, 3) and m.reachable.shape == (len(m.centers), 1)
    fk = independent_fk(pa10)
    tol = FLOAT32_TOL * max(1.0, pa10.reach)  # the stored float32 configurations
    for i in np.flatnonzero(m.reachable[:, 0]):
        assert np.linalg.norm(fk(m.q[i, 0].astype(float)).translation - m.centers[i]) <= tol
    S = pa10.nodes(pa10.neutral())[0]
    d = np.linalg.norm(m.centers - S, axis=1)
    assert np.all(m.reachability[d > pa10.reach] == 0)
    assert set(np.unique(m.reachability)) <= {0.0, 1.0}
    # Most of the ball is reachable with a free attitude.
    assert m.reachability[d < 0.8 * pa10.reach].mean() > 0.5


def test_tool_axis_map(pa10):
    m = compute_map("pa10", 0.3, 6, workers=0, tool_axis=(0, 0, -1))
    np.testing.assert_allclose(m.orientations[:, :, 2], np.tile([0, 0, -1.0], (6, 1)),
                               atol=1e-12)
    fk = independent_fk(pa10)
    i, k = np.argwhere(m.reachable)[0]
    np.testing.assert_allclose(fk(m.q[i, k].astype(float)).rotation[:, 2], [0, 0, -1],
                               atol=FLOAT32_TOL)


def test_npz_round_trip(coarse, tmp_path):
    path = coarse.save(tmp_path / "map.npz")
    with np.load(path, allow_pickle=False) as z:
        for key in ("centers", "orientations", "reachable", "q", "reachability", "robot",
                    "resolution", "version", "manipulability"):
            assert key in z.files, key
        assert z["reachable"].dtype == bool
        assert str(z["robot"]) == "pa10" and float(z["resolution"]) == 0.25
        assert str(z["version"]) == cp.__version__
    back = ReachMap.load(path)
    assert back.same_map(coarse)
    with pytest.raises(cp.InvalidArgumentError, match="map"):
        ReachMap.load(tmp_path / "missing.npz")


def test_argument_errors():
    with pytest.raises(cp.InvalidArgumentError, match="resolution"):
        plan_map("pa10", 0.0)
    with pytest.raises(cp.InvalidArgumentError, match="orientations"):
        plan_map("pa10", 0.3, orientations=-2)
    with pytest.raises(cp.InvalidArgumentError, match="tool_axis"):
        plan_map("pa10", 0.3, tool_axis=(1, 2))
    with pytest.raises(cp.UnsupportedStructureError, match="position"):
        plan_map("planar7", 0.3)  # a planar chain takes positions only
    with pytest.raises(cp.UnsupportedStructureError, match="cart"):
        plan_map("cart9", 0.3, position_only=True)  # a sliding base: no ball bounds its reach
    with pytest.raises(cp.InvalidArgumentError, match="robot"):
        plan_map(cp.load_robot("pa10"), 0.3)
    with pytest.raises(cp.InvalidArgumentError, match="workers"):
        compute_map("pa10", 0.3, workers=-1)
    with pytest.raises(cp.RobotNotFoundError):
        plan_map("no_such_robot", 0.3)


# --- pictures --------------------------------------------------------------------------------
def test_plot_and_html(coarse, tmp_path):
    backend = matplotlib.get_backend()
    fig = plot_slices(coarse, tmp_path / "map.png")
    assert len(fig.axes) == 4  # three slices and the colour bar
    assert (tmp_path / "map.png").stat().st_size > 10_000
    plot_slices(coarse, value="manipulability")
    assert matplotlib.get_backend() == backend
    html = map_html(coarse, tmp_path / "map.html")
    assert html.lstrip().lower().startswith("<!doctype html") or "<html" in html[:500].lower()
    assert (tmp_path / "map.html").read_text(encoding="utf-8") == html


# --- command line ----------------------------------------------------------------------------
def cli(*args: str, cwd: Path) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "catenary_pin.reach", *args], cwd=cwd,
                          capture_output=True, text=True, timeout=300)


def test_cli_writes_the_map_plot_and_page(tmp_path):
    r = cli("pa10", "--resolution", "0.3", "--orientations", "6", "--out", "m.npz",
            "--workers", "0", "--plot", "m.png", "--html", "m.html", "--manipulability",
            cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    for word in ("poses", "poses/s", "workers", "reachable poses"):
        assert word in r.stdout
    m = ReachMap.load(tmp_path / "m.npz")
    assert m.orientations.shape == (6, 3, 3) and m.manipulability is not None
    assert (tmp_path / "m.png").is_file() and (tmp_path / "m.html").is_file()
    ref = compute_map("pa10", 0.3, 6, workers=0, manipulability=True)
    assert ref.same_map(m)


@pytest.mark.parametrize("args, word", [
    (["pa10", "--resolution", "-1", "--out", "x.npz", "--workers", "0"], "resolution"),
    (["pa10", "--resolution", "0.3", "--tool-axis", "1,2", "--out", "x.npz"], "tool-axis"),
    (["nope_robot", "--resolution", "0.3", "--out", "x.npz"], "nope_robot"),
    (["planar7", "--resolution", "0.3", "--out", "x.npz"], "position"),
])
def test_cli_bad_arguments_exit_2(tmp_path, args, word):
    r = cli(*args, cwd=tmp_path)
    assert r.returncode == 2
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error:") and word in lines[0], r.stderr
    assert not (tmp_path / "x.npz").exists()


# --- engines ---------------------------------------------------------------------------------
@needs_dask
def test_same_bits_in_process_and_on_one_or_two_workers():
    from distributed import Client, LocalCluster

    plan = plan_map("pa10", 0.3, 8, manipulability=True, chunk_poses=300)
    assert len(plan.chunks) > 4
    ref = run_plan(plan)  # in this process, no Dask
    with LocalCluster(n_workers=1, threads_per_worker=1, host="127.0.0.1",
                      dashboard_address=None) as cluster, Client(cluster) as client:
        one = run_plan(plan, client=client)
        cluster.scale(2)
        client.wait_for_workers(2, timeout=120)
        two = run_plan(plan, client=client)
    assert one.stats.workers == 1 and two.stats.workers == 2
    assert ref.same_map(one) and ref.same_map(two)
    assert ref.q.tobytes() == two.q.tobytes()
    # The chunk size is how the work is cut, not what it computes.
    big = plan_map("pa10", 0.3, 8, manipulability=True, chunk_poses=4000)
    assert len(big.chunks) == 1 and ref.same_map(run_plan(big))


def test_embedded_cluster_of_compute_map():
    m = compute_map("pa10", 0.4, 4, workers=1, processes=False)
    assert m.stats.engine == "local threads" and m.stats.workers == 1
    assert m.same_map(compute_map("pa10", 0.4, 4, workers=0))


def _dask_cli(name: str) -> list[str]:
    exe = Path(sys.executable).with_name("dask")
    return [str(exe), name] if exe.is_file() else [sys.executable, "-m", "distributed.cli."
                                                   f"dask_{name}"]


@pytest.fixture
def dask_cluster(tmp_path):
    """A real ``dask scheduler`` and two ``dask worker`` processes (nannies, one thread each)
    on 127.0.0.1; yields ``(address, worker processes)``; stops everything it started."""
    sched_file = tmp_path / "scheduler.json"
    procs: list[subprocess.Popen] = []
    log = open(tmp_path / "dask.log", "w")  # noqa: SIM115 - closed in the finally below
    try:
        procs.append(subprocess.Popen(
            _dask_cli("scheduler") + ["--host", "127.0.0.1", "--port", "0", "--no-dashboard",
                                      "--scheduler-file", str(sched_file)],
            stdout=log, stderr=subprocess.STDOUT, start_new_session=True))
        deadline = time.monotonic() + 60
        while not sched_file.exists() and time.monotonic() < deadline:
            time.sleep(0.1)
        assert sched_file.exists(), "dask scheduler did not start"
        time.sleep(0.2)  # the file is written in one go, but let it land
        address = json.loads(sched_file.read_text())["address"]
        for _ in range(2):
            procs.append(subprocess.Popen(
                _dask_cli("worker") + [address, "--nthreads", "1", "--nworkers", "1",
                                       "--host", "127.0.0.1", "--no-dashboard"],
                stdout=log, stderr=subprocess.STDOUT, start_new_session=True))
        yield address, procs[1:]
    finally:
        for p in reversed(procs):
            if p.poll() is None:
                p.terminate()
        deadline = time.monotonic() + 3  # a graceful close, all of them together
        for p in reversed(procs):
            with contextlib.suppress(subprocess.TimeoutExpired):
                p.wait(timeout=max(0.1, deadline - time.monotonic()))
            if p.poll() is None or p is not procs[0]:
                # Its own session: the nanny's worker goes with it, and nothing else.
                with contextlib.suppress(ProcessLookupError, PermissionError):
                    os.killpg(p.pid, signal.SIGKILL)
                p.wait(timeout=10)
        log.close()


@needs_dask
def test_killed_worker_is_retried_and_nothing_is_lost(dask_cluster):
    from distributed import Client

    address, _ = dask_cluster
    plan = plan_map("pa10", 0.2, 12, chunk_poses=600)
    ref = run_plan(plan)  # in this process, no Dask
    with Client(address, timeout="60s") as client:
        client.wait_for_workers(2, timeout=120)
        out: dict = {}

        def run():
            try:
                out["map"] = run_plan(plan, client=client)
            except BaseException as e:  # reported by the main thread
                out["error"] = e

        worker = threading.Thread(target=run, daemon=True)
        worker.start()
        # Once both workers run chunks, kill one (SIGKILL, no goodbye) in the middle of one.
        pids = client.run(os.getpid)
        busy: list = []
        deadline = time.monotonic() + 120
        while len(busy) < 2 and time.monotonic() < deadline and worker.is_alive():
            busy = [a for a, keys in client.processing().items()
                    if any(str(k).startswith("catenary-reach-") for k in keys)]
            time.sleep(0.02)
        assert len(busy) == 2, "the two workers never ran chunks at the same time"
        victim = sorted(busy)[0]
        assert worker.is_alive(), "the map finished before a worker could be killed"
        os.kill(pids[victim], signal.SIGKILL)
        worker.join(timeout=300)
        assert not worker.is_alive()
        assert "error" not in out, out.get("error")
        assert victim not in client.scheduler_info()["workers"]
    assert out["map"].same_map(ref)


# --- base placement --------------------------------------------------------------------------
def test_base_placement_finds_the_true_base(pa10):
    m = compute_map("pa10", 0.2, 6, workers=0, tool_axis=(0, 0, -1))
    # Top-down picks that the map reached, in front of and below the shoulder (robot frame).
    rel = m.centers - m.center
    front = (rel[:, 0] > 0.3) & (np.abs(rel[:, 1]) < 0.3) & (rel[:, 2] < -0.2)
    pairs = [(i, k) for i, k in np.argwhere(m.reachable) if front[i]][::7][:8]
    assert len(pairs) == 8
    T = np.tile(np.eye(4), (8, 1, 1))
    for t, (i, k) in enumerate(pairs):
        T[t, :3, :3], T[t, :3, 3] = m.orientations[k], m.centers[i]
    # The same tasks in a world where the robot's base stands at (1, 0.5), turned by 90 degrees.
    base, yaw = np.array([1.0, 0.5, 0.0]), np.pi / 2
    Rz = np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])
    world = T.copy()
    world[:, :3, :3] = Rz @ T[:, :3, :3]
    world[:, :3, 3] = T[:, :3, 3] @ Rz.T + base
    xs = np.arange(-1.0, 3.01, 0.5)
    floor = np.array([(x, y) for x in xs for y in xs])
    yaws = [0.0, np.pi / 2, np.pi, -np.pi / 2]
    ranked = base_placement(m, world, floor, yaws=yaws)
    assert ranked.method == "lookup" and len(ranked.score) == len(floor) * 4
    assert np.all(np.diff(ranked.score) <= 0)
    true = np.flatnonzero(np.all(np.abs(ranked.bases - base) < 1e-12, axis=1)
                          & (np.abs(ranked.yaws - yaw) < 1e-12))
    assert len(true) == 1 and ranked.score[true[0]] == 1.0 == ranked.best[2]
    assert np.all(ranked.orientation_error[true[0]] < 1e-6)
    far = np.linalg.norm(ranked.bases[:, :2] - [1.0, 0.5], axis=1) > 2.5
    assert far.any() and np.all(ranked.score[far] == 0)
    # Solving confirms: from the true base every task is reached, from far away none.
    exact = base_placement(m, world, [base[:2], [3.0, 3.0]], yaws=[yaw], solve=True)
    assert exact.method == "solve"
    np.testing.assert_array_equal(exact.score, [1.0, 0.0])
    fk = independent_fk(pa10)
    for t in range(8):
        H = fk(exact.q[0, t])
        np.testing.assert_allclose(H.translation, T[t, :3, 3], atol=1e-6)
    with pytest.raises(cp.InvalidArgumentError, match="floor_grid"):
        base_placement(m, world, np.zeros((3, 4)))
    with pytest.raises(cp.InvalidArgumentError, match="task_poses"):
        base_placement(m, np.ones((2, 4, 4)), floor)
