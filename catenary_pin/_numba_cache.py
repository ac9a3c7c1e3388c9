"""numba's on-disk cache for the compiled kernels.

Every kernel of the package (:mod:`catenary_pin.decode.kernel`,
:mod:`catenary_pin.nodes.equilibrium`) is decorated by :func:`jit`: ``numba.njit(cache=True)``
where numba finds a writable place for its cache files, in this order:

1. ``NUMBA_CACHE_DIR`` when set (numba's own rule);
2. the ``__pycache__`` folder beside the source (a checkout, an editable install, a wheel
   installed into a writable folder, ``pip install --target`` included);
3. numba's user-wide cache folder (``~/.cache/numba``: a read-only site-packages);
4. else a folder of this package in the system's temporary directory
   (``catenary_pin-numba-<uid>``), so that a read-only install with no writable home still
   compiles once per machine rather than once per process;
5. else no cache: the kernels compile in every process (a warning says so once).

Compiling all of them takes tens of seconds; loading them from the cache a fraction of a
second. ``python -m catenary_pin._numba_warm`` compiles (or loads) every kernel through the code
paths the package uses, so that the first solve after an install does not compile
(``scripts/bootstrap.py`` runs it after installing; after a wheel install, run it once). This
module imports nothing of the package, so that every kernel module can use it.
"""

from __future__ import annotations

import os
import tempfile
import warnings
from pathlib import Path

import numba

KERNELS: list = []  # every dispatcher made by jit(), in definition order
_FALLBACK: dict[str, str] = {}  # qualified name -> where its cache went, when not numba's own


def temp_cache_dir() -> Path:
    """The package's own cache folder in the temporary directory (step 4 above)."""
    uid = os.getuid() if hasattr(os, "getuid") else "user"
    return Path(tempfile.gettempdir()) / f"catenary_pin-numba-{uid}"


def _temp_cache(py_func):
    """A numba function cache in :func:`temp_cache_dir`, or None when that fails too."""
    try:
        from numba.core.caching import (
            CompileResultCacheImpl,
            FunctionCache,
            UserWideCacheLocator,
        )

        class _TempLocator(UserWideCacheLocator):
            def __init__(self, func, py_file):
                super().__init__(func, py_file)
                self._cache_path = str(temp_cache_dir() / self.get_suitable_cache_subpath(
                    py_file))

        class _TempImpl(CompileResultCacheImpl):
            _locator_classes = [_TempLocator]

        class _TempCache(FunctionCache):
            _impl_class = _TempImpl

        return _TempCache(py_func)
    except Exception:  # numba's internals moved, or the folder is not writable
        return None


def jit(**options):
    """``numba.njit(cache=True, **options)``, falling back as the module docstring says when
    numba has no cache location for the source file."""
    def wrap(fn):
        try:
            disp = numba.njit(cache=True, **options)(fn)
        except RuntimeError:  # "cannot cache function ...: no locator available"
            disp = numba.njit(cache=False, **options)(fn)
            cache = _temp_cache(fn)
            if cache is not None:
                disp._cache = cache
                _FALLBACK[fn.__qualname__] = str(temp_cache_dir())
            else:
                _FALLBACK[fn.__qualname__] = "none"
                if list(_FALLBACK.values()).count("none") == 1:
                    warnings.warn("catenary_pin: no writable cache folder for numba (set "
                                  "NUMBA_CACHE_DIR); the kernels compile in every process",
                                  RuntimeWarning, stacklevel=2)
        KERNELS.append(disp)
        return disp
    return wrap


def kernel_stats() -> list[dict]:
    """Per kernel: its cache folder, the signatures loaded from the cache (hits) and the ones
    compiled (misses) in this process."""
    out = []
    for disp in KERNELS:
        name = f"{disp.py_func.__module__}.{disp.py_func.__qualname__}"
        try:
            stats = disp.stats
            path = stats.cache_path
            hits, misses = sum(stats.cache_hits.values()), sum(stats.cache_misses.values())
        except AttributeError:  # NUMBA_DISABLE_JIT: plain functions
            path, hits, misses = None, 0, 0
        out.append({"kernel": name, "cache_path": path, "hits": hits, "misses": misses,
                    "signatures": len(getattr(disp, "signatures", ()))})
    return out
