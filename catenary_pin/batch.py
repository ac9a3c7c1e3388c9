"""Many full-pose S-R-S targets in one call, vectorised with numpy.

For a full pose the node problem has one free node, the elbow, and its solution is closed form
(:func:`catenary_pin.ik.elbow_closed_form`): the minimiser of the linear field over the circle
where :math:`|E - S| = r_1` and :math:`|W - E| = r_2` meet. Decoding is closed form too
(:mod:`catenary_pin.decode`), so a whole batch is a fixed sequence of array operations over
``N`` targets and the 8 decoding branches; no convex solver runs.

Every configuration is then checked by Pinocchio FK, one call per target (the part that is not
vectorised). Targets the vectorised path does not settle -- out of the joint limits for the field's
elbow, singular (S, E, W aligned, gimbal lock), or not confirmed by FK -- go through
:class:`catenary_pin.IKSolver` one by one (elbow-circle search, previous-value rules), so the
batch reports exactly what the scalar solver would.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from . import result as st
from .errors import InvalidArgumentError, UnsupportedStructureError
from .ik import IKSolver
from .robot import Robot


@dataclass
class BatchResult:
    """Arrays over the ``N`` targets (``q`` is ``(N, nq)``; failed rows hold the neutral q)."""

    q: np.ndarray
    success: np.ndarray
    status: np.ndarray
    position_error: np.ndarray
    orientation_error: np.ndarray
    fallback: np.ndarray  # rows settled by the scalar solver
    solve_time: float  # whole call, FK verification included

    @property
    def rate(self) -> float:
        """Targets per second of the whole call."""
        return len(self.q) / self.solve_time if self.solve_time > 0 else float("inf")


def _skew(w: np.ndarray) -> np.ndarray:
    return np.array([[0.0, -w[2], w[1]], [w[2], 0.0, -w[0]], [-w[1], w[0], 0.0]])


def _rot(w: np.ndarray, angle: np.ndarray) -> np.ndarray:
    """Rodrigues' rotations about the fixed unit axis ``w`` by an array of angles."""
    K = _skew(w)
    s, c = np.sin(angle)[..., None, None], np.cos(angle)[..., None, None]
    return np.eye(3) + s * K + (1 - c) * (K @ K)


def _sincos(A, B, C):
    """The two solutions of ``A cos x + B sin x = C`` (arrays), and where they exist."""
    rho = np.hypot(A, B)
    ratio = C / np.where(rho > 1e-12, rho, 1.0)
    ok = (rho > 1e-12) & (np.abs(ratio) <= 1 + 1e-9)
    base = np.arctan2(B, A)
    delta = np.arccos(np.clip(ratio, -1.0, 1.0))
    return np.stack([base + delta, base - delta], axis=-1), ok


def _angle_about(axis, v, t):
    """Angle turning ``v`` onto ``t`` about ``axis`` (arrays of vectors, last axis 3)."""
    vp = v - (v @ axis)[..., None] * axis
    tp = t - (t @ axis)[..., None] * axis
    ok = (np.linalg.norm(vp, axis=-1) > 1e-9) & (np.linalg.norm(tp, axis=-1) > 1e-9)
    return np.arctan2(np.cross(vp, tp) @ axis, np.sum(vp * tp, axis=-1)), ok


def _split(R, w1, w2, w3):
    """Davenport angles ``R = rot(w1, a) rot(w2, b) rot(w3, c)`` for a stack of rotations:
    arrays ``(..., 2)`` for the two solutions, and a validity mask."""
    par = (w3 @ w2) * w2
    A = w1 @ (w3 - par)
    B = w1 @ np.cross(w2, w3)
    C = np.einsum("i,...ij,j->...", w1, R, w3) - w1 @ par
    b, ok = _sincos(np.full(C.shape, A), np.full(C.shape, B), C)  # (..., 2)
    v = _rot(w2, b) @ w3  # (..., 2, 3)
    Rw3 = np.broadcast_to((R @ w3)[..., None, :], v.shape)
    a, ok_a = _angle_about(w1, v, Rw3)
    R3 = np.swapaxes(_rot(w1, a) @ _rot(w2, b), -1, -2) @ R[..., None, :, :]
    x = np.cross(w3, [1.0, 0.0, 0.0])
    if np.linalg.norm(x) < 0.5:
        x = np.cross(w3, [0.0, 1.0, 0.0])
    x = x / np.linalg.norm(x)
    c, ok_c = _angle_about(w3, np.broadcast_to(x, v.shape), R3 @ x)
    return a, b, c, ok[..., None] & ok_a & ok_c


