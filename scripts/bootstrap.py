"""Create (or reuse) the project's virtual environment in .venv and install the package into it.

    python3 scripts/bootstrap.py          # runtime + test dependencies
    python3 scripts/bootstrap.py --bench  # also the benchmark peers (pin-pink, ikpy)

Only python3 with venv and pip is needed. The install is skipped when pyproject.toml has not
changed since the last successful one (a hash stamp in .venv).
"""

from __future__ import annotations

import argparse
import hashlib
import subprocess
import sys
import venv
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
VENV = ROOT / ".venv"
PY = VENV / "bin" / "python"


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--bench", action="store_true", help="install the benchmark peers too")
    args = parser.parse_args()
    extras = "test,bench" if args.bench else "test"
    if not PY.exists():
        print(f"creating {VENV}", flush=True)
        venv.EnvBuilder(with_pip=True).create(VENV)
    digest = hashlib.sha256((ROOT / "pyproject.toml").read_bytes() + extras.encode()).hexdigest()
    stamp = VENV / ".catenary_pin_stamp"
    if stamp.exists() and stamp.read_text() == digest:
        return 0
    pip = [str(PY), "-m", "pip", "install", "--disable-pip-version-check", "-q"]
    subprocess.run(pip + ["--upgrade", "pip"], check=True)
    subprocess.run(pip + ["-e", f"{ROOT}[{extras}]"], check=True)
    stamp.write_text(digest)
    print("environment ready: .venv", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
