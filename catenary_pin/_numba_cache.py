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

**Compile messages.** Kernels compile lazily, on the first call with new argument types: only
what a run uses. The first cache miss of a process prints, once, to stderr::

    catenary_pin: compiling kernels for this machine (once, about N s) ...

with ``N`` estimated from the kernels of that file (and the files it calls) that are not in the
cache; then one line per compiled kernel, and a line every few seconds while one is still
compiling, so that no run is silent. ``CATENARY_PIN_COMPILE_MESSAGES=0`` silences them.
``python -m catenary_pin._numba_warm`` compiles (or checks) every kernel at once. This module
imports nothing of the package, so that every kernel module can use it.
"""

from __future__ import annotations

import hashlib
import inspect
import os
import sys
import tempfile
import threading
import time
import types
import warnings
from pathlib import Path

import numba
from numba.core import caching
from numba.core.dispatcher import Dispatcher

KERNELS: list = []  # every dispatcher made by jit(), in definition order
_FALLBACK: dict[str, str] = {}  # qualified name -> where its cache went, when not numba's own
# Seconds to compile one kernel's signature on the project's 2-core machine, unloaded
# (scripts/first_use.py measures the whole); the estimate of the first compile message.
SECONDS_PER_KERNEL = 2.0
TICK_S = 4.0  # at most this long without a line while a kernel compiles


def temp_cache_dir() -> Path:
    """The package's own cache folder in the temporary directory (step 4 above)."""
    uid = os.getuid() if hasattr(os, "getuid") else "user"
    return Path(tempfile.gettempdir()) / f"catenary_pin-numba-{uid}"


def _file_hash(path: str) -> bytes:
    with open(path, "rb") as f:
        return hashlib.sha256(f.read()).digest()


def _callees(fn) -> list:
    """The kernels of other source files that ``fn`` names: globals, or ``module.attr``."""
    own = inspect.getfile(fn)
    names = set(fn.__code__.co_names)
    out = []
    for name in sorted(names):
        obj = fn.__globals__.get(name)
        cands = ([getattr(obj, n, None) for n in sorted(names)]
                 if isinstance(obj, types.ModuleType) else [obj])
        for c in cands:
            if isinstance(c, Dispatcher) and inspect.getfile(c.py_func) != own:
                out.append(c)
    return out


def _stamp_of(disp) -> object:
    cache = getattr(disp, "_cache", None)
    loc = getattr(getattr(cache, "_impl", None), "locator", None)
    return loc.get_source_stamp() if loc is not None else _file_hash(inspect.getfile(
        disp.py_func))


def _dependency_stamp(fn) -> tuple:
    return tuple(sorted((f"{c.py_func.__module__}.{c.py_func.__qualname__}", _stamp_of(c))
                        for c in _callees(fn)))


class _Stamped:
    """Locator mixin: the source stamp also holds the callees' stamps (module docstring)."""

    @classmethod
    def from_function(cls, py_func, py_file):
        self = super().from_function(py_func, py_file)
        if self is not None:
            self._deps = _dependency_stamp(py_func)
        return self

    def get_source_stamp(self):
        return super().get_source_stamp(), self._deps


_STAMPED: dict = {}


def _stamped(locator_cls):
    if locator_cls not in _STAMPED:
        _STAMPED[locator_cls] = type(f"Stamped{locator_cls.__name__}", (_Stamped, locator_cls),
                                     {})
    return _STAMPED[locator_cls]


class _TempLocator(caching.UserWideCacheLocator):
    def __init__(self, func, py_file):
        super().__init__(func, py_file)
        self._cache_path = str(temp_cache_dir() / self.get_suitable_cache_subpath(py_file))


class _ReportingCache(caching.FunctionCache):
    """numba's function cache, reporting a miss (a compile starts) and a save (it ended)."""

    def load_overload(self, sig, target_context):
        data = super().load_overload(sig, target_context)
        if data is None and self._enabled:
            PROGRESS.start(self)
        return data

    def save_overload(self, sig, data):
        super().save_overload(sig, data)
        PROGRESS.done(self)


def _cache_with(locators, py_func):
    impl = type("Impl", (caching.CompileResultCacheImpl,),
                {"_locator_classes": [_stamped(c) for c in locators]})
    cls = type("Cache", (_ReportingCache,), {"_impl_class": impl})
    try:
        return cls(py_func)
    except RuntimeError:  # "cannot cache function ...: no locator available"
        return None