def _frames(u, v):
    """Orthonormal frames with first axis along ``u`` and ``u, v`` in the first plane."""
    e1 = u / np.linalg.norm(u, axis=-1, keepdims=True)
    v2 = v - np.sum(v * e1, axis=-1, keepdims=True) * e1
    n = np.linalg.norm(v2, axis=-1, keepdims=True)
    ok = n[..., 0] > 1e-9
    e2 = v2 / np.where(n > 1e-12, n, 1.0)
    return np.stack([e1, e2, np.cross(e1, e2)], axis=-1), ok


def _configurations(robot: Robot, angles: np.ndarray) -> np.ndarray:
    """Pinocchio configurations of many chain-angle vectors (continuous joints as cos, sin)."""
    Q = np.tile(robot.neutral(), (len(angles), 1))
    for k, j in enumerate(robot.structure.joints):
        jm = robot.model.joints[j]
        if jm.nq == 2:
            Q[:, jm.idx_q], Q[:, jm.idx_q + 1] = np.cos(angles[:, k]), np.sin(angles[:, k])
        else:
            Q[:, jm.idx_q] = angles[:, k]
    return Q


def _rotation_angle(R: np.ndarray) -> np.ndarray:
    """Angle of each rotation, accurate near zero (atan2 of the skew part and the trace)."""
    s = 0.5 * np.linalg.norm(np.stack([R[:, 2, 1] - R[:, 1, 2], R[:, 0, 2] - R[:, 2, 0],
                                        R[:, 1, 0] - R[:, 0, 1]], axis=1), axis=1)
    c = 0.5 * (np.trace(R, axis1=1, axis2=2) - 1.0)
    return np.arctan2(s, c)


def _wrist_for_tip(dec, R14, W, tip, q7):
    """Joints 5 and 6 pointing the last link at ``tip`` (joint 7 held at ``q7``), vectorised:
    ``rot(w5, a) rot(w6, b) t0 = R14^T (tip - W)``; arrays ``(n, 2, 2)`` and a validity mask."""
    w5, w6 = dec.w[4], dec.w[5]
    t0 = _rot(dec.w[6], np.array(q7)) @ dec.t0
    t = np.einsum("nkji,nj->nki", R14, tip - W)  # (n, 2, 3): R14^T (tip - W)
    par = (t0 @ w6) * w6
    A = w5 @ (t0 - par)
    B = w5 @ np.cross(w6, t0)
    C = t @ w5 - w5 @ par
    b, ok = _sincos(np.full(C.shape, A), np.full(C.shape, B), C)  # (n, 2, 2)
    v = _rot(w6, b) @ t0  # (n, 2, 2, 3)
    a, ok_a = _angle_about(w5, v, np.broadcast_to(t[:, :, None, :], v.shape))
    return a, b, np.full(a.shape, float(q7)), ok[..., None] & ok_a


