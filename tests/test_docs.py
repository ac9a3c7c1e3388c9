"""The documentation site, built as a user builds it: ``python scripts/build_docs.py --out DIR``.

One build (into a temporary folder; the notebooks' outputs come from the cache of
``build/docs/cache`` when the library has not changed since they last ran) is checked as a
reader meets it: the script exits 0 and says so, every page of the guide, the gallery and the API
reference is there, every public name of the package has an entry, each gallery page shows the
PNG figures its notebook drew, no local ``href``/``src`` points at a missing file or anchor, and
the front page renders in headless chromium. A second build with a notebook that raises must fail
and name the cell's error.
"""

from __future__ import annotations

import importlib
import importlib.util
import json
import re
import shutil
import subprocess
import sys
import tempfile
from html.parser import HTMLParser
from pathlib import Path
from urllib.parse import unquote, urlsplit

import pytest

ROOT = Path(__file__).resolve().parents[1]
SCRIPT = ROOT / "scripts" / "build_docs.py"
MISSING = [m for m in ("sphinx", "myst_nb", "furo", "sphinx_autodoc_typehints")
           if importlib.util.find_spec(m) is None]
needs_docs = pytest.mark.skipif(bool(MISSING), reason=f"the docs extra is not installed "
                                f"(missing {', '.join(MISSING)}): python3 scripts/bootstrap.py "
                                f"--no-system")
NOTEBOOKS = sorted(p.stem for p in (ROOT / "notebooks").glob("[0-9][0-9]_*.ipynb"))
GUIDE = ["robots", "fields", "obstacles", "tracking", "batch", "reachability", "visualisation"]
NAMESPACES = ["catenary_pin", "catenary_pin.obstacles", "catenary_pin.track",
              "catenary_pin.reach", "catenary_pin.viz"]
PAGES = (["index", "getting-started", "method", "benchmark", "api/index", "gallery/index",
          "api/generated/modules"] + [f"guide/{g}" for g in GUIDE]
         + [f"gallery/{nb}" for nb in NOTEBOOKS] + [f"api/generated/{ns}" for ns in NAMESPACES])
BUILD_TIMEOUT = 1800  # s: a cold build executes every notebook on 2 shared cores


def build(out: Path, *extra: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, str(SCRIPT), "--out", str(out), *extra], cwd=ROOT,
                          capture_output=True, text=True, timeout=BUILD_TIMEOUT)


