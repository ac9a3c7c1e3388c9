"""Offset 7-DOF arms (Panda, xArm7): nodes to joint values, and full poses by a search over q7.

The structure (:mod:`catenary_pin.robots.structure`, kind ``"offset_srs"``): axes 1, 2, 3 meet at
the shoulder S; the elbow node E is the point of axis 4 nearest axis 3; axes 5 and 6 meet at the
wrist node W; the tip T lies on axis 7. Each consecutive pair of nodes is fixed in one link
(S and E in link 3, E and W in link 4, W and T in link 6), so the link lengths are constant and
a position target is an exact node chain S-E-W-T. Unlike an S-R-S arm, axes 3 and 5 miss axis 4
(Panda: by 82.5 mm each) and axis 7 misses the wrist (Panda: 88 mm), so the wrist is not held by
a full pose: it lies on the circle :math:`W(q_7)` about axis 7.

Everything is written in product-of-exponentials form about the axes :math:`h_i` at the neutral
configuration. With :math:`G = T_{target} T(q^0)^{-1}`:

* :math:`W(q_7) = G\\,e^{-\\hat\\xi_7 q_7} W^0` and :math:`R_{1..6} = G_R R(h_7, -q_7)`;
* :math:`|W - S|` fixes :math:`q_4` (subproblem 3, two values);
* the shoulder rotation :math:`R_{123}` takes :math:`v^0 = e^{\\hat\\xi_4 q_4}W^0 - S` onto
  :math:`W - S`: a minimal rotation, then a turn :math:`\\psi` about :math:`W - S`, which must put
  axis 5 at its fixed angle to axis 6, :math:`(R_{123}R_4 h_5)\\cdot(R_{1..6}h_6) = h_5\\cdot h_6`
  (subproblem 4, two values);
* :math:`R_{123}` splits into :math:`q_1, q_2` (subproblem 2, two values) and :math:`q_3`; the
  rest :math:`R_4^T R_{123}^T R_{1..6} = R_5 R_6` gives :math:`q_5, q_6` (subproblem 1).

So every :math:`q_7` has up to 8 exact solutions, in closed form: the full pose is a bounded
1-D search over :math:`q_7` (:meth:`OffsetSRSDecoder.full_pose` takes a stack of samples).
"""

from __future__ import annotations

import numpy as np

from catenary_pin.decode.stacked_subproblems import dot, rotate, rotation, sp1, sp2, sp3, sp4
from catenary_pin.decode.zero import zero_geometry
from catenary_pin.geometry import perpendicular


def _unit(v):
    n = np.linalg.norm(v, axis=-1, keepdims=True)
    return v / np.where(n > 1e-15, n, 1.0)


def _frame(a, b):
    """Orthonormal frames (columns) from the pairs ``a``, ``b`` (Gram-Schmidt)."""
    e1 = _unit(a)
    e2 = _unit(b - e1 * dot(b, e1)[..., None])
    return np.stack([e1, e2, np.cross(e1, e2)], -1)


def _minimal_rotation(a, b):
    """The rotation about ``a x b`` taking direction ``a`` onto direction ``b``."""
    n = np.cross(a, b)
    s = np.linalg.norm(n, axis=-1)
    c = dot(a, b)
    axis = np.where((s > 1e-12)[..., None], n / np.where(s > 1e-12, s, 1.0)[..., None],
                    perpendicular(np.array([0.0, 0.0, 1.0])))
    return rotation(axis, np.arctan2(s, c))


