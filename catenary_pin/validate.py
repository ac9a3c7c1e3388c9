"""Input checks shared by the public entry points; each failure names the argument."""

from __future__ import annotations

import math
import numbers
from typing import Any

import numpy as np
from numpy.typing import NDArray

from catenary_pin.errors import InvalidArgumentError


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


def real_array(value, name: str, what: str = "vector") -> np.ndarray:
    """``value`` as a float array, refusing what numpy would convert silently: strings (numeric
    or not), bools and complex numbers (their imaginary part would be dropped)."""
    if isinstance(value, (str, bytes, bool, np.bool_)) or value is None:
        raise InvalidArgumentError(name, f"expected a numeric {what}, got {type(value).__name__}")
    try:
        raw = np.asarray(value)
    except (TypeError, ValueError, OverflowError) as e:
        raise InvalidArgumentError(name, f"not a numeric {what} ({e})") from None
    kind = raw.dtype.kind
    if kind == "O":  # mixed Python objects: look at each entry
        for x in raw.ravel():
            if isinstance(x, (str, bytes, bool, np.bool_, complex, np.complexfloating)):
                kind = "b" if isinstance(x, (bool, np.bool_)) else "c" if isinstance(
                    x, (complex, np.complexfloating)) else "U"
                break
    if kind in "US":
        raise InvalidArgumentError(name, f"expected a numeric {what}, got strings")
    if kind == "b" or (isinstance(value, (list, tuple)) and _has_bool(value)):
        raise InvalidArgumentError(name, f"expected a numeric {what}, got bools")
    if kind == "c":
        raise InvalidArgumentError(name, f"expected a real {what}, got complex numbers")
    try:
        return np.asarray(raw, dtype=float)
    except (TypeError, ValueError, OverflowError) as e:
        raise InvalidArgumentError(name, f"not a numeric {what} ({e})") from None


def _has_bool(value) -> bool:
    return any(isinstance(x, (bool, np.bool_)) or (isinstance(x, (list, tuple)) and _has_bool(x))
               for x in value)


_F64 = np.dtype(np.float64)


def all_finite(a: np.ndarray) -> bool:
    """Whether every entry of the float array ``a`` is finite (a finite sum says so at once; a
    sum that overflows or is NaN is checked entry by entry)."""
    return math.isfinite(float(np.sum(a))) or bool(np.all(np.isfinite(a)))


def as_vector(value, name: str, *dims: int) -> np.ndarray:
    """A finite float vector whose length is one of ``dims``."""
    if (type(value) is np.ndarray and value.dtype == _F64 and value.ndim == 1
            and value.shape[0] in dims):
        # A float64 vector already: a finite sum means finite values (the common case, cheaply;
        # a sum that overflows goes the long way).
        if math.isfinite(float(value.sum())):
            return value
    v = real_array(value, name)
    if v.ndim != 1 or v.shape[0] not in dims:
        want = " or ".join(str(d) for d in dims)
        raise InvalidArgumentError(name, f"expected a vector of length {want}, got shape {v.shape}")
    if not np.all(np.isfinite(v)):
        raise InvalidArgumentError(name, "contains NaN or infinite values")
    return v


def as_field(value, name: str, *dims: int) -> np.ndarray:
    """A field vector: finite and not zero (a zero field makes every stretched chain optimal, so
    the node problem has no unique answer)."""
    v = as_vector(value, name, *dims)
    if not np.any(v):
        raise InvalidArgumentError(name, "is zero: a zero field has no unique optimum; give a "
                                   "direction (nodes are pulled along minus the field)")
    return v


def as_position(value, name: str, planar_dim: int) -> np.ndarray:
    return as_vector(value, name, *sorted({planar_dim, 3}))


def as_rotation(value, name: str, tol: float = 1e-6, project: bool = True) -> np.ndarray:
    """A proper rotation matrix (orthonormal to ``tol``, determinant +1), projected onto SO(3)
    unless ``project`` is False (a stored shape keeps the numbers it was given)."""
    R = real_array(value, name, "3x3 rotation matrix")
    if R.shape != (3, 3):
        raise InvalidArgumentError(name, f"expected a 3x3 rotation matrix, got shape {R.shape}")
    if not np.all(np.isfinite(R)):
        raise InvalidArgumentError(name, "contains NaN or infinite values")
    dev = float(np.abs(R.T @ R - np.eye(3)).max())
    if dev > tol:
        raise InvalidArgumentError(name, f"not orthonormal (|R^T R - I| = {dev:.3g})")
    if np.linalg.det(R) < 0:
        raise InvalidArgumentError(name, "determinant is -1: a reflection, not a rotation")
    if not project:
        return R
    # Re-orthonormalise so that downstream algebra sees an exact rotation.
    u, _, vt = np.linalg.svd(R)
    return u @ vt




