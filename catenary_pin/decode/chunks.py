"""The batch's compiled loops: full poses over row chunks claimed by threads from an atomic
counter (:func:`solve_pose_chunks`, :mod:`catenary_pin.decode.atomics`), the FK confirmation of
the rows from Pinocchio's joint placements (:func:`confirm_joint_frames`) and the rotation check
of the input (:func:`rotation_defects`).
"""

from __future__ import annotations

import math

import numpy as np

from catenary_pin._numba_cache import deferred
from catenary_pin.decode.boundary import boundary_pose
from catenary_pin.decode.compiled import BOUNDARY, FOUND, LIMITS, jit
from catenary_pin.decode.pose import _joint_frame_error, _put_q, solve_pose
from catenary_pin.decode.vec import _cross, _dot, _m, _v

# numba intrinsics: imported with numba, on the first kernel call (catenary_pin._numba_cache)
fetch_add, load_acquire, store_release = deferred("catenary_pin.decode.atomics", "fetch_add",
                                                  "load_acquire", "store_release")


@jit
def solve_pose_chunks(P, Rs, G, L, slots, Q, codes, bounds, state, boundary):
    """:func:`solve_pose` over ``N`` targets in the row chunks ``[bounds[c], bounds[c + 1])``,
    each found branch written as its Pinocchio configuration into the row of ``Q`` (N, nq), as
    :func:`solve_pose_w` places it (``Q``'s other entries are left as they are: the neutral
    configuration, say), and each row's code into ``codes``. With ``boundary``, a row that no
    turn of the elbow brings into the limits is searched on the limit boundary
    (:func:`~catenary_pin.decode.boundary.boundary_pose`): ``LIMITS`` is then the compiled
    certificate that the scalar solver's searches find nothing either, and ``BOUNDARY`` a
    clipped configuration for the FK check.

    Any number of threads may run it at once on the same arrays: each claims the next chunk from
    the counter ``state[0]`` (an atomic increment) until none is left, and once a chunk's rows
    are written sets its flag ``state[1 + c]`` to 1 with release ordering (:func:`chunk_done`
    reads it), so that a thread never needs the GIL between two chunks."""
    out = np.empty(13)
    n_chunks = bounds.shape[0] - 1
    while True:
        c = fetch_add(state, 0, 1)
        if c >= n_chunks:
            return
        for n in range(bounds[c], bounds[c + 1]):
            code, _ = solve_pose(P[n], Rs[n], G, L, out)
            if code == LIMITS and boundary:
                code, _ = boundary_pose(Rs[n], G, L, out)
            codes[n] = code
            if code == FOUND or code == BOUNDARY:
                _put_q(slots, out, Q[n], 0)
        store_release(state, 1 + c, 1)


@jit
def chunk_done(state, c):
    """Whether chunk ``c`` of :func:`solve_pose_chunks` is written (acquire ordering: its rows
    are then visible to the caller)."""
    return load_acquire(state, 1 + c) == 1


@jit
def confirm_joint_frames(J, M, start, codes, P, Rs, pos_tol, rot_tol, pos_err, rot_err,
                         success):
    """Position and orientation errors of the end effector at ``J[m] * M`` against the target
    of row ``n = start + m`` of ``P`` (N, 3) and ``Rs`` (N, 3, 3), into ``pos_err[n]``,
    ``rot_err[n]`` and ``success[n]`` (both within tolerance), for the rows whose code is
    ``FOUND`` (the others are left as they are). ``J`` (K, 12): the placements of the frame's
    parent joint that Pinocchio's ``forwardKinematics`` wrote; ``M`` (12): the frame's fixed
    placement in that joint (``model.frames[id].placement``); both in Pinocchio's storage (the
    rotation column by column, then the translation). ``J[m] * M`` is what Pinocchio's
    ``updateFramePlacement`` computes."""
    for m in range(J.shape[0]):
        n = start + m
        if codes[n] != FOUND and codes[n] != BOUNDARY:
            continue
        e = _joint_frame_error(J[m], M, _v(P[n]), _m(Rs[n]))
        pos_err[n], rot_err[n] = e[0], e[1]
        success[n] = e[0] <= pos_tol and e[1] <= rot_tol


@jit
def confirm_rows(J, M, rows, P, Rs, pos_tol, rot_tol, pos_err, rot_err, success):
    """:func:`confirm_joint_frames` for the rows ``rows`` (``J[m]`` is row ``rows[m]``'s
    placement): the batch runs FK on the rows the kernel settled only."""
    for m in range(J.shape[0]):
        n = rows[m]
        e = _joint_frame_error(J[m], M, _v(P[n]), _m(Rs[n]))
        pos_err[n], rot_err[n] = e[0], e[1]
        success[n] = e[0] <= pos_tol and e[1] <= rot_tol


@jit
def rotation_defects(Rs):
    """``max |R^T R - I|`` (entrywise) and the smallest determinant over ``Rs`` (N, 3, 3), and
    the sum of all entries (not finite when an entry is not: the caller's finite test)."""
    dev, det, total = 0.0, math.inf, 0.0
    for n in range(Rs.shape[0]):
        R = _m(Rs[n])
        for i in range(3):
            for j in range(3):
                g = R[i] * R[j] + R[3 + i] * R[3 + j] + R[6 + i] * R[6 + j]
                dev = max(dev, abs(g - (1.0 if i == j else 0.0)))
        for i in range(9):
            total += R[i]
        det = min(det, _dot((R[0], R[1], R[2]), _cross((R[3], R[4], R[5]), (R[6], R[7], R[8]))))
    return dev, det, total

