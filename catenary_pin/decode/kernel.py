"""The compiled full-pose path of one solver (:class:`PoseKernel`), and the names of the
compiled S-R-S kernels it calls.

For a full pose the node problem has one free node, the elbow ``E``, and its optimum is closed
form (:func:`catenary_pin.nodes.elbow.elbow_closed_form`): the minimiser of :math:`c^\\top E`
over the circle where :math:`|E - S| = r_1` and :math:`|W - E| = r_2` meet. Decoding is
closed form too
(:mod:`catenary_pin.decode.srs`, product-of-exponentials about the neutral axes): joint 4 from
:math:`|W - S|` (two values), the shoulder rotation from the triangle S, E, W and the wrist
rotation from the attitude, each split into three Davenport angles (two values): 8 branches. Each
branch is shifted by :math:`2\\pi` multiples into the limits, nearest to the reference; the in-limit
branch nearest the reference wins. When none is in the limits the elbow turns about S-W, nearest
turns first (5 degree steps, then 1 degree), as the scalar search does; the batch then searches
the joint-limit boundary (:mod:`catenary_pin.decode.boundary`).

The kernels live in one module per concept, each compiled by numba and cached on disk
(:mod:`catenary_pin.decode.compiled`):

========================================  =======================================================
:mod:`~catenary_pin.decode.vec`           3-tuples and row-major 9-tuple rotations
:mod:`~catenary_pin.decode.euler`         Davenport angles, limit shifts
:mod:`~catenary_pin.decode.branches`      joint 4, the 8 branches at one elbow, the field's elbow
:mod:`~catenary_pin.decode.scan`          the elbow-circle scan and its closed-form filter
:mod:`~catenary_pin.decode.boundary`      the joint-limit boundary search (the batch's certificate)
:mod:`~catenary_pin.decode.pose`          one full pose, its work array, the FK check
:mod:`~catenary_pin.decode.wrists`        held wrists of position targets
:mod:`~catenary_pin.decode.chunks`        the batch's threaded row chunks and FK confirmation
========================================  =======================================================

They are the arithmetic of the numpy code in :mod:`catenary_pin.decode.srs`, written for scalars
so that a solve costs microseconds. They settle only the regular case: singular geometry (S, E,
W aligned, a gimbal lock, a field along S-W) returns a code and the caller takes the general
path, which has the previous-value rules. ``python -m catenary_pin._numba_warm`` fills the cache.
"""

from __future__ import annotations

import ctypes

import numpy as np
import pinocchio as pin

from catenary_pin.decode.boundary import limit_boundary
from catenary_pin.decode.branches import _best_branch, _field_elbow, _joint4
from catenary_pin.decode.chunks import (
    chunk_done,
    confirm_joint_frames,
    confirm_rows,
    rotation_defects,
    solve_pose_chunks,
)
from catenary_pin.decode.compiled import (
    _EYE,
    BOUNDARY,
    FOUND,
    LIMITS,
    SINGULAR,
    UNCHECKED,
    UNREACHABLE,
)
from catenary_pin.decode.euler import _middle, _split, _split1
from catenary_pin.decode.pose import (
    W_FRAME,
    W_G,
    W_L,
    W_OUT,
    W_SLOTS,
    W_TARGET,
    check_pose_w,
    joint_frame_error,
    pose_error,
    solve_pose,
    solve_pose_w,
)
from catenary_pin.decode.scan import _turn_filter, _turn_may_fit, decode_nodes
from catenary_pin.decode.vec import _rodrigues
from catenary_pin.decode.wrists import decode_position_q, first_wrist, wrist_candidates
from catenary_pin.geometry import perpendicular as orthogonal_unit

__all__ = [
    "BOUNDARY", "FOUND", "LIMITS", "SINGULAR", "UNCHECKED", "UNREACHABLE", "W_FRAME", "W_G",
    "W_L", "W_OUT", "W_SLOTS", "W_TARGET", "PoseKernel", "_best_branch", "_field_elbow",
    "_joint4", "_middle", "_rodrigues", "_split", "_split1", "_turn_filter", "_turn_may_fit",
    "check_pose_w", "chunk_done", "confirm_joint_frames", "confirm_rows", "decode_nodes",
    "decode_position_q", "first_wrist", "joint_frame_error", "limit_boundary", "pose_error",
    "rotation_defects",
    "solve_pose", "solve_pose_chunks", "solve_pose_w", "wrist_candidates",
]


