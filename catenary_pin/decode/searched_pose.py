"""One full pose of a searched arm (joints ahead of a closed-form 6R: Tiago's torso and first
joint, PR2's, Romeo's trunk, Centauro's) in one compiled call: the scan over the searched
joints' samples that :class:`catenary_pin.ik.searched_six_r.SearchedSixRStrategy` runs in
Python, in the same stages, with the same samples, keys and choice.

At each sample ``s`` of the searched joints, :math:`G(s) = E_0(d)\\,E_1(q_1)` (rotation
:math:`R_G`, translation :math:`t_G`) leaves the 6R pose :math:`G^{-1} T`, solved in closed form
by the candidates of :func:`~catenary_pin.decode.six_r_candidates.raw_candidates` (on the chain
read from its tip when its shoulder, not its wrist, is spherical:
:mod:`catenary_pin.decode.reversed_6r`), each checked and polished as
:func:`~catenary_pin.decode.six_r_pose._quick` checks them. A node ``x`` carried by the 6R
sits at :math:`R_G x' + t_G` (``x'`` its place in the 6R's frame), so the field's potential
:math:`\\sum_k f_k \\cdot x_k` is that of the rotated rows :math:`R_G^T f_k` plus
:math:`\\sum_k f_k \\cdot t_G` and the nodes carried by the searched joints themselves: the 6R
kernel's :func:`~catenary_pin.decode.six_r_kernel.choose` ranks each sample's solutions, and the
least total wins. With the field, each stage takes its samples in the order of a lower bound on
their potential (:mod:`catenary_pin.decode.potential_bound`) and stops where the bound reaches
the best potential found: no sample left can beat it, so the choice is the one every sample
would give; a sample whose bound says no configuration exists is not solved. Where the 6R's
nodes are two meeting points, an elbow and the tip (Baxter, Romeo, PR2), the samples take the
elbow's band instead (:mod:`catenary_pin.decode.band_bound`), and a sample is solved only if
the circle's bound, which knows the limits' reach, lets it beat the best as well. The searched
joints' motion at the first two stages' samples is placed once per solver. With ``q_prev`` the
key is the largest joint step, and the samples are taken nearest first: the step of the
searched joint alone bounds a sample's key from below, so the scan stops once that bound
reaches the best key. Baxter's 6R, whose axes meet in pairs, has its roots from the 1-D search
of :func:`~catenary_pin.decode.paired_kernel.paired_roots` at each sample; the search is
reached through an argument that is None for every other arm, so that their kernels are
compiled without it.

The chosen solution gets solve_6r's accuracy bound; its configuration is written for one
Pinocchio FK confirmation (:meth:`catenary_pin.decode.six_r_pose.SixRPose.check`, whose
``check_pose_6r_w`` reads the frame and target at the same header entries). Where the scan finds
nothing inside the limits, it runs again over every sample, keeping the candidates that leave
the limits least (the repair's seeds); where that finds nothing either, or the accuracy bound
fails, the Python strategy decides (its repair and its reports).

With no joint searched (``o = 0``) the scan is one 6R solve: a 6R read from its tip (a spherical
shoulder, or axes 3-5 parallel) gets its compiled full pose here. Position targets
(:func:`solve_position_w`) run the general path's attitude search in the same call: the
sampled attitudes in its order, each with every sample of the searched joints, until as many
attitudes had an answer inside the limits as it asks for; the least key over all of them wins.
That serves every 6R arm with a compiled full pose (``o = 0``) as well as the searched ones.
"""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin

from catenary_pin._numba_cache import jit
from catenary_pin.decode.band_bound import ON as BAND_ON
from catenary_pin.decode.band_bound import SIZE as BAND_SIZE
from catenary_pin.decode.band_bound import band_bound, band_constants, band_target
from catenary_pin.decode.paired_6r import STEPS as PAIRED_STEPS
from catenary_pin.decode.paired_6r import PairedSixRSolver
from catenary_pin.decode.paired_kernel import paired_roots
from catenary_pin.decode.potential_bound import B_STRIDE, bound_rows, lower_bound
from catenary_pin.decode.six_r_candidates import raw_candidates
from catenary_pin.decode.six_r_kernel import _fk, _newton, _smin_above, choose
from catenary_pin.decode.six_r_layout import (
    ANGLE_TOL,
    C_SIZE,
    CAP,
    FK_TOL,
    O_DEFECT,
    O_NN,
    O_NODES,
    O_R,
    O_TIP,
    O_W,
    O_WC,
    POLISH_TOL,
    TWO_PI,
    W_SIZE,
)
from catenary_pin.decode.six_r_pose import (
    BAD_INPUT,
    CHECK_ALL,
    H_BYREF,
    H_FRAME,
    H_TARGET,
    LIMITS,
    NO_SOLUTION,
    SixRPose,
    _fits,
    _fk_nodes,
)
from catenary_pin.decode.six_r_subproblems import _add, _d, _mm, _mv, _sub, _v

_jit = jit(nogil=True, fastmath=False)

#: Header entries beyond six_r_pose's (whose H_FRAME, H_TARGET and H_BYREF keep their places):
#: offsets of the reversed chain's constants, the searched joints, the samples, the nodes of
#: the searched joints, the 6R's field rows, the best angles, the scratch pose, the
#: configuration and its slots; the counts; whether the candidates nearest the limits are kept
#: (on a second pass after a miss only: keeping them cost about 1 us a sample); the tip's
#: inverse placement at angles 0 and the rows of the potential's lower bound; the paired
#: search's constants (axes, points, the tip's inverse, its scratch pose, samples, steps); the
#: elbow band's constants (:func:`~catenary_pin.decode.band_bound.band_constants`); the
#: searched joints' motion at the first two stages' samples (:meth:`SearchedPose._frames`);
#: a position target's atlas (:meth:`catenary_pin.ik.atlas.Atlas.packed`).
(H_WK, H_Q, H_N, H_L, H_FP, H_SLOTS, _FRAME, _TARGET, H_OUT, H_NN, _BYREF, H_C2, H_S,
 H_GRID, H_PRE, H_NPRE, H_BEST, H_X, H_REV, H_ORDER, H_FR, H_ATT, H_NATT, H_Q1P, H_NQ1P,
 H_PATIENCE, H_ENOUGH, H_RS, H_NEAR, H_KEEP, H_MINV, H_BOUND, H_PAIRED, H_BAND,
 H_FRAMES, H_ATLAS) = range(36)
