"""Create (or reuse) the project's virtual environment in .venv and install the package into it.

    python3 scripts/bootstrap.py             # runtime, test and benchmark dependencies
    python3 scripts/bootstrap.py --no-system # skip the Debian packages (chromium)
    python3 scripts/bootstrap.py --no-warm   # do not fill numba's cache

Only python3 with venv and pip is needed. The Python install is skipped when pyproject.toml has
not changed since the last successful one (a hash stamp in .venv). The visualisation tests drive
Debian's chromium; when it is missing and we are root on a Debian-like system, it is installed
with apt-get (otherwise those tests skip and say why).

Last, the main job's numba kernels (the full-pose ones) are compiled into numba's on-disk cache
(``python -m catenary_pin._numba_warm``, with a line of progress every few seconds: under a
minute the first time or after a kernel changes on a 2-core machine, about two seconds when the
cache is current), so that the main job loads them instead of compiling them; every other kernel
compiles on its first use, with its progress printed (``python -m catenary_pin._numba_warm
--all`` compiles them all at once). The
benchmark's Drake peer is not installed here (its own extra:
``.venv/bin/python -m pip install -e '.[drake]'``).
"""

from __future__ import annotations

import argparse
import hashlib
import os
import shutil
import subprocess
import sys
import venv
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
VENV = ROOT / ".venv"
PY = VENV / "bin" / "python"


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--no-system", action="store_true",
                        help="do not apt-get install chromium for the browser tests")
    parser.add_argument("--no-warm", action="store_true",
                        help="do not compile the numba kernels into their cache")
    args = parser.parse_args()
    if not args.no_system:
        install_chromium()
    extras = "test,bench,docs"
    if not PY.exists():
        print(f"creating {VENV}", flush=True)
        venv.EnvBuilder(with_pip=True).create(VENV)
    digest = hashlib.sha256((ROOT / "pyproject.toml").read_bytes() + extras.encode()).hexdigest()
    stamp = VENV / ".catenary_pin_stamp"
    if not (stamp.exists() and stamp.read_text() == digest):
        pip = [str(PY), "-m", "pip", "install", "--disable-pip-version-check", "-q"]
        subprocess.run(pip + ["--upgrade", "pip"], check=True)
        subprocess.run(pip + ["-e", f"{ROOT}[{extras}]"], check=True)
        stamp.write_text(digest)
        print("environment ready: .venv", flush=True)
    if not args.no_warm:
        warm_kernels()
    return 0


def warm_kernels() -> None:
    """Fill numba's cache with every kernel (best effort: a failure only warns, and the kernels
    then compile on first use). Its progress lines go straight to the terminal; with a current
    cache it only checks the cache's index files (about a second)."""
    proc = subprocess.run([str(PY), "-m", "catenary_pin._numba_warm", "--quiet"], cwd=ROOT)
    if proc.returncode != 0:
        print("warning: could not fill numba's cache (the kernels will compile on first use)",
              flush=True)


def install_chromium() -> None:
    """Debian's chromium for the real-browser tests (best effort: a failure only warns)."""
    if shutil.which("chromium") or not shutil.which("apt-get") or os.geteuid() != 0:
        return
    print("installing Debian's chromium for the visualisation tests", flush=True)
    env = dict(os.environ, DEBIAN_FRONTEND="noninteractive")
    for cmd in (["apt-get", "update", "-q"],
                ["apt-get", "install", "-y", "-q", "--no-install-recommends", "chromium"]):
        if subprocess.run(cmd, env=env, stdout=subprocess.DEVNULL).returncode != 0:
            print(f"warning: {' '.join(cmd)} failed; browser tests will be skipped", flush=True)
            return


if __name__ == "__main__":
    sys.exit(main())
