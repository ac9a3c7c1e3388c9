"""Joint angles against joint limits: 2 pi shifts, nearest equivalents, range checks."""

from __future__ import annotations

import numpy as np

from catenary_pin.geometry import TWO_PI


def nearest_equivalent(angles, ref, lo, hi, revolute=None):
    """Shift each angle by multiples of 2 pi: inside the limits if possible, nearest to ``ref``.

    Entries where ``revolute`` is False (prismatic joints) are left as they are."""
    a = np.asarray(angles, dtype=float)  # (n,) or a stack (k, n)
    ref = np.asarray(ref, dtype=float)
    k0 = np.round((ref - a) / TWO_PI)
    shifts = np.array([-1.0, 0.0, 1.0]).reshape((3,) + (1,) * a.ndim)
    c = a[None] + (k0[None] + shifts) * TWO_PI
    inside = (c >= lo - 1e-9) & (c <= hi + 1e-9)
    # Prefer inside the limits, then nearest to ref.
    key = np.where(inside, 0.0, 1e9) + np.abs(c - ref)
    out = np.take_along_axis(c, np.argmin(key, axis=0)[None], axis=0)[0]
    if revolute is not None:
        out = np.where(revolute, out, a)
    return out


def within(angles: np.ndarray, lo: np.ndarray, hi: np.ndarray, tol: float = 1e-9) -> bool:
    return bool(((angles >= lo - tol) & (angles <= hi + tol)).all())