HDR = 37
#: The paired search's constants: axes, points, the tip's inverse, its scratch pose, samples
#: and steps.
PAIRED_SIZE = 64
#: Where the 6R's candidates come from (H_REV): its closed form, the closed form of the chain
#: read from its tip, or the paired axes' 1-D search (Baxter).
FORWARD, REVERSED, PAIRED = 0.0, 1.0, 2.0
#: Candidate rows: a paired search may find a root twice (from both ends of a branch).
SCAP = 2 * CAP
#: Code of :func:`solve_position_w`: ``patience`` attitudes without an answer inside the limits
#: (the Python strategy repairs the nearest exact solutions).
REPAIR = -5
#: Pose error (metres, rotation entries) beyond which a candidate is dropped unpolished: the
#: least-squares branches of a 6R pose out of reach at that sample. Two Gauss-Newton steps
#: rescued none of the 2,040 such candidates of 1,200 Tiago samples (all 1.6 mm off or more),
#: and their singular Jacobians (lstsq in LAPACK) made the scan 4x slower (Tiago: 537 -> 124 us).
FAR = 1e-3
#: Candidates kept that leave the limits least (unchecked; the repair's seeds, checked by the
#: caller): a row of the sum of their excursions beyond the limits, then the chain's angles.
NEAR, NEAR_ROW = 8, 9
#: Per searched joint: revolute (1) or prismatic (0), axis, point at 0, lower, upper, reference.
S_STRIDE = 10
#: Per node carried by a searched joint: that joint's index, the point at 0, the field row.
PRE_STRIDE = 7


@_jit
def _joint(G, a, S, j):
    """``G`` composed with searched joint ``j``'s exponential at ``a`` (rotation row-major,
    translation)."""
    Rg, tg = G
    b = j * S_STRIDE
    w = (S[b + 1], S[b + 2], S[b + 3])
    if S[b] == 0.0:  # a slide
        return Rg, _add(_mv(Rg, (w[0] * a, w[1] * a, w[2] * a)), tg)
    r = (S[b + 4], S[b + 5], S[b + 6])
    c, s = math.cos(a), math.sin(a)
    v = 1.0 - c
    E = (c + v * w[0] * w[0], v * w[0] * w[1] - s * w[2], v * w[0] * w[2] + s * w[1],
         v * w[1] * w[0] + s * w[2], c + v * w[1] * w[1], v * w[1] * w[2] - s * w[0],
         v * w[2] * w[0] - s * w[1], v * w[2] * w[1] + s * w[0], c + v * w[2] * w[2])
    return _mm(Rg, E), _add(_mv(Rg, _sub(r, _mv(E, r))), tg)


@_jit
def _near(a, lo, hi, ref, revolute):
    """``a`` moved by 2 pi multiples into ``[lo, hi]`` nearest ``ref`` (angles.nearest_equivalent
    for one value; choose's rule)."""
    if not revolute:
        return a
    k0, bc, bk = float(round((ref - a) / TWO_PI)), a, math.inf
    for s in range(-1, 2):
        c = a + (k0 + s) * TWO_PI
        kk = (0.0 if lo - 1e-9 <= c <= hi + 1e-9 else 1e9) + abs(c - ref)
        bc, bk = (c, kk) if kk < bk else (bc, bk)
    return bc


@_jit
def _frame(W, vals, o, S):
    """``G`` (the searched joints' motion at ``vals``) and the potential of the nodes that
    the searched joints carry."""
    o_pre, npre = int(W[H_PRE]), int(W[H_NPRE])
    G = ((1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0), (0.0, 0.0, 0.0))
    const = 0.0
    for j in range(o):
        G = _joint(G, vals[j], S, j)
        for k in range(npre):
            b = o_pre + PRE_STRIDE * k
            if W[b] == j:
                x = _add(_mv(G[0], (W[b + 1], W[b + 2], W[b + 3])), G[1])
                const += _d(x, (W[b + 4], W[b + 5], W[b + 6]))
    return G, const


@_jit
def _framed(W, frames, row):
    """:func:`_frame`'s motion and potential from row ``row`` of a table of frames (the
    motion's rotation row-major and translation, then the searched joints' nodes)."""
    o_pre, npre = int(W[H_PRE]), int(W[H_NPRE])
    r = row * (12 + 3 * npre)
    G = ((frames[r], frames[r + 1], frames[r + 2], frames[r + 3], frames[r + 4],
          frames[r + 5], frames[r + 6], frames[r + 7], frames[r + 8]), _v(frames, r + 9))
    const = 0.0
    for k in range(npre):
        b = o_pre + PRE_STRIDE * k
        const += _d(_v(frames, r + 12 + 3 * k), (W[b + 4], W[b + 5], W[b + 6]))
    return G, const


@_jit
def _sub_pose(p, R, W, vals, o, S, X):
    """The 6R's target ``G^-1 T`` at searched values ``vals`` into ``X`` (position, rotation
    row-major; then the same inverted when the chain is read from its tip), the 6R's field rows
    rotated by ``R_G^T`` into the FR part, and the potential of ``G``'s own part."""
    o_fp, o_fr, npost = int(W[H_FP]), int(W[H_FR]), int(W[H_NN])
    G, const = _frame(W, vals, o, S)
    Rg, tg = G
    Rt = (Rg[0], Rg[3], Rg[6], Rg[1], Rg[4], Rg[7], Rg[2], Rg[5], Rg[8])
    for k in range(npost):
        f = _v(W, o_fp + 3 * k)
        const += _d(f, tg)
        fr = _mv(Rt, f)
        W[o_fr + 3 * k], W[o_fr + 3 * k + 1], W[o_fr + 3 * k + 2] = fr[0], fr[1], fr[2]
    Rs = _mm(Rt, (R[0, 0], R[0, 1], R[0, 2], R[1, 0], R[1, 1], R[1, 2], R[2, 0], R[2, 1],
                  R[2, 2]))
    ps = _mv(Rt, _sub((p[0], p[1], p[2]), tg))
    for i in range(3):
        X[i] = ps[i]
        for j in range(3):
            X[3 + 3 * i + j] = Rs[3 * i + j]
            X[15 + 3 * i + j] = Rs[3 * j + i]  # the inverse's rotation: Rs^T
    pi_ = _mv((Rs[0], Rs[3], Rs[6], Rs[1], Rs[4], Rs[7], Rs[2], Rs[5], Rs[8]), ps)
    X[12], X[13], X[14] = -pi_[0], -pi_[1], -pi_[2]
    return const


