"""One full pose of an offset 7-DOF arm in one compiled call (:func:`offset_pose_w`): the q7
search of :meth:`catenary_pin.ik.offset_srs.OffsetSRSStrategy` (samples of q7, zooms where no
sample has a solution inside the limits, one refined cell) over
:func:`~catenary_pin.decode.offset_kernel.offset_scan`, the Pinocchio configuration of the chosen
angles and the target copied for the FK confirmation
(:func:`~catenary_pin.decode.six_r_pose.check_pose_6r_w`, whose header entries this work array
shares).

The work array ``W`` starts with a header of offsets (the same entries as
:mod:`catenary_pin.decode.six_r_pose` where they name the same part): the decoder's constants
``C`` (17, 3), the limits and reference (3, 7), the field on E and on W, the base q7 grid, the
scan's scratch (samples, margins, violations), the chosen angles, the configuration slots, the
frame's placement in its parent joint, the target and the configuration.
"""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin

from catenary_pin.decode.compiled import jit
from catenary_pin.decode.euler import _shift
from catenary_pin.decode.offset_kernel import _scan
from catenary_pin.decode.six_r_pose import H_BYREF, H_FRAME, H_TARGET, H, check_pose_6r_w
from catenary_pin.decode.vec import (
    _add,
    _cross,
    _dot,
    _m,
    _mm,
    _mv,
    _norm,
    _rodrigues,
    _scale,
    _sub,
    _t,
    _v,
)

#: Header entries of this layout (H_FRAME, H_TARGET, H_BYREF as in six_r_pose).
O_C, O_L, O_F, O_GRID, O_BUF, O_OUT, O_SLOTS, O_Q, O_POLISH = 0, 1, 2, 3, 4, 5, 8, 9, 11
NEAR = 21  # samples of q7 within 0.1 rad of q_prev's, scanned first when tracking
BAD_INPUT, POLISH_FAILED = -1, 3


@jit
def _linspace_into(buf, n, center, half, lo, hi):
    """``clip(center + linspace(-half, half, n), lo, hi)`` into ``buf[:n]``."""
    step = 2.0 * half / (n - 1)
    for k in range(n):
        buf[k] = min(hi, max(lo, center - half + k * step))


@jit
def _polish(C, X, a, p, R, lo, hi):
    """Gauss-Newton steps (the least-norm step of the 6x7 Jacobian) on the joint angles ``a``
    towards ``(p, R)`` with the arm's own product of exponentials (``C``'s axes; ``X``: the
    axis points, 7 x 3 values, then the neutral angles): an approximate structure's answer (URDF
    rounding) brought onto the real arm. Whether it converged to 1e-12 inside the limits."""
    J = np.empty((6, 7))
    A = np.empty((6, 7))
    Rt = _m(R)
    for it in range(8):
        G, g = (1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0), (0.0, 0.0, 0.0)
        for i in range(7):
            w, r = _v(C[i]), (X[3 * i], X[3 * i + 1], X[3 * i + 2])
            ws, rs = _mv(G, w), _add(_mv(G, r), g)
            J[0, i], J[1, i], J[2, i] = ws[0], ws[1], ws[2]
            J[3, i], J[4, i], J[5, i] = rs[0], rs[1], rs[2]  # the axis point, for now
            E = _rodrigues(w, a[i] - X[21 + i])
            g, G = _add(_mv(G, _sub(r, _mv(E, r))), g), _mm(G, E)
        pe = _add(_mv(G, _v(C[10])), g)
        Re = _mm(G, (C[14, 0], C[14, 1], C[14, 2], C[15, 0], C[15, 1], C[15, 2], C[16, 0],
                     C[16, 1], C[16, 2]))
        ep = _sub(_v(p), pe)
        D = _mm(Rt, _t(Re))
        c = max(-1.0, min(1.0, 0.5 * (D[0] + D[4] + D[8] - 1.0)))
        ang = math.acos(c)
        k = 0.5 if ang < 1e-8 else 0.5 * ang / math.sin(ang)
        er = (k * (D[7] - D[5]), k * (D[2] - D[6]), k * (D[3] - D[1]))
        err = max(_norm(ep), _norm(er))
        if err < 1e-13:
            break
        if it == 7 or ang > 0.1:
            return False
        for i in range(7):  # linear rows: w_i x (pe - r_i)
            lin = _cross((J[0, i], J[1, i], J[2, i]), _sub(pe, (J[3, i], J[4, i], J[5, i])))
            J[3, i], J[4, i], J[5, i] = J[0, i], J[1, i], J[2, i]
            J[0, i], J[1, i], J[2, i] = lin[0], lin[1], lin[2]
        e = (ep[0], ep[1], ep[2], er[0], er[1], er[2])
        for r in range(6):  # [J J^T | e]
            for c2 in range(6):
                acc = 0.0
                for i in range(7):
                    acc += J[r, i] * J[c2, i]
                A[r, c2] = acc + (1e-14 if r == c2 else 0.0)
            A[r, 6] = e[r]
        for c2 in range(6):  # Gauss-Jordan, partial pivoting
            piv = c2
            for r in range(c2 + 1, 6):
                if abs(A[r, c2]) > abs(A[piv, c2]):
                    piv = r
            if A[piv, c2] == 0.0:
                return False
            for j in range(7):
                A[piv, j], A[c2, j] = A[c2, j], A[piv, j]
            d = A[c2, c2]
            for j in range(7):
                A[c2, j] /= d
            for r in range(6):
                if r != c2:
                    f = A[r, c2]
                    for j in range(7):
                        A[r, j] -= f * A[c2, j]
        for i in range(7):
            step = 0.0
            for r in range(6):
                step += J[r, i] * A[r, 6]
            a[i] += step
    for i in range(7):
        if not lo[i] - 1e-9 <= a[i] <= hi[i] + 1e-9:
            return False
    return True


