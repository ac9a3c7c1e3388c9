"""The API pages and their cross-references: one entry per public object, every reference checked.

The package exports the same object under several names (``catenary_pin.Box`` is also
``catenary_pin.obstacles.Box``, and is defined in ``catenary_pin.obstacles.shapes``), and the
docstrings name objects either way. The rules:

* **Pages from ``__all__``.** At ``builder-inited`` one page per public namespace of
  :data:`PUBLIC` is written into ``api/generated/``: the namespace's docstring, then an entry
  for every name of its ``__all__`` (a name exported later is documented without editing the
  site), and a page of every other module's docstring (where the math of each step lives).
* **One entry per object.** An object is documented in the first namespace of :data:`PUBLIC`
  whose ``__all__`` holds it; a later namespace lists it with a link to that entry, so no object
  is described twice.
* **Every reference is checked.** A reference Sphinx cannot resolve (``missing-reference``) is
  imported: a name that does not import (a typo, a removed function) stays unresolved, and the
  nitpicky build fails on it. One that names a documented object under another path
  (``catenary_pin.obstacles.shapes.Box``, ``~catenary_pin.robots.model.Robot.nodes``) links to
  its entry; one that names an existing object the site does not document (a private helper of a
  module) is rendered as code without a link.
"""

from __future__ import annotations

import importlib
import inspect

from docutils import nodes

# Public namespaces, in the order that decides where a shared object is documented.
PUBLIC = ("catenary_pin", "catenary_pin.obstacles", "catenary_pin.track", "catenary_pin.reach",
          "catenary_pin.viz")

_HOME: dict[int, str] | None = None  # id(object) -> its documented full name


def homes() -> dict[int, str]:
    """Where each public object is documented: ``id(obj) -> "namespace.name"``."""
    global _HOME
    if _HOME is None:
        _HOME = {}
        for ns in PUBLIC:
            mod = importlib.import_module(ns)
            for name in getattr(mod, "__all__", ()):
                obj = getattr(mod, name)
                if _documentable(obj):
                    _HOME.setdefault(id(obj), f"{ns}.{name}")
    return _HOME


def _documentable(obj) -> bool:
    return inspect.isclass(obj) or inspect.isfunction(obj) or callable(obj)


def public_names() -> list[str]:
    """Every name in the ``__all__`` of a public namespace, as ``namespace.name``."""
    out = []
    for ns in PUBLIC:
        mod = importlib.import_module(ns)
        out += [f"{ns}.{name}" for name in getattr(mod, "__all__", ())]
    return out


def locate(dotted: str):
    """The object a dotted name imports to, with its owner chain, or None."""
    parts = dotted.split(".")
    for i in range(len(parts), 0, -1):
        try:
            obj = importlib.import_module(".".join(parts[:i]))
        except Exception:  # noqa: BLE001 - not a module: try a shorter prefix
            continue
        chain = [obj]
        try:
            for attr in parts[i:]:
                obj = getattr(obj, attr)
                chain.append(obj)
        except AttributeError:
            return None
        return chain
    return None


def _candidates(target: str, node) -> list[str]:
    """Full names a reference may mean, most specific first: in the current class and module,
    in the module (and class) whose docstring holds it, as written, and the public object of
    that short name when exactly one exists."""
    mod, cls = node.get("py:module"), node.get("py:class")
    out = []
    if mod and cls:
        out.append(f"{mod}.{cls}.{target}")
    if mod:
        out.append(f"{mod}.{target}")
    # "…/file.py:docstring of catenary_pin.reach.engine.compute_map": the defining scope
    source = str(node.source or "")
    if "docstring of " in source:
        scope = source.rsplit("docstring of ", 1)[1].strip().split(".")
        out += [".".join([*scope[:i], target]) for i in range(len(scope), 1, -1)]
    out.append(target.lstrip("."))
    short = target.rsplit(".", 1)[-1]
    named = {home for home in homes().values() if home.rsplit(".", 1)[-1] == short}
    if len(named) == 1 and "." not in target:
        out.append(named.pop())
    return list(dict.fromkeys(out))


def _instance_attribute(name: str) -> bool:
    """``pkg.mod.Class.attr`` where ``attr`` is set on instances (``self.attr = ...``)."""
    owner, _, attr = name.rpartition(".")
    chain = locate(owner)
    if not chain or not inspect.isclass(chain[-1]):
        return False
    try:
        source = inspect.getsource(chain[-1])
    except (OSError, TypeError):
        return False
    return f"self.{attr} =" in source or f"self.{attr}:" in source


_ROLES = ("class", "func", "meth", "attr", "data", "exc", "obj", "mod", "function", "method",
          "attribute", "exception", "module", "property")