@_jit
def _keep_near(W, q, L, vals, o, base):
    """Keeps ``q`` (the 6R's angles, after the searched values ``vals``) among the NEAR
    candidates that leave the limits least, shifted as angles.nearest_equivalent shifts them;
    ``base``: the searched values' own excursion."""
    out = base
    for j in range(6):
        c = _near(q[j], L[0, j], L[1, j], L[2, j], True)
        out += max(L[0, j] - c, 0.0) + max(c - L[1, j], 0.0)
    o_k = int(W[H_NEAR])
    if not out < W[o_k + NEAR_ROW * (NEAR - 1)]:
        return
    i = NEAR - 1
    while i > 0 and W[o_k + NEAR_ROW * (i - 1)] > out:  # sorted insertion
        W[o_k + NEAR_ROW * i:o_k + NEAR_ROW * (i + 1)] = \
            W[o_k + NEAR_ROW * (i - 1):o_k + NEAR_ROW * i]
        i -= 1
    b = o_k + NEAR_ROW * i
    W[b] = out
    for j in range(o):
        W[b + 1 + j] = vals[j]
    for j in range(6):
        W[b + 1 + o + j] = _near(q[j], L[0, j], L[1, j], L[2, j], True)


@_jit
def _paired(P, X, Q, lo3, hi3):
    """The paired 6R's roots of the pose in ``X`` into ``Q`` (paired_kernel.paired_roots on
    ``G = T M^-1``; ``P`` its constants; ``lo3, hi3``: the limits of its joint 3, whose roots
    outside are not refined): how many."""
    ax, pts = P[0:18].reshape((6, 3)), P[18:30].reshape((4, 3))
    Ti, G = P[30:46].reshape((4, 4)), P[46:62].reshape((1, 4, 4))
    for i in range(3):
        for j in range(4):
            x = X[i] * Ti[3, j]
            for k in range(3):
                x += X[3 + 3 * i + k] * Ti[k, j]
            G[0, i, j] = x
    G[0, 3, 0], G[0, 3, 1], G[0, 3, 2], G[0, 3, 3] = 0.0, 0.0, 0.0, 1.0
    return paired_roots(ax, pts, G, int(P[62]), int(P[63]), Q,
                        np.empty(Q.shape[0], dtype=np.int64), lo3, hi3)


@_jit
def _solutions(W, C, C2, Q, N, Wk, X, kind, L, vals, o, base, pw):
    """The 6R's checked solutions of the pose in ``X`` that fit the limits ``L`` (the others
    could never be chosen, and skip the FK check: the least excursions are kept, unchecked,
    for the repair) into ``Q[:m]`` (nodes into ``N``): m."""
    ps, Rs, reversed_ = X[0:3], X[3:12].reshape((3, 3)), kind == REVERSED
    # A candidate within FAR (largest entry) of the 6R's pose, whose inverse the reversed chain
    # solves, has its wrist centre within FAR (2 + 3 (|ps| + |tip - wc|)) of the target's:
    # a wrist whose subproblems miss by more writes nothing.
    Cs = C2 if reversed_ else C
    Wk[134] = 0.0 if W[H_KEEP] != 0.0 else 1.0  # the repair's pass keeps what leaves the limits
    Wk[133] = FAR * (2.0 + 3.0 * (math.sqrt(_d(_v(X, 0), _v(X, 0))) + math.sqrt(_d(
        _sub(_v(Cs, O_TIP + 9), _v(Cs, O_WC)), _sub(_v(Cs, O_TIP + 9), _v(Cs, O_WC))))))
    if pw is not None:  # pruned at compile time where pw is None: no paired search compiled
        keep = W[H_KEEP] != 0.0  # the repair's seeds: every root
        k = _paired(pw, X, Q, -math.inf if keep else L[0, 2] - 1e-6,
                    math.inf if keep else L[1, 2] + 1e-6)
    elif reversed_:
        k = raw_candidates(X[12:15], X[15:24].reshape((3, 3)), C2, Q, Wk)
    else:
        k = raw_candidates(ps, Rs, C, Q, Wk)
    tol, q, m = max(POLISH_TOL, 20.0 * C[O_DEFECT]), Wk[120:126], 0
    for i in range(k):
        fits = True
        for j in range(6):
            a = -Q[i, 5 - j] if reversed_ else Q[i, j]
            q[j] = math.pi - ((math.pi - a) % TWO_PI)
            fits = fits and _fits(q[j], L[0, j], L[1, j])
        if not fits:
            if W[H_KEEP] != 0.0:
                _keep_near(W, q, L, vals, o, base)
            continue
        err = _fk_nodes(C, q, Rs, ps, N, m)
        if err > FAR:  # a least-squares branch: no solution within two Gauss-Newton steps
            continue
        if err > tol:
            Wk[126:132] = q
            if _newton(C, q, Rs, ps, Wk, N, m):
                for j in range(6):
                    q[j] = math.pi - ((math.pi - q[j]) % TWO_PI)
            elif err <= FK_TOL:
                q[:] = Wk[126:132]
                _fk_nodes(C, q, Rs, ps, N, m)
            else:
                continue
        Q[m], m = q, m + 1
    return m


