"""One full-pose S-R-S target, compiled: the field's elbow, the branches and the scan
(:func:`solve_pose`), the single-target work array (:func:`solve_pose_w`, offsets ``W_*``) and
the FK check of a configuration against its target from Pinocchio's storage of the frame's
parent joint (:func:`check_pose_w`, :func:`joint_frame_error`).
"""

from __future__ import annotations

import math

from catenary_pin.decode.branches import _field_elbow
from catenary_pin.decode.compiled import FOUND, UNCHECKED, jit
from catenary_pin.decode.scan import _decode
from catenary_pin.decode.vec import _add, _cross, _dot, _m, _mm, _mv, _norm, _sub, _t, _v


@jit
def solve_pose(p, R, G, L, out):
    """One full-pose target. ``G`` holds the robot's constants (:class:`PoseKernel`), ``L`` the
    lower limits, upper limits and reference (3, 7). Writes the joint angles into ``out[:7]``,
    the field's elbow point (the node problem's optimum) into ``out[7:10]`` and the wrist point
    into ``out[10:13]``; returns ``(code, psi)`` with ``psi`` the turn about S-W that brought the
    elbow into the limits."""
    Rt = _m(R)
    # Orthonormality: the algebra below assumes an exact rotation.
    dev = 0.0
    for i in range(3):
        for j in range(3):
            g = Rt[i] * Rt[j] + Rt[3 + i] * Rt[3 + j] + Rt[6 + i] * Rt[6 + j]
            dev = max(dev, abs(g - (1.0 if i == j else 0.0)))
    det = _dot((Rt[0], Rt[1], Rt[2]), _cross((Rt[3], Rt[4], Rt[5]), (Rt[6], Rt[7], Rt[8])))
    if not (dev <= 1e-12 and det > 0.0 and math.isfinite(p[0] + p[1] + p[2])):
        return UNCHECKED, 0.0
    W = _add(_v(p), _mv(Rt, _v(G[16])))
    code, E, d, z = _field_elbow(W, G)
    if code != FOUND:
        return code, 0.0
    out[7], out[8], out[9] = E[0], E[1], E[2]
    out[10], out[11], out[12] = W[0], W[1], W[2]
    return _decode(E, W, Rt, W, True, d, z, G, L, 2, out)


# The work array of the single-target path (:func:`solve_pose_w`, :func:`check_pose_w`): one
# kernel argument instead of five, since each array argument costs numba's dispatcher about
# 0.1 us. Offsets: the robot's constants ``G`` (18, 3), the limits and reference ``L`` (3, 7), the
# configuration slots (as floats), the end-effector frame's placement in its parent joint
# (Pinocchio's storage), the target (position, then the rotation row by row; written by the
# solve), and ``out`` (27 values, then the configuration).
W_G, W_L, W_SLOTS, W_FRAME, W_TARGET, W_OUT = 0, 54, 75, 89, 101, 113


@jit
def solve_pose_w(p, R, W):
    """One full-pose target (:func:`solve_pose`), its constants and results in the work array ``W``
    (offsets ``W_*``). On ``FOUND``, also: the link slacks :math:`r_1 - |E - S|`,
    :math:`r_2 - |W - E|` into ``out[13:15]``, the node points S, E, W and the tip into
    ``out[15:27]``, the Pinocchio configuration into ``out[27:]`` (:func:`_write_q`; the other
    entries are left as they are) and the target into ``W`` for :func:`check_pose_w`. One call
    does what the scalar path's Python would in several."""
    if p.shape[0] != 3 or R.shape[0] != 3 or R.shape[1] != 3:
        return UNCHECKED, 0.0  # the caller checks the layout only: the general path names it
    G = W[W_G:W_L].reshape((18, 3))
    out = W[W_OUT:]
    code, psi = solve_pose(p, R, G, W[W_L:W_SLOTS].reshape((3, 7)), out)
    if code == FOUND:
        _write_found(p, G, W[W_SLOTS:W_FRAME], out)
        Rt = _m(R)
        for i in range(3):
            W[W_TARGET + i] = p[i]
        for i in range(9):
            W[W_TARGET + 3 + i] = Rt[i]
    return code, psi