def missing_reference(app, env, node, contnode):
    if node.get("refdomain") != "py":
        return None
    target = "".join(node.get("reftarget", "").split())  # a reference broken over two lines
    in_package = target.startswith("catenary_pin") or str(node.get("py:module") or "").startswith(
        "catenary_pin") or "catenary_pin" in str(node.source or "")
    if not in_package:
        return None  # another library's name: the ignore list of conf.py decides
    domain = env.get_domain("py")
    for name in _candidates(target, node):
        chain = locate(name)
        if chain is None:
            if _instance_attribute(name):
                return nodes.literal(contnode.astext(), contnode.astext())
            continue
        # The documented entry of the object, or of its owner plus the attribute's name.
        parts = name.split(".")
        for depth in range(len(chain) - 1, -1, -1):
            home = homes().get(id(chain[depth]))
            if home is None:
                continue
            tail = parts[len(parts) - (len(chain) - 1 - depth):] if depth < len(chain) - 1 else []
            full = ".".join([home, *tail])
            for role, refnode in domain.resolve_any_xref(env, node["refdoc"], app.builder, full,
                                                         node, contnode):
                if role.split(":")[-1] in _ROLES:
                    return refnode
        return nodes.literal(contnode.astext(), contnode.astext())  # exists, not documented
    if node.get("reftype") == "class" and _free_form_type(target):
        return contnode  # a word of a NumPy-style type ("(M, 3) float ndarray"), not a name
    return None


def _free_form_type(target: str) -> bool:
    """A word that NumPy-style type text turns into a class reference: a shape letter (``M``),
    a number, a lowercase word (``path``, ``nq``) or several words; never a CamelCase name."""
    return (not target.replace(".", "").replace("_", "").isalnum() or len(target) <= 2
            or target[:1].isdigit() or target.islower())


def _directive(obj) -> str:
    if inspect.isclass(obj):
        return "autoexception" if issubclass(obj, BaseException) else "autoclass"
    if inspect.isfunction(obj) or inspect.isbuiltin(obj) or callable(obj):
        return "autofunction"
    return "autodata"


def namespace_page(ns: str) -> str:
    """The MyST source of the page of one public namespace."""
    mod = importlib.import_module(ns)
    lines = [f"# `{ns}`", "", "```{eval-rst}", f".. automodule:: {ns}", "   :no-members:", "```",
             ""]
    for name in getattr(mod, "__all__", ()):
        obj = getattr(mod, name)
        full = f"{ns}.{name}"
        home = homes().get(id(obj)) if _documentable(obj) else None
        if home is not None and home != full:
            lines += [f"`{name}`", f": the same object as {{py:obj}}`{home}`.", ""]
            continue
        kind = _directive(obj)
        if kind == "autodata":
            lines += ["```{eval-rst}", f".. py:data:: {full}", "", f"   {_value(obj)}", "```",
                      ""]
            continue
        lines += ["```{eval-rst}", f".. {kind}:: {full}"]
        if kind in ("autoclass", "autoexception"):
            lines += ["   :members:"]
        lines += ["```", ""]
    return "\n".join(lines)


def _value(obj) -> str:
    """A constant's value in one line: its repr when short, else its keys or its size."""
    import types

    if isinstance(obj, types.UnionType):
        return "A type: " + " | ".join(f"``{a.__name__}``" for a in obj.__args__) + "."
    text = repr(obj)
    if len(text) <= 70:
        return f"``{text}``"
    if isinstance(obj, dict):
        return "Keys: " + ", ".join(f"``{k!r}``" for k in obj) + "."
    if hasattr(obj, "__len__"):
        return f"{len(obj)} entries."
    return f"A ``{type(obj).__name__}``."


def modules() -> list[str]:
    """Every module of the package outside :data:`PUBLIC`, ``__main__`` ones excepted."""
    import pkgutil

    import catenary_pin

    names = [m.name for m in pkgutil.walk_packages(catenary_pin.__path__, "catenary_pin.")]
    return sorted(n for n in names if n not in PUBLIC and not n.endswith("__main__"))


def modules_page() -> str:
    lines = ["# Modules", "",
             "The docstring of every module of the package, in the folders of the pipeline "
             "(robots, node problem, decoding, IK, obstacles, tracking, maps, pictures). The "
             "public names of each are documented on the pages of the namespaces that export "
             "them.", ""]
    for name in modules():
        lines += ["```{eval-rst}", f".. automodule:: {name}", "   :no-members:", "```", ""]
    return "\n".join(lines)


def write_pages(app) -> None:
    """Write ``api/generated/*.md`` into the source folder (only files whose text changed)."""
    from pathlib import Path

    out = Path(app.srcdir) / "api" / "generated"
    out.mkdir(parents=True, exist_ok=True)
    pages = {f"{ns}.md": namespace_page(ns) for ns in PUBLIC}
    pages["modules.md"] = modules_page()
    for name, text in pages.items():
        path = out / name
        if not path.exists() or path.read_text() != text:
            path.write_text(text)


def setup(app):
    app.connect("builder-inited", write_pages)
    app.connect("missing-reference", missing_reference)
