"""When a solver switches from its numpy path to its compiled kernel.

A compiled kernel costs seconds to compile, once per machine (numba's cache keeps it), and
seconds more under load; its numpy twin gives the same answers at about a millisecond a solve
(S-R-S full pose). A short run, such as ``python -m catenary_pin.track ellipse`` (241 solves,
0.3 s on the numpy path against about 10 s of compiling), is better off not compiling at all, and
a long run should compile once. So a solver uses its kernel:

* ``compile="auto"`` (the default): at once when every entry point of the kernel is current in
  this machine's cache (after ``python -m catenary_pin._numba_warm``, which the bootstrap runs,
  or after any earlier run that compiled it); otherwise once the numpy path has spent, on the
  solves of this process, as long as the compile is estimated to take (rent, then buy). The
  total time is then never more than about twice that of the better choice made in hindsight,
  and a run that stays short never compiles;
* ``"eager"``: from the first solve (benchmarks, batch jobs, the warm-up);
* ``"never"``: the numpy path only.

``CATENARY_PIN_COMPILE`` (one of the three names) sets the process's default. The answers do not
depend on the choice: both paths solve the same problem and every success is confirmed by the
same Pinocchio FK check.
"""

from __future__ import annotations

import math
import os
import threading
from collections.abc import Callable, Sequence

from catenary_pin.errors import InvalidArgumentError

MODES = ("auto", "eager", "never")
ENV = "CATENARY_PIN_COMPILE"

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
    they add up to the compile estimate."""

    def __init__(self, mode: str, entries: Sequence, make: Callable[[], object]):
        self.mode = check_mode(mode)
        self.entries = tuple(entries)
        self.make = make
        self.key = ",".join(sorted(f"{k.py_func.__module__}.{k.py_func.__qualname__}"
                                   for k in self.entries))
        self.budget = math.inf  # compile seconds to rent before buying (mode "auto")

    def start(self):
        """The kernel now (``eager``, or ``auto`` with a current cache), else None."""
        if self.mode == "never":
            return None
        if self.mode == "eager":
            return self.make()
        from catenary_pin import _numba_cache as registry

        registry.materialize()
        if all(registry.cached(k) for k in self.entries):
            return self.make()
        with _LOCK:
            if _SPENT.get(self.key) == math.inf:  # another solver of this process compiled it
                return self.make()
        self.budget = registry.compile_estimate(self.entries)
        return None

    @property
    def pending(self) -> bool:
        return self.mode == "auto" and self.budget < math.inf

    def charge(self, seconds: float):
        """Add a numpy solve's ``seconds``; the kernel once the rent reaches the budget (and
        from then on for every solver of this process), else None."""
        with _LOCK:
            spent = _SPENT.get(self.key, 0.0) + seconds
            if spent < self.budget:
                _SPENT[self.key] = spent
                return None
            _SPENT[self.key] = math.inf
        self.budget = math.inf
        return self.make()


def spent(entries: Sequence) -> float:
    """The seconds the numpy twin of the kernel group ``entries`` has spent in this process
    (``inf`` once it is compiled); for tests and tools."""
    key = ",".join(sorted(f"{k.py_func.__module__}.{k.py_func.__qualname__}" for k in entries))
    with _LOCK:
        return _SPENT.get(key, 0.0)
