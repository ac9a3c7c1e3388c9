"""Build the documentation site (Sphinx, furo theme, notebooks executed by myst-nb) and check it.

    .venv/bin/python scripts/build_docs.py                    # -> build/docs/html/index.html
    .venv/bin/python scripts/build_docs.py --out DIR          # somewhere else
    .venv/bin/python scripts/build_docs.py --force            # execute every notebook again
    .venv/bin/python scripts/build_docs.py --no-execute       # pages only, while editing them

Steps:

1. Stage ``docs/`` and the gallery's notebooks (``notebooks/NN_*.ipynb``, copied into
   ``gallery/``) into a temporary source folder, and the self-contained 3-D pages of two
   scenarios (``python -m catenary_pin.track ... --html``) into its ``_extra/scenes/``.
2. Run Sphinx with warnings as errors (``-W --keep-going``) and nitpicky cross-references
   (``-n``): a warning, an unresolved reference or a failing notebook cell fails the build.
3. Check every local ``href`` and ``src`` of the HTML: the file must exist, and a ``#fragment``
   must name an ``id`` in it.

The notebooks run once per state of the library: their outputs are cached by jupyter-cache in
``--cache`` (default ``build/docs/cache``) under a key hashed from the package's sources, the
bundled robots and scenes, so editing the library re-executes them. Exit status: 0 clean, 1
warnings, a failed notebook or broken links, 2 the ``docs`` extra is not installed.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time
from html.parser import HTMLParser
from pathlib import Path
from urllib.parse import unquote, urlsplit

ROOT = Path(__file__).resolve().parent.parent
DOCS = ROOT / "docs"
NOTEBOOKS = ROOT / "notebooks"
DEFAULT_OUT = ROOT / "build" / "docs" / "html"
DEFAULT_CACHE = ROOT / "build" / "docs" / "cache"
REQUIRED = ("sphinx", "myst_nb", "furo", "sphinx_autodoc_typehints")
# The self-contained meshcat pages the tracking page links: (file name, scenario arguments).
SCENES = (
    ("ellipse.html", ["ellipse"]),
    ("shelf.html", ["shelf"]),
)


def missing_requirements() -> list[str]:
    import importlib.util

    return [name for name in REQUIRED if importlib.util.find_spec(name) is None]


def sources_key() -> str:
    """A hash of what the notebooks' outputs depend on besides their own cells."""
    h = hashlib.sha256(sys.version.encode())
    for folder, pattern in (("catenary_pin", "*.py"), ("robots", "*"), ("scenes", "*")):
        for path in sorted((ROOT / folder).rglob(pattern)):
            if path.is_file() and "__pycache__" not in path.parts:
                h.update(str(path.relative_to(ROOT)).encode())
                h.update(path.read_bytes())
    return h.hexdigest()[:16]


def cache_folder(root: Path) -> Path:
    """The cache of this state of the library; caches of other states are removed once they
    have not been touched for an hour (another build may still be using one)."""
    key = sources_key()
    root.mkdir(parents=True, exist_ok=True)
    for old in root.iterdir():
        if old.is_dir() and old.name != key and time.time() - old.stat().st_mtime > 3600:
            shutil.rmtree(old, ignore_errors=True)
    return root / key


def kernel_folder(parent: Path) -> Path:
    """A Jupyter data folder whose ``python3`` kernel is this interpreter (the notebooks ask for
    ``python3``; a kernelspec elsewhere that runs ``python`` from PATH could be another Python)."""
    spec = parent / "jupyter" / "kernels" / "python3"
    spec.mkdir(parents=True)
    (spec / "kernel.json").write_text(json.dumps({
        "argv": [sys.executable, "-m", "ipykernel_launcher", "-f", "{connection_file}"],
        "display_name": "Python 3 (catenary_pin docs)", "language": "python"}))
    return parent / "jupyter"


def stage(src: Path, env: dict, notebooks: Path = NOTEBOOKS) -> list[str]:
    """Copy the pages, the notebooks and the scenario pages into ``src``; returns the
    notebooks' names."""
    shutil.copytree(DOCS, src, ignore=shutil.ignore_patterns("_build", "__pycache__"))
    gallery = src / "gallery"
    gallery.mkdir(exist_ok=True)
    names = []
    for nb in sorted(notebooks.glob("[0-9][0-9]_*.ipynb")):
        shutil.copy2(nb, gallery / nb.name)
        names.append(nb.stem)
    scenes = src / "_extra" / "scenes"
    scenes.mkdir(parents=True)
    for name, args in SCENES:
        cmd = [sys.executable, "-m", "catenary_pin.track", *args, "--html", str(scenes / name)]
        proc = subprocess.run(cmd, cwd=ROOT, env=env, capture_output=True, text=True)
        if proc.returncode != 0 or not (scenes / name).is_file():
            raise RuntimeError(f"{' '.join(cmd[1:])} failed ({proc.returncode}):\n"
                               f"{proc.stdout[-2000:]}{proc.stderr[-2000:]}")
    return names


