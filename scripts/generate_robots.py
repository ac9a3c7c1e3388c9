"""Write robots/NAME.urdf from robots/NAME.dh.json (the DH tables are the source of truth).

    python scripts/generate_robots.py          # rewrite every URDF
    python scripts/generate_robots.py --check  # exit 1 if a URDF is out of date
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from catenary_pin.robots.dh import load_table, urdf_from_table  # noqa: E402


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--check", action="store_true", help="only report stale files")
    args = parser.parse_args(argv)
    stale = []
    for table_path in sorted((ROOT / "robots").glob("*.dh.json")):
        table = load_table(table_path)
        urdf = ROOT / "robots" / f"{table.name}.urdf"
        text = urdf_from_table(table)
        if not urdf.exists() or urdf.read_text() != text:
            stale.append(urdf.name)
            if not args.check:
                urdf.write_text(text)
        print(f"{urdf.name}: {'stale' if args.check and urdf.name in stale else 'ok'}")
    return 1 if args.check and stale else 0


if __name__ == "__main__":
    raise SystemExit(main())