@jit
def _bounds(C, p, R, grid, n, fe, fw, use_prev, ref, lo, hi, bounds):
    r"""Lower bounds ``bounds[:n]`` on the score of any solution at each sample of ``grid``,
    which let the scan take the samples best bound first and stop at the first bound no
    better than its best (the same answer as the full scan, certified by the bounds).

    The field's potential: the wrist :math:`W(q_7)` is known, and the elbow of every solution
    lies on the circle :math:`|E - S| = r_1`, :math:`|E - W| = r_2` (both distances fixed in
    links 3 and 4), whose least :math:`f_E \cdot E` is :math:`f_E \cdot c - \rho\,|f_E -
    (f_E \cdot u) u|` (centre ``c``, radius ``rho``, axis ``u`` along S-W). With ``use_prev``
    the joint motion is at least that of q7. A sample whose spheres do not meet has no
    solution: its bound is 1e300 (last, and never a reason to stop before a solution)."""
    S, E0, W0, T0, P7 = _v(C[7]), _v(C[8]), _v(C[9]), _v(C[10]), _v(C[11])
    if use_prev:
        for k in range(n):
            bounds[k] = abs(_shift(grid[k], ref[6], lo[6], hi[6]) - ref[6]) - 1e-12
        return
    MR = (C[14, 0], C[14, 1], C[14, 2], C[15, 0], C[15, 1], C[15, 2], C[16, 0], C[16, 1], C[16, 2])
    GR = _mm(_m(R), _t(MR))
    Gp = _sub(_v(p), _mv(GR, T0))
    r1, r2 = _norm(_sub(E0, S)), _norm(_sub(W0, E0))
    h7, w7 = _v(C[6]), _sub(W0, P7)
    for k in range(n):
        W = _add(_mv(GR, _add(P7, _mv(_rodrigues(h7, -grid[k]), w7))), Gp)
        v = _sub(W, S)
        d = _norm(v)
        if d < 1e-12 or d > r1 + r2 or d < abs(r1 - r2):
            bounds[k] = 1e300
            continue
        u = _scale(1.0 / d, v)
        a = 0.5 * (r1 * r1 - r2 * r2 + d * d) / d
        rho = math.sqrt(max(0.0, r1 * r1 - a * a))
        fu = _dot(fe, u)
        perp = _sub(fe, _scale(fu, u))
        bounds[k] = (_dot(fw, W) + _dot(fe, S) + a * fu - rho * _norm(perp)
                     - 1e-12 * (1.0 + abs(_dot(fw, W)) + abs(_dot(fe, S)) + r1))


@jit
def _order(keys, n, order):
    """The indices of ``keys[:n]`` in ascending order into ``order[:n]`` (insertion sort: a
    few dozen keys, and far less to compile than numpy's sort)."""
    for i in range(n):
        k, j = keys[i], i
        while j > 0 and keys[order[j - 1]] > k:
            order[j] = order[j - 1]
            j -= 1
        order[j] = i