@_jit
def _sample(p, R, W, d, v, byref, best, pw, prune=True):
    """One sample (torso ``d``, searched joint ``v``): its solutions ranked by the kernel's
    choose and kept in the BEST part when its key is below ``best`` (``prune``: skipped when
    the searched joints' own steps already reach it). Returns the best key, whether the sample
    had a closed-form solution, and whether one inside the limits."""
    o_s, o_b = int(W[H_S]), int(W[H_BEST])
    o, npost = int(W[o_s]), int(W[H_NN])
    S, X, vals = W[o_s + 1:o_s + 1 + S_STRIDE * o], W[int(W[H_X]):int(W[H_X]) + 24], \
        W[o_b + 8:o_b + 10]
    j1 = (o - 1) * S_STRIDE
    lb = 0.0
    if byref and o > 0:  # the searched joints' own steps bound the sample's key from below
        lb = abs(v - S[j1 + 9])
        if o == 2:
            lb = max(lb, abs(d - S[9]))
        if prune and lb >= best:
            return best, False, False
    if o == 2:
        vals[0], vals[1] = d, v
    elif o == 1:
        vals[0] = v
    o_wk, o_q, o_n, o_l = int(W[H_WK]), int(W[H_Q]), int(W[H_N]), int(W[H_L])
    const = _sub_pose(p, R, W, vals, o, S, X)
    C, C2, Wk = W[HDR:int(W[H_C2])], W[int(W[H_C2]):o_s], W[o_wk:o_q]
    Q, N = W[o_q:o_n].reshape((SCAP, 6)), W[o_n:o_l].reshape((SCAP, npost, 3))
    L = W[o_l:o_l + 18].reshape((3, 6))
    base = 0.0
    for j in range(o):  # the searched values' own excursion (a torso's reference may leave)
        base += max(S[S_STRIDE * j + 7] - vals[j], 0.0) + max(vals[j] - S[S_STRIDE * j + 8], 0.0)
    m = _solutions(W, C, C2, Q, N, Wk, X, W[H_REV], L, vals, o, base, pw)
    if m == 0:
        return best, False, False
    FR = W[int(W[H_FR]):int(W[H_FR]) + 3 * npost].reshape((npost, 3))
    b, _, key = choose(Q, N, m, L, FR, byref)
    if b >= 0:
        total = max(key, lb) if byref else key + const
        if total < best:
            best = total
            for j in range(o):
                W[o_b + j] = vals[j]
            for j in range(6):
                W[o_b + o + j] = Q[b, j]
    return best, True, b >= 0


