"""Lazy package exports (PEP 562): a name is imported from its module on first access.

A package ``__init__`` lists ``name -> module`` and gets a module ``__getattr__`` and
``__dir__``, so that ``import catenary_pin`` does not load coal, scipy, cvxpy, matplotlib,
meshcat or Dask until a name that needs them is used (``tests/test_import_cost.py``).
"""

from __future__ import annotations

import importlib
import importlib.util


def lazy(package: str, exports: dict[str, str]):
    """``(__getattr__, __dir__)`` for ``package`` whose names ``exports`` (name -> absolute
    module) are imported on first access and then kept in the package's namespace."""
    pkg_globals = importlib.import_module(package).__dict__

    def __getattr__(name: str):
        module = exports.get(name)
        if module is None:  # a submodule not imported yet, as the eager package had them
            if importlib.util.find_spec(f"{package}.{name}") is None:
                raise AttributeError(f"module {package!r} has no attribute {name!r}")
            return importlib.import_module(f"{package}.{name}")
        value = getattr(importlib.import_module(module), name)
        pkg_globals[name] = value
        return value

    def __dir__():
        return sorted(set(pkg_globals) | set(exports))

    return __getattr__, __dir__
