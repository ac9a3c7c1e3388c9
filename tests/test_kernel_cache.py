"""The kernel cache's stamps follow the callees' files (:mod:`catenary_pin._numba_cache`).

numba keys a cached function on its own source file only; a kernel that calls a kernel of
another file would keep its old copy of the callee after that file changed. Two small kernel
modules in a temporary package: the caller's answer follows an edit of the callee's file in the
next process, and an unchanged pair loads from the cache.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent

CALLEE = """
from catenary_pin._numba_cache import jit

@jit()
def value():
    return {v}
"""
CALLER = """
from catenary_pin._numba_cache import jit
from kpkg.callee import value

@jit()
def twice():
    return 2 * value()
"""
RUN = """
import json
from catenary_pin import _numba_cache
from kpkg.caller import twice
out = twice()
stats = {k["kernel"]: k for k in _numba_cache.kernel_stats()}
print(json.dumps({"out": out, "caller": stats["kpkg.caller.twice"]}))
"""


def _run(tmp: Path) -> dict:
    env = dict(os.environ, NUMBA_CACHE_DIR=str(tmp / "cache"),
               PYTHONPATH=os.pathsep.join([str(tmp), str(ROOT)]),
               CATENARY_PIN_COMPILE_MESSAGES="0")
    proc = subprocess.run([sys.executable, "-c", RUN], env=env, cwd=tmp, capture_output=True,
                          text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr[-3000:]
    return json.loads(proc.stdout.strip().splitlines()[-1])


def test_a_callee_edit_recompiles_its_callers(tmp_path):
    pkg = tmp_path / "kpkg"
    pkg.mkdir()
    (pkg / "__init__.py").write_text("")
    (pkg / "callee.py").write_text(CALLEE.format(v=1))
    (pkg / "caller.py").write_text(CALLER)
    first = _run(tmp_path)
    assert first["out"] == 2 and first["caller"]["misses"] == 1
    again = _run(tmp_path)
    assert again["out"] == 2 and again["caller"]["hits"] == 1 and again["caller"]["misses"] == 0
    (pkg / "callee.py").write_text(CALLEE.format(v=21))  # the caller's file is unchanged
    edited = _run(tmp_path)
    assert edited["out"] == 42 and edited["caller"]["misses"] == 1


CALLER_THROUGH_HELPER = """
from catenary_pin._numba_cache import jit
from kpkg.callee import value

@jit()
def helper():
    return value()

@jit()
def twice():
    return 2 * helper()
"""


def test_a_callee_reached_through_a_helper_of_the_callers_file_recompiles_it(tmp_path):
    """The caller names only a kernel of its own file, which names the other file's kernel:
    the edit of that file still reaches the caller (it once kept the stale copy)."""
    pkg = tmp_path / "kpkg"
    pkg.mkdir()
    (pkg / "__init__.py").write_text("")
    (pkg / "callee.py").write_text(CALLEE.format(v=1))
    (pkg / "caller.py").write_text(CALLER_THROUGH_HELPER)
    assert _run(tmp_path)["out"] == 2
    (pkg / "callee.py").write_text(CALLEE.format(v=21))
    edited = _run(tmp_path)
    assert edited["out"] == 42 and edited["caller"]["misses"] == 1


LITERALS = """
import json
import numpy as np
from catenary_pin._numba_cache import jit

@jit()
def at(x, i):
    return x[i]

@jit()
def total(x):
    m = 0  # a literal 0 while numba infers m's type, then an int64
    s = at(x, 0)
    for _ in range(3):
        m = m + 1
        s += at(x, m)
    return s

@jit()
def pick(t, i):
    return t[i]  # a heterogeneous tuple: i must be a constant

@jit()
def second():
    return pick((1, 2.5), 1)

print(json.dumps({"total": total(np.arange(5.0)), "at": [str(s) for s in at.signatures],
                  "second": second(), "pick": [str(s) for s in pick.signatures]}))
"""


def test_a_constant_argument_does_not_compile_a_copy_of_its_callee(tmp_path):
    # numba would compile ``at`` twice (Literal[int](0) and int64); a callee that needs the
    # constant (a heterogeneous tuple's index) still gets it
    env = dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path / "cache"), PYTHONPATH=str(ROOT),
               CATENARY_PIN_COMPILE_MESSAGES="0")
    proc = subprocess.run([sys.executable, "-c", LITERALS], env=env, cwd=tmp_path,
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr[-3000:]
    out = json.loads(proc.stdout.strip().splitlines()[-1])
    assert out["total"] == 6.0
    assert len(out["at"]) == 1 and "Literal" not in out["at"][0], out["at"]
    assert out["second"] == 2.5
    assert any("Literal" in s for s in out["pick"]), out["pick"]