@_jit
def _stage(p, R, W, torsos, q1s, skip, byref, best, pw, frames):
    """Every sample of ``torsos`` x ``q1s`` (a torso within 1e-12 of one in ``skip`` was
    tried before); the best key and whether any sample had a solution. With the field, the
    samples go in the order of their potential's lower bound (potential_bound), and stop
    where it reaches the best potential found. ``frames``: the searched joints' motion and
    the points of their nodes at each sample, row by row (:meth:`SearchedPose._frames`), or
    empty (computed here)."""
    found, nq = False, len(q1s)
    lbs = np.empty(len(torsos) * nq)
    o = int(W[int(W[H_S])])
    S = W[int(W[H_S]) + 1:int(W[H_S]) + 1 + S_STRIDE * o]
    Rt = (R[0, 0], R[0, 1], R[0, 2], R[1, 0], R[1, 1], R[1, 2], R[2, 0], R[2, 1], R[2, 2])
    o_m, o_bd = int(W[H_MINV]), int(W[H_BOUND])
    T = (_mm(Rt, W[o_m:o_m + 9]), _add(_mv(Rt, _v(W, o_m + 9)), (p[0], p[1], p[2])))
    F, B, npost = W[int(W[H_FP]):], W[o_bd:], int(W[H_NN])
    vals, keep = np.empty(2), W[H_KEEP] != 0.0
    Pb = W[int(W[H_BAND]):int(W[H_BAND]) + BAND_SIZE]
    band = Pb[BAND_ON] != 0.0
    target = band_target(T, p, F, Pb) if band else ((0.0, 0.0, 0.0), 0.0)
    for i, d in enumerate(torsos):
        seen = False
        for x in skip:
            seen = seen or abs(d - x) <= 1e-12
        for iv in range(nq):
            if seen:
                lbs[i * nq + iv] = math.inf
            elif byref or keep:  # the repair's seeds: every sample, those out of the limits too
                lbs[i * nq + iv] = 0.0
            else:
                if len(frames) > 0:  # the grids' motions, placed once: 0.16 us a sample
                    G, c = _framed(W, frames, i * nq + iv)
                else:
                    vals[0], vals[o - 1] = d, q1s[iv]
                    G, c = _frame(W, vals, o, S)
                if band:
                    # the elbow's band: above the circle's bound on 66 % of Baxter's samples,
                    # below it on 1 % (where the limits leave no reach: 3.4 us to find out)
                    lb = c + band_bound(G, target, F, Pb)
                else:
                    lb = c + lower_bound(G, T, F, B, npost)  # inf: no solution here
                lbs[i * nq + iv] = -math.inf if math.isnan(lb) else lb
    order = np.arange(len(lbs)) if byref else np.argsort(lbs, kind="mergesort")
    reach = band and not (byref or keep)
    for i in order:
        if lbs[i] == math.inf:  # a torso tried before, or no solution at this sample
            continue
        if not lbs[i] < best:  # no sample left can beat the best
            break
        if reach:
            # the band knows nothing of the limits, the circle's bound knows their reach:
            # where it says no solution inside them (Romeo: 93 % of the samples solved) or
            # none below the best, the sample is not solved
            if len(frames) > 0:
                G, c = _framed(W, frames, i)
            else:
                vals[0], vals[o - 1] = torsos[i // nq], q1s[i % nq]
                G, c = _frame(W, vals, o, S)
            lc = c + lower_bound(G, T, F, B, npost)
            if not (lc < best or math.isnan(lc)):
                continue
        best, f, _ = _sample(p, R, W, torsos[i // nq], q1s[i % nq], byref, best, pw)
        found = found or f
    return best, found


@_jit
def _reset_near(W):
    o_k = int(W[H_NEAR])
    for i in range(NEAR):
        W[o_k + NEAR_ROW * i] = math.inf


@_jit
def _scan(p, R, W, S, o, byref, pw):
    """The general path's stages over the searched joints' grids: the best key and whether
    any sample had a closed-form solution."""
    o_b, o_r, o_g = int(W[H_BEST]), int(W[H_ORDER]), int(W[H_GRID])
    K = int(W[o_g])
    j1 = (o - 1) * S_STRIDE
    lo1, hi1, ref1, turn = S[j1 + 7], S[j1 + 8], S[j1 + 9], S[j1] != 0.0
    # the grids (counts first): the searched joint's, its dense one, the torso's, its dense one
    nd, ntg, ntd = int(W[o_g + 1]), int(W[o_g + 2]), int(W[o_g + 3])
    g1 = W[o_g + 4:o_g + 4 + K]
    dense = W[o_g + 4 + K:o_g + 4 + K + nd]
    tgrid = W[o_g + 4 + K + nd:o_g + 4 + K + nd + ntg]
    tdense = W[o_g + 4 + K + nd + ntg:o_g + 4 + K + nd + ntg + ntd]
    order = W[o_r:o_r + K + 1]
    n_s = 0  # the samples, moved next to the reference; with q_prev its own value first
    if byref:
        order[0], n_s = min(max(ref1, lo1), hi1), 1
    for i in range(K):
        order[n_s], n_s = _near(g1[i], lo1, hi1, ref1, turn), n_s + 1
    if byref:  # nearest first: the bound then skips the rest
        for i in range(1, n_s):
            v, j = order[i], i - 1
            while j >= 0 and abs(order[j] - ref1) > abs(v - ref1):
                order[j + 1], j = order[j], j - 1
            order[j + 1] = v
    here = W[o_b + 10:o_b + 11]
    here[0] = S[9] if o == 2 else 0.0  # the torso's reference
    none = W[o_b + 11:o_b + 11]
    o_f, n_f = int(W[H_FRAMES]), K * (12 + 3 * int(W[H_NPRE]))  # the frames of a torso row
    best, found = _stage(p, R, W, here, order[:n_s], none, byref, math.inf, pw,
                         W[o_f:o_f + n_f])
    if o == 2:  # the torso over its range, then finer (the general path's order)
        if best == math.inf:
            best, f = _stage(p, R, W, tgrid, g1, here, byref, best, pw,
                             W[o_f + n_f:o_f + (1 + ntg) * n_f])
            found = found or f
        if best == math.inf:
            W[o_b + 12:o_b + 12 + ntg] = tgrid
            tried = W[o_b + 11:o_b + 12 + ntg]
            tried[0] = here[0]
            best, f = _stage(p, R, W, tdense, g1, tried, byref, best, pw, none)
            found = found or f
    if best == math.inf:  # a self-motion within less than a grid step: the dense grid
        best, f = _stage(p, R, W, here, dense, none, byref, best, pw, none)
        found = found or f
    if best == math.inf and o == 2:  # and a narrow window in both
        best, f = _stage(p, R, W, tdense, dense, here, byref, best, pw, none)
        found = found or f
    return best, found


@_jit
def solve_searched_w(p, R, W, pw=None):
    """Scan the searched joint's samples for ``(p, R)`` in the general path's stages, choose,
    and write the configuration into ``W``. Returns 0, or CHECK_ALL (the chosen solution fails
    solve_6r's accuracy bound), BAD_INPUT (shapes, or a rotation off by more than ``Wk[132]``),
    NO_SOLUTION (no closed-form solution that fits the limits at any sample) or LIMITS (none
    inside them after all): the Python strategy decides (its reports and the repair are
    there)."""
    if p.shape[0] != 3 or R.shape[0] != 3 or R.shape[1] != 3:
        return BAD_INPUT
    o_s, byref = int(W[H_S]), W[H_BYREF] != 0.0
    o = int(W[o_s])
    S = W[o_s + 1:o_s + 1 + S_STRIDE * o]
    dev = 0.0
    for i in range(3):
        for j in range(3):
            x = R[0, i] * R[0, j] + R[1, i] * R[1, j] + R[2, i] * R[2, j]
            dev = max(dev, abs(x - (1.0 if i == j else 0.0)))
    if not (dev <= W[int(W[H_WK]) + 132] and math.isfinite(p[0] + p[1] + p[2])):
        return BAD_INPUT
    for keep in range(2):  # a miss: the same samples again, keeping the repair's seeds
        W[H_KEEP] = float(keep)
        _reset_near(W)
        if o == 0:  # a 6R alone (read from its tip): one sample
            best, found, _ = _sample(p, R, W, 0.0, 0.0, byref, math.inf, pw)
        else:
            best, found = _scan(p, R, W, S, o, byref, pw)
        if found and best < math.inf:
            break
    if not found:
        return NO_SOLUTION
    if best == math.inf:
        return LIMITS
    return _finish(p, R, W, o)


@_jit
def _finish(p, R, W, o):
    """solve_6r's accuracy bound on the chosen solution (CHECK_ALL where it fails), then its
    configuration and the target (``R``: the attitude solved) into ``W``; 0."""
    o_b, S = int(W[H_BEST]), W[int(W[H_S]) + 1:int(W[H_S]) + 1 + S_STRIDE * o]
    vals = W[o_b + 8:o_b + 10]
    for j in range(o):
        vals[j] = W[o_b + j]
    X = W[int(W[H_X]):int(W[H_X]) + 24]
    _sub_pose(p, R, W, vals, o, S, X)
    o_wk, o_q, o_n, o_l = int(W[H_WK]), int(W[H_Q]), int(W[H_N]), int(W[H_L])
    C, Wk = W[HDR:int(W[H_C2])], W[o_wk:o_q]
    N = W[o_n:o_l].reshape((SCAP, int(W[H_NN]), 3))
    q = W[o_b + o:o_b + o + 6]
    err = _fk(C, q, X[3:12].reshape((3, 3)), X[0:3], Wk, N, 0)
    if err > max(POLISH_TOL, 20.0 * C[O_DEFECT]) or (err > 0.0 and
                                                    not _smin_above(Wk, err / ANGLE_TOL)):
        return CHECK_ALL
    o_sl, o_out = int(W[H_SLOTS]), int(W[H_OUT])
    n = o + 6
    for i in range(n):  # the configuration: (cos, sin) for a continuous joint
        j, a = o_out + int(W[o_sl + i]), W[o_b + i]
        if W[o_sl + n + i] != 0.0:
            W[j], W[j + 1] = math.cos(a), math.sin(a)
        else:
            W[j] = a
    o_t = int(W[H_TARGET])
    for i in range(3):
        W[o_t + i] = p[i]
        for j in range(3):
            W[o_t + 3 + 3 * i + j] = R[i, j]
    return 0


@_jit
def _nearest_attitudes(p, W, at):
    """The attitudes of the atlas' ``k`` tips nearest ``p``, nearest first (ties to the lower
    index, as :meth:`catenary_pin.ik.atlas.Atlas.nearest` takes them), into ``W[at:]``."""
    A = int(W[H_ATLAS])
    n, k = int(W[A]), int(W[A + 1])
    tips, rots = W[A + 2:A + 2 + 3 * n], W[A + 2 + 3 * n:A + 2 + 12 * n]
    d2 = np.empty(n)
    for i in range(n):
        dx, dy, dz = tips[3 * i] - p[0], tips[3 * i + 1] - p[1], tips[3 * i + 2] - p[2]
        d2[i] = dx * dx + dy * dy + dz * dz
    for j in range(k):
        b = 0
        for i in range(1, n):
            if d2[i] < d2[b]:
                b = i
        W[at + 9 * j:at + 9 * j + 9] = rots[9 * b:9 * b + 9]
        d2[b] = math.inf


@_jit
def solve_position_w(p, W, pw=None):
    """A position target: the sampled attitudes in the general path's order (the first, the
    reference's own attitude, written by the caller), each with every sample of the searched
    joints (the torso at its reference, its limits and their middle), until ``enough``
    attitudes had an answer inside the limits (or one had and ``patience`` were tried); the
    least key over all of them. Returns 0 (the configuration written, the target's rotation
    the attitude solved), REPAIR (``patience`` attitudes without an answer inside the limits),
    BAD_INPUT, NO_SOLUTION or LIMITS."""
    if p.shape[0] != 3 or not math.isfinite(p[0] + p[1] + p[2]):
        return BAD_INPUT
    o_s, byref = int(W[H_S]), W[H_BYREF] != 0.0
    o = int(W[o_s])
    S = W[o_s + 1:o_s + 1 + S_STRIDE * o]
    o_att, n_att = int(W[H_ATT]), int(W[H_NATT])
    q1p = W[int(W[H_Q1P]):int(W[H_Q1P]) + int(W[H_NQ1P])]
    patience, enough = int(W[H_PATIENCE]), int(W[H_ENOUGH])
    _nearest_attitudes(p, W, o_att + 9)
    R = W[int(W[H_RS]):int(W[H_RS]) + 9].reshape((3, 3))
    tors = W[int(W[H_RS]) + 9:int(W[H_RS]) + 13]
    if o == 2:  # the torso at its reference, then over its range (lower, middle, upper)
        tors[0], tors[1], tors[3] = S[9], S[7], S[8]
        tors[2] = S[7] + (S[8] - S[7]) / 2.0
    nt = 4 if o == 2 else 1
    for keep in range(2):  # a miss: the same attitudes again, keeping the repair's seeds
        W[H_KEEP] = float(keep)
        _reset_near(W)
        best, found, at, code = _attitudes(p, R, W, tors, nt, q1p, o, byref, n_att, o_att,
                                           patience, enough, pw)
        if code == 0 and found and best < math.inf:
            break
    if code != 0:
        return code
    if not found:
        return NO_SOLUTION
    if best == math.inf:
        return LIMITS
    for i in range(9):
        R[i // 3, i % 3] = W[o_att + 9 * at + i]
    return _finish(p, R, W, o)


@_jit
def _attitudes(p, R, W, tors, nt, q1p, o, byref, n_att, o_att, patience, enough, pw):
    """solve_position_w's search: the best key, whether any sample had a closed-form
    solution, the attitude of the best, and 0 or REPAIR."""
    best, useful, found, at = math.inf, 0, False, -1
    for k in range(n_att):
        for i in range(9):
            R[i // 3, i % 3] = W[o_att + 9 * k + i]
        inside = False
        for t in range(nt):
            for iv in range(len(q1p) if o > 0 else 1):
                v = q1p[iv] if o > 0 else 0.0
                b0 = best
                best, f, ins = _sample(p, R, W, tors[t], v, byref, best, pw, False)
                found, inside = found or f, inside or ins
                if best < b0:
                    at = k
        useful += inside
        if useful >= enough or (useful and k + 1 >= patience):
            break
        if k + 1 == patience:
            return best, found, at, REPAIR
    return best, found, at, 0


def chain_constants(chain, defect: float = 0.0) -> np.ndarray:
    """The 6R kernel's constants that its FK reads (axes, points, tip, defect), for a chain
    whose own closed form is not the one solved (read from its tip instead)."""
    C = np.zeros(C_SIZE)
    C[O_W:O_W + 18], C[O_R:O_R + 18] = chain.axes.ravel(), chain.points.ravel()
    C[O_TIP:O_TIP + 9], C[O_TIP + 9:O_TIP + 12] = chain.tip[:3, :3].ravel(), chain.tip[:3, 3]
    C[O_DEFECT] = defect
    return C


def _with_nodes(C, counts, points) -> np.ndarray:
    """``C`` with the nodes its FK follows: per node the joints it follows and its point."""
    C[O_NN] = len(counts)
    for k, (c, x) in enumerate(zip(counts, points, strict=True)):
        C[O_NODES + 4 * k], C[O_NODES + 4 * k + 1:O_NODES + 4 * k + 4] = c, x
    return C


class SearchedPose(SixRPose):
    """The compiled full-pose scan of one searched strategy (its work array; the Pinocchio FK
    confirmation is :class:`~catenary_pin.decode.six_r_pose.SixRPose`'s).

    ``full``: the whole chain (a :class:`~catenary_pin.decode.screw.ScrewChain`), ``o`` the
    number of searched joints, ``kernel`` the 6R's
    :class:`~catenary_pin.decode.six_r_kernel.SixRKernel` (of the chain read from its tip when
    ``reversed_``) or its :class:`~catenary_pin.decode.paired_6r.PairedSixRSolver`, ``lo``,
    ``hi``, ``ref`` the whole chain's limits and default reference,
    ``field`` the default field (one row per node), ``node_joint`` the chain joint carrying each
    node and ``home`` the nodes at angles 0. ``grids``: the searched joint's samples, its dense
    grid, the torso's samples and its dense grid (the last two empty with one searched joint),
    in the order :meth:`~catenary_pin.ik.searched_six_r.SearchedSixRStrategy._full` tries
    them. ``position``: ``(attitudes, samples, patience, enough, atlas)`` for position targets
    (:meth:`solve_position`): the sampled attitudes (k, 3, 3), the searched joint's samples,
    the general path's rules for stopping and the :class:`~catenary_pin.ik.atlas.Atlas` whose
    nearest attitudes come after the reference's own."""

    def __init__(self, robot, full, o, kernel, reversed_, grids, lo, hi, ref, field,
                 node_joint, home, position=None):
        from catenary_pin.decode.kernel import joint_placement
        from catenary_pin.decode.screw import ScrewChain

        self.robot, self.model, self.n_searched = robot, robot.model, o
        post = [k for k, j in enumerate(node_joint) if j >= o]
        pre = [k for k, j in enumerate(node_joint) if j < o]
        self._post, self._pre = np.array(post, dtype=int), np.array(pre, dtype=int)
        npost = max(1, len(post))
        sub = ScrewChain(full.axes[o:], full.points[o:], full.revolute[o:], full.tip,
                         full.joints[o:])
        counts = [int(node_joint[k]) - o + 1 for k in post]
        # FK and nodes on the chain itself; the candidates from the chain solved (C2)
        paired = isinstance(kernel, PairedSixRSolver)
        own = reversed_ or paired
        C = (chain_constants(sub, kernel.defect if paired else kernel.solver.defect) if own
             else kernel.C.copy())
        C = _with_nodes(C, counts, home[post])
        C2 = kernel.C if reversed_ else C
        idx, two, q0 = robot._chain_slots()
        n = o + 6
        atts, q1p, patience, enough, atlas = position if position is not None else (
            np.zeros((0, 3, 3)), np.zeros(0), 0, 0, None)
        packed = atlas.packed() if atlas is not None else np.zeros(2)
        na = int(packed[1])  # the atlas' attitudes, after the reference's own
        atts = np.concatenate([np.zeros((na, 3, 3)), atts])
        n_att = len(atts)
        sizes = [("C", C_SIZE), ("C2", C_SIZE), ("S", 1 + S_STRIDE * o),
                 ("grid", 4 + sum(map(len, grids))),
                 ("Wk", W_SIZE), ("Q", SCAP * 6), ("N", SCAP * npost * 3), ("L", 18),
                 ("FP", 3 * npost), ("FR", 3 * npost), ("pre", PRE_STRIDE * max(1, len(pre))),
                 ("best", 13 + len(grids[2])), ("X", 24),
                 ("order", len(grids[0]) + 1), ("slots", 2 * n),
                 ("frame", 12), ("target", 12), ("att", 9 * (1 + n_att)),
                 ("q1p", len(q1p)), ("rs", 13), ("near", NEAR * NEAR_ROW),
                 ("minv", 12), ("bound", B_STRIDE * npost), ("paired", PAIRED_SIZE),
                 ("band", BAND_SIZE), ("atlas", len(packed)),
                 ("frames", (1 + len(grids[2])) * len(grids[0]) * (12 + 3 * len(pre))),
                 ("out", len(q0))]
        off, at = {}, HDR
        for name, size in sizes:
            off[name], at = at, at + size
        W = np.zeros(at)
        for h, name in ((H_WK, "Wk"), (H_Q, "Q"), (H_N, "N"), (H_L, "L"), (H_FP, "FP"),
                        (H_SLOTS, "slots"), (H_FRAME, "frame"), (H_TARGET, "target"),
                        (H_OUT, "out"), (H_C2, "C2"), (H_S, "S"), (H_GRID, "grid"),
                        (H_PRE, "pre"), (H_BEST, "best"), (H_X, "X"), (H_ORDER, "order"),
                        (H_FR, "FR"), (H_ATT, "att"), (H_Q1P, "q1p"), (H_RS, "rs"),
                        (H_NEAR, "near"), (H_MINV, "minv"), (H_BOUND, "bound"),
                        (H_PAIRED, "paired"), (H_BAND, "band"), (H_FRAMES, "frames"),
                        (H_ATLAS, "atlas")):
            W[h] = off[name]
        W[H_NN], W[H_NPRE] = npost, len(pre)
        W[H_REV] = PAIRED if paired else REVERSED if reversed_ else FORWARD
        if paired:
            b = off["paired"]
            W[b:b + 18], W[b + 18:b + 30] = kernel.w.ravel(), kernel._points.ravel()
            W[b + 30:b + 46], W[b + 62], W[b + 63] = kernel._tip_inv.ravel(), kernel.samples, \
                PAIRED_STEPS
        if len(post) == 4:
            W[off["band"]:off["band"] + BAND_SIZE] = band_constants(
                full.axes[o:], full.points[o:], np.asarray(node_joint)[post] - o, home[post],
                full.tip[:3, 3])
        W[H_NATT], W[H_NQ1P], W[H_PATIENCE], W[H_ENOUGH] = 1 + n_att, len(q1p), patience, enough
        W[off["att"] + 9:off["att"] + 9 * (1 + n_att)] = np.ravel(atts)
        W[off["q1p"]:off["q1p"] + len(q1p)] = q1p
        W[off["atlas"]:off["atlas"] + len(packed)] = packed
        W[off["C"]:off["C"] + C_SIZE], W[off["C2"]:off["C2"] + C_SIZE] = C, C2
        Minv = np.linalg.inv(full.tip)
        W[off["minv"]:off["minv"] + 12] = np.concatenate([Minv[:3, :3].ravel(), Minv[:3, 3]])
        if post:
            W[off["bound"]:off["bound"] + B_STRIDE * len(post)] = bound_rows(
                full.axes, full.points, lo, hi, o, np.asarray(node_joint)[post],
                home[post], full.tip[:3, 3], FAR).ravel()
        W[off["Wk"] + 132] = 1e-12  # the rotation tolerance (raw_candidates reads Wk[132])
        # the limits of the chain solved (read from its tip: joint i is 5 - i, angle negated)
        lo6, hi6 = np.asarray(lo[o:], float), np.asarray(hi[o:], float)
        if reversed_:
            lo6, hi6 = -hi6[::-1], -lo6[::-1]
        W[off["Wk"] + 135:off["Wk"] + 147] = np.concatenate([lo6, hi6])
        s = off["S"]
        W[s] = o
        for j in range(o):
            b = s + 1 + S_STRIDE * j
            W[b] = float(full.revolute[j])
            W[b + 1:b + 4], W[b + 4:b + 7] = full.axes[j], full.points[j]
            W[b + 7], W[b + 8] = lo[j], hi[j]
        g = off["grid"]
        W[g:g + 4] = [len(x) for x in grids]
        W[g + 4:g + 4 + sum(map(len, grids))] = np.concatenate(grids)
        f = self._frames(full, o, grids, ref, np.asarray(node_joint)[pre], home[pre])
        W[off["frames"]:off["frames"] + f.size] = f.ravel()
        for k, i in enumerate(pre):
            b = off["pre"] + PRE_STRIDE * k
            W[b], W[b + 1:b + 4] = node_joint[i], home[i]
        W[off["slots"]:off["slots"] + 2 * n] = np.concatenate([idx, two]).astype(float)
        fid = robot.ee_frame_id
        self.jid = self.model.frames[fid].parentJoint
        Mf = self.model.frames[fid].placement
        W[off["frame"]:off["frame"] + 12] = np.concatenate([Mf.rotation.ravel(order="F"),
                                                           Mf.translation])
        W[off["out"]:] = q0
        self.W, self.off = W, off
        # the paired search's constants, or None: the scan compiled without it (23 s less)
        self._pw = W[off["paired"]:off["paired"] + PAIRED_SIZE] if paired else None
        self.o = {H_FRAME: off["frame"]}  # what SixRPose.check reads
        self.L = W[off["L"]:off["L"] + 18].reshape(3, 6)
        self.L[0], self.L[1] = lo[o:], hi[o:]
        self.F = np.array(np.broadcast_to(field, (len(node_joint), 3)), dtype=float)
        self.ref0, self.field0 = np.array(ref, dtype=float), self.F.copy()
        self.q = W[off["out"]:]
        self._set(self.ref0, self.field0, False)
        self._dirty = False
        self.fk_data, self.joint = joint_placement(self.model, self.jid, q0)
        self._fk = pin.forwardKinematics

    @staticmethod
    def _frames(full, o, grids, ref, joints, points) -> np.ndarray:
        """The searched joints' motion ``G`` (rotation row-major, translation) and the points
        of the nodes they carry (``joints``, ``points`` at angles 0), one row per sample of
        the scan's first two stages: the reference torso, then each of the torso's samples,
        each with the searched joint's samples (no torso with one searched joint)."""
        g1 = np.asarray(grids[0], float)
        if o == 0:  # a 6R alone: one sample, no motion searched
            return np.zeros((0, 12 + 3 * len(joints)))
        torsos = np.concatenate([[ref[0]], grids[2]]) if o == 2 else np.zeros(1)
        a = np.zeros((len(torsos) * len(g1), full.n))
        a[:, o - 1] = np.tile(g1, len(torsos))
        if o == 2:
            a[:, 0] = np.repeat(torsos, len(g1))
        P = full.placements(a, o)
        G = P[:, -1]
        rows = [G[:, :3, :3].reshape(-1, 9), G[:, :3, 3]]
        for j, x in zip(joints, points, strict=True):
            M = P[:, int(j)]
            rows.append(np.einsum("kij,j->ki", M[:, :3, :3], x) + M[:, :3, 3])
        return np.concatenate(rows, axis=1)

    def _set(self, ref, field, byref) -> None:
        W, off, o = self.W, self.off, self.n_searched
        self.L[2] = ref[o:]
        for j in range(o):
            W[off["S"] + 1 + S_STRIDE * j + 9] = ref[j]
        fp = W[off["FP"]:off["FP"] + 3 * max(1, len(self._post))].reshape(-1, 3)
        fp[:len(self._post)] = field[self._post]
        for k, i in enumerate(self._pre):
            W[off["pre"] + PRE_STRIDE * k + 4:off["pre"] + PRE_STRIDE * k + 7] = field[i]
        W[H_BYREF] = 1.0 if byref else 0.0

    def set(self, ref=None, field=None) -> None:
        """The reference (``q_prev``'s chain angles: the least joint motion chooses) and the
        field of the next solve; None: the defaults (the field chooses)."""
        if ref is None and field is None:
            if self._dirty:
                self._set(self.ref0, self.field0, False)
                self._dirty = False
            return
        self._dirty = True
        F = self.field0 if field is None else np.broadcast_to(field, self.F.shape)
        self._set(self.ref0 if ref is None else ref, F, ref is not None)

    def solve(self, p, R) -> int:
        """:func:`solve_searched_w` on this work array (``p``, ``R``: float64, C order)."""
        return solve_searched_w(p, R, self.W, self._pw)

    def solve_position(self, p, start) -> int:
        """:func:`solve_position_w` on this work array, ``start`` the first attitude (the
        reference's own); ``p`` float64, C order."""
        self.W[self.off["att"]:self.off["att"] + 9] = start.ravel()
        return solve_position_w(p, self.W, self._pw)

    def nearest(self) -> np.ndarray:
        """The chain angles (k, n) of the last solve's candidates that leave the limits least,
        least first (not checked by FK: the caller checks them)."""
        b, n = self.off["near"], self.n_searched + 6
        rows = self.W[b:b + NEAR * NEAR_ROW].reshape(NEAR, NEAR_ROW)
        return rows[np.isfinite(rows[:, 0]), 1:1 + n].copy()

    @property
    def angles(self) -> np.ndarray:
        """The chosen chain angles of the last successful solve."""
        b = self.off["best"]
        return self.W[b:b + self.n_searched + 6].copy()