def _placement_memory(M):
    """The 12 doubles of a placement that lives in a Pinocchio Data (``data.oMf[i]``,
    ``data.oMi[j]``) as a byte view of that storage; None when the binding does not expose it
    that way."""
    R, t = M.rotation, M.translation
    try:
        ra, ta = R.__array_interface__["data"][0], t.__array_interface__["data"][0]
    except (AttributeError, KeyError, TypeError):
        return None
    if R.dtype != np.float64 or t.dtype != np.float64 or not R.flags.f_contiguous \
            or ta - ra != 9 * 8 or R.flags.owndata or t.flags.owndata:
        return None
    return memoryview((ctypes.c_double * 12).from_address(ra)).cast("B")


def joint_placement(model, jid: int, q0):
    """A Pinocchio Data of its own and the 12 doubles of its placement of joint ``jid``, read in
    place after each ``forwardKinematics`` call (the rotation column by column, then the
    translation); None for them when the binding does not expose that storage (checked at
    ``q0`` against the SE3 accessor: the SE3 objects are read then)."""
    data = model.createData()
    view = _placement_memory(data.oMi[jid])
    if view is None:
        return data, None
    F = np.frombuffer(view, dtype=np.float64)
    pin.forwardKinematics(model, data, q0)
    M = data.oMi[jid]
    ok = np.array_equal(F, np.concatenate([M.rotation.ravel(order="F"), M.translation]))
    return data, F if ok else None