class _Links(HTMLParser):
    """The ``href``/``src`` values and the ``id``/``name`` anchors of one HTML page."""

    def __init__(self):
        super().__init__()
        self.links: list[str] = []
        self.ids: set[str] = set()

    def handle_starttag(self, tag, attrs):
        for key, value in attrs:
            if value is None:
                continue
            if key in ("href", "src"):
                self.links.append(value)
            elif key == "id" or (key == "name" and tag == "a"):
                self.ids.add(value)


def broken_links(site: Path) -> list[str]:
    """Local links of every page of ``site`` whose file or fragment does not exist."""
    pages = {p.resolve(): p for p in site.rglob("*.html")}
    parsed: dict[Path, _Links] = {}

    def parse(path: Path) -> _Links:
        if path not in parsed:
            p = _Links()
            p.feed(path.read_text(encoding="utf-8", errors="replace"))
            parsed[path] = p
        return parsed[path]

    broken = []
    for page in sorted(pages):
        for link in parse(page).links:
            parts = urlsplit(link)
            if parts.scheme or parts.netloc or link.startswith(("mailto:", "data:", "javascript:")):
                continue
            target = (page.parent / unquote(parts.path)).resolve() if parts.path else page
            if target.is_dir():
                target = target / "index.html"
            if not target.exists():
                broken.append(f"{page.relative_to(site.resolve())}: {link} (no such file)")
            elif parts.fragment and target.suffix == ".html" and \
                    unquote(parts.fragment) not in parse(target).ids:
                broken.append(f"{page.relative_to(site.resolve())}: {link} (no such anchor)")
    return broken


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=DEFAULT_OUT, help="HTML output folder")
    parser.add_argument("--cache", type=Path, default=DEFAULT_CACHE,
                        help="jupyter-cache folder for the executed notebooks")
    parser.add_argument("--force", action="store_true",
                        help="execute every notebook, ignoring the cache")
    parser.add_argument("--notebooks", type=Path, default=NOTEBOOKS,
                        help="folder of the gallery's NN_name.ipynb (default: notebooks/)")
    parser.add_argument("--no-execute", action="store_true",
                        help="render the notebooks without running them (for editing pages; "
                             "the gallery then has no figures)")
    args = parser.parse_args(argv)
    missing = missing_requirements()
    if missing:
        print(f"build_docs: the docs extra is not installed (missing {', '.join(missing)}); run "
              "`python3 scripts/bootstrap.py --no-system`", file=sys.stderr)
        return 2
    t0 = time.perf_counter()
    out = args.out.resolve()
    with tempfile.TemporaryDirectory(prefix="catenary-docs-") as tmp:
        tmp = Path(tmp)
        env = dict(os.environ, MPLBACKEND="module://matplotlib_inline.backend_inline",
                   PYDEVD_DISABLE_FILE_VALIDATION="1",
                   # Sphinx 10's deprecations in the extensions: not this site's warnings
                   PYTHONWARNINGS="ignore::DeprecationWarning",
                   JUPYTER_PATH=str(kernel_folder(tmp)),
                   CATENARY_DOCS_EXECUTION="off" if args.no_execute else
                   "force" if args.force else "cache",
                   CATENARY_DOCS_CACHE=str(cache_folder(args.cache.resolve())))
        src = tmp / "src"
        try:
            notebooks = stage(src, env, args.notebooks.resolve())
        except RuntimeError as exc:
            print(f"build_docs: staging failed: {exc}", file=sys.stderr)
            return 1
        t_stage = time.perf_counter() - t0
        if out.exists():
            shutil.rmtree(out)
        warnings = tmp / "warnings.txt"
        cmd = [sys.executable, "-m", "sphinx", "-b", "html", "-W", "--keep-going", "-n", "-q",
               "-w", str(warnings), "-d", str(tmp / "doctrees"), str(src), str(out)]
        proc = subprocess.run(cmd, cwd=ROOT, env=env)
        text = warnings.read_text() if warnings.exists() else ""
    t_build = time.perf_counter() - t0 - t_stage
    if proc.returncode != 0 or text.strip():
        print(f"build_docs: Sphinx failed (exit {proc.returncode}); warnings:\n{text}",
              file=sys.stderr)
        return 1
    broken = broken_links(out)
    if broken:
        print("build_docs: broken local links:\n  " + "\n  ".join(broken), file=sys.stderr)
        return 1
    pages = sum(1 for _ in out.rglob("*.html"))
    how = "rendered without running" if args.no_execute else "executed or cached"
    print(f"build_docs: {pages} HTML files, {len(notebooks)} notebooks {how}, "
          f"no warning, no broken local link; staging {t_stage:.1f} s, Sphinx "
          f"{t_build:.1f} s; open {out / 'index.html'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
