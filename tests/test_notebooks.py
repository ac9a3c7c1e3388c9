"""The example notebooks: jupytext percent scripts ``notebooks/NN_name.py``, each paired with its
``.ipynb``, linted by ruff and executed top to bottom with nbclient.

Every ``notebooks/NN_*.py`` is picked up, so a new notebook is tested as soon as it exists. The
``.py`` is the source: after editing it, ``jupytext --sync notebooks/NN_name.py`` rewrites the
``.ipynb`` (without outputs). What the notebooks claim in words is checked in
``test_notebook_claims.py``; here they only have to run, cleanly.

The kernel is this interpreter's own ipykernel: a ``python3`` kernelspec written to a temporary
folder runs ``sys.executable -m ipykernel_launcher``, so a ``python3`` kernelspec elsewhere on the
machine (a user-level one pointing at another Python) cannot be picked up by mistake. It runs with
the inline matplotlib backend, as under Jupyter. Nothing is installed.
"""

from __future__ import annotations

import ast
import importlib.util
import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

nbformat = pytest.importorskip("nbformat")
nbclient = pytest.importorskip("nbclient")
jupytext = pytest.importorskip("jupytext")
pytest.importorskip("ipykernel")
from jupyter_client.kernelspec import KernelSpecManager  # noqa: E402
from jupyter_client.manager import KernelManager  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
NOTEBOOKS = ROOT / "notebooks"
SCRIPTS = sorted(NOTEBOOKS.glob("[0-9][0-9]_*.py"))
IDS = [p.stem for p in SCRIPTS]
KERNEL = "python3"  # the kernelspec name the notebooks ask for
FORMATS = "ipynb,py:percent"
CELL_TIMEOUT = 120  # seconds per cell; each notebook runs in well under a minute
SYNC = "run `jupytext --sync {}` after editing the .py"


@pytest.fixture(scope="module")
def kernel_dirs(tmp_path_factory) -> Path:
    """A kernelspec folder whose only kernel, ``python3``, is this interpreter."""
    root = tmp_path_factory.mktemp("kernels")
    spec = root / KERNEL
    spec.mkdir()
    (spec / "kernel.json").write_text(json.dumps({
        "argv": [sys.executable, "-m", "ipykernel_launcher", "-f", "{connection_file}"],
        "display_name": "Python 3 (catenary_pin test)", "language": "python"}))
    return root


def _execute(nb, kernel_dirs: Path, cwd: Path):
    ksm = KernelSpecManager(kernel_dirs=[str(kernel_dirs)], ensure_native_kernel=False)
    km = KernelManager(kernel_name=KERNEL, kernel_spec_manager=ksm)
    env = dict(os.environ, MPLBACKEND="module://matplotlib_inline.backend_inline",
               PYDEVD_DISABLE_FILE_VALIDATION="1")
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


def _cells(nb) -> list[tuple[str, str]]:
    return [(cell.cell_type, cell.source) for cell in nb.cells]


def test_there_are_notebooks():
    names = {p.name for p in SCRIPTS}
    assert names >= {
        "01_planar_obstacles.py",
        "02_cart_gravity_modes.py",
        "03_pa10_ellipse.py",
        "04_delta_forward_kinematics.py",
        "05_gravity_shapes_the_arm.py",
    }
    assert not (NOTEBOOKS / "make_notebooks.py").exists()  # the .py files are the source


def test_kernel_is_this_interpreter(kernel_dirs: Path, tmp_path: Path):
    nb = nbformat.v4.new_notebook()
    nb.cells.append(nbformat.v4.new_code_cell("import sys; print(sys.executable)"))
    _execute(nb, kernel_dirs, tmp_path)
    out = "".join(o.get("text", "") for o in nb.cells[0].outputs).strip()
    assert Path(out).resolve() == Path(sys.executable).resolve()


@pytest.mark.parametrize("path", SCRIPTS, ids=IDS)
def test_script_is_a_paired_percent_notebook(path: Path):
    text = path.read_text(encoding="utf-8")
    assert text.startswith("# ---\n# jupyter:\n"), f"{path.name}: no jupytext YAML header"
    nb = jupytext.read(path)
    assert nb.metadata.get("jupytext", {}).get("formats") == FORMATS, path.name
    assert nb.metadata.get("kernelspec", {}).get("name") == KERNEL, path.name
    assert any(cell.cell_type == "code" for cell in nb.cells), path.name
    assert "# %%\n" in text, f"{path.name}: not a percent script"


@pytest.mark.parametrize("path", SCRIPTS, ids=IDS)
def test_ipynb_has_the_same_cells_without_outputs(path: Path):
    ipynb = path.with_suffix(".ipynb")
    assert ipynb.is_file(), f"{ipynb.name} is missing: " + SYNC.format(path.relative_to(ROOT))
    nb = nbformat.read(ipynb, as_version=4)
    nbformat.validate(nb)
    assert _cells(nb) == _cells(jupytext.read(path)), (
        f"{ipynb.name} differs from {path.name}: " + SYNC.format(path.relative_to(ROOT)))
    assert nb.metadata.get("jupytext", {}).get("formats") == FORMATS, ipynb.name
    for cell in nb.cells:
        if cell.cell_type == "code":
            assert cell.outputs == [] and cell.execution_count is None, (ipynb.name, cell.id)


@pytest.mark.parametrize("path", SCRIPTS, ids=IDS)
def test_notebook_has_no_assert_nor_backend_switch(path: Path):
    """Claims are tested in test_notebook_claims.py; the backend is the kernel's (inline)."""
    tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
    for node in ast.walk(tree):
        assert not isinstance(node, ast.Assert), f"{path.name}:{node.lineno}: assert"
        if isinstance(node, ast.Call) and isinstance(node.func, ast.Attribute):
            target = node.func.value
            assert not (node.func.attr == "use" and isinstance(target, ast.Name)
                        and target.id in ("matplotlib", "mpl")), (
                f"{path.name}:{node.lineno}: matplotlib.use")


@pytest.mark.skipif(importlib.util.find_spec("ruff") is None, reason="ruff is not installed")
def test_ruff_is_clean_on_the_notebooks():
    proc = subprocess.run([sys.executable, "-m", "ruff", "check", "--no-cache", "notebooks/"],
                          cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stdout + proc.stderr


@pytest.mark.timeout(240)
@pytest.mark.parametrize("path", SCRIPTS, ids=IDS)
def test_notebook_runs(path: Path, kernel_dirs: Path):
    nb = jupytext.read(path)
    try:
        _execute(nb, kernel_dirs, NOTEBOOKS)
    except nbclient.exceptions.CellExecutionError as exc:  # the failing cell and its traceback
        pytest.fail(f"{path.name}: a cell failed:\n{exc}", pytrace=False)
    outputs = [o for cell in nb.cells if cell.cell_type == "code" for o in cell.outputs]
    assert not [o for o in outputs if o.output_type == "error"]
    images = [o for o in outputs if o.output_type in ("display_data", "execute_result")
              and "image/png" in o.get("data", {})]
    assert images, f"{path.name} produced no image/png output"
