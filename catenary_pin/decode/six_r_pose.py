"""One full pose of a 6R arm in one compiled call (:func:`solve_pose_6r_w`) and its Pinocchio FK
confirmation (:func:`check_pose_6r_w`): the 6-DOF twin of :mod:`catenary_pin.decode.pose`.

The call solves the pose in closed form (the candidates of
:func:`~catenary_pin.decode.six_r_kernel.solve_6r`, each checked by the kernel's own product of
exponentials and polished as solve_6r polishes; solve_6r's accuracy bound on the chosen one
only, :func:`_quick`), shifts each solution
by :math:`2\\pi` multiples into the limits nearest the reference and chooses
(:func:`~catenary_pin.decode.six_r_kernel.choose`: the least potential
:math:`\\sum_k f_k \\cdot p_k` of the nodes, or with ``q_prev`` the least joint motion), then
writes the Pinocchio configuration of the chosen angles and copies the target, so that one
``pinocchio.forwardKinematics`` call and :func:`check_pose_6r_w` (the frame's fixed placement in
its parent joint applied as ``updateFramePlacement`` does) confirm it on the requested frame.

Everything lives in one work array ``W`` (one kernel argument instead of eight: each array
argument costs numba's dispatcher about 0.1 us). Its header (``H`` values) holds the offsets of
the parts: the chain's constants ``C``, the kernel's scratch ``Wk``, the candidates ``Q``
(CAP, 6), their nodes ``N`` (CAP, nodes, 3), the limits and reference ``L`` (3, 6), the field's
rows ``F`` (nodes, 3), the configuration slots, the frame's placement in its parent joint
(Pinocchio's storage: the rotation column by column, then the translation), the target
(position, rotation row by row) and the configuration.
"""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin

from catenary_pin._numba_cache import jit
from catenary_pin.decode.six_r_candidates import _fits, raw_candidates
from catenary_pin.decode.six_r_kernel import _fk, _newton, _smin_above, choose
from catenary_pin.decode.six_r_layout import (
    ANGLE_TOL,
    CAP,
    FK_TOL,
    O_DEFECT,
    O_NN,
    O_NODES,
    O_R,
    O_TIP,
    O_W,
    POLISH_TOL,
    TWO_PI,
    W_SIZE,
)
from catenary_pin.decode.six_r_subproblems import _add, _d, _mm, _mv, _sub, _v

_jit = jit(nogil=True, fastmath=False)

#: Header entries: offsets of Wk, Q, N, L, F, slots, frame, target, configuration; node count.
H_WK, H_Q, H_N, H_L, H_F, H_SLOTS, H_FRAME, H_TARGET, H_OUT, H_NN, H_BYREF = range(11)
H = 12
#: Codes of :func:`solve_pose_6r_w` below 0 (0 and above: the chosen candidate row).
BAD_INPUT, NO_SOLUTION, LIMITS = -1, -2, -3
CHECK_ALL = -4  # the chosen solution fails the quick pass's bound: the general path decides


def layout(c_size: int, n_nodes: int, nq: int) -> np.ndarray:
    """The header of a work array: the parts' offsets (see the module docstring)."""
    nn = max(1, n_nodes)
    sizes = (c_size, W_SIZE, CAP * 6, CAP * nn * 3, 18, nn * 3, 12, 12, 12, nq)
    off = np.cumsum((H, *sizes))
    head = np.zeros(H)
    head[H_WK:H_OUT + 1] = off[1:10]
    head[H_NN] = nn
    head[11] = off[10]  # the total size
    return head


@_jit
def _fk_nodes(C, q, R, p, N, row):
    """:func:`~catenary_pin.decode.six_r_kernel._fk` without the Jacobian (the same
    arithmetic): the pose error (largest entry) and the node points into ``N[row]``."""
    G, g = (1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0), (0.0, 0.0, 0.0)
    for i in range(6):
        w, r = _v(C, O_W + 3 * i), _v(C, O_R + 3 * i)
        c, s = math.cos(q[i]), math.sin(q[i])
        v = 1.0 - c
        E = (c + v * w[0] * w[0], v * w[0] * w[1] - s * w[2], v * w[0] * w[2] + s * w[1],
             v * w[1] * w[0] + s * w[2], c + v * w[1] * w[1], v * w[1] * w[2] - s * w[0],
             v * w[2] * w[0] - s * w[1], v * w[2] * w[1] + s * w[0], c + v * w[2] * w[2])
        g, G = _add(_mv(G, _sub(r, _mv(E, r))), g), _mm(G, E)
        for k in range(int(C[O_NN])):
            if C[O_NODES + 4 * k] == i + 1:
                x = _add(_mv(G, _v(C, O_NODES + 4 * k + 1)), g)
                N[row, k, 0], N[row, k, 1], N[row, k, 2] = x[0], x[1], x[2]
    pe, Re, err = _add(_mv(G, _v(C, O_TIP + 9)), g), _mm(G, C[O_TIP:O_TIP + 9]), 0.0
    for i in range(3):
        err = max(err, abs(pe[i] - p[i]))
        for j in range(3):
            err = max(err, abs(Re[3 * i + j] - R[i, j]))
    return err


