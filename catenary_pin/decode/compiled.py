"""The decorator and the result codes of the compiled S-R-S kernels (:mod:`catenary_pin.decode`).

Every kernel module of the full-pose path (:data:`KERNEL_MODULES`) is compiled with :func:`jit`:
``numba.njit(nogil=True)`` cached on disk (:mod:`catenary_pin._numba_cache`). numba keys a
cached function on its own source file only, while a kernel compiles its callees from the other
modules into itself: a change to a callee would leave the caller's cached code stale. So every
kernel here is keyed on the stamps (modification time, size) of all the kernel modules together:
a change to any of them recompiles them all, as it did when they were one file.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from catenary_pin._numba_cache import jit as _cached_jit

FOUND = 0  # a branch inside the limits; angles valid
UNREACHABLE = 1  # |W - S| outside [|r1 - r2|, r1 + r2]
SINGULAR = 2  # degenerate geometry: the general path decides
LIMITS = 3  # no branch inside the limits on the scanned circle (nor on the limit boundary)
UNCHECKED = 4  # not finite, or not a rotation to 1e-12: the general path validates the input
BOUNDARY = 5  # a configuration on the joint-limit boundary, clipped: the FK check decides

_EYE = np.eye(3)  # a placeholder attitude for position targets

KERNEL_MODULES = ("compiled", "vec", "euler", "branches", "scan", "boundary", "pose", "wrists",
                  "chunks")
_HERE = Path(__file__).resolve().parent


def source_stamp() -> tuple:
    """The stamps of every kernel module, the cache key of each kernel."""
    out = []
    for name in KERNEL_MODULES:
        try:
            st = os.stat(_HERE / f"{name}.py")
            out.append((name, st.st_mtime, st.st_size))
        except OSError:  # pragma: no cover - an installed package without one of its sources
            out.append((name, None, None))
    return tuple(out)


def jit(fn):
    """``numba.njit(nogil=True, fastmath=False)`` with numba's disk cache, keyed on
    :func:`source_stamp`."""
    return _cached_jit(nogil=True, fastmath=False, stamp=source_stamp)(fn)