@jit
def check_pose_w(J, W):
    """Position and orientation error of the end effector at ``J * M`` against the target that
    :func:`solve_pose_w` copied into ``W``; ``J``: the placement of the frame's parent joint that
    Pinocchio's ``forwardKinematics`` wrote, ``M`` the frame's fixed placement in it (both
    Pinocchio's storage; ``J * M`` is what ``updateFramePlacement`` computes)."""
    t = W[W_TARGET:W_OUT]
    return _joint_frame_error(J, W[W_FRAME:W_TARGET], (t[0], t[1], t[2]),
                              (t[3], t[4], t[5], t[6], t[7], t[8], t[9], t[10], t[11]))


@jit
def _joint_frame_error(f, M, p, Rt):
    """Errors of the placement ``f * M`` (both 12 values in Pinocchio's storage: the rotation
    column by column, then the translation) against the position ``p`` and the rotation ``Rt``
    (a row-major 9-tuple)."""
    Rm = (M[0], M[3], M[6], M[1], M[4], M[7], M[2], M[5], M[8])
    Rj = (f[0], f[3], f[6], f[1], f[4], f[7], f[2], f[5], f[8])
    return _pose_error(_add(_mv(Rj, (M[9], M[10], M[11])), (f[9], f[10], f[11])), _mm(Rj, Rm),
                       p, Rt)


@jit
def _write_found(p, G, slots, out):
    """After a branch is found (angles in ``out[:7]``, elbow and wrist in ``out[7:13]``): the
    link slacks into ``out[13:15]``, the node points S, E, W and the tip ``p`` into
    ``out[15:27]``, the configuration into ``out[27:]`` (:func:`_write_q`)."""
    S, E, W = _v(G[0]), (out[7], out[8], out[9]), (out[10], out[11], out[12])
    out[13] = _norm(_v(G[1])) - _norm(_sub(E, S))
    out[14] = _norm(_v(G[2])) - _norm(_sub(W, E))
    for i in range(3):  # the node points S, E, W, tip
        out[15 + i], out[18 + i], out[21 + i], out[24 + i] = S[i], E[i], W[i], p[i]
    _write_q(slots, out)


@jit
def _write_q(slots, out):
    """The configuration of the angles ``out[:7]`` into ``out[27:]`` (:func:`_put_q`)."""
    _put_q(slots, out, out, 27)


@jit
def _put_q(slots, angles, q, start):
    """The chain angles ``angles[:7]`` into the configuration ``q[start:]``: chain joint ``i``
    at ``slots[i]``, or ``(cos, sin)`` from there for a continuous joint (``slots[7 + i]`` is
    1); the other entries are left as they are."""
    for i in range(7):
        j = start + int(slots[i])  # the slots may be stored as floats (solve_pose_w)
        if slots[7 + i]:
            q[j], q[j + 1] = math.cos(angles[i]), math.sin(angles[i])
        else:
            q[j] = angles[i]


@jit
def joint_frame_error(J, M, p, R):
    """Position and orientation error of the end effector at ``J * M`` (:func:`check_pose_w`)
    against the target ``p``, ``R``."""
    return _joint_frame_error(J, M, _v(p), _m(R))


@jit
def _pose_error(t, R, p, Rt):
    M = _mm(_t(R), Rt)
    return (_norm(_sub(t, p)), math.atan2(0.5 * _norm((M[7] - M[5], M[2] - M[6], M[3] - M[1])),
                                          0.5 * (M[0] + M[4] + M[8] - 1.0)))


@jit
def pose_error(t, R, p, Rt):
    """Position error ``|t - p|`` and the angle of ``R^T Rt``."""
    return _pose_error(_v(t), _m(R), _v(p), _m(Rt))

