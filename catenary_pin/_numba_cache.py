"""numba's on-disk cache for the compiled kernels, and what a user sees while they compile.

Every kernel of the package (:mod:`catenary_pin.decode.kernel`, the chain solvers of
:mod:`catenary_pin.nodes`) is decorated by :func:`jit`: ``numba.njit`` with a cache at the
first writable place of, in this order:

1. ``NUMBA_CACHE_DIR`` when set (numba's own rule);
2. the ``__pycache__`` folder beside the source (a checkout, an editable install, a wheel
   installed into a writable folder, ``pip install --target`` included);
3. numba's user-wide cache folder (``~/.cache/numba``: a read-only site-packages);
4. else a folder of this package in the system's temporary directory
   (``catenary_pin-numba-<uid>``), so that a read-only install with no writable home still
   compiles once per machine rather than once per process;
5. else no cache: the kernels compile in every process (a warning says so once).

**Stamps.** numba keys a cache entry on the hash of the kernel's own source file. A kernel that
calls a kernel of another file would then keep a stale copy of its callee after the callee's
file changed; so each kernel's stamp also holds the stamps of the kernels of other files that it
names (found in its globals, directly or as ``module.name``), recursively.

**Lazy numba.** ``import catenary_pin`` does not import numba: :func:`jit` returns a
:class:`Kernel` placeholder, and the first call of any kernel imports numba, makes every
registered kernel's dispatcher (in definition order) and puts the dispatchers in place of the
placeholders in every module's namespace (:func:`materialize`), so that compiled callers find
dispatchers, and Python callers call them without the placeholder. Kernels defined after that
are dispatchers at once. :func:`deferred` does the same for objects that need numba to exist
(the batch's atomic intrinsics).

**Compile messages.** Kernels compile lazily, on the first call with new argument types: only
what a run uses. The first cache miss of a process prints, once, to stderr::

    catenary_pin: compiling kernels for this machine (once, about N s) ...

with ``N`` estimated from the source lines of the kernels that this kernel calls, directly or
not, and that are not in the cache; then a line per compiled kernel (callees compiled within
two seconds of the last line are counted in the next), and a line every few seconds while one
is still compiling, so that no run is silent. ``CATENARY_PIN_COMPILE_MESSAGES=0`` silences them.
``python -m catenary_pin._numba_warm`` compiles (or checks) every kernel at once. This module
imports nothing of the package, so that every kernel module can use it; what needs numba is in
:mod:`catenary_pin._numba_support`.
"""

from __future__ import annotations

import functools
import importlib
import os
import sys
import tempfile
import threading
import warnings
from pathlib import Path

KERNELS: list = []  # every kernel made by jit(), in definition order (Kernel or dispatcher)
_DEFERRED: list = []  # placeholders of deferred(), resolved with the kernels
_FALLBACK: dict[str, str] = {}  # qualified name -> where its cache went, when not numba's own
_LOCK = threading.RLock()
_STATE = {"ready": False}  # True once numba is imported and every kernel has its dispatcher


def temp_cache_dir() -> Path:
    """The package's own cache folder in the temporary directory (step 4 above)."""
    uid = os.getuid() if hasattr(os, "getuid") else "user"
    return Path(tempfile.gettempdir()) / f"catenary_pin-numba-{uid}"


class Kernel:
    """A kernel before numba is imported: calling it (or reading a dispatcher attribute)
    makes every kernel's dispatcher (:func:`materialize`) and forwards."""

    def __init__(self, fn, options: dict, stamp=None):
        functools.update_wrapper(self, fn)
        self.py_func = fn
        self._options = options
        self._stamp = stamp
        self._disp = None

    def __call__(self, *args):
        disp = self._disp
        if disp is None:
            materialize()
            disp = self._disp
        return disp(*args)

    def __getattr__(self, name):
        if name.startswith("__") or name in ("_disp", "_options", "_stamp", "py_func"):
            raise AttributeError(name)
        materialize()
        return getattr(self._disp, name)

    def __repr__(self):
        return f"<catenary_pin kernel {self.py_func.__module__}.{self.py_func.__qualname__}>"


class _Deferred:
    """An object of ``module`` that needs numba (an intrinsic), imported by :func:`materialize`."""

    def __init__(self, module: str, name: str):
        self.module, self.name, self.value = module, name, None


def deferred(module: str, *names: str):
    """Placeholders for ``names`` of ``module`` (one, or a tuple), replaced by the objects
    themselves in every namespace when numba is imported; the objects at once if it is."""
    out = []
    for name in names:
        if _STATE["ready"]:
            out.append(getattr(importlib.import_module(module), name))
        else:
            d = _Deferred(module, name)
            _DEFERRED.append(d)
            out.append(d)
    return out[0] if len(out) == 1 else tuple(out)


