"""Execute the example notebooks (notebooks/*.ipynb) top to bottom with nbclient.

The kernel is this interpreter's own ipykernel: a kernelspec written to a temporary folder runs
``sys.executable -m ipykernel_launcher``, so a ``python3`` kernelspec elsewhere on the machine (a
user-level one pointing at another Python) cannot be picked up by mistake. Nothing is installed.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

nbformat = pytest.importorskip("nbformat")
nbclient = pytest.importorskip("nbclient")
pytest.importorskip("ipykernel")
from jupyter_client.kernelspec import KernelSpecManager  # noqa: E402
from jupyter_client.manager import KernelManager  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
NOTEBOOKS = ROOT / "notebooks"
PATHS = sorted(NOTEBOOKS.glob("*.ipynb"))
KERNEL = "catenary-pin-test"
CELL_TIMEOUT = 120  # seconds per cell; each notebook runs in well under a minute


@pytest.fixture(scope="module")
def kernel_dirs(tmp_path_factory) -> Path:
    """A kernelspec folder whose only kernel is this interpreter."""
    root = tmp_path_factory.mktemp("kernels")
    spec = root / KERNEL
    spec.mkdir()
    (spec / "kernel.json").write_text(json.dumps({
        "argv": [sys.executable, "-m", "ipykernel_launcher", "-f", "{connection_file}"],
        "display_name": "catenary_pin (test)", "language": "python"}))
    return root


def _execute(nb, kernel_dirs: Path, cwd: Path):
    ksm = KernelSpecManager(kernel_dirs=[str(kernel_dirs)], ensure_native_kernel=False)
    km = KernelManager(kernel_name=KERNEL, kernel_spec_manager=ksm)
    env = dict(os.environ, MPLBACKEND="Agg", PYDEVD_DISABLE_FILE_VALIDATION="1")
    client = nbclient.NotebookClient(nb, km=km, timeout=CELL_TIMEOUT, allow_errors=False,
                                     resources={"metadata": {"path": str(cwd)}})
    with _environ(env):
        client.execute()
    return nb


class _environ:
    """Temporarily replace os.environ (the kernel inherits it when it starts)."""

    def __init__(self, env: dict):
        self.env, self.saved = env, None

    def __enter__(self):
        self.saved = dict(os.environ)
        os.environ.update(self.env)

    def __exit__(self, *exc):
        os.environ.clear()
        os.environ.update(self.saved)


def test_there_are_notebooks():
    assert [p.name for p in PATHS] == [
        "01_planar_obstacles.ipynb",
        "02_cart_gravity_modes.ipynb",
        "03_pa10_ellipse.ipynb",
        "04_delta_forward_kinematics.ipynb",
        "05_gravity_shapes_the_arm.ipynb",
    ]


def test_kernel_is_this_interpreter(kernel_dirs: Path, tmp_path: Path):
    nb = nbformat.v4.new_notebook()
    nb.cells.append(nbformat.v4.new_code_cell("import sys; print(sys.executable)"))
    _execute(nb, kernel_dirs, tmp_path)
    out = "".join(o.get("text", "") for o in nb.cells[0].outputs).strip()
    assert Path(out).resolve() == Path(sys.executable).resolve()


@pytest.mark.parametrize("path", PATHS, ids=[p.stem for p in PATHS])
def test_notebook_is_stored_without_outputs(path: Path):
    nb = nbformat.read(path, as_version=4)
    nbformat.validate(nb)
    for cell in nb.cells:
        if cell.cell_type == "code":
            assert cell.outputs == [] and cell.execution_count is None, (path.name, cell.id)


def test_notebooks_match_their_generator():
    proc = subprocess.run([sys.executable, str(NOTEBOOKS / "make_notebooks.py"), "--check"],
                          capture_output=True, text=True, timeout=60)
    assert proc.returncode == 0, proc.stdout + proc.stderr


@pytest.mark.timeout(240)
@pytest.mark.parametrize("path", PATHS, ids=[p.stem for p in PATHS])
def test_notebook_runs(path: Path, kernel_dirs: Path):
    nb = nbformat.read(path, as_version=4)
    try:
        _execute(nb, kernel_dirs, NOTEBOOKS)
    except nbclient.exceptions.CellExecutionError as exc:  # the failing cell and its traceback
        pytest.fail(f"{path.name}: a cell failed:\n{exc}", pytrace=False)
    images = [o for cell in nb.cells if cell.cell_type == "code" for o in cell.outputs
              if o.output_type in ("display_data", "execute_result")
              and "image/png" in o.get("data", {})]
    assert images, f"{path.name} produced no image/png output"
    errors = [o for cell in nb.cells if cell.cell_type == "code" for o in cell.outputs
              if o.output_type == "error"]
    assert not errors