@pytest.fixture(scope="module")
def site(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("docs") / "html"
    proc = build(out)
    assert proc.returncode == 0, f"build failed ({proc.returncode}):\n{proc.stderr[-6000:]}"
    assert "no warning, no broken local link" in proc.stdout, proc.stdout[-2000:]
    return out


class Page(HTMLParser):
    """Links (``href``, ``src``), anchors (``id``) and images of one HTML page."""

    def __init__(self, path: Path):
        super().__init__()
        self.links: list[str] = []
        self.ids: set[str] = set()
        self.images: list[str] = []
        self.feed(path.read_text(encoding="utf-8", errors="replace"))

    def handle_starttag(self, tag, attrs):
        a = dict(attrs)
        self.links += [a[k] for k in ("href", "src") if a.get(k)]
        if a.get("id"):
            self.ids.add(a["id"])
        if tag == "img" and a.get("src"):
            self.images.append(a["src"])


@pytest.mark.slow
@needs_docs
def test_every_page_is_built(site: Path):
    missing = [p for p in PAGES if not (site / f"{p}.html").is_file()]
    assert not missing, missing
    assert len(NOTEBOOKS) >= 6
    for scene in ("ellipse", "shelf"):  # the self-contained meshcat pages the tracking page embeds
        text = (site / "scenes" / f"{scene}.html").read_text()
        assert "<script" in text and "src=\"http" not in text, scene


@pytest.mark.slow
@needs_docs
def test_every_public_name_has_an_entry(site: Path):
    """Each name of each namespace's ``__all__``: an entry (an anchor of its full name) on the
    namespace's page, or a link there to the entry of the same object under an earlier name."""
    missing = []
    for ns in NAMESPACES:
        page = Page(site / "api" / "generated" / f"{ns}.html")
        for name in importlib.import_module(ns).__all__:
            full = f"{ns}.{name}"
            if full not in page.ids and not any(link.split("#")[-1].startswith("catenary_pin.")
                                                and link.endswith(f".{name}")
                                                for link in page.links):
                missing.append(full)
    assert not missing, missing
    api = Page(site / "api" / "generated" / "catenary_pin.html")
    for name in ("catenary_pin.IKSolver", "catenary_pin.IKSolver.solve", "catenary_pin.IKOptions",
                 "catenary_pin.IKResult", "catenary_pin.load_robot", "catenary_pin.Robot",
                 "catenary_pin.HalfSpace", "catenary_pin.NodeConstraint", "catenary_pin.Box",
                 "catenary_pin.solve_srs_batch"):
        assert name in api.ids, name


@pytest.mark.slow
@needs_docs
def test_getting_started_explains_every_status(site: Path):
    """The status table has a row for every status a solve can end in."""
    from catenary_pin.ik import STATUSES

    text = (site / "getting-started.html").read_text()
    rows = set(re.findall(r'<td[^>]*>\s*(?:<p>)?\s*<code[^>]*><span class="pre">([a-z_]+)</span>',
                          text))
    assert set(STATUSES) <= rows, sorted(set(STATUSES) - rows)


def _png_size(path: Path) -> tuple[int, int]:
    data = path.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n", f"{path.name} is not a PNG"
    return int.from_bytes(data[16:20], "big"), int.from_bytes(data[20:24], "big")


@pytest.mark.slow
@needs_docs
def test_gallery_pages_show_their_figures(site: Path):
    total = 0
    for nb in NOTEBOOKS:
        page = site / "gallery" / f"{nb}.html"
        pngs = [src for src in Page(page).images if src.split("?")[0].endswith(".png")]
        assert pngs, f"{nb}: no PNG output on the page"
        for src in pngs:
            w, h = _png_size((page.parent / unquote(src)).resolve())
            assert w >= 200 and h >= 150, (nb, src, w, h)
        total += len(pngs)
    assert total >= 8, total
    # the robots page runs its own example: the arms of four structures solved, a figure
    robots = site / "guide" / "robots.html"
    assert [s for s in Page(robots).images if s.endswith(".png")], "guide/robots: no figure"
    assert "<td><p><code class=\"docutils literal notranslate\"><span class=\"pre\">success" \
        in robots.read_text()


@pytest.mark.slow
@needs_docs
def test_no_broken_local_link(site: Path):
    pages = {p.resolve(): None for p in site.rglob("*.html")}
    parsed: dict[Path, Page] = {}
    broken = []
    for page in pages:
        parsed.setdefault(page, Page(page))
        for link in parsed[page].links:
            parts = urlsplit(link)
            if parts.scheme or parts.netloc:
                continue
            target = (page.parent / unquote(parts.path)).resolve() if parts.path else page
            if target.is_dir():
                target = target / "index.html"
            if not target.exists():
                broken.append((page.name, link))
            elif parts.fragment and target.suffix == ".html":
                anchors = parsed.setdefault(target, Page(target)).ids
                if unquote(parts.fragment) not in anchors:
                    broken.append((page.name, link))
    assert not broken, broken[:20]
    assert len(pages) >= len(PAGES)


@pytest.mark.skipif(shutil.which("chromium") is None,
                    reason="headless Chromium not installed (Debian: apt-get install -y chromium)")
@pytest.mark.slow
@needs_docs
def test_front_page_renders_in_chromium(site: Path, tmp_path: Path):
    """The front page as headless chromium draws it: text on the page and the theme's sidebar
    (a tinted strip on the left), i.e. the HTML and its local stylesheet both loaded."""
    import numpy as np
    from PIL import Image

    shot = tmp_path / "front.png"
    with tempfile.TemporaryDirectory() as profile:
        subprocess.run([shutil.which("chromium"), "--headless", "--no-sandbox", "--disable-gpu",
                        "--no-first-run", "--disable-background-networking",
                        f"--user-data-dir={profile}", "--window-size=1280,900",
                        "--hide-scrollbars", f"--screenshot={shot}",
                        (site / "index.html").as_uri()], capture_output=True, timeout=120)
    assert shot.is_file(), "chromium wrote no screenshot"
    img = np.asarray(Image.open(shot).convert("RGB")).astype(int)
    dark = (img.sum(axis=2) < 200).mean()  # text
    assert dark > 0.005, dark
    sidebar, main = img[:, :150].reshape(-1, 3), img[:, 600:].reshape(-1, 3)
    assert np.median(sidebar, axis=0).tolist() != np.median(main, axis=0).tolist()


@pytest.mark.slow
@needs_docs
def test_a_failing_notebook_fails_the_build(tmp_path: Path):
    nb = {"cells": [{"cell_type": "code", "execution_count": None, "id": "boom", "metadata": {},
                     "outputs": [], "source": "raise RuntimeError('this notebook fails')"}],
          "metadata": {"kernelspec": {"display_name": "Python 3", "language": "python",
                                      "name": "python3"}},
          "nbformat": 4, "nbformat_minor": 5}
    (tmp_path / "nb").mkdir()
    (tmp_path / "nb" / "01_fails.ipynb").write_text(json.dumps(nb))
    proc = build(tmp_path / "html", "--notebooks", str(tmp_path / "nb"), "--cache",
                 str(tmp_path / "cache"))
    assert proc.returncode == 1, proc.stdout[-2000:] + proc.stderr[-2000:]
    assert "this notebook fails" in proc.stdout + proc.stderr


@pytest.mark.slow
@needs_docs
def test_no_role_is_left_unrendered(site: Path):
    """A reStructuredText role written in a MyST page (``:mod:`x```) shows as its source text."""
    leaks = [p.name for p in site.rglob("*.html")
             if re.search(r":(mod|class|func|meth|attr|data|exc|math):`", p.read_text())]
    assert not leaks, leaks


# --- what help() and repr() tell a user (no build) ----------------------------------------------
def test_help_of_the_solver_lists_every_option():
    import pydoc

    import catenary_pin as cp

    text = pydoc.render_doc(cp.IKSolver, renderer=pydoc.plaintext)
    assert "Keyword Args:" in text, text[:2000]
    options = text.split("Keyword Args:", 1)[1]
    missing = [name for name in cp.IKOptions.__dataclass_fields__
               if not re.search(rf"(^|[ ,]){name}[,:]", options, re.MULTILINE)]
    assert not missing, missing


def test_repr_of_a_solver_is_one_line():
    """``IKResult``'s one-line repr is tested with the first-use checks (test_first_use.py)."""
    import catenary_pin as cp

    solver = cp.IKSolver(cp.load_robot("planar7"), theta=1.0,
                         halfspaces=[cp.HalfSpace((0, 1), 60.0)])
    text = repr(solver)
    assert "\n" not in text and len(text) < 300, text
    assert text.startswith("IKSolver(robot='planar7', kind='planar', backend='auto'"), text
    assert "theta=1.0" in text and "1 halfspaces" in text, text
    assert "alpha" not in text  # defaults are left out
    assert repr(cp.IKSolver(cp.load_robot("pa10"))).startswith(
        "IKSolver(robot='pa10', kind='srs', backend='auto'")
