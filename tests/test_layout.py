"""The package's shape: no import cycle (function-level imports included), small classes.

The import graph is read from the source with :mod:`ast`, so an import inside a function counts as
much as one at the top of a module. Importing ``a.b.c`` also runs ``a/__init__`` and
``a/b/__init__``, so a package's ``__init__`` is a node of the graph like any module.
"""

from __future__ import annotations

import ast
import re
import subprocess
import sys
from pathlib import Path

import pytest

PKG = Path(__file__).resolve().parent.parent / "catenary_pin"


def _module_name(path: Path) -> str:
    parts = list(path.relative_to(PKG.parent).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts = parts[:-1]
    return ".".join(parts)


def _modules() -> dict[str, Path]:
    return {_module_name(p): p for p in PKG.rglob("*.py")}


def _imports(name: str, path: Path, known: set[str]) -> set[str]:
    """Package modules imported anywhere in ``path`` (with the packages whose __init__ runs)."""
    is_pkg = path.name == "__init__.py"
    base = name if is_pkg else name.rpartition(".")[0]
    targets: set[str] = set()
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            mods = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                up = base.split(".")[: len(base.split(".")) - (node.level - 1)]
                root = ".".join(up + ([node.module] if node.module else []))
            else:
                root = node.module or ""
            mods = [root] + [f"{root}.{a.name}" for a in node.names]
        else:
            continue
        for m in mods:
            if m in known:
                targets.add(m)
            # the packages above it run their __init__ first
            parts = m.split(".")
            for k in range(1, len(parts)):
                if ".".join(parts[:k]) in known:
                    targets.add(".".join(parts[:k]))
    targets.discard(name)
    # a module's own parent packages are already importing; they are not a dependency
    return {t for t in targets if not name.startswith(t + ".")}


def import_graph() -> dict[str, set[str]]:
    mods = _modules()
    known = set(mods)
    return {n: _imports(n, p, known) for n, p in mods.items()}


def find_cycle(graph: dict[str, set[str]]) -> list[str] | None:
    colour: dict[str, int] = {}
    stack: list[str] = []

    def visit(n: str) -> list[str] | None:
        colour[n] = 1
        stack.append(n)
        for m in sorted(graph.get(n, ())):
            if colour.get(m) == 1:
                return stack[stack.index(m):] + [m]
            if colour.get(m) is None:
                found = visit(m)
                if found:
                    return found
        stack.pop()
        colour[n] = 2
        return None

    for n in sorted(graph):
        if colour.get(n) is None:
            found = visit(n)
            if found:
                return found
    return None


def test_cycle_finder_finds_a_cycle():
    assert find_cycle({"a": {"b"}, "b": {"c"}, "c": {"a"}}) == ["a", "b", "c", "a"]
    assert find_cycle({"a": {"b"}, "b": set()}) is None


def test_no_import_cycle_inside_the_package():
    cycle = find_cycle(import_graph())
    assert cycle is None, "import cycle: " + " -> ".join(cycle)


def _classes():
    for path in PKG.rglob("*.py"):
        for node in ast.walk(ast.parse(path.read_text(), str(path))):
            if isinstance(node, ast.ClassDef):
                yield path, node


@pytest.mark.parametrize("limit", [400])
def test_no_class_over_400_lines(limit):
    big = [(p.name, c.name, c.end_lineno - c.lineno + 1) for p, c in _classes()
           if c.end_lineno - c.lineno + 1 > limit]
    assert not big, big


def test_ik_solver_facade_is_small():
    sizes = {c.name: c.end_lineno - c.lineno + 1 for _, c in _classes()}
    assert sizes["IKSolver"] <= 300, sizes["IKSolver"]


def test_layout_follows_the_pipeline():
    """The folders a newcomer reads, in the paper's order, then the layers above the solver."""
    for folder in ("robots", "nodes", "decode", "ik", "obstacles", "track", "reach", "viz", "cli"):
        assert (PKG / folder / "__init__.py").is_file(), folder
    assert (PKG / "geometry.py").is_file()


# The layers above the solver (catenary_pin.cli's docstring): each module imports only from its
# own layer or those below. The ``__main__`` modules are the commands' entry points and belong to
# the command-line layer wherever ``python -m`` needs them; ``_numba_warm`` is the bootstrap's
# tool (it runs the main job's scenario to compile its kernels), a command of its own.
SOLVER, APPS, PICTURES, COMMANDS = 0, 1, 2, 3
ENTRY_POINTS = {"catenary_pin.track.__main__", "catenary_pin.reach.__main__"}
TOOLS = {"catenary_pin._numba_warm"}


def layer(name: str) -> int:
    if name in ENTRY_POINTS or name in TOOLS or _within(name, "catenary_pin.cli"):
        return COMMANDS
    if _within(name, "catenary_pin.viz"):
        return PICTURES
    if _within(name, "catenary_pin.track") or _within(name, "catenary_pin.reach"):
        return APPS
    return SOLVER


def _within(name: str, pkg: str) -> bool:
    return name == pkg or name.startswith(pkg + ".")


def _upward_imports(graph: dict[str, set[str]]) -> list[str]:
    """Every import of a module from a layer above its own, and between track and reach."""
    bad = []
    for src, targets in sorted(graph.items()):
        for dst in sorted(targets):
            apps = {_within(n, "catenary_pin.track") for n in (src, dst)}
            if layer(dst) > layer(src) or (
                    layer(src) == layer(dst) == APPS and apps == {True, False}):
                bad.append(f"{src} -> {dst}")
    return bad


def test_layer_rule_finds_an_upward_import():
    graph = {"catenary_pin.track.ellipse": {"catenary_pin.viz.plot"},
             "catenary_pin.reach.engine": {"catenary_pin.track"},
             "catenary_pin.viz.plot": {"catenary_pin.track.result"},  # allowed: downward
             "catenary_pin.viz.reach": {"catenary_pin.cli.reach"}}
    assert _upward_imports(graph) == [
        "catenary_pin.reach.engine -> catenary_pin.track",
        "catenary_pin.track.ellipse -> catenary_pin.viz.plot",
        "catenary_pin.viz.reach -> catenary_pin.cli.reach"]


def test_layers_solver_apps_pictures_command_lines():
    """track and reach never import viz, the command lines or each other; viz never imports the
    command lines; nothing below the command lines imports them (function-level imports count)."""
    graph = import_graph()
    assert "catenary_pin.cli.track" in graph and "catenary_pin.viz.reach" in graph
    assert _upward_imports(graph) == []


def test_entry_points_only_run_the_command_lines():
    """``python -m catenary_pin.track`` and ``python -m catenary_pin.reach`` run
    ``catenary_pin.cli.<command>.main`` and nothing else of the package."""
    graph = import_graph()
    for entry in sorted(ENTRY_POINTS):
        command = "catenary_pin.cli." + entry.split(".")[1]
        assert graph[entry] == {"catenary_pin.cli", command}, (entry, graph[entry])
        tree = ast.parse((PKG / entry.split(".")[1] / "__main__.py").read_text())
        calls = [n.func.id for n in ast.walk(tree)
                 if isinstance(n, ast.Call) and isinstance(n.func, ast.Name)]
        assert "main" in calls, entry


def _fresh_modules(code: str) -> set[str]:
    """The package modules loaded by ``code`` in a fresh interpreter."""
    out = subprocess.run(
        [sys.executable, "-c", code + "; import sys; print(' '.join(sorted(m for m in "
         "sys.modules if m.split('.')[0] == 'catenary_pin')))"],
        capture_output=True, text=True, timeout=600, check=True).stdout
    return set(out.split())


def test_importing_track_and_reach_loads_no_picture_or_command_line():
    """The same rule on what Python really loads: every module of track and reach imported in a
    fresh process leaves viz and cli out of ``sys.modules``."""
    names = sorted(n for n in import_graph() if layer(n) == APPS)
    loaded = _fresh_modules("import importlib; " + "; ".join(
        f"importlib.import_module({n!r})" for n in names))
    assert set(names) <= loaded
    above = sorted(m for m in loaded if layer(m) > APPS)
    assert above == [], above


def test_the_reach_command_does_not_import_the_scenarios():
    """``catenary_pin.cli`` imports nothing, so ``python -m catenary_pin.reach`` pays for neither
    the tracking scenarios nor the pictures before its ``main`` runs."""
    base = _fresh_modules("import catenary_pin")
    loaded = _fresh_modules("import catenary_pin.reach.__main__")
    assert loaded - base == {"catenary_pin.reach", "catenary_pin.reach.__main__",
                             "catenary_pin.cli", "catenary_pin.cli.reach"}


def _console_scripts(pyproject: str) -> dict[str, str]:
    """``[project.scripts]`` of ``pyproject`` (``name = "module:function"`` lines; tomllib is
    Python 3.11+ and the package supports 3.10)."""
    section = re.search(r"^\[project\.scripts\]\n(.*?)(?=^\[|\Z)", pyproject, re.M | re.S)
    if section is None:
        return {}
    return dict(re.findall(r'^([\w.-]+)\s*=\s*"([^"]+)"', section.group(1), re.M))


def test_interrupt_guard_names_the_real_commands():
    """The import-time Ctrl-C guard keys on module names and script names: each must be a
    command whose entry point runs a ``catenary_pin.cli`` main (which releases the guard)."""
    from catenary_pin._interrupt import COMMANDS as GUARDED
    from catenary_pin._interrupt import SCRIPTS

    mains = {e.removesuffix(".__main__") for e in ENTRY_POINTS}
    assert set(GUARDED) == mains
    scripts = _console_scripts((PKG.parent / "pyproject.toml").read_text())
    assert scripts, "no [project.scripts] in pyproject.toml"
    assert set(SCRIPTS) == set(scripts)
    for script, target in scripts.items():
        module, _, func = target.partition(":")
        assert func == "main" and layer(module) == COMMANDS and _within(module,
                                                                        "catenary_pin.cli")
        # the console script and ``python -m`` say the same program name
        assert SCRIPTS[script] == GUARDED["catenary_pin." + module.split(".")[-1]], script
    for module in GUARDED:
        assert (PKG / module.split(".")[1] / "__main__.py").is_file(), module
