"""What :mod:`catenary_pin._numba_cache` needs numba for: cache locators with dependency stamps,
a cache that reports its misses, and the compile messages (imported with numba, on the first
call of a kernel; the module docstring of :mod:`catenary_pin._numba_cache` says why)."""

from __future__ import annotations

import hashlib
import inspect
import os
import sys
import threading
import time
import types

from numba.core import caching, errors
from numba.core import types as nbtypes
from numba.core.dispatcher import Dispatcher
from numba.core.registry import CPUDispatcher


class _Registry:
    """catenary_pin._numba_cache, bound by it (:func:`bind`): this module does not import it,
    which imports this one."""

    module = None

    def __getattr__(self, name):
        return getattr(type(self).module, name)


registry = _Registry()


def bind(module) -> None:
    _Registry.module = module

# compile seconds per source line of a kernel, 2-core machine, unloaded: the full-pose path (515
# lines) took 17 s, the planar chain's (768 lines) 45 s; the first message's estimate
SECONDS_PER_LINE = 0.045
TICK_S = 4.0  # at most this long without a line while a kernel compiles


def file_hash(path: str) -> bytes:
    with open(path, "rb") as f:
        return hashlib.sha256(f.read()).digest()


def is_kernel(obj) -> bool:
    return isinstance(obj, (Dispatcher, registry.Kernel))


def callees(fn) -> list:
    """The kernels of other source files that ``fn`` names (globals, or ``module.attr``),
    directly or through the kernels of its own file that it names, recursively: a kernel that
    reaches another file's kernel only through a helper of its own file keeps a compiled copy
    of it too (searched_pose.solve_searched_w reached six_r_candidates.raw_candidates through
    three helpers, and kept a stale copy after raw_candidates changed)."""
    own = inspect.getfile(fn)
    out, seen, todo = {}, set(), [fn]
    while todo:
        f = todo.pop()
        if f in seen:
            continue
        seen.add(f)
        names = set(f.__code__.co_names)
        for name in sorted(names):
            obj = f.__globals__.get(name)
            cands = ([getattr(obj, n, None) for n in sorted(names)]
                     if isinstance(obj, types.ModuleType) else [obj])
            for c in cands:
                if not is_kernel(c):
                    continue
                if inspect.getfile(c.py_func) != own:
                    out.setdefault(id(c), c)
                else:
                    todo.append(c.py_func)
    return list(out.values())


def _stamp_of(kernel) -> object:
    disp = registry.dispatcher_of(kernel)
    loc = getattr(getattr(getattr(disp, "_cache", None), "_impl", None), "locator", None)
    return loc.get_source_stamp() if loc is not None else file_hash(inspect.getfile(
        kernel.py_func))


def dependency_stamp(fn, extra=None) -> tuple:
    deps = tuple(sorted((f"{c.py_func.__module__}.{c.py_func.__qualname__}", _stamp_of(c))
                        for c in callees(fn)))
    return deps if extra is None else (deps, extra())


class _Stamped:
    """Locator mixin: the source stamp also holds the callees' stamps (and a kernel module's
    own ``stamp=``)."""

    extra = None

    @classmethod
    def from_function(cls, py_func, py_file):
        self = super().from_function(py_func, py_file)
        if self is not None:
            self._deps = dependency_stamp(py_func, cls.extra)
        return self

    def get_source_stamp(self):
        return super().get_source_stamp(), self._deps


class NonLiteralDispatcher(CPUDispatcher):
    """A kernel called from another kernel compiles for its arguments' plain types.

    numba types a constant argument (``f(x, 0)``, or a counter's first value ``m = 0`` while
    type inference is still going) as ``Literal[int](0)`` and compiles the callee once more for
    it: a copy per constant. Over ``_numba_warm --all`` that made 27 kernels compile 2-21 times,
    and the warm-up took 178 s on an empty cache against 145 s without the copies. As numba does
    for a call from Python, the plain types are tried first and the literal ones only where those
    do not compile."""

    def get_call_template(self, args, kws):
        plain = tuple(nbtypes.unliteral(a) for a in args)
        plain_kws = {k: nbtypes.unliteral(v) for k, v in kws.items()}
        if plain == tuple(args) and plain_kws == kws:
            return super().get_call_template(args, kws)
        try:
            return super().get_call_template(plain, plain_kws)
        except errors.TypingError:
            return super().get_call_template(args, kws)


class TempLocator(caching.UserWideCacheLocator):
    """The package's folder in the temporary directory (step 4 of the cache places)."""

    def __init__(self, func, py_file):
        super().__init__(func, py_file)
        self._cache_path = str(registry.temp_cache_dir() / self.get_suitable_cache_subpath(
            py_file))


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


def cache_with(locators, py_func, extra=None):
    """A reporting cache at the first of ``locators`` that takes ``py_func``, or None."""
    stamped = [type(f"Stamped{c.__name__}", (_Stamped, c), {"extra": extra}) for c in locators]
    impl = type("Impl", (caching.CompileResultCacheImpl,), {"_locator_classes": stamped})
    cls = type("Cache", (_ReportingCache,), {"_impl_class": impl})
    try:
        return cls(py_func)
    except RuntimeError:  # "cannot cache function ...: no locator available"
        return None


def numba_locators() -> list:
    return list(caching.CacheImpl._locator_classes)


def _name(py_func) -> str:
    return f"{py_func.__module__.removeprefix('catenary_pin.')}.{py_func.__qualname__}"


def _lines(py_func) -> int:
    try:
        return len(inspect.getsourcelines(py_func)[0])
    except (OSError, TypeError):
        return 20


def reachable(py_func) -> list:
    """The kernels that compiling ``py_func`` compiles: itself and, recursively, the kernels it
    names (same file or not)."""
    by_func = {k.py_func: k for k in registry.KERNELS}
    seen, todo = {}, [py_func]
    while todo:
        f = todo.pop()
        if f in seen:
            continue
        seen[f] = by_func.get(f)
        names = set(f.__code__.co_names)
        for name in names:
            obj = f.__globals__.get(name)
            cands = ([getattr(obj, n, None) for n in names]
                     if isinstance(obj, types.ModuleType) else [obj])
            todo.extend(c.py_func for c in cands if is_kernel(c))
    return [k for k in seen.values() if k is not None]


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
                lines = sum(_lines(k.py_func) for k in reachable(cache._py_func)
                            if not registry.cached(k))
                self._say(f"compiling kernels for this machine (once, about "
                          f"{max(1.0, lines * SECONDS_PER_LINE):.0f} s) ...")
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
                    if self.active and now - self.last < TICK_S / 2:
                        break  # a callee, shortly after the last line: the next line counts it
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