@jit
def offset_pose_w(p, R, W, zoom_limit, samples):
    """The full pose ``(p, R)`` on the work array ``W``: returns 0 (the chosen angles, the
    configuration and the target written), 1 (no solution at any sample: out of reach, or only
    between samples), 2 (solutions, none inside the limits) or ``BAD_INPUT`` (shapes, values
    not finite, or not a rotation to 1e-9). An approximate structure's answer is then polished
    by :func:`polish_pose_w`."""
    if p.shape[0] != 3 or R.shape[0] != 3 or R.shape[1] != 3:
        return BAD_INPUT
    dev = 0.0
    for i in range(3):
        if not math.isfinite(p[i]):
            return BAD_INPUT
        for j in range(3):
            if not math.isfinite(R[i, j]):
                return BAD_INPUT
            g = R[0, i] * R[0, j] + R[1, i] * R[1, j] + R[2, i] * R[2, j]
            dev = max(dev, abs(g - (1.0 if i == j else 0.0)))
    det = (R[0, 0] * (R[1, 1] * R[2, 2] - R[1, 2] * R[2, 1])
           - R[0, 1] * (R[1, 0] * R[2, 2] - R[1, 2] * R[2, 0])
           + R[0, 2] * (R[1, 0] * R[2, 1] - R[1, 1] * R[2, 0]))
    if dev > 1e-9 or det <= 0.0:
        return BAD_INPUT
    oc, ol, of, og, ob = int(W[O_C]), int(W[O_L]), int(W[O_F]), int(W[O_GRID]), int(W[O_BUF])
    C = W[oc:oc + 51].reshape((17, 3))
    lo, hi, ref = W[ol:ol + 7], W[ol + 7:ol + 14], W[ol + 14:ol + 21]
    fe, fw = (W[of], W[of + 1], W[of + 2]), (W[of + 3], W[of + 4], W[of + 5])
    base = W[og:og + samples]
    size = samples + NEAR
    buf, margin, viol = W[ob:ob + size], W[ob + size:ob + 2 * size], W[ob + 2 * size:ob + 3 * size]
    bounds = W[ob + 3 * size:ob + 4 * size]
    out = W[int(W[O_OUT]):int(W[O_OUT]) + 7]
    use_prev = W[H_BYREF] != 0.0
    lo7, hi7 = base[0], base[samples - 1]
    n = samples
    if use_prev:
        _linspace_into(buf, NEAR, ref[6], 0.1, lo7, hi7)
        buf[NEAR:size] = base
        n = size
    else:
        buf[:samples] = base
    # One call site of the scan (each would compile a copy of it): the coarse grid and its
    # zooms, then one refined cell about the chosen q7 (its own answer kept if the cell has
    # none).
    zooms, fine, keep, order = 0, False, np.empty(7), np.empty(size, dtype=np.int64)
    while True:
        _bounds(C, p, R, buf, n, fe, fw, use_prev, ref, lo, hi, bounds)
        _order(bounds, n, order)
        code, _ = _scan(C, p, R, buf[:n], lo, hi, ref, fe, fw, use_prev, out, margin[:n],
                        viol[:n], order[:n], bounds[:n])
        if fine:
            if code != 0:
                out[:] = keep
            break
        if code == 0:
            keep[:] = out
            step = (base[1] - base[0]) if not use_prev else 0.01
            _linspace_into(buf, 9, out[6], step, lo7, hi7)
            n, fine = 9, True
            continue
        if zooms == zoom_limit:
            return code
        # Solutions only between samples (a near-S-R-S wrist reaches a pose in a narrow q7
        # window), or inside the limits only between them: zoom 16-fold into the cell of the
        # sample nearest to having one.
        i = int(np.argmax(margin[:n])) if code == 1 else int(np.argmin(viol[:n]))
        _linspace_into(buf, samples, buf[i], 2.0 * (buf[1] - buf[0]), lo7, hi7)
        n = samples
        zooms += 1
    _write_configuration(W, out)
    ot = int(W[H_TARGET])
    for i in range(3):
        W[ot + i] = p[i]
        for j in range(3):
            W[ot + 3 + 3 * i + j] = R[i, j]
    return 0


@jit
def _write_configuration(W, out):
    """The Pinocchio configuration of the angles ``out`` into ``W``: (cos, sin) for a
    continuous joint."""
    os_, oq = int(W[O_SLOTS]), int(W[O_Q])
    for i in range(7):
        j = oq + int(W[os_ + i])
        if W[os_ + 7 + i] != 0.0:
            W[j], W[j + 1] = math.cos(out[i]), math.sin(out[i])
        else:
            W[j] = out[i]


@jit
def polish_pose_w(p, R, W):
    """After :func:`offset_pose_w` found an approximate structure's answer: polish it onto the
    arm (:func:`_polish`) and write its configuration; 0, or ``POLISH_FAILED`` (the unpolished
    answer stays, for the general path's polish). A kernel of its own, so that exact arms do
    not compile it."""
    oc, ol = int(W[O_C]), int(W[O_L])
    out = W[int(W[O_OUT]):int(W[O_OUT]) + 7]
    a = out.copy()
    if not _polish(W[oc:oc + 51].reshape((17, 3)), W[oc + 51:ol], a, p, R, W[ol:ol + 7],
                   W[ol + 7:ol + 14]):
        return POLISH_FAILED
    out[:] = a
    _write_configuration(W, out)
    return 0