def _decode(dec, E, W, Rt, d, lo, hi, ref, tip=None):
    """Vectorised closed-form decoding: the in-limit branch nearest ``ref`` for each row.

    ``Rt`` is the attitude of each row, or None with ``tip`` (position only: joint 7 keeps
    ``ref[6]``). Returns the joint angles (n, 7) and whether an in-limit, non-singular branch
    was found."""
    w = dec.w
    S = dec.S
    n = len(E)
    # Joint 4 from |W - S| (two values), then the shoulder rotation for each.
    w4 = w[3]
    bpar = (dec.b @ w4) * w4
    A4 = 2 * (dec.a @ (dec.b - bpar))
    B4 = 2 * (dec.a @ np.cross(w4, dec.b))
    C4 = d**2 - dec.a @ dec.a - dec.b @ dec.b - 2 * (dec.a @ bpar)
    q4, ok4 = _sincos(np.full(n, A4), np.full(n, B4), C4)  # (n, 2)
    R4 = _rot(w4, q4)  # (n, 2, 3, 3)
    v = dec.a + R4 @ dec.b  # (n, 2, 3)
    F0, okf0 = _frames(np.broadcast_to(dec.a, v.shape), v)
    F1, okf1 = _frames(E - S, W - S)
    R123 = F1[:, None] @ np.swapaxes(F0, -1, -2)  # (n, 2, 3, 3)
    a1, a2, a3, ok_sh = _split(R123, w[0], w[1], w[2])  # (n, 2, 2)
    R14 = R123 @ R4
    if Rt is None:
        a5, a6, a7, ok_wr = _wrist_for_tip(dec, R14, W, tip, ref[6])
    else:
        Rw = np.swapaxes(R14, -1, -2) @ Rt[:, None] @ dec.R_ee0.T
        a5, a6, a7, ok_wr = _split(Rw, w[4], w[5], w[6])  # (n, 2, 2)
    # Candidates (n, q4 branch, shoulder branch, wrist branch, 7).
    shape = (n, 2, 2, 2)
    cand = np.stack([
        np.broadcast_to(a1[:, :, :, None], shape), np.broadcast_to(a2[:, :, :, None], shape),
        np.broadcast_to(a3[:, :, :, None], shape), np.broadcast_to(q4[:, :, None, None], shape),
        np.broadcast_to(a5[:, :, None, :], shape), np.broadcast_to(a6[:, :, None, :], shape),
        np.broadcast_to(a7[:, :, None, :], shape)], axis=-1).reshape(n, 8, 7)
    valid = (ok4[:, None, None, None] & okf0[:, :, None, None] & okf1[:, None, None, None]
             & ok_sh[:, :, :, None] & ok_wr[:, :, None, :]).reshape(n, 8)
    k0 = np.round((ref - cand) / (2 * np.pi))
    shifted = cand[None] + (k0[None] + np.array([-1.0, 0.0, 1.0])[:, None, None, None]) * 2 * np.pi
    inside_k = (shifted >= lo - 1e-9) & (shifted <= hi + 1e-9)
    key = np.where(inside_k, 0.0, 1e9) + np.abs(shifted - ref)
    cand = np.take_along_axis(shifted, np.argmin(key, axis=0)[None], axis=0)[0]
    inside = np.all((cand >= lo - 1e-9) & (cand <= hi + 1e-9), axis=-1) & valid
    cost = np.where(inside, np.abs(cand - ref).sum(axis=-1), np.inf)
    best = np.argmin(cost, axis=1)
    angles = cand[np.arange(n), best]
    return angles, np.isfinite(cost[np.arange(n), best])


