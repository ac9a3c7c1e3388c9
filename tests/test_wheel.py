"""The package works installed from its wheel, away from the checkout.

The wheel is built from the checkout, installed with ``--no-deps --target`` into a temporary
folder, and the main job runs from a folder outside the checkout with only that folder (and the
test environment's site-packages, for the dependencies) on the path.
"""

from __future__ import annotations

import os
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest
import tomllib

ROOT = Path(__file__).resolve().parent.parent


@pytest.fixture(scope="module")
def wheel(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("wheel")
    proc = subprocess.run(
        [sys.executable, "-m", "pip", "wheel", "--no-deps", "--no-build-isolation", "-q",
         "-w", str(out), str(ROOT)], capture_output=True, text=True, timeout=600)
    if proc.returncode != 0 and "setuptools" in proc.stderr:
        # No build backend in this environment: let pip fetch one (the registries are reachable).
        proc = subprocess.run([sys.executable, "-m", "pip", "wheel", "--no-deps", "-q", "-w",
                               str(out), str(ROOT)], capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr[-2000:]
    (whl,) = out.glob("catenary_pin-*.whl")
    return whl


def test_wheel_holds_every_subpackage_and_the_robots(wheel):
    names = zipfile.ZipFile(wheel).namelist()
    packages = {str(p.parent.relative_to(ROOT)).replace(os.sep, ".")
                for p in (ROOT / "catenary_pin").rglob("__init__.py")}
    listed = set(tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]
                 ["packages"])
    assert packages <= listed, f"pyproject.toml misses {sorted(packages - listed)}"
    for pkg in packages:
        assert f"{pkg.replace('.', '/')}/__init__.py" in names, pkg
    for robot in ("planar7", "cart9", "dlr7", "pa10", "iiwa14"):
        assert f"catenary_pin/robots/data/{robot}.urdf" in names, robot
        assert f"catenary_pin/robots/data/{robot}.dh.json" in names, robot


@pytest.fixture(scope="module")
def site(wheel, tmp_path_factory) -> Path:
    """The wheel installed into a folder of its own (one install, and one numba cache, for the
    tests below)."""
    target = tmp_path_factory.mktemp("site")
    subprocess.run([sys.executable, "-m", "pip", "install", "--no-deps", "-q", "--target",
                    str(target), str(wheel)], check=True, capture_output=True, timeout=300)
    return target


def _run_installed(site: Path, cwd: Path, argv: list[str],
                   default_policy: bool = False) -> subprocess.CompletedProcess:
    """``main(argv)`` of the installed copy, run from ``cwd`` (outside the checkout); with
    ``default_policy``, under the compile policy a user gets (not the suite's ``eager``)."""
    # The installed copy comes first on the path (the editable finder of the test environment
    # only answers after it); the assertion checks which copy ran.
    env = dict(os.environ, PYTHONPATH=str(site), PYTHONNOUSERSITE="1")
    if default_policy:
        env.pop("CATENARY_PIN_COMPILE", None)
    code = ("import sys, catenary_pin, pathlib; "
            f"assert pathlib.Path(catenary_pin.__file__).is_relative_to({str(site)!r}), "
            "catenary_pin.__file__; "
            "from catenary_pin.cli.track import main; "
            f"sys.exit(main({argv!r}))")
    return subprocess.run([sys.executable, "-c", code], cwd=cwd, env=env,
                          capture_output=True, text=True, timeout=900)


def test_main_job_runs_from_the_installed_wheel(site, tmp_path):
    """As a user runs it after ``pip install``: the installed copy's kernels are in no cache, and
    the main job compiles none of them (the default compile policy, ik.compile_policy)."""
    proc = _run_installed(site, tmp_path, ["ellipse", "--quiet", "--out", "run.json"],
                          default_policy=True)
    assert proc.returncode == 0, proc.stdout[-2000:] + proc.stderr[-2000:]
    assert (tmp_path / "run.json").is_file()
    assert "succeeded                                 241" in proc.stdout, proc.stdout
    assert "compil" not in proc.stderr, proc.stderr


def test_wheel_holds_the_bundled_scenes(wheel):
    names = zipfile.ZipFile(wheel).namelist()
    for f in ("workcell.json", "workcell_path.json", "shelf.json", "bin.obj"):
        assert f"catenary_pin/scenes/{f}" in names, f


@pytest.mark.parametrize("scene, path", [
    ("scenes/workcell.json", "scenes/workcell_path.json"),  # the README's command, verbatim
    ("workcell", "workcell_path"),  # by name
])
def test_readme_scene_example_runs_from_the_installed_wheel(site, tmp_path, scene, path):
    """The README's ``track scene`` example, from a folder without ``scenes/``: the bundled
    scene and path (package data) are found by name or by the checkout's relative path."""
    assert not (tmp_path / "scenes").exists()
    proc = _run_installed(site, tmp_path, ["scene", "--robot", "iiwa14", "--scene", scene,
                                           "--path", path, "--quiet", "--out", "run.json"])
    assert proc.returncode == 0, proc.stdout[-2000:] + proc.stderr[-2000:]
    assert "waypoints" in proc.stdout and (tmp_path / "run.json").is_file()
