"""The constants of the compiled 6R solve (:mod:`catenary_pin.decode.six_r_kernel`): the
tolerances of its reference, :class:`catenary_pin.decode.six_r.SixRSolver`, and the layout of
its arrays.

``C`` (``C_SIZE`` floats, one chain's constants): the six joint axes (``O_W``) and points
(``O_R``) at angles 0, the tip frame and its inverse (rotation row-major, then translation),
the reference's constants of the spherical-wrist (``O_WC``, ``O_S``, ``O_CASE``) or the
three-parallel-axes (``O_H`` .. ``O_MINV``, ``O_RANK1``, ``O_S3``, ``O_S4``) solve, which kind
(``O_KIND``: 0 spherical, 1 parallel), its defect, and the nodes (``O_NN`` of them from
``O_NODES``: the number of joints each follows, then its point at angles 0).

``Q``: ``CAP`` candidate rows of six angles (at most 10 are used: 4 quartic roots and
``t1 = pi``, twice). ``Wk`` (``W_SIZE`` floats): the FK's rotation (0:9), position (9:12) and
Jacobian (12:48, rows linear then angular), scratch (48:120), the candidate being checked
(120:126) and its copy before the polish (126:132), the rotation tolerance (132), the
wrist-centre gap beyond which a spherical wrist's candidates are not written (133; 0: all are),
whether shoulder angles outside the limits get no wrist (134), and those limits (135:147).
"""

from __future__ import annotations

import math

TWO_PI, EXACT, RCOND = 2.0 * math.pi, 1e-9, 6 * 2.220446049250313e-16  # EXACT: subproblems'
FK_TOL, POLISH_TOL, ANGLE_TOL = 1e-9, 1e-12, 1e-9  # six_r's
CAP, MAX_NODES, W_SIZE = 16, 8, 147  # candidate rows (at most 10: 4 roots, t1 = pi; x2); work
# C: axes, points, tip, its inverse, SixRSolver's constants, nodes (joints followed, point)
O_W, O_R, O_TIP, O_TINV, O_WC, O_S, O_V6 = 0, 18, 36, 48, 60, 63, 66
O_H, O_HP, O_HQ, O_HV, O_HU = 69, 72, 75, 78, 81
O_KIND, O_CASE, O_RANK1, O_S3, O_S4, O_DEFECT = 84, 85, 86, 87, 88, 89
O_F, O_U, O_SV, O_VT, O_MINV, O_NN, O_NODES = 90, 92, 96, 98, 102, 106, 107
C_SIZE, CASES = O_NODES + 4 * MAX_NODES, ("23parallel", "12meet", "23meet")