class OffsetSRSDecoder:
    """Closed-form decoding of an offset 7-DOF arm (all 8 branches of each ``q7``)."""

    def __init__(self, robot):
        z = zero_geometry(robot)
        self.z = z
        self.h = z.axes
        self.P = z.points
        self.S, self.E0, self.W0, self.T0 = z.nodes
        self.M_R = np.array(z.ee.rotation)
        self.tip0 = np.array(z.ee.translation)
        self.c56 = float(self.h[4] @ self.h[5])
        self.y3 = perpendicular(self.h[2])
        self.y6 = perpendicular(self.h[5])

    # --- shared stages ------------------------------------------------------------------------
    def _shoulder(self, R123):
        """``(q1, q2, q3)`` of shoulder rotations (...,3,3): two each, on a new axis -2."""
        h1, h2, h3 = self.h[0], self.h[1], self.h[2]
        q1, q2, ok = sp2(h1, h2, h3, R123 @ h3)
        R12 = rotation(h1, q1) @ rotation(h2, q2)  # (..., 2, 3, 3)
        target = np.swapaxes(R12, -1, -2) @ (R123 @ self.y3)[..., None, :, None]
        q3 = sp1(h3, self.y3, target[..., 0])
        return q1, q2, q3, ok

    def _q4(self, d):
        return sp3(self.h[3], self.W0 - self.E0, self.S - self.E0, d)

    # --- full pose ----------------------------------------------------------------------------
    def full_pose(self, position, rotation_, q7):
        """Joint values (N, 8, 7) and a mask (N, 8) of the branches that exist, for the samples
        ``q7`` (N,) of a full-pose target."""
        h = self.h
        q7 = np.asarray(q7, dtype=float)
        G_R = rotation_ @ self.M_R.T
        G_p = position - G_R @ self.tip0
        P7 = self.P[6]
        W = (P7 + rotate(h[6], -q7, self.W0 - P7)) @ G_R.T + G_p  # (N, 3)
        R16 = G_R @ rotation(h[6], -q7)  # (N, 3, 3)
        u = R16 @ h[5]
        v = W - self.S
        d = np.linalg.norm(v, axis=-1)
        q4, ok4 = self._q4(d)  # (N, 2)
        R4 = rotation(h[3], q4)  # (N, 2, 3, 3)
        v0 = self.E0 - self.S + R4 @ (self.W0 - self.E0)  # (N, 2, 3)
        vh = _unit(v)[:, None, :]
        Rmin = _minimal_rotation(_unit(v0), vh)  # (N, 2, 3, 3)
        x = Rmin @ R4 @ h[4]
        psi, okp = sp4(vh, x, u[:, None, :], self.c56)  # (N, 2, 2)
        R123 = rotation(np.broadcast_to(vh[..., None, :], psi.shape + (3,)), psi) @ \
            Rmin[:, :, None]  # (N, 2, 2, 3, 3)
        q1, q2, q3, ok12 = self._shoulder(R123)  # (N, 2, 2, 2)
        X = np.swapaxes(R123 @ R4[:, :, None], -1, -2) @ R16[:, None, None]  # R5 R6
        q5 = sp1(h[4], h[5], X @ h[5])  # (N, 2, 2)
        R5 = rotation(h[4], q5)
        q6 = sp1(h[5], self.y6, (np.swapaxes(R5, -1, -2) @ X) @ self.y6)
        shape = q1.shape
        out = np.empty(shape + (7,))
        out[..., 0], out[..., 1], out[..., 2] = q1, q2, q3
        out[..., 3] = q4[:, :, None, None]
        out[..., 4] = q5[..., None]
        out[..., 5] = q6[..., None]
        out[..., 6] = q7[:, None, None, None]
        ok = ok4[:, :, None, None] & okp[..., None] & ok12
        return out.reshape(len(q7), 8, 7), ok.reshape(len(q7), 8)

    def elbow_wrist(self, angles):
        """Nodes E and W (..., 3) of joint values (..., 7), for the field's potential."""
        h, S = self.h, self.S
        R123 = (rotation(h[0], angles[..., 0]) @ rotation(h[1], angles[..., 1])
                @ rotation(h[2], angles[..., 2]))
        E = S + R123 @ (self.E0 - S)
        v0 = self.E0 - S + rotate(h[3], angles[..., 3], self.W0 - self.E0)
        W = S + (R123 @ v0[..., None])[..., 0]
        return E, W

    # --- position targets: from the node chain ------------------------------------------------
    def from_nodes(self, E, W, T, q7: float):
        """Joint values (..., 8, 7) and a mask (..., 8) of chains S-E-W-T (``E``, ``W`` of shape
        (..., 3): one chain or a stack; ``q7`` is free: axis 7 carries the tip)."""
        h, S = self.h, self.S
        E, W = np.asarray(E, dtype=float), np.asarray(W, dtype=float)
        lead = E.shape[:-1]
        v = W - S
        q4, ok4 = self._q4(np.linalg.norm(v, axis=-1))  # (..., 2)
        R4 = rotation(h[3], q4)  # (..., 2, 3, 3)
        v0 = self.E0 - S + R4 @ (self.W0 - self.E0)  # (..., 2, 3)
        F0 = _frame(np.broadcast_to(self.E0 - S, v0.shape), v0)
        F = _frame(E - S, v)[..., None, :, :]
        R123 = F @ np.swapaxes(F0, -1, -2)  # (..., 2, 3, 3)
        q1, q2, q3, ok12 = self._shoulder(R123)  # (..., 2, 2)
        y = (np.swapaxes(R123 @ R4, -1, -2) @ (T - W)[..., None, :, None])[..., 0]  # (..., 2, 3)
        q5, q6, ok56 = sp2(h[4], h[5], np.broadcast_to(self.T0 - self.W0, y.shape), y)
        out = np.empty(lead + (2, 2, 2, 7))
        out[..., 0], out[..., 1], out[..., 2] = q1[..., None], q2[..., None], q3[..., None]
        out[..., 3] = q4[..., :, None, None]
        out[..., 4], out[..., 5] = q5[..., :, None, :], q6[..., :, None, :]
        out[..., 6] = q7
        ok = ok4[..., :, None, None] & ok12[..., None] & ok56[..., :, None, :]
        return out.reshape(lead + (8, 7)), ok.reshape(lead + (8,))
