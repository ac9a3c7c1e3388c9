"""S-R-S arms: node points (S, E, W, tip) to joint values, in closed form (all 8 branches).

Everything is written in product-of-exponentials form about the joint axes at the neutral
configuration :math:`q^0` (read from Pinocchio), so any URDF with the right structure decodes the
same way, whatever its joint frames:
:math:`T(q) = e^{\\hat\\xi_1 q_1}\\cdots e^{\\hat\\xi_n q_n} T(q^0)`.

The elbow angle comes from :math:`|W - S|` (two values), the shoulder rotation from the triangle
S, E, W, split into three angles about the shoulder axes (two values), the wrist rotation from the
end-effector attitude, split likewise (two values): up to 8 branches. Singular cases (S, E, W
aligned; a gimbal lock) keep the previous value of the free angle. :mod:`catenary_pin.decode.kernel`
is the compiled twin of this module; the tests hold the two to the same answers.
"""

from __future__ import annotations

import itertools

import numpy as np

from catenary_pin.decode.zero import zero_geometry
from catenary_pin.geometry import cross, norm, perpendicular, point_on_circle, rot, sphere_circle


def _sincos_solve(A: float, B: float, C: float) -> list[float]:
    """Solutions of ``A cos x + B sin x = C`` (clamped at tangency: noise must not lose one)."""
    rho = np.hypot(A, B)
    if rho < 1e-12:
        return []
    c = np.clip(C / rho, -1.0, 1.0)
    base, delta = np.arctan2(B, A), np.arccos(c)
    if delta < 1e-12:
        return [float(base)]
    return [float(base + delta), float(base - delta)]


def _angle_about(axis: np.ndarray, v: np.ndarray, t: np.ndarray) -> float | None:
    """Angle that turns ``v`` onto ``t`` about ``axis`` (Paden-Kahan subproblem 1)."""
    vp = v - (v @ axis) * axis
    tp = t - (t @ axis) * axis
    if norm(vp) < 1e-9 or norm(tp) < 1e-9:
        return None
    return float(np.arctan2(axis @ cross(vp, tp), vp @ tp))


def split_rotation(R: np.ndarray, w1, w2, w3, prev: tuple[float, float, float]):
    """All ``(a, b, c)`` with ``R = rot(w1, a) rot(w2, b) rot(w3, c)`` (Davenport angles).

    ``b`` solves ``w1 . R w3 = w1 . rot(w2, b) w3``; then ``a`` and ``c`` by subproblem 1. At a
    gimbal lock (``rot(w2, b) w3`` parallel to ``w1``) only ``a + c`` is determined: ``a`` keeps
    its previous value.
    """
    par = (w3 @ w2) * w2
    perp = w3 - par
    A = w1 @ perp
    B = w1 @ cross(w2, w3)
    C = w1 @ R @ w3 - w1 @ par
    out = []
    for b in _sincos_solve(A, B, C):
        v = rot(w2, b) @ w3
        a = _angle_about(w1, v, R @ w3)
        if a is None:  # gimbal lock
            a = prev[0]
        R3 = (rot(w1, a) @ rot(w2, b)).T @ R
        x = perpendicular(w3)
        c = _angle_about(w3, x, R3 @ x)
        out.append((a, b, 0.0 if c is None else c))
    return out