def _support():
    """:mod:`catenary_pin._numba_support` (numba's side), bound to this registry."""
    from catenary_pin import _numba_support

    _numba_support.bind(sys.modules[__name__])
    return _numba_support


def _numba_cache(py_func, stamp=None):
    """A cache at numba's own places (steps 1-3), or None."""
    sup = _support()
    return sup.cache_with(sup.numba_locators(), py_func, stamp)


def _temp_cache(py_func, stamp=None):
    """A cache in :func:`temp_cache_dir` (step 4), or None when that fails too."""
    sup = _support()
    try:
        return sup.cache_with([sup.TempLocator], py_func, stamp)
    except Exception:  # the folder is not writable
        return None


def _dispatch(fn, options: dict, stamp):
    """numba's dispatcher of ``fn`` with the cache of the module docstring."""
    import numba
    from numba.core.dispatcher import Dispatcher

    disp = numba.njit(cache=False, **options)(fn)
    if isinstance(disp, Dispatcher):  # not NUMBA_DISABLE_JIT
        disp.__class__ = _support().NonLiteralDispatcher
        cache = _numba_cache(fn, stamp)
        if cache is None:
            cache = _temp_cache(fn, stamp)
            _FALLBACK[fn.__qualname__] = "none" if cache is None else str(temp_cache_dir())
            if cache is None and list(_FALLBACK.values()).count("none") == 1:
                warnings.warn("catenary_pin: no writable cache folder for numba (set "
                              "NUMBA_CACHE_DIR); the kernels compile in every process",
                              RuntimeWarning, stacklevel=3)
        if cache is not None:
            disp._cache = cache
    return disp


def materialize() -> None:
    """Import numba, make every kernel's dispatcher and every deferred object, and put them in
    place of their placeholders in every module's namespace (once per process)."""
    with _LOCK:
        if _STATE["ready"]:
            return
        swap = {}
        for d in _DEFERRED:
            d.value = getattr(importlib.import_module(d.module), d.name)
            swap[id(d)] = d.value
        for k in KERNELS:
            if type(k) is Kernel and k._disp is None:
                k._disp = _dispatch(k.py_func, k._options, k._stamp)
                swap[id(k)] = k._disp
        for mod in list(sys.modules.values()):
            ns = getattr(mod, "__dict__", None)
            if type(ns) is not dict:
                continue
            for name, value in list(ns.items()):
                if type(value) in (Kernel, _Deferred) and id(value) in swap:
                    ns[name] = swap[id(value)]
        _STATE["ready"] = True


def jit(stamp=None, **options):
    """``numba.njit(**options)`` with the cache of the module docstring, made on first use;
    ``stamp``: a callable whose value joins the kernel's cache stamp (a kernel module's own
    notion of its sources)."""
    def wrap(fn):
        with _LOCK:
            kernel = _dispatch(fn, options, stamp) if _STATE["ready"] else Kernel(fn, options,
                                                                                 stamp)
            KERNELS.append(kernel)
        return kernel
    return wrap


def dispatcher_of(kernel):
    """The dispatcher of a kernel (itself once numba is in); None before."""
    return kernel._disp if type(kernel) is Kernel else kernel


def cached(kernel) -> bool:
    """Whether the cache holds a current entry (any signature) for ``kernel``."""
    cache = getattr(dispatcher_of(kernel), "_cache", None)
    files = getattr(cache, "_cache_file", None)
    return files is not None and bool(files._load_index())


def compile_estimate(kernels) -> float:
    """Seconds that compiling ``kernels`` and the kernels they call is estimated to take: their
    source lines with no current cache entry, at the compile messages' rate (numba imported)."""
    sup = _support()
    todo = {}
    for kernel in kernels:
        for k in sup.reachable(kernel.py_func):
            todo[id(k)] = k
    lines = sum(sup._lines(k.py_func) for k in todo.values() if not cached(k))
    return max(1.0, lines * sup.SECONDS_PER_LINE)


def missing() -> list:
    """The registered kernels with no current cache entry (numba imported: :func:`materialize`
    first)."""
    materialize()
    return [k for k in KERNELS if not cached(k)]


def kernel_stats() -> list[dict]:
    """Per kernel: its cache folder, the signatures loaded from the cache (hits) and the ones
    compiled (misses) in this process (none for a kernel whose numba was never imported)."""
    out = []
    for kernel in KERNELS:
        name = f"{kernel.py_func.__module__}.{kernel.py_func.__qualname__}"
        disp = dispatcher_of(kernel)
        try:
            stats = disp.stats
            path = stats.cache_path
            hits, misses = sum(stats.cache_hits.values()), sum(stats.cache_misses.values())
        except AttributeError:  # not made yet, or NUMBA_DISABLE_JIT: plain functions
            path, hits, misses = None, 0, 0
        out.append({"kernel": name, "cache_path": path, "hits": hits, "misses": misses,
                    "signatures": len(getattr(disp, "signatures", ()))})
    return out
