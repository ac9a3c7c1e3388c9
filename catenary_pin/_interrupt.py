"""Ctrl-C while a command line of the package is still importing: one line, status 130.

``python -m catenary_pin.track`` imports the package (numpy, Pinocchio, SciPy: seconds on a loaded
machine) before the command's ``main`` runs, so a Ctrl-C in that time would print a
``KeyboardInterrupt`` traceback from deep inside an import. The package's ``__init__`` imports this
module first, which calls :func:`guard_imports`: when this process *is* one of the guarded commands
(``python -m MODULE`` in ``sys.orig_argv``, or a console script of that name), SIGINT and SIGTERM
end it at once with one line on stderr and status 130 or 143; nothing has been written yet, so
there is nothing to clean up. The command's ``main`` calls :func:`release` on entry, which puts
Python's own handlers back (SIGINT raises ``KeyboardInterrupt`` again, so that ``finally`` blocks
remove temporary files), and handles the signals itself. Imported as a library, the package changes
no signal handler. Only the standard library is imported here.
"""

from __future__ import annotations

import os
import signal
import sys

#: Modules run by ``python -m`` and console scripts whose ``main`` calls :func:`release`, with
#: the program name their messages use. The commands live in :mod:`catenary_pin.cli`; these are
#: their entry points (``catenary_pin/track/__main__.py``, ``catenary_pin/reach/__main__.py``
#: and the console scripts of ``pyproject.toml``, all calling ``catenary_pin.cli.*.main``).
COMMANDS = {
    "catenary_pin.track": "python -m catenary_pin.track",
    "catenary_pin.reach": "reach",
}
SCRIPTS = {"catenary-track": "python -m catenary_pin.track", "catenary-reach": "reach"}

_previous: dict[int, object] = {}


def command_name(orig_argv: list[str] | None = None) -> str | None:
    """The guarded command this process runs (its program name), or None."""
    argv = list(getattr(sys, "orig_argv", []) if orig_argv is None else orig_argv)
    i = 1
    while i < len(argv):
        a = argv[i]
        if a == "-m":
            return COMMANDS.get(argv[i + 1]) if i + 1 < len(argv) else None
        if a.startswith("-m"):  # python -mcatenary_pin.track
            return COMMANDS.get(a[2:])
        if a in ("-X", "-W"):  # options with a separate value
            i += 2
            continue
        if a == "-c" or a == "-" or not a.startswith("-"):  # a script or -c: not ``-m``
            break
        i += 1
    script = os.path.basename(sys.argv[0]) if sys.argv else ""
    return SCRIPTS.get(script.removesuffix(".exe"))


def guard_imports() -> None:
    """Install the early handlers when this process runs a guarded command (else nothing)."""
    prog = command_name()
    if prog is None or _previous:
        return

    def early(signum, frame):
        word = "interrupted" if signum == signal.SIGINT else "terminated"
        os.write(2, f"{prog}: {word}\n".encode())
        os._exit(130 if signum == signal.SIGINT else 143)

    try:
        for s in (signal.SIGINT, signal.SIGTERM):
            _previous[s] = signal.signal(s, early)
    except ValueError:  # not the main thread: leave the handlers alone
        _previous.clear()


def release() -> None:
    """Give the signals back to Python's own handlers (the command handles them from here)."""
    while _previous:
        s, handler = _previous.popitem()
        signal.signal(s, handler)


_pending = [False]


def on_sigint(signum, frame):
    """A command's SIGINT handler: Python's own (``KeyboardInterrupt``), and a flag that the
    command's waiting loops read (:func:`pending`). Python runs a handler between any two
    bytecodes of the main thread, so the ``KeyboardInterrupt`` can be raised inside a garbage
    collector callback or a ``__del__``, where Python prints "Exception ignored" and drops it
    (Dask's ``GCDiagnosis`` callback did, in a map run whose Ctrl-C was then lost): the flag
    is not dropped."""
    _pending[0] = True
    raise KeyboardInterrupt


def pending() -> bool:
    """Whether a command's Ctrl-C was received (:func:`on_sigint`), raised or not."""
    return _pending[0]


def clear() -> None:
    """A command's run starts with no Ctrl-C received."""
    _pending[0] = False


def handle_sigint() -> None:
    """For a command's ``main``: no Ctrl-C received yet; SIGINT goes to :func:`on_sigint`; and a
    ``KeyboardInterrupt`` that Python drops after it prints nothing (the command reports the
    interruption in its one line). ``ValueError`` outside the main thread."""
    signal.signal(signal.SIGINT, on_sigint)
    clear()
    previous = sys.unraisablehook

    def hook(unraisable):
        if not (isinstance(unraisable.exc_value, KeyboardInterrupt) and _pending[0]):
            previous(unraisable)

    sys.unraisablehook = hook


guard_imports()