def _numba_cache(py_func):
    """A cache at numba's own places (steps 1-3), or None."""
    return _cache_with(list(caching.CacheImpl._locator_classes), py_func)


def _temp_cache(py_func):
    """A cache in :func:`temp_cache_dir` (step 4), or None when that fails too."""
    try:
        return _cache_with([_TempLocator], py_func)
    except Exception:  # the folder is not writable
        return None


def jit(**options):
    """``numba.njit(**options)`` with the cache of the module docstring."""
    def wrap(fn):
        disp = numba.njit(cache=False, **options)(fn)
        if isinstance(disp, Dispatcher):  # not NUMBA_DISABLE_JIT
            cache = _numba_cache(fn)
            if cache is None:
                cache = _temp_cache(fn)
                _FALLBACK[fn.__qualname__] = "none" if cache is None else str(temp_cache_dir())
                if cache is None and list(_FALLBACK.values()).count("none") == 1:
                    warnings.warn("catenary_pin: no writable cache folder for numba (set "
                                  "NUMBA_CACHE_DIR); the kernels compile in every process",
                                  RuntimeWarning, stacklevel=2)
            if cache is not None:
                disp._cache = cache
        KERNELS.append(disp)
        return disp
    return wrap


def _name(py_func) -> str:
    return f"{py_func.__module__.removeprefix('catenary_pin.')}.{py_func.__qualname__}"


def cached(disp) -> bool:
    """Whether the cache holds a current entry (any signature) for the kernel ``disp``."""
    cache = getattr(disp, "_cache", None)
    files = getattr(cache, "_cache_file", None)
    return files is not None and bool(files._load_index())


def missing(files: set | None = None) -> list:
    """The registered kernels (of the source ``files``, all when None) with no current cache
    entry."""
    return [d for d in KERNELS if isinstance(d, Dispatcher) and not cached(d)
            and (files is None or inspect.getfile(d.py_func) in files)]


def _related_files(py_func) -> set:
    """The source file of ``py_func`` and, recursively, those of the kernels it calls."""
    files, todo = set(), [py_func]
    while todo:
        f = todo.pop()
        path = inspect.getfile(f)
        if path in files:
            continue
        files.add(path)
        same = [d.py_func for d in KERNELS if isinstance(d, Dispatcher)
                and inspect.getfile(d.py_func) == path]
        todo.extend(c.py_func for g in same for c in _callees(g))
    return files


class _Progress:
    """The compile messages: announced once per process, a line per compiled kernel, and a
    line every :data:`TICK_S` seconds while a kernel still compiles."""

    def __init__(self):
        self.lock = threading.Lock()
        self.active: list = []  # (cache, start time), nested compiles last
        self.t0 = None
        self.count = 0
        self.last = 0.0
        self.enabled = os.environ.get("CATENARY_PIN_COMPILE_MESSAGES", "1") != "0"

    def _say(self, text: str) -> None:
        self.last = time.perf_counter()
        if self.enabled:
            print(f"catenary_pin: {text}", file=sys.stderr, flush=True)

    def start(self, cache) -> None:
        with self.lock:
            now = time.perf_counter()
            if self.t0 is None:
                self.t0 = now
                n = max(1, len(missing(_related_files(cache._py_func))))
                self._say(f"compiling kernels for this machine (once, about "
                          f"{n * SECONDS_PER_KERNEL:.0f} s) ...")
                threading.Thread(target=self._tick, name="catenary_pin-compile-progress",
                                 daemon=True).start()
            self.active.append((cache, now))

    def done(self, cache) -> None:
        with self.lock:
            for k in range(len(self.active) - 1, -1, -1):
                if self.active[k][0] is cache:
                    _, began = self.active.pop(k)
                    self.count += 1
                    now = time.perf_counter()
                    self._say(f"  compiled {_name(cache._py_func)} ({now - began:.1f} s; "
                              f"{self.count} kernels, {now - self.t0:.0f} s so far)")
                    break

    def _tick(self) -> None:
        while True:
            time.sleep(0.5)
            with self.lock:
                now = time.perf_counter()
                if self.active and now - self.last >= TICK_S:
                    cache, began = self.active[-1]
                    self._say(f"  still compiling {_name(cache._py_func)} ({now - began:.0f} s; "
                              f"{now - self.t0:.0f} s so far)")


PROGRESS = _Progress()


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
