"""When a solver switches from its numpy path to its compiled kernel.

A compiled kernel costs seconds to compile, once per machine (numba's cache keeps it), and
seconds more under load; its numpy twin gives the same answers at about a millisecond a solve
(S-R-S full pose). A short run, such as ``python -m catenary_pin.track ellipse`` (241 solves,
0.3 s on the numpy path against about 10 s of compiling), is better off not compiling at all, and
a long run should compile once. So a solver uses its kernel:

* ``compile="auto"`` (the default): once the numpy path has spent, on the solves of this
  process, as long as switching would cost (rent, then buy). Switching costs importing numba
  and loading the kernels when this machine's cache holds them (about :data:`LOAD_S`; after
  ``python -m catenary_pin._numba_warm``, which the bootstrap runs, or any earlier run that
  compiled them), and compiling them when it does not (the compile messages' estimate, tens of
  seconds). The total time is then never more than about twice that of the better choice made
  in hindsight: a run that stays short never touches numba, a long one switches once;
* ``"eager"``: from the first solve (benchmarks, batch jobs, the warm-up);
* ``"never"``: the numpy path only.

``CATENARY_PIN_COMPILE`` (one of the three names) sets the process's default. Both paths solve
the same problem by the same rules (``tests/test_compile_policy.py`` compares their answers), and
every success is confirmed by the same Pinocchio FK check.
"""

from __future__ import annotations

import math
import os
import threading
from collections.abc import Callable, Sequence

from catenary_pin.errors import InvalidArgumentError

MODES = ("auto", "eager", "never")
ENV = "CATENARY_PIN_COMPILE"

# The numpy time after which a solver looks at the cache: about what importing numba and loading
# the full-pose kernels from the cache take (0.4 + 0.45 s, 2-core machine, unloaded).
LOAD_S = 0.8

_SPENT: dict[str, float] = {}  # per kernel group: seconds its numpy twin has spent, process-wide
_LOCK = threading.Lock()


def default_mode() -> str:
    """The process's default mode: ``CATENARY_PIN_COMPILE`` if set, else ``"auto"``."""
    mode = os.environ.get(ENV, "auto").strip().lower() or "auto"
    if mode not in MODES:
        raise InvalidArgumentError(ENV, f"must be one of {', '.join(MODES)}, got {mode!r}")
    return mode


def check_mode(mode) -> str:
    """``mode`` checked (None: the process default)."""
    if mode is None:
        return default_mode()
    if not isinstance(mode, str) or mode not in MODES:
        raise InvalidArgumentError("compile", f"must be one of {', '.join(map(repr, MODES))} "
                                   f"or None, got {mode!r}")
    return mode


class CompilePolicy:
    """The switch of one solver's kernel (the module docstring says when it happens).

    ``entries``: the kernels the compiled path calls first (their cache entries decide whether
    it is current); ``make``: builds the solver's kernel object (compiling happens on its first
    call). :meth:`start` gives the kernel at once or None; while it is None, :meth:`charge`
    takes the seconds of each solve that the kernel would have served and gives the kernel once
    they add up to the cost of switching."""

    def __init__(self, mode: str, entries: Sequence, make: Callable[[], object]):
        self.mode = check_mode(mode)
        self.entries = tuple(entries)
        self.make = make
        self.key = ",".join(sorted(f"{k.py_func.__module__}.{k.py_func.__qualname__}"
                                   for k in self.entries))
        self.budget = math.inf  # seconds to rent before buying (mode "auto")
        self.looked = True  # whether the cache was looked at

    def start(self):
        """The kernel now (``eager``, or once this process has switched), else None."""
        if self.mode == "never":
            return None
        if self.mode == "auto":
            with _LOCK:
                if _SPENT.get(self.key) != math.inf:
                    self.budget, self.looked = LOAD_S, False
                    return None
        return self.make()

    @property
    def pending(self) -> bool:
        return self.mode == "auto" and self.budget < math.inf

    def charge(self, seconds: float):
        """Add a numpy solve's ``seconds``; the kernel once the rent reaches the cost of
        switching (and from then on for every solver of this process), else None."""
        with _LOCK:
            spent = _SPENT.get(self.key, 0.0) + seconds
            if spent != math.inf:
                _SPENT[self.key] = spent
        if spent < self.budget:
            return None
        if spent != math.inf and not self.looked:  # loading, or compiling?
            from catenary_pin import _numba_cache as registry

            self.looked = True
            registry.materialize()
            if not all(registry.cached(k) for k in self.entries):
                self.budget = registry.compile_estimate(self.entries)
                if spent < self.budget:
                    return None
        with _LOCK:
            _SPENT[self.key] = math.inf
        self.budget = math.inf
        return self.make()


def spent(entries: Sequence) -> float:
    """The seconds the numpy twin of the kernel group ``entries`` has spent in this process
    (``inf`` once it is compiled); for tests and tools."""
    key = ",".join(sorted(f"{k.py_func.__module__}.{k.py_func.__qualname__}" for k in entries))
    with _LOCK:
        return _SPENT.get(key, 0.0)
