"""Closed-form S-R-S decoding vectorised with numpy: many elbow points at once.

The arithmetic of :class:`catenary_pin.decode.SRSDecoder` over arrays of rows, used by the
solver's elbow-circle search (all the turns of the elbow in one call, for a full pose or for a
position target with joint 7 held). The full-pose solve of many targets uses the compiled kernel
(:mod:`catenary_pin.srs_kernel`) instead.
"""

from __future__ import annotations

import numpy as np

from .decode import orthogonal_unit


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
    x = orthogonal_unit(w3)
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


def decode_rows(dec, E, W, Rt, d, lo, hi, ref, tip=None):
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
