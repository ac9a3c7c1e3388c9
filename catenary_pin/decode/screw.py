"""Product-of-exponentials (screw) description of a serial chain, read off its axis lines.

At chain angles 0 joint ``i`` has a unit direction ``w_i`` and a point ``r_i`` on its axis, both
in the world frame. A revolute joint turned by ``t`` moves the world by the rigid motion

    E_i(t) = [[R, (I - R) r_i], [0, 1]],   R = I + sin(t) K + (1 - cos(t)) K^2   (Rodrigues),

with ``K`` the cross-product matrix of ``w_i``; a prismatic joint slid by ``t`` translates the world
by ``t w_i``. Forward kinematics is the product of exponentials (Brockett)

    T(t_1, ..., t_n) = E_1(t_1) E_2(t_2) ... E_n(t_n) M,

``M`` the end-effector placement at angles 0. Writing ``E_i = I + s_i B_i + c_i C_i`` with
``B_i = [[K, -K r_i], [0, 0]]``, ``C_i = [[K^2, -K^2 r_i], [0, 0]]``, ``s_i = sin t``,
``c_i = 1 - cos t`` (prismatic: ``B_i = [[0, w_i], [0, 0]]``, ``C_i = 0``, ``s_i = t``), every
factor of every configuration is one fused array expression, so ``fk_many`` evaluates many
configurations with a handful of numpy calls.

Chain angles are those of :meth:`catenary_pin.robots.model.Robot.configuration`: a continuous joint
(Pinocchio ``JointModelRUB*``, ``nq = 2``) stores ``(cos t, sin t)``; others store ``t``.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin

from catenary_pin.decode.subproblems import cross
from catenary_pin.errors import InvalidArgumentError
from catenary_pin.robots.structure import axis_lines

_UNIT_TOL = 1e-9


def _cross_matrix(w: np.ndarray) -> np.ndarray:
    return np.array([[0.0, -w[2], w[1]], [w[2], 0.0, -w[0]], [-w[1], w[0], 0.0]])


def model_configuration(model: pin.Model, joints, angles, q_ref: np.ndarray | None = None
                        ) -> np.ndarray:
    """Pinocchio configuration with chain joints ``joints`` (ids) set to ``angles``.

    One-slot joints take the angle (or displacement); continuous joints (``nq = 2``, ``nv = 1``)
    take ``(cos t, sin t)``. Other joints keep ``q_ref`` (default: the neutral configuration).
    """
    a = np.asarray(angles, dtype=float)
    if a.shape != (len(joints),):
        raise InvalidArgumentError("angles", f"expected {len(joints)} chain values, got shape "
                                   f"{a.shape}")
    q = pin.neutral(model) if q_ref is None else np.array(q_ref, dtype=float)
    for j, t in zip(joints, a, strict=True):
        jm = model.joints[j]
        if jm.nq == 1:
            q[jm.idx_q] = t
        elif jm.nq == 2 and jm.nv == 1:
            q[jm.idx_q], q[jm.idx_q + 1] = np.cos(t), np.sin(t)
        else:
            raise InvalidArgumentError("joints", f"joint {model.names[j]!r} has nq={jm.nq}, "
                                       f"nv={jm.nv}: not a one-degree-of-freedom joint")
    return q


@dataclass(frozen=True)
class ScrewChain:
    """A serial chain as a product of exponentials.

    Attributes:
        axes: (n, 3) unit joint directions, world frame, chain angles 0.
        points: (n, 3) a point on each axis (prismatic: any point, unused by ``fk``).
        revolute: (n,) True for a revolute joint, False for a prismatic one.
        tip: (4, 4) homogeneous placement of the end-effector frame at angles 0.
        joints: Pinocchio joint ids of the chain when built from a model (else empty).
    """

    axes: np.ndarray
    points: np.ndarray
    revolute: np.ndarray
    tip: np.ndarray
    joints: tuple[int, ...] = ()
    _b: np.ndarray = field(init=False, repr=False, compare=False)
    _c: np.ndarray = field(init=False, repr=False, compare=False)

    def __post_init__(self):
        w = np.array(self.axes, dtype=float)
        r = np.array(self.points, dtype=float)
        rev = np.array(self.revolute, dtype=bool)
        tip = np.array(self.tip, dtype=float)
        if w.ndim != 2 or w.shape[1] != 3 or len(w) == 0:
            raise InvalidArgumentError("axes", f"expected shape (n, 3), got {w.shape}")
        n = len(w)
        if r.shape != (n, 3):
            raise InvalidArgumentError("points", f"expected shape ({n}, 3), got {r.shape}")
        if rev.shape != (n,):
            raise InvalidArgumentError("revolute", f"expected shape ({n},), got {rev.shape}")
        if tip.shape != (4, 4):
            raise InvalidArgumentError("tip", f"expected shape (4, 4), got {tip.shape}")
        for name, v in (("axes", w), ("points", r), ("tip", tip)):
            if not np.all(np.isfinite(v)):
                raise InvalidArgumentError(name, "contains NaN or infinite values")
        if np.max(np.abs(np.linalg.norm(w, axis=1) - 1.0)) > _UNIT_TOL:
            raise InvalidArgumentError("axes", "rows must be unit vectors")
        rt = tip[:3, :3]
        if (np.max(np.abs(rt.T @ rt - np.eye(3))) > 1e-9 or np.linalg.det(rt) < 0
                or np.max(np.abs(tip[3] - (0, 0, 0, 1))) > 0):
            raise InvalidArgumentError("tip", "not a rigid transform (rotation, translation)")
        b = np.zeros((n, 4, 4))
        c = np.zeros((n, 4, 4))
        for i in range(n):
            if rev[i]:
                k = _cross_matrix(w[i])
                k2 = k @ k
                b[i, :3, :3], b[i, :3, 3] = k, -k @ r[i]
                c[i, :3, :3], c[i, :3, 3] = k2, -k2 @ r[i]
            else:
                b[i, :3, 3] = w[i]
        for name, v in (("axes", w), ("points", r), ("revolute", rev), ("tip", tip),
                        ("_b", b), ("_c", c)):
            v.setflags(write=False)
            object.__setattr__(self, name, v)
        object.__setattr__(self, "joints", tuple(int(j) for j in self.joints))

    @property
    def n(self) -> int:
        return len(self.axes)

    # --- constructors ---------------------------------------------------------------------------
    @classmethod
    def from_model(cls, model: pin.Model, joints, frame_id: int) -> ScrewChain:
        """Screws of chain ``joints`` (Pinocchio ids, base to tip) of ``model`` and the placement
        of frame ``frame_id``, all at chain angles 0 (other joints neutral)."""
        joints = [int(j) for j in joints]
        if not 0 <= int(frame_id) < model.nframes:
            raise InvalidArgumentError("frame_id", f"{frame_id} is not a frame of the model")
        for j in joints:
            if not 0 < j < model.njoints:
                raise InvalidArgumentError("joints", f"{j} is not a joint id of the model")
        q0 = model_configuration(model, joints, np.zeros(len(joints)))
        return cls._from_q(model, joints, int(frame_id), q0)

    @classmethod
    def from_robot(cls, robot) -> ScrewChain:
        """Screws of a :class:`catenary_pin.robots.model.Robot` chain, tip at its ee frame."""
        joints = list(robot.structure.joints)
        q0 = robot.configuration(np.zeros(len(joints)))
        return cls._from_q(robot.model, joints, robot.ee_frame_id, q0)

    @classmethod
    def _from_q(cls, model, joints, frame_id, q0) -> ScrewChain:
        data = model.createData()
        lines = axis_lines(model, data, q0, joints)
        pin.framesForwardKinematics(model, data, q0)
        return cls(np.array([ln.direction for ln in lines]), np.array([ln.point for ln in lines]),
                   np.array([ln.revolute for ln in lines]),
                   data.oMf[frame_id].homogeneous.copy(), tuple(joints))

    # --- kinematics -----------------------------------------------------------------------------
    def exponentials(self, angles: np.ndarray) -> np.ndarray:
        """Factors ``E_i(t_i)`` of (m, n) chain values: shape (m, n, 4, 4)."""
        a = np.asarray(angles, dtype=float)
        rev = self.revolute
        s = np.where(rev, np.sin(a), a)
        c = np.where(rev, 1.0 - np.cos(a), 0.0)
        e = s[..., None, None] * self._b + c[..., None, None] * self._c
        e[..., 0, 0] += 1.0
        e[..., 1, 1] += 1.0
        e[..., 2, 2] += 1.0
        e[..., 3, 3] = 1.0
        return e

    def placements(self, angles: np.ndarray, joints: int | None = None) -> np.ndarray:
        """Placements ``E_1 ... E_k`` of the links after each of the first ``joints`` joints
        (all by default) for (m, n) chain values: shape (m, joints, 4, 4), the tip not applied."""
        e = self.exponentials(angles)
        k = self.n if joints is None else int(joints)
        P = np.empty(e.shape[:1] + (k, 4, 4))
        if k:
            P[:, 0] = e[:, 0]
        for i in range(1, k):
            P[:, i] = P[:, i - 1] @ e[:, i]
        return P

    def fk_many(self, angles: np.ndarray) -> np.ndarray:
        """End-effector placements (m, 4, 4) of (m, n) chain values."""
        a = np.asarray(angles, dtype=float)
        if a.ndim != 2 or a.shape[1] != self.n:
            raise InvalidArgumentError("angles", f"expected shape (m, {self.n}), got {a.shape}")
        e = self.exponentials(a)
        t = e[:, 0]
        for i in range(1, self.n):
            t = t @ e[:, i]
        return t @ self.tip

    def fk_jacobian_many(self, angles: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Placements (m, 4, 4) and geometric Jacobians (m, 6, n) (see :meth:`jacobian`) of
        (m, n) chain values, in one pass over the joints."""
        a = np.asarray(angles, dtype=float)
        if a.ndim != 2 or a.shape[1] != self.n:
            raise InvalidArgumentError("angles", f"expected shape (m, {self.n}), got {a.shape}")
        e = self.exponentials(a)
        ws, rs = np.empty((len(a), self.n, 3)), np.empty((len(a), self.n, 3))
        ws[:, 0], rs[:, 0] = self.axes[0], self.points[0]
        g = e[:, 0]
        for i in range(1, self.n):
            ws[:, i] = g[:, :3, :3] @ self.axes[i]
            rs[:, i] = g[:, :3, :3] @ self.points[i] + g[:, :3, 3]
            g = g @ e[:, i]
        t = g @ self.tip
        rev = self.revolute[:, None]
        lin = np.where(rev, cross(ws, t[:, None, :3, 3] - rs), ws)
        ang = np.where(rev, ws, 0.0)
        return t, np.concatenate([lin, ang], axis=2).transpose(0, 2, 1)

    def fk(self, angles: np.ndarray) -> np.ndarray:
        """End-effector placement (4, 4) of chain values ``angles`` (n,)."""
        a = np.asarray(angles, dtype=float)
        if a.shape != (self.n,):
            raise InvalidArgumentError("angles", f"expected shape ({self.n},), got {a.shape}")
        return self.fk_many(a[None])[0]

    def jacobian(self, angles: np.ndarray) -> np.ndarray:
        """Geometric Jacobian (6, n) at the tip origin, world axes: rows (linear; angular).

        Column ``i`` is ``(w'_i x (p - r'_i); w'_i)`` for a revolute joint and ``(w'_i; 0)`` for a
        prismatic one, ``w'_i, r'_i`` the axis moved by the joints before it, ``p`` the tip origin
        (Pinocchio's ``LOCAL_WORLD_ALIGNED`` frame Jacobian).
        """
        a = np.asarray(angles, dtype=float)
        e = self.exponentials(a[None])[0]
        g = np.eye(4)
        ws, rs = np.empty((self.n, 3)), np.empty((self.n, 3))
        for i in range(self.n):
            ws[i] = g[:3, :3] @ self.axes[i]
            rs[i] = g[:3, :3] @ self.points[i] + g[:3, 3]
            g = g @ e[i]
        p = (g @ self.tip)[:3, 3]
        lin = np.where(self.revolute[:, None], np.cross(ws, p - rs), ws)
        ang = np.where(self.revolute[:, None], ws, 0.0)
        return np.vstack([lin.T, ang.T])
