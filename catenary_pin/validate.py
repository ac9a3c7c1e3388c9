"""Input checks shared by the public entry points; each failure names the argument."""

from __future__ import annotations

import math
import numbers

import numpy as np

from .errors import InvalidArgumentError


def finite_real(value) -> float | None:
    """``value`` as a float when it is a real number (not a bool) with a finite float value,
    else None (``10**400`` included: it has no float)."""
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        return None
    try:
        v = float(value)
    except (TypeError, ValueError, OverflowError):
        return None
    return v if math.isfinite(v) else None


def as_vector(value, name: str, *dims: int) -> np.ndarray:
    """A finite float vector whose length is one of ``dims``."""
    if isinstance(value, (str, bytes)) or value is None:
        raise InvalidArgumentError(name, f"expected a numeric vector, got {type(value).__name__}")
    try:
        v = np.asarray(value, dtype=float)
    except (TypeError, ValueError, OverflowError) as e:
        raise InvalidArgumentError(name, f"not a numeric vector ({e})") from None
    if v.ndim != 1 or v.shape[0] not in dims:
        want = " or ".join(str(d) for d in dims)
        raise InvalidArgumentError(name, f"expected a vector of length {want}, got shape {v.shape}")
    if not np.all(np.isfinite(v)):
        raise InvalidArgumentError(name, "contains NaN or infinite values")
    return v


def as_position(value, name: str, planar_dim: int) -> np.ndarray:
    return as_vector(value, name, *sorted({planar_dim, 3}))


def as_rotation(value, name: str, tol: float = 1e-6) -> np.ndarray:
    """A proper rotation matrix (orthonormal to ``tol``, determinant +1)."""
    if isinstance(value, (str, bytes)) or value is None:
        raise InvalidArgumentError(name,
                                   f"expected a 3x3 rotation matrix, got {type(value).__name__}")
    try:
        R = np.asarray(value, dtype=float)
    except (TypeError, ValueError, OverflowError) as e:
        raise InvalidArgumentError(name, f"not a numeric matrix ({e})") from None
    if R.shape != (3, 3):
        raise InvalidArgumentError(name, f"expected a 3x3 rotation matrix, got shape {R.shape}")
    if not np.all(np.isfinite(R)):
        raise InvalidArgumentError(name, "contains NaN or infinite values")
    dev = float(np.abs(R.T @ R - np.eye(3)).max())
    if dev > tol:
        raise InvalidArgumentError(name, f"not orthonormal (|R^T R - I| = {dev:.3g})")
    if np.linalg.det(R) < 0:
        raise InvalidArgumentError(name, "determinant is -1: a reflection, not a rotation")
    # Re-orthonormalise so that downstream algebra sees an exact rotation.
    u, _, vt = np.linalg.svd(R)
    return u @ vt


def as_halfspaces(value) -> list[tuple[np.ndarray, float]]:
    """Half-spaces as ``(normal, offset)`` pairs meaning ``normal . x <= offset``.

    Accepts objects with ``normal`` and ``offset`` attributes, or pairs.
    """
    if value is None:
        return []
    if hasattr(value, "normal") and hasattr(value, "offset"):
        raise InvalidArgumentError("halfspaces", "expected a list of half-spaces, got one "
                                   "half-space (wrap it in a list)")
    if isinstance(value, (str, bytes)) or not hasattr(value, "__iter__"):
        raise InvalidArgumentError("halfspaces", f"expected a list of (normal, offset), got "
                                   f"{type(value).__name__}")
    out = []
    for k, h in enumerate(value):
        if hasattr(h, "normal") and hasattr(h, "offset"):
            n, o = h.normal, h.offset
        else:
            try:
                n, o = h
            except (TypeError, ValueError, OverflowError):
                raise InvalidArgumentError(f"halfspaces[{k}]",
                                           "expected (normal, offset)") from None
        n = as_vector(n, f"halfspaces[{k}].normal", 2, 3)
        norm = np.linalg.norm(n)
        if norm < 1e-12:
            raise InvalidArgumentError(f"halfspaces[{k}].normal", "is zero")
        try:
            o = float(o)
        except (TypeError, ValueError, OverflowError):
            raise InvalidArgumentError(f"halfspaces[{k}].offset", "not a number") from None
        if not np.isfinite(o):
            raise InvalidArgumentError(f"halfspaces[{k}].offset", "is not finite")
        out.append((n / norm, o / norm))
    return out