def solve_srs_batch(robot: Robot, positions, rotations, field=(0.0, 0.0, -1.0),
                    solver: IKSolver | None = None) -> BatchResult:
    """Full-pose IK for ``N`` targets at once (``positions`` (N, 3), ``rotations`` (N, 3, 3)).

    The elbow is the field's choice on its circle, as in :class:`~catenary_pin.IKSolver` with
    ``backend="closed_form"``; every success is confirmed by Pinocchio FK.
    """
    t0 = time.perf_counter()
    if not isinstance(robot, Robot) or robot.kind != "srs":
        raise UnsupportedStructureError("solve_srs_batch needs a spherical-revolute-spherical arm")
    P = np.asarray(positions, dtype=float)
    Rt = np.asarray(rotations, dtype=float)
    if P.ndim != 2 or P.shape[1] != 3:
        raise InvalidArgumentError("positions", f"expected shape (N, 3), got {P.shape}")
    if Rt.shape != (len(P), 3, 3):
        raise InvalidArgumentError("rotations", f"expected shape ({len(P)}, 3, 3), got {Rt.shape}")
    if not (np.all(np.isfinite(P)) and np.all(np.isfinite(Rt))):
        raise InvalidArgumentError("positions", "positions or rotations contain NaN or inf")
    dev = np.abs(np.swapaxes(Rt, 1, 2) @ Rt - np.eye(3)).max(axis=(1, 2)) if len(P) else []
    if len(P) and (np.max(dev) > 1e-6 or np.min(np.linalg.det(Rt)) < 0):
        raise InvalidArgumentError("rotations", "not all proper rotation matrices")
    solver = solver or IKSolver(robot, backend="closed_form", field=tuple(field))
    dec = solver.srs
    c = np.asarray(field, dtype=float)
    lo, hi = solver.lo, solver.hi
    n = len(P)
    S = dec.S
    W = P + Rt @ dec.w_ee
    r1, r2 = np.linalg.norm(dec.a), np.linalg.norm(dec.b)
    z = W - S
    d = np.linalg.norm(z, axis=1)
    reachable = (d <= r1 + r2) & (d >= abs(r1 - r2)) & (d > 1e-12)
    z = z / np.where(d > 1e-12, d, 1.0)[:, None]
    h = (r1**2 - r2**2 + d**2) / (2 * np.where(d > 1e-12, d, 1.0))
    rho = np.sqrt(np.clip(r1**2 - h**2, 0.0, None))
    cperp = c - (z @ c)[:, None] * z
    ncp = np.linalg.norm(cperp, axis=1)
    regular = reachable & (ncp > 1e-9)
    E = S + h[:, None] * z - rho[:, None] * cperp / np.where(ncp > 1e-12, ncp, 1.0)[:, None]
    ref = np.clip(solver.zero.q0, lo, hi)
    angles, found = _decode(dec, E, W, Rt, d, lo, hi, ref)
    found &= regular
    # The field's elbow is out of the limits: turn it about S-W, nearest turns first (5 deg).
    todo = np.flatnonzero(regular & ~found)
    if len(todo):
        psis = np.deg2rad(5.0) * np.concatenate([[k, -k] for k in range(1, 37)])
        m = len(psis)
        Ez = (E[todo] - S)[:, None, :]
        zt = z[todo][:, None, :]
        ps = psis[None, :, None]
        # Rodrigues about each row's own axis z.
        Er = (Ez * np.cos(ps) + np.cross(zt, Ez) * np.sin(ps)
              + zt * np.sum(zt * Ez, axis=-1, keepdims=True) * (1 - np.cos(ps)))
        a2, f2 = _decode(dec, (S + Er).reshape(-1, 3), np.repeat(W[todo], m, axis=0),
                         np.repeat(Rt[todo], m, axis=0), np.repeat(d[todo], m), lo, hi, ref)
        f2 = f2.reshape(len(todo), m)
        first = np.argmax(f2, axis=1)
        ok = f2[np.arange(len(todo)), first]
        angles[todo[ok]] = a2.reshape(len(todo), m, 7)[np.flatnonzero(ok), first[ok]]
        found[todo[ok]] = True
    # Pinocchio FK check, target by target (the loop does nothing else).
    model, data, fid = robot.model, robot.data, robot.ee_frame_id
    q_out = np.tile(robot.neutral(), (n, 1))
    q_out[found] = _configurations(robot, angles[found])
    pos_fk = np.zeros((n, 3))
    rot_fk = np.tile(np.eye(3), (n, 1, 1))
    for i in np.flatnonzero(found):
        pin.forwardKinematics(model, data, q_out[i])
        M = pin.updateFramePlacement(model, data, fid)
        pos_fk[i] = M.translation
        rot_fk[i] = M.rotation
    pos_err = np.where(found, np.linalg.norm(pos_fk - P, axis=1), np.inf)
    rot_err = np.where(found, _rotation_angle(np.swapaxes(rot_fk, 1, 2) @ Rt), np.nan)
    rot_tol = solver.options.orientation_tolerance
    success = found & (pos_err <= solver.pos_tol) & (rot_err <= rot_tol)
    status = np.where(success, st.SUCCESS, st.SOLVER_ERROR).astype(object)
    # Everything else, one by one through the scalar solver (limits search, singular cases).
    fallback = ~success
    for i in np.flatnonzero(fallback):
        res = solver.solve(P[i], Rt[i])
        q_out[i], pos_err[i], rot_err[i] = res.q, res.position_error, res.orientation_error
        status[i], success[i] = res.status, res.success
    return BatchResult(q_out, success, status, pos_err, rot_err, fallback,
                       time.perf_counter() - t0)
