"""When a solver's compiled kernel takes over from its numpy twin (:mod:`catenary_pin.ik.
compile_policy`): at once with a current cache or ``compile="eager"``, after the rent with
``"auto"``, never with ``"never"``; the answers are the same either way."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import catenary_pin as cp
from catenary_pin import _numba_cache as registry
from catenary_pin.ik import compile_policy
from catenary_pin.ik.batch import solve_srs_batch

ROOT = Path(__file__).resolve().parent.parent


def _targets(robot, n, seed=5):
    rng = np.random.default_rng(seed)
    return [robot.ee_pose(robot.random_configuration(rng)) for _ in range(n)]


@pytest.fixture
def cold(monkeypatch):
    """As on a machine whose cache does not hold the kernels (or does: ``cached=True``), with a
    rent of ``load`` s before the cache is looked at and ``compile`` s before compiling."""
    registry.materialize()
    monkeypatch.setattr(compile_policy, "_SPENT", {})
    monkeypatch.delenv(compile_policy.ENV, raising=False)

    def costs(compile, load=0.005, cached=False):
        monkeypatch.setattr(registry, "cached", lambda kernel: cached)
        monkeypatch.setattr(registry, "compile_estimate", lambda kernels: compile)
        monkeypatch.setattr(compile_policy, "LOAD_S", load)
    return costs


def test_auto_runs_the_numpy_path_until_it_has_paid_for_the_compile(cold):
    cold(0.02)
    robot = cp.load_robot("pa10")
    solver = cp.IKSolver(robot)
    assert solver.options.compile == "auto" and solver._kernel is None
    reference = cp.IKSolver(robot, compile="eager")
    assert reference._kernel is not None
    switched = None
    for i, M in enumerate(_targets(robot, 200)):
        res = solver.solve(M.translation, M.rotation)
        ref = reference.solve(M.translation, M.rotation)
        assert res.success and ref.success
        np.testing.assert_allclose(res.q, ref.q, atol=1e-9)  # the same answer either way
        if switched is None and solver._kernel is not None:
            switched = i
    # about 1 ms a numpy solve: the 20 ms rent is spent after a few dozen solves, not at once
    assert switched is not None and 3 <= switched < 150, switched
    assert compile_policy.spent(solver.strategy.compile_policy.entries) == np.inf
    # a solver made after the switch in this process uses the kernel at once
    assert cp.IKSolver(robot)._kernel is not None


def test_auto_with_a_current_cache_switches_after_the_cost_of_loading(cold):
    cold(1e9, load=0.01, cached=True)  # compiling would never pay; loading does
    robot = cp.load_robot("pa10")
    solver = cp.IKSolver(robot)
    for M in _targets(robot, 100):
        assert solver.solve(M.translation, M.rotation).success
    assert solver._kernel is not None


def test_never_stays_on_the_numpy_path_and_eager_compiles_at_once(cold):
    cold(0.0)
    robot = cp.load_robot("pa10")
    never = cp.IKSolver(robot, compile="never")
    for M in _targets(robot, 5):
        assert never.solve(M.translation, M.rotation).success
    assert never._kernel is None
    assert cp.IKSolver(robot, compile="eager")._kernel is not None


def test_a_batch_compiles_whatever_the_policy_waits_for(cold):
    cold(1e9)  # a rent no run reaches
    robot = cp.load_robot("pa10")
    solver = cp.IKSolver(robot)
    assert solver._kernel is None
    poses = _targets(robot, 20)
    P = np.array([M.translation for M in poses])
    R = np.array([M.rotation for M in poses])
    out = solve_srs_batch(robot, P, R, solver=solver)
    assert solver._kernel is not None
    assert np.all(out.success)


def test_the_option_and_the_environment_are_checked(monkeypatch):
    robot = cp.load_robot("pa10")
    with pytest.raises(cp.InvalidArgumentError, match="compile"):
        cp.IKSolver(robot, compile="sometimes")
    monkeypatch.setenv(compile_policy.ENV, "later")
    with pytest.raises(cp.InvalidArgumentError, match=compile_policy.ENV):
        cp.IKSolver(robot)
    monkeypatch.setenv(compile_policy.ENV, "never")
    assert cp.IKSolver(robot).options.compile == "never"


COLD_RUN = """
import json, numpy as np
import catenary_pin as cp
from catenary_pin import _numba_cache
robot = cp.load_robot("pa10")
solver = cp.IKSolver(robot)
rng = np.random.default_rng(2)
ok = 0
for _ in range(50):
    M = robot.ee_pose(robot.random_configuration(rng))
    ok += solver.solve(M.translation, M.rotation).success
compiled = [k["kernel"] for k in _numba_cache.kernel_stats() if k["misses"]]
import sys
print(json.dumps({"ok": ok, "compiled": compiled, "kernel": solver._kernel is not None,
                  "numba": "numba" in sys.modules}))
"""


def test_a_short_run_on_an_empty_cache_compiles_nothing(tmp_path):
    """The main job's case: a cold machine, a few dozen solves: no compile, no message, no
    numba."""
    env = {k: v for k, v in os.environ.items() if k != compile_policy.ENV}
    env["NUMBA_CACHE_DIR"] = str(tmp_path / "empty")
    proc = subprocess.run([sys.executable, "-c", COLD_RUN], env=env, cwd=tmp_path,
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr[-3000:]
    out = json.loads(proc.stdout.strip().splitlines()[-1])
    assert out == {"ok": 50, "compiled": [], "kernel": False, "numba": False}, out
    assert "compil" not in proc.stderr