class PoseKernel:
    """The compiled full-pose path of one solver: the robot's constants packed once, the kernel
    call and the Pinocchio FK check.

    ``G`` (18, 3): S, a, b (shoulder to elbow and elbow to wrist at the neutral configuration), the
    7 axes, the two helper vectors, the neutral end-effector rotation (3 rows), the field, the
    wrist point in the end-effector frame and the wrist-to-tip vector at the neutral
    configuration. ``L`` (3, 7): lower limits, upper limits, reference.
    """

    def __init__(self, robot, dec, lo, hi, field, ref):
        w = np.asarray(dec.w, dtype=float)
        G = np.vstack([dec.S, dec.a, dec.b, w, orthogonal_unit(w[2]), orthogonal_unit(w[6]),
                       dec.R_ee0, field, dec.w_ee, dec.t0])
        L = np.vstack([lo, hi, ref])
        self.robot = robot
        # one kernel per solver, with its own Pinocchio data (a Robot may be shared by threads)
        self.model, self.data, self.fid = robot.model, robot.model.createData(), robot.ee_frame_id
        idx, two, q0 = robot._chain_slots()
        self.slots = np.concatenate([idx, two]).astype(np.int64)
        # The frame's placement in its parent joint (the FK checks apply it, as Pinocchio's
        # updateFramePlacement does).
        self.jid = self.model.frames[self.fid].parentJoint
        Mf = self.model.frames[self.fid].placement
        self.frame_in_joint = np.concatenate([Mf.rotation.ravel(order="F"), Mf.translation])
        # The work array of the single-target path (solve_pose_w; offsets W_*); G, L and out
        # are views of it, for the other kernels. ``out`` ends with the configuration (the
        # neutral one outside the chain), which :attr:`q` views.
        self.W = np.concatenate([G.ravel(), L.ravel(), self.slots, self.frame_in_joint,
                                 np.zeros(12), np.zeros(27), q0]).astype(float)
        self.G = self.W[W_G:W_L].reshape(18, 3)
        self.L = self.W[W_L:W_SLOTS].reshape(3, 7)
        self.out = self.W[W_OUT:]
        self.q = self.out[27:]
        self._slack, self._nodes = self.out[13:15], self.out[15:27].reshape(4, 3)
        # A Pinocchio Data of the kernel's own, whose placement of the frame's parent joint is
        # read in place after each forwardKinematics call (None when the binding does not
        # expose Pinocchio's storage: then the SE3 objects are read).
        self.fk_data, self.joint = joint_placement(self.model, self.jid, q0)

    def work(self, G=None, L=None) -> np.ndarray:
        """A copy of the work array :attr:`W` with another ``G`` (a field) or ``L`` (a
        reference)."""
        W = self.W.copy()
        if G is not None:
            W[W_G:W_L] = G.ravel()
        if L is not None:
            W[W_L:W_SLOTS] = L.ravel()
        return W

    def results(self, W) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The configuration, the link slacks and the node points (4, 3) that
        :func:`solve_pose_w` wrote into ``W``, as arrays of the caller's own (copies when ``W``
        is :attr:`W`, which the next solve overwrites; views of a copy made by :meth:`work`)."""
        if W is self.W:
            return self.q.copy(), self._slack.copy(), self._nodes.copy()
        out = W[W_OUT:]
        return out[27:], out[13:15], out[15:27].reshape(4, 3)

    def check(self, W) -> tuple[float, float]:
        """Pinocchio FK of the configuration that :func:`solve_pose_w` wrote into ``W``: one
        ``forwardKinematics`` call on the kernel's own Data, the placement read where Pinocchio
        wrote it and the errors against ``W``'s target (:func:`check_pose_w`)."""
        q = self.q if W is self.W else W[W_OUT + 27:]
        if self.joint is None:
            t = W[W_TARGET:W_OUT]
            return self.fk_error(q, t[:3], t[3:].reshape(3, 3))
        pin.forwardKinematics(self.model, self.fk_data, q)
        return check_pose_w(self.joint, W)

    def with_reference(self, ref) -> np.ndarray:
        L = self.L.copy()
        L[2] = ref
        return L

    def with_field(self, field) -> np.ndarray:
        G = self.G.copy()
        G[15] = field
        return G

    def decode(self, E, W, tip, R, L=None, n_steps=2) -> tuple[int, float]:
        """Kernel decoding of node points (:func:`decode_nodes`); the angles are in
        :attr:`out`."""
        full = R is not None
        return decode_nodes(np.asarray(E, dtype=float), np.asarray(W, dtype=float),
                            np.asarray(tip, dtype=float), R if full else _EYE, full, self.G,
                            self.L if L is None else L, n_steps, self.out)

    def first_wrist(self, Ws, tip, G=None, L=None, n_steps=1) -> tuple[int, int, float]:
        """:func:`first_wrist` over the wrist candidates ``Ws`` (K, 3)."""
        return first_wrist(np.ascontiguousarray(Ws, dtype=float), np.asarray(tip, dtype=float),
                           self.G if G is None else G, self.L if L is None else L, n_steps,
                           self.slots, self.out)

    def decode_position(self, E, W, tip, G, L, held_first, wrists) -> tuple[int, float, bool]:
        """:func:`decode_position_q`; ``wrists``: ``(S, r3, dmin, dmax, turns)`` of the held
        wrist candidates. The configuration is in :attr:`q` on ``FOUND``."""
        return decode_position_q(E, W, tip, G, L, self.slots, held_first, *wrists, self.out)

    def solve(self, p, R, G=None, L=None) -> tuple[int, float]:
        """Kernel solve of one target; the angles, elbow and wrist are in :attr:`out`."""
        return solve_pose(p, R, self.G if G is None else G, self.L if L is None else L, self.out)

    def fk_check(self, q, p, R) -> tuple[float, float]:
        """:meth:`fk_error` through the kernel's own Data: one ``forwardKinematics`` call and
        the placement of the frame's parent joint read where Pinocchio wrote it."""
        if self.joint is None:
            return self.fk_error(q, p, R)
        pin.forwardKinematics(self.model, self.fk_data, q)
        return joint_frame_error(self.joint, self.frame_in_joint, p, R)

    def fk_error(self, q, p, R) -> tuple[float, float]:
        """Position and orientation error of ``q``'s end effector, by Pinocchio FK."""
        pin.forwardKinematics(self.model, self.data, q)
        M = pin.updateFramePlacement(self.model, self.data, self.fid)
        return pose_error(M.translation, M.rotation, p, R)

    def fk_joint_frames(self, Q) -> np.ndarray:
        """Placements (K, 12) of the end-effector frame's parent joint at configurations ``Q``
        (K, nq) by Pinocchio FK, one ``pin.forwardKinematics`` call per row (no frame update:
        :func:`confirm_joint_frames` applies the frame's fixed placement), read from the Data
        it wrote; rows of Pinocchio's storage (the rotation column by column, then the
        translation)."""
        m, jid = self.model, self.jid
        d = m.createData()  # one per call (thread safety), kept alive while its storage is read
        fk = pin.forwardKinematics
        n = len(Q)
        view = _placement_memory(d.oMi[jid])
        if view is not None and n:
            buf = bytearray()
            put = buf.extend
            for q in Q:
                fk(m, d, q)
                put(view)
            F = np.frombuffer(buf, dtype=np.float64).reshape(n, 12)
            # The view must be the placement Pinocchio wrote: the last row against the SE3
            # accessor (exactly: the same doubles).
            M = d.oMi[jid]
            if np.array_equal(F[-1], np.concatenate([M.rotation.ravel(order="F"),
                                                      M.translation])):
                return F
        F = np.empty((n, 12))
        for i, q in enumerate(Q):
            fk(m, d, q)
            M = d.oMi[jid]
            F[i, :9] = M.rotation.ravel(order="F")
            F[i, 9:] = M.translation
        return F

