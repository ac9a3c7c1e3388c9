"""Reachability maps at the batch kernel's speed: rates, engines, completeness and memory.

``.venv/bin/python scripts/benchmark_reach.py [--json reach.json] [--short]`` measures, in one
run on this machine:

* ``solve_srs_batch`` on random reachable FK targets of pa10, and on the poses of the map
  ``pa10 --resolution 0.1 --orientations 40`` (about half of them unreachable);
* that map in process, on an embedded Dask cluster of 1 and of 2 local workers, and on a real
  ``dask scheduler`` with 2 ``dask worker`` processes on 127.0.0.1 (poses/s of the solve, the
  cluster's start-up excluded);
* completeness: a sample of the poses the map calls unreachable, each given to
  ``IKSolver(robot).solve`` (default options: the elbow-circle scan, the 8 branches, the
  limit-boundary search); the fraction it solves;
* the compiled kernel's time per row of the map's poses on one thread, by the code it gave
  (found, joint_limits, infeasible), FK excluded: where the batch's time goes;
* the peak resident memory (``ru_maxrss`` of the process) of
  ``python -m catenary_pin.reach pa10 --resolution R --orientations 50 --out m.zarr
  --workers 0`` for R = 0.08 and 0.04 (8x the poses).

Every rate is the best of ``--repeat`` runs (the machine is shared). No figure is asserted.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import socket
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

import catenary_pin as cp
from catenary_pin.reach import compute_map, plan_map

# Timings of the compiled paths from the first solve (catenary_pin.ik.compile_policy: the
# default policy runs the numpy twin until it has paid for loading the kernels).
os.environ.setdefault("CATENARY_PIN_COMPILE", "eager")

ROOT = Path(__file__).resolve().parents[1]


def fk_targets(robot, n, seed=0):
    rng = np.random.default_rng(seed)
    Ms = [robot.ee_pose(robot.random_configuration(rng)) for _ in range(n)]
    return np.array([M.translation for M in Ms]), np.array([M.rotation for M in Ms])


def best_rate(fn, n, repeat):
    rates = []
    for _ in range(repeat):
        t = time.perf_counter()
        fn()
        rates.append(n / (time.perf_counter() - t))
    return max(rates)


def map_poses(resolution, k):
    plan = plan_map("pa10", resolution, k)
    c, R = plan.grid.centers, plan.orientations
    return np.repeat(c, len(R), axis=0), np.tile(R, (len(c), 1, 1))


def kernel_us_per_row(robot, P, R, repeat):
    """Microseconds per row of the batch's kernel on one thread (FK excluded), by result code:
    each class of rows solved again on its own, best of ``repeat``."""
    from catenary_pin.decode import compiled as codes_
    from catenary_pin.decode.chunks import solve_pose_chunks
    from catenary_pin.ik.batch import _kernel_of

    kernel, boundary, _ = _kernel_of(robot, None)
    G = kernel.with_field(np.array([0.0, 0.0, -1.0]))

    def run(Pp, Rr):
        n = len(Pp)
        Q, c = np.zeros((n, robot.nq)), np.full(n, -1, dtype=np.int64)
        t = time.perf_counter()
        solve_pose_chunks(Pp, Rr, G, kernel.L, kernel.slots, Q, c,
                          np.array([0, n], dtype=np.int64), np.zeros(2, dtype=np.int64),
                          boundary)
        return time.perf_counter() - t, c

    _, c = run(P, R)
    out = {}
    for code, name in (("FOUND", "found"), ("LIMITS", "joint_limits"),
                       ("UNREACHABLE", "infeasible"), ("BOUNDARY", "boundary")):
        rows = np.flatnonzero(c == getattr(codes_, code))
        if len(rows):
            Pp, Rr = np.ascontiguousarray(P[rows]), np.ascontiguousarray(R[rows])
            t = min(run(Pp, Rr)[0] for _ in range(repeat))
            out[name] = {"rows": int(len(rows)), "us_per_row": 1e6 * t / len(rows)}
    return out


def free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def real_cluster_rate(resolution, k, repeat):
    """The map on ``dask scheduler`` + 2 ``dask worker`` processes started here."""
    dask = shutil.which("dask", path=str(Path(sys.executable).parent)) or shutil.which("dask")
    if dask is None:
        return None, "no dask command"
    port = free_port()
    addr = f"tcp://127.0.0.1:{port}"
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    procs = [subprocess.Popen([dask, "scheduler", "--host", "127.0.0.1", "--port", str(port),
                               "--no-dashboard"], env=env, stdout=subprocess.DEVNULL,
                              stderr=subprocess.DEVNULL)]
    try:
        time.sleep(3)
        for _ in range(2):
            procs.append(subprocess.Popen([dask, "worker", addr, "--nthreads", "1",
                                           "--host", "127.0.0.1", "--no-dashboard"], env=env,
                                          stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL))
        from distributed import Client

        with Client(addr, timeout="30s") as c:
            c.wait_for_workers(2, timeout=120)
        rates = []
        for _ in range(repeat):
            m = compute_map("pa10", resolution, k, scheduler=addr)
            rates.append(m.poses / m.stats.elapsed)
        return max(rates), addr
    finally:
        for p in procs[::-1]:
            p.terminate()
        for p in procs:
            try:
                p.wait(timeout=20)
            except subprocess.TimeoutExpired:
                p.kill()


def completeness(name, resolution, k, sample, seed=1):
    """Of ``sample`` poses the map calls unreachable, how many IKSolver.solve solves."""
    robot = cp.load_robot(name)
    m = compute_map(name, resolution, k, workers=0)
    i, j = np.nonzero(~m.reachable)
    rng = np.random.default_rng(seed)
    pick = rng.choice(len(i), size=min(sample, len(i)), replace=False)
    solver = cp.IKSolver(robot)
    solved = []
    for s in pick:
        res = solver.solve(m.centers[i[s]], m.orientations[j[s]])
        if res.success:
            solved.append([int(i[s]), int(j[s])])
    return {"robot": name, "resolution": resolution, "orientations": k,
            "unreachable_poses": int(len(i)), "sampled": int(len(pick)),
            "solved_by_IKSolver": len(solved), "fraction": len(solved) / max(len(pick), 1),
            "solved_examples": solved[:10]}


def peak_memory(resolution, k, folder):
    out = Path(folder) / f"m{resolution:g}.zarr"
    t = time.perf_counter()
    p = subprocess.Popen([sys.executable, "-m", "catenary_pin.reach", "pa10", "--resolution",
                          str(resolution), "--orientations", str(k), "--out", str(out),
                          "--workers", "0", "--quiet"], cwd=ROOT, stdout=subprocess.PIPE,
                         stderr=subprocess.PIPE, text=True)
    _, status, usage = os.wait4(p.pid, 0)
    p.returncode = os.waitstatus_to_exitcode(status)
    poses = None
    for line in p.stdout.read().splitlines():
        if line.startswith("poses ") or line.startswith("poses  "):
            poses = int(line.split()[-1])
    shutil.rmtree(out, ignore_errors=True)
    return {"resolution": resolution, "orientations": k, "poses": poses,
            "peak_rss_MB": usage.ru_maxrss / 1024.0, "seconds": time.perf_counter() - t,
            "exit": p.returncode}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", metavar="FILE")
    ap.add_argument("--short", action="store_true", help="fewer targets, one repeat")
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--sample", type=int, default=400, help="completeness sample per robot")
    ap.add_argument("--skip", nargs="*", default=(), choices=("dask", "real", "memory"))
    a = ap.parse_args(argv)
    repeat = 1 if a.short else a.repeat
    res, k = 0.1, 40
    robot = cp.load_robot("pa10")
    out: dict = {"machine": {"cpus": os.cpu_count()}, "map": f"pa10 {res} m, {k} orientations"}
    P, R = fk_targets(robot, 20_000 if a.short else 100_000)
    cp.solve_srs_batch(robot, P[:5000], R[:5000])  # compile or load the kernels
    out["batch_reachable"] = best_rate(lambda: cp.solve_srs_batch(robot, P, R), len(P), repeat)
    MP, MR = map_poses(res, k)
    b = cp.solve_srs_batch(robot, MP, MR)
    out["map_poses"] = len(MP)
    out["map_reachable_fraction"] = float(b.success.mean())
    out["batch_map_poses"] = best_rate(lambda: cp.solve_srs_batch(robot, MP, MR), len(MP),
                                       repeat)
    out["batch_map_fallback_rows"] = int(b.fallback.sum())
    out["kernel_us_per_row"] = kernel_us_per_row(robot, MP, MR, repeat)
    rates = []
    for _ in range(repeat):
        m = compute_map("pa10", res, k, workers=0)
        rates.append(m.poses / m.stats.elapsed)
    out["map_in_process"] = max(rates)
    if "dask" not in a.skip:
        for w in (1, 2):
            rates = []
            for _ in range(repeat):
                m = compute_map("pa10", res, k, workers=w)
                rates.append(m.poses / m.stats.elapsed)
            out[f"map_{w}_local_workers"] = max(rates)
    if "real" not in a.skip:
        out["map_real_scheduler_2_workers"], out["real_scheduler"] = real_cluster_rate(res, k,
                                                                                       repeat)
    n = 100 if a.short else a.sample
    out["completeness"] = [completeness("pa10", res, k, n), completeness("iiwa14", res, k, n)]
    if "memory" not in a.skip:
        with tempfile.TemporaryDirectory() as d:
            out["memory"] = [peak_memory(0.08, 50, d), peak_memory(0.04, 50, d)]
        out["memory_ratio"] = out["memory"][1]["peak_rss_MB"] / out["memory"][0]["peak_rss_MB"]
    out["map_vs_batch_reachable"] = out["map_in_process"] / out["batch_reachable"]
    out["batch_map_vs_reachable"] = out["batch_map_poses"] / out["batch_reachable"]
    rows = [("solve_srs_batch, reachable FK targets", f"{out['batch_reachable']:,.0f} poses/s"),
            ("solve_srs_batch, the map's poses", f"{out['batch_map_poses']:,.0f} poses/s "
             f"({100 * out['map_reachable_fraction']:.1f} % reachable, "
             f"{out['batch_map_fallback_rows']} scalar rows)"),
            ("map in process", f"{out['map_in_process']:,.0f} poses/s")]
    rows += [(f"kernel on the map's {k} rows, 1 thread",
              f"{v['us_per_row']:.2f} us/row ({v['rows']} rows)")
             for k, v in out["kernel_us_per_row"].items()]
    for w in (1, 2):
        if f"map_{w}_local_workers" in out:
            rows.append((f"map, {w} local Dask worker(s)",
                         f"{out[f'map_{w}_local_workers']:,.0f} poses/s"))
    if out.get("map_real_scheduler_2_workers"):
        rows.append(("map, dask scheduler + 2 dask workers",
                     f"{out['map_real_scheduler_2_workers']:,.0f} poses/s"))
    rows += [("map / batch on reachable", f"{out['map_vs_batch_reachable']:.2f}"),
             ("batch on map poses / on reachable", f"{out['batch_map_vs_reachable']:.2f}")]
    for c in out["completeness"]:
        rows.append((f"completeness {c['robot']}", f"{c['solved_by_IKSolver']} of {c['sampled']}"
                     f" unreachable poses solved by IKSolver.solve ({100 * c['fraction']:.2f} %)"))
    for mem in out.get("memory", []):
        rows.append((f"peak memory, {mem['resolution']} m x 50", f"{mem['peak_rss_MB']:.0f} MB "
                     f"({mem['poses']} poses, {mem['seconds']:.1f} s)"))
    if "memory_ratio" in out:
        rows.append(("peak memory 0.04 / 0.08", f"{out['memory_ratio']:.2f}"))
    width = max(len(r[0]) for r in rows)
    print("\n".join(f"{x:<{width}}  {y}" for x, y in rows))
    text = json.dumps(out, indent=2)
    print(text)
    if a.json:
        Path(a.json).write_text(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