@_jit
def _quick(p, R, C, Q, N, Wk, L, F, by_ref):
    """The choice with solve_6r's accuracy check on the chosen solution only. Each candidate
    is treated as solve_6r treats it (its FK error within the polish tolerance: kept as it
    is; otherwise the same Gauss-Newton steps, kept if they converge or it was within 1e-9),
    but the bound that certifies its angles within 1e-9 of an exact solution (a 6x6
    inversion) is checked on the chosen one alone; where it fails, ``CHECK_ALL``: solve_6r
    decides. Returns the row, or the codes of solve_pose_6r_w."""
    k = raw_candidates(p, R, C, Q, Wk)
    if k < 0:
        return BAD_INPUT
    tol, q, m, fit = max(POLISH_TOL, 20.0 * C[O_DEFECT]), Wk[120:126], 0, 0
    for i in range(k):
        fits = True
        for j in range(6):
            q[j] = math.pi - ((math.pi - Q[i, j]) % TWO_PI)
            fits = fits and _fits(q[j], L[0, j], L[1, j])
        if not fits:  # it could never be chosen: no FK check
            continue
        fit += 1
        err = _fk_nodes(C, q, R, p, N, m)
        if err > tol:
            Wk[126:132] = q
            if _newton(C, q, R, p, Wk, N, m):
                for j in range(6):
                    q[j] = math.pi - ((math.pi - q[j]) % TWO_PI)
            elif err <= FK_TOL:
                q[:] = Wk[126:132]
                _fk_nodes(C, q, R, p, N, m)
            else:
                continue
        Q[m], m = q, m + 1
    if m == 0:  # none fits the limits, or none is a solution: the general path decides
        return NO_SOLUTION if fit else LIMITS
    best, _, _ = choose(Q, N, m, L, F, by_ref)
    if best < 0:
        return LIMITS
    err = _fk(C, Q[best], R, p, Wk, N, best)
    if err > tol or (err > 0.0 and not _smin_above(Wk, err / ANGLE_TOL)):
        return CHECK_ALL
    return best


@_jit
def solve_pose_6r_w(p, R, W):
    """Solve ``(p, R)``, choose and write the configuration into ``W`` (offsets in its header):
    the quick pass (:func:`_quick`). Returns the chosen candidate row (its angles in ``Q``,
    shifted into the limits), or ``CHECK_ALL`` (the general path decides, with solve_6r's
    checked solutions: the kernel holds one copy of the candidates' loop, not two), or
    ``BAD_INPUT`` (shapes; not finite or not a rotation to the tolerance in ``Wk[132]``),
    ``NO_SOLUTION`` (no closed-form solution) or ``LIMITS`` (none inside the limits)."""
    if p.shape[0] != 3 or R.shape[0] != 3 or R.shape[1] != 3:
        return BAD_INPUT
    o_wk, o_q, o_n, o_l = int(W[H_WK]), int(W[H_Q]), int(W[H_N]), int(W[H_L])
    o_f, o_s, o_t = int(W[H_F]), int(W[H_SLOTS]), int(W[H_TARGET])
    o_out, nn = int(W[H_OUT]), int(W[H_NN])
    Q = W[o_q:o_n].reshape((CAP, 6))
    N = W[o_n:o_l].reshape((CAP, nn, 3))
    C, Wk, L, F = W[H:o_wk], W[o_wk:o_q], W[o_l:o_f].reshape((3, 6)), W[o_f:o_s].reshape((nn, 3))
    best = _quick(p, R, C, Q, N, Wk, L, F, W[H_BYREF] != 0.0)
    if best < 0:
        return best
    for i in range(6):  # the configuration: (cos, sin) for a continuous joint
        j, a = o_out + int(W[o_s + i]), Q[best, i]
        if W[o_s + 6 + i] != 0.0:
            W[j], W[j + 1] = math.cos(a), math.sin(a)
        else:
            W[j] = a
    for i in range(3):
        W[o_t + i] = p[i]
        for j in range(3):
            W[o_t + 3 + 3 * i + j] = R[i, j]
    return best