class OffsetPose:
    """The work array of one offset strategy (:func:`offset_pose_w`) and a Pinocchio Data of
    its own for the FK confirmation. ``C``: the decoder's constants (17, 3); ``grid``: the
    base samples of q7 over its range; ``field``: the default field (a vector, or the rows of
    E and W); ``points``, ``q0_angles``: the axis points (7, 3) and the chain angles where the
    axes and points were read (the exact product of exponentials); ``polish``: polish every
    answer on it (an approximate structure)."""

    def __init__(self, robot, C, lo, hi, ref, field, grid, points, q0_angles, polish):
        from catenary_pin.decode.kernel import joint_placement

        self.robot, self.model = robot, robot.model
        idx, two, q0 = robot._chain_slots()
        n, size = len(grid), len(grid) + NEAR
        parts = (51 + 28, 21, 6, n, 4 * size, 7, 12, 12, 14, len(q0))
        off = np.cumsum((H, *parts))
        W = np.zeros(int(off[-1]))
        # header: C, L, F, grid, scratch, out, frame, target, slots, configuration
        for e, k in zip((O_C, O_L, O_F, O_GRID, O_BUF, O_OUT, H_FRAME, H_TARGET, O_SLOTS, O_Q),
                        range(10), strict=True):
            W[e] = off[k]
        self.W, self.samples = W, n
        W[int(W[O_C]):int(W[O_L])] = np.concatenate([np.ravel(C), np.ravel(points), q0_angles])
        self.polish = bool(polish)
        W[O_POLISH] = 1.0 if polish else 0.0
        self.L = W[int(W[O_L]):int(W[O_L]) + 21].reshape(3, 7)
        self.L[0], self.L[1], self.L[2] = lo, hi, ref
        self.F = W[int(W[O_F]):int(W[O_F]) + 6].reshape(2, 3)
        self.ref0, self.field0 = np.array(ref, dtype=float), self._rows(field)
        self.F[:] = self.field0
        W[int(W[O_GRID]):int(W[O_GRID]) + n] = grid
        self.out = W[int(W[O_OUT]):int(W[O_OUT]) + 7]
        W[int(W[O_SLOTS]):int(W[O_SLOTS]) + 14] = np.concatenate([idx, two]).astype(float)
        fid = robot.ee_frame_id
        self.jid = self.model.frames[fid].parentJoint
        Mf = self.model.frames[fid].placement
        o = int(W[H_FRAME])
        W[o:o + 12] = np.concatenate([Mf.rotation.ravel(order="F"), Mf.translation])
        self.q = W[int(W[O_Q]):]
        self.q[:] = q0
        self._dirty = False
        self.fk_data, self.joint = joint_placement(self.model, self.jid, q0)
        self._fk = pin.forwardKinematics

    @staticmethod
    def _rows(field) -> np.ndarray:
        """The field's rows on E and W: one vector for both, or rows 1 and 2 of a per-node
        field (S, E, W, tip)."""
        f = np.asarray(field, dtype=float)
        return np.array([f, f]) if f.ndim == 1 else np.array([f[1], f[2]])

    def set(self, ref=None, field=None) -> None:
        """The reference (``q_prev``'s chain angles: the least joint motion chooses) and the
        field of the next solve; None: the defaults."""
        if ref is None and field is None:
            if self._dirty:
                self.L[2], self.F[:], self.W[H_BYREF] = self.ref0, self.field0, 0.0
                self._dirty = False
            return
        self._dirty = True
        self.L[2] = self.ref0 if ref is None else ref
        self.W[H_BYREF] = 0.0 if ref is None else 1.0
        self.F[:] = self.field0 if field is None else self._rows(field)

    def solve(self, p, R, zooms: int) -> int:
        """:func:`offset_pose_w` (``p``, ``R``: float64, C order), and for an approximate
        structure :func:`polish_pose_w` (``POLISH_FAILED``: the unpolished answer stays); the
        angles are in :attr:`out`, the configuration in :attr:`q`."""
        code = offset_pose_w(p, R, self.W, zooms, self.samples)
        if code == 0 and self.polish:
            return polish_pose_w(p, R, self.W)
        return code

    def check(self) -> tuple[float, float]:
        """Pinocchio FK of :attr:`q`: the requested frame's errors against the target."""
        self._fk(self.model, self.fk_data, self.q)
        if self.joint is not None:
            return check_pose_6r_w(self.joint, self.W)
        M = pin.updateFramePlacement(self.model, self.fk_data, self.robot.ee_frame_id)
        J = np.concatenate([M.rotation.ravel(order="F"), M.translation])
        W = self.W.copy()
        o = int(W[H_FRAME])
        W[o:o + 12] = np.concatenate([np.eye(3).ravel(), np.zeros(3)])
        return check_pose_6r_w(J, W)
