"""Planar chains (and the planar stage of the arm on a cart): node points to joint angles.

Link :math:`i` turns by the sum of the joints before it, so
:math:`q_i = s_i[(\\varphi_i - \\varphi^0_i) - (\\varphi_{i-1} - \\varphi^0_{i-1})]`, with
:math:`\\varphi_i` the direction (atan2) of link :math:`i` and :math:`s_i = \\pm 1` the axis sign.
"""

from __future__ import annotations

import numpy as np

from catenary_pin.geometry import wrap


def planar_angles(uv: np.ndarray, phi0: np.ndarray, signs: np.ndarray) -> np.ndarray:
    """Relative joint angles of a planar chain from node coordinates ``uv`` (m, 2)."""
    d = np.diff(uv, axis=0)
    phi = np.arctan2(d[:, 1], d[:, 0]) - phi0
    rel = np.diff(np.concatenate([[0.0], phi]))
    return wrap(rel * signs)