@_jit
def check_pose_6r_w(J, W):
    """Position error and rotation angle of the frame at ``J * M`` against the target that
    :func:`solve_pose_6r_w` copied into ``W``: ``J`` the placement of the frame's parent joint
    as Pinocchio's ``forwardKinematics`` wrote it, ``M`` the frame's fixed placement in it."""
    M, t = W[int(W[H_FRAME]):], W[int(W[H_TARGET]):]
    Rj = (J[0], J[3], J[6], J[1], J[4], J[7], J[2], J[5], J[8])
    Rm = (M[0], M[3], M[6], M[1], M[4], M[7], M[2], M[5], M[8])
    pos = _add(_mv(Rj, (M[9], M[10], M[11])), (J[9], J[10], J[11]))
    Rf = _mm(Rj, Rm)
    e = _sub(pos, (t[0], t[1], t[2]))
    # R_f^T R_t: its skew part and trace give the angle (atan2, accurate near 0)
    D = _mm((Rf[0], Rf[3], Rf[6], Rf[1], Rf[4], Rf[7], Rf[2], Rf[5], Rf[8]),
            (t[3], t[4], t[5], t[6], t[7], t[8], t[9], t[10], t[11]))
    s = (D[7] - D[5], D[2] - D[6], D[3] - D[1])
    return (math.sqrt(_d(e, e)),
            math.atan2(0.5 * math.sqrt(_d(s, s)), 0.5 * (D[0] + D[4] + D[8] - 1.0)))


class SixRPose:
    """The single full-pose path of one solver: the work array of a
    :class:`~catenary_pin.decode.six_r_kernel.SixRKernel`'s chain (its constants copied), the
    limits, reference and field, and a Pinocchio Data of its own for the FK confirmation.

    ``kernel``: the chain's SixRKernel (rotations to 1e-12: anything else goes to the general
    path, which projects or refuses it); ``lo``, ``hi``, ``ref``: the chain's limits and default
    reference; ``field``: the default field, one vector or one row per node."""

    def __init__(self, robot, kernel, lo, hi, ref, field):
        from catenary_pin.decode.kernel import joint_placement

        self.robot, self.model = robot, robot.model
        nn = kernel.nodes.shape[1]
        idx, two, q0 = robot._chain_slots()
        head = layout(len(kernel.C), nn, len(q0))
        W = np.zeros(int(head[11]))
        W[:H] = head
        o = [int(x) for x in head[:H_NN]]
        W[H:o[H_WK]] = kernel.C
        W[o[H_WK] + 132] = 1e-12  # the rotation tolerance (solve_6r reads Wk[132])
        fid = robot.ee_frame_id
        self.jid = self.model.frames[fid].parentJoint
        Mf = self.model.frames[fid].placement
        W[o[H_SLOTS]:o[H_SLOTS] + 12] = np.concatenate([idx, two]).astype(float)
        W[o[H_FRAME]:o[H_FRAME] + 12] = np.concatenate([Mf.rotation.ravel(order="F"),
                                                        Mf.translation])
        W[o[H_OUT]:] = q0
        self.W, self.o = W, o
        self.L = W[o[H_L]:o[H_F]].reshape(3, 6)
        self.L[0], self.L[1], self.L[2] = lo, hi, ref
        self.F = W[o[H_F]:o[H_SLOTS]].reshape(nn, 3)
        self.ref0, self.field0 = np.array(ref, dtype=float), field
        self.F[:] = field
        self.Q = W[o[H_Q]:o[H_N]].reshape(16, 6)
        self.q = W[o[H_OUT]:]
        self._dirty = False
        # Pinocchio's placement of the frame's parent joint, read where forwardKinematics
        # writes it (None when the binding does not expose its storage: the SE3 is read).
        self.fk_data, self.joint = joint_placement(self.model, self.jid, q0)
        self._fk = pin.forwardKinematics

    def set(self, ref=None, field=None) -> None:
        """The reference (``q_prev``'s chain angles: the least joint motion chooses) and the
        field of the next solve; None: the defaults (the field chooses)."""
        if ref is None and field is None:
            if self._dirty:
                self.L[2], self.F[:], self.W[H_BYREF] = self.ref0, self.field0, 0.0
                self._dirty = False
            return
        self._dirty = True
        self.L[2] = self.ref0 if ref is None else ref
        self.W[H_BYREF] = 0.0 if ref is None else 1.0
        self.F[:] = self.field0 if field is None else field

    def solve(self, p, R) -> int:
        """:func:`solve_pose_6r_w` on this work array (``p``, ``R``: float64, C order)."""
        return solve_pose_6r_w(p, R, self.W)

    def check(self) -> tuple[float, float]:
        """Pinocchio FK of the configuration the last solve wrote: position and orientation
        errors of the requested frame against its target."""
        self._fk(self.model, self.fk_data, self.q)
        if self.joint is not None:
            return check_pose_6r_w(self.joint, self.W)
        M = pin.updateFramePlacement(self.model, self.fk_data, self.robot.ee_frame_id)
        J = np.concatenate([M.rotation.ravel(order="F"), M.translation])
        ident = np.concatenate([np.eye(3).ravel(), np.zeros(3)])
        W = self.W.copy()
        W[self.o[H_FRAME]:self.o[H_FRAME] + 12] = ident
        return check_pose_6r_w(J, W)
