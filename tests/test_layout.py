"""The package's shape: no import cycle (function-level imports included), small classes.

The import graph is read from the source with :mod:`ast`, so an import inside a function counts as
much as one at the top of a module. Importing ``a.b.c`` also runs ``a/__init__`` and
``a/b/__init__``, so a package's ``__init__`` is a node of the graph like any module.
"""

from __future__ import annotations

import ast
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
    """The folders a newcomer reads, in the paper's order."""
    for folder in ("robots", "nodes", "decode", "ik", "obstacles", "track", "viz"):
        assert (PKG / folder / "__init__.py").is_file(), folder
    assert (PKG / "geometry.py").is_file()
