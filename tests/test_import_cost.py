"""``import catenary_pin`` loads only what every use needs: not cvxpy, matplotlib, meshcat, Dask,
numba or scipy, nor coal beyond what Pinocchio itself imports (checked in fresh processes on
``sys.modules``; the time is measured by ``scripts/first_use.py``, not asserted)."""

from __future__ import annotations

import json
import subprocess
import sys

HEAVY = ("cvxpy", "matplotlib", "meshcat", "dask", "distributed", "coal", "numba", "scipy",
         "clarabel", "proxsuite")


def _loaded(code: str) -> dict:
    probe = code + ("\nimport json, sys\n"
                    f"print(json.dumps({{m: m in sys.modules for m in {HEAVY!r}}}))")
    proc = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True,
                          timeout=300)
    assert proc.returncode == 0, proc.stderr[-3000:]
    return json.loads(proc.stdout.strip().splitlines()[-1])


def test_import_loads_no_optional_heavy_module():
    pin = _loaded("import pinocchio")
    cp = _loaded("import catenary_pin")
    for m in HEAVY:
        if m == "coal" and pin[m]:  # Pinocchio's own bindings import coal
            continue
        assert not cp[m], f"import catenary_pin imported {m}"


def test_lazy_names_load_on_use():
    """The lazy names are the same objects as their modules'; coal, numba and the kernels load
    when a name or a solve needs them."""
    code = """
import numpy as np
import catenary_pin as cp
from catenary_pin.obstacles import shapes
assert cp.Box is shapes.Box and "Box" in dir(cp)
import catenary_pin.obstacles as obs
assert obs.load_scene.__module__ == "catenary_pin.obstacles.scene"
assert obs.scene.load_scene is obs.load_scene  # a submodule by attribute, as before
robot = cp.load_robot("pa10")
M = robot.ee_pose(robot.random_configuration(np.random.default_rng(0)))
assert cp.IKSolver(robot).solve(M.translation, M.rotation).success
"""
    out = _loaded(code)
    assert out["numba"] and "scipy" in out


def test_unknown_names_raise_attribute_error():
    code = """
import catenary_pin as cp, catenary_pin.obstacles as obs
for mod in (cp, obs):
    try:
        mod.no_such_name
    except AttributeError:
        pass
    else:
        raise SystemExit(1)
"""
    _loaded(code)