def as_array(value: Any, argument: str, shape: tuple[int | None, ...]) -> NDArray[np.float64]:
    """``value`` as a finite float array of the given shape (``None`` = any length)."""
    arr = np.array(real_array(value, argument, "array"), dtype=float)
    wrong = arr.ndim != len(shape) or any(
        s is not None and s != n for s, n in zip(shape, arr.shape, strict=True)
    )
    if wrong:
        want = "(" + ", ".join("k" if s is None else str(s) for s in shape) + ")"
        raise InvalidArgumentError(argument, f"expected shape {want}, got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise InvalidArgumentError(argument, "contains NaN or infinite values")
    return arr


def real_number(value: Any, argument: str) -> float:
    """``value`` as a float when it is a real number (a 0-d real array too); NaN and inf pass, a
    bool or a string (``float("1")`` would take it) does not."""
    if isinstance(value, bool | np.bool_):
        raise InvalidArgumentError(argument, "expected a number, got a bool")
    if isinstance(value, np.ndarray) and value.ndim == 0 and value.dtype.kind in "iuf":
        value = value.item()
    if not isinstance(value, numbers.Real):
        raise InvalidArgumentError(argument, f"expected a number, got {value!r}")
    try:
        return float(value)
    except (TypeError, ValueError, OverflowError):
        raise InvalidArgumentError(argument, f"expected a number, got {value!r}") from None


def finite(value: Any, argument: str) -> float:
    """``value`` as a float when it is a finite real number (:func:`real_number`)."""
    x = real_number(value, argument)
    if not math.isfinite(x):
        raise InvalidArgumentError(argument, f"must be finite, got {x}")
    return x


def positive(value: Any, argument: str, allow_zero: bool = False) -> float:
    """``value`` as a finite float above 0 (or at 0, with ``allow_zero``)."""
    x = finite(value, argument)
    if x < 0 or (x == 0 and not allow_zero):
        raise InvalidArgumentError(argument, f"must be {'>= 0' if allow_zero else '> 0'}, got {x}")
    return x


def frozen(arr: NDArray[np.float64]) -> NDArray[np.float64]:
    arr = np.array(arr, dtype=float)
    arr.flags.writeable = False
    return arr


def as_points(value: Any, argument: str, minimum: int = 1) -> NDArray[np.float64]:
    """An ``(m, dim)`` array of at least ``minimum`` points, dim 2 or 3."""
    arr = as_array(value, argument, (None, None))
    if arr.shape[1] not in (2, 3):
        raise InvalidArgumentError(argument, f"points must be 2-D or 3-D, got dim {arr.shape[1]}")
    if arr.shape[0] < minimum:
        what = "one point" if minimum == 1 else f"{minimum} points (a chain with a link)"
        raise InvalidArgumentError(argument, f"needs at least {what}, got {arr.shape[0]}")
    return arr


def embed3(p: NDArray[np.float64]) -> NDArray[np.float64]:
    """Pad 2-D points with ``z = 0`` (works on a point or on an array of points)."""
    if p.shape[-1] == 3:
        return p
    return np.concatenate([p, np.zeros(p.shape[:-1] + (1,))], axis=-1)


def as_int(name: str, value, minimum: int) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < minimum:
        raise InvalidArgumentError(name, f"expected an integer >= {minimum}, got {value!r}")
    return int(value)


def as_choice(name: str, value, choices) -> str:
    if value not in choices:
        raise InvalidArgumentError(name, f"must be one of {', '.join(choices)}; got {value!r}")
    return value


def as_point(name: str, value) -> np.ndarray:
    try:
        p = np.array(value, dtype=float)
    except (TypeError, ValueError, OverflowError):
        raise InvalidArgumentError(name, f"expected 3 numbers, got {value!r}") from None
    if p.shape != (3,) or not np.all(np.isfinite(p)):
        raise InvalidArgumentError(name, f"expected 3 finite numbers, got {value!r}")
    return p


_F64 = np.dtype(np.float64)


def kernel_pose(position, rotation=None) -> tuple[np.ndarray, np.ndarray | None] | None:
    """A compiled path's target as float64 C-order arrays, a position (3,) and, unless None, a
    rotation (3, 3) (Pinocchio's SE3.rotation, column-major, is copied); None for anything else,
    which the general path validates and names. A few attribute tests, no conversion: the
    compiled full poses run in microseconds."""
    if not (type(position) is np.ndarray and position.dtype is _F64
            and position.shape == (3,)):
        return None
    if position.strides != (8,):
        position = np.ascontiguousarray(position)
    if rotation is None:
        return position, None
    if not (type(rotation) is np.ndarray and rotation.dtype is _F64
            and rotation.shape == (3, 3)):
        return None
    if rotation.strides != (24, 8):
        rotation = np.ascontiguousarray(rotation)
    return position, rotation