class SRSDecoder:
    """Closed-form decoding of a spherical-revolute-spherical arm (all 8 branches)."""

    def __init__(self, robot):
        z = zero_geometry(robot)
        self.z = z
        self.w = z.axes
        S0, E0, W0, T0 = z.nodes
        self.S = S0
        self.a = E0 - S0  # shoulder to elbow at q0
        self.b = W0 - E0  # elbow to wrist at q0
        self.t0 = T0 - W0  # wrist to tip at q0
        self.W0 = W0
        self.R_ee0 = z.ee.rotation
        # Wrist point in the end-effector frame: W = p - R w_ee for any pose (p, R).
        self.w_ee = z.ee.actInv(W0)

    def wrist_point(self, position: np.ndarray, rotation: np.ndarray) -> np.ndarray:
        return position + rotation @ self.w_ee

    def elbow_angles(self, dist_sw: float) -> list[float]:
        """Values of joint 4 giving ``|W - S| = dist_sw``: |a + rot(w4, q) b|^2 = dist^2."""
        w4 = self.w[3]
        bpar = (self.b @ w4) * w4
        bperp = self.b - bpar
        A = 2 * (self.a @ bperp)
        B = 2 * (self.a @ cross(w4, self.b))
        C = dist_sw**2 - self.a @ self.a - self.b @ self.b - 2 * (self.a @ bpar)
        return _sincos_solve(A, B, C)

    def shoulder_rotation(self, q4, E, W, R_prev, roll: float = 0.0):
        """Rotation of the shoulder mapping the neutral triangle (S, E0, W(q4)) onto (S, E, W).

        With S, E, W aligned (a stretched or folded elbow) the roll about the arm is free: the
        previous one is kept, turned by ``roll`` (the arm angle of a straight arm, which the
        limit search scans as it scans the elbow circle of a bent one)."""
        u = self.a
        v = self.a + rot(self.w[3], q4) @ self.b
        x, y = E - self.S, W - self.S
        f0, ok0 = _frame(u, v)
        f1, ok1 = _frame(x, y)
        if not (ok0 and ok1):
            # S, E, W aligned: the roll about the arm is free; keep the previous one.
            f1, _ = _frame(x, rot(x / norm(x), roll) @ R_prev @ f0[:, 1])
        return f1 @ f0.T

    def project_elbow(self, E: np.ndarray, W: np.ndarray) -> np.ndarray:
        """The point of the elbow circle (both links stretched) nearest to ``E``.

        The node solver meets the link constraints to its tolerance only; decoding from the exact
        circle makes the joint angles reproduce W and the attitude to rounding error."""
        r1, r2 = norm(self.a), norm(self.b)
        # a stretched elbow lands a few ulps outside
        circle = sphere_circle(self.S, W, r1, r2, slack=1e-12 * (r1 + r2))
        if circle is None:
            return E
        on = point_on_circle(*circle, E - self.S)
        return E if on is None else on

    def candidates(self, E, W, tip=None, rotation=None, prev=None, roll: float = 0.0):
        """All joint vectors (chain order) that put the nodes at S, E, W and the tip/attitude
        (``roll``: the arm's turn about S-W when S, E, W are aligned, see
        :meth:`shoulder_rotation`)."""
        prev = self.z.q0 if prev is None else prev
        E = self.project_elbow(E, W)
        R_prev = rot(self.w[0], prev[0]) @ rot(self.w[1], prev[1]) @ rot(self.w[2], prev[2])
        out = []
        for q4 in self.elbow_angles(float(norm(W - self.S))):
            R123 = self.shoulder_rotation(q4, E, W, R_prev, roll)
            R4 = rot(self.w[3], q4)
            sh = split_rotation(R123, self.w[0], self.w[1], self.w[2], tuple(prev[:3]))
            if rotation is not None:
                Rw = (R123 @ R4).T @ rotation @ self.R_ee0.T
                wr = split_rotation(Rw, self.w[4], self.w[5], self.w[6], tuple(prev[4:]))
            else:
                wr = self._wrist_for_tip(R123 @ R4, W, tip, prev)
            for s, w in itertools.product(sh, wr):
                out.append(np.array([*s, q4, *w]))
        return out

    def _wrist_for_tip(self, R14, W, tip, prev):
        """Joints 5 and 6 pointing the last link at ``tip``; joint 7 keeps its previous value."""
        w5, w6 = self.w[4], self.w[5]
        t0 = rot(self.w[6], prev[6]) @ self.t0
        t = R14.T @ (tip - W)
        par = (t0 @ w6) * w6
        A = w5 @ (t0 - par)
        B = w5 @ cross(w6, t0)
        C = w5 @ t - w5 @ par
        out = []
        for q6 in _sincos_solve(A, B, C):
            v = rot(w6, q6) @ t0
            q5 = _angle_about(w5, v, t)
            out.append((prev[4] if q5 is None else q5, q6, prev[6]))
        return out


def _frame(u: np.ndarray, v: np.ndarray):
    """Orthonormal frame with first axis along u and u, v spanning its first two axes."""
    e1 = u / norm(u)
    v2 = v - (v @ e1) * e1
    n = norm(v2)
    ok = n > 1e-9 * max(1.0, norm(v))
    e2 = v2 / n if ok else perpendicular(e1)
    return np.column_stack([e1, e2, cross(e1, e2)]), ok
