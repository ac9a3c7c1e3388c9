"""Every inverse-kinematics solution of a 6R arm, in closed form, from its joint axis lines.

The chain is a :class:`~catenary_pin.decode.screw.ScrewChain`, ``T(t) = E_1 ... E_6 M``; the
target ``T*`` gives the motion ``g = T* M^-1 = E_1(t_1) ... E_6(t_6)``. Two families are solved
exactly (Paden-Kahan subproblems, :mod:`catenary_pin.decode.subproblems`), up to 8 solutions each:

``spherical_wrist`` -- axes 4, 5, 6 meet at ``W`` (PUMA family, Kinova j2s6s200). ``E_4 E_5 E_6``
fixes ``W``, so ``E_1 E_2 E_3 W = g W``: the first three joints place the wrist centre.

* axes 2 and 3 parallel (direction ``h``): rotations about them keep ``h . x``, so
  ``h . (E_1^-1 g W) = h . W`` is SP4 in ``t_1``; ``E_2`` keeps the distance to its axis point
  ``r_2``, so ``|E_3 W - r_2| = |E_1^-1 g W - r_2|`` is SP3 in ``t_3``; then SP1 gives ``t_2``.
* axes 1 and 2 meet at ``S``: ``|E_3 W - S| = |g W - S|`` is SP3 in ``t_3``, then SP2 gives
  ``(t_1, t_2)``.
* axes 2 and 3 meet at ``X``: ``|E_1^-1 g W - X| = |W - X|`` is SP3 in ``t_1``, then SP2 gives
  ``(t_2, t_3)``.

The wrist rotation ``R_4 R_5 R_6 = (R_1 R_2 R_3)^T R_g`` then gives ``(t_4, t_5)`` by SP2 on the
direction ``w_6`` (which ``R_6`` keeps) and ``t_6`` by SP1.

``three_parallel`` -- axes 2, 3, 4 parallel to ``h`` (UR3/5/10, Unitree z1). Rotations about them
keep ``h . x``, so with ``P`` a point and ``w_6`` the direction of axis 6 (both kept by ``E_6``):

    h . (E_1^-1 g P) = h . (E_5 P),     h . (R_1^T R_g w_6) = h . (R_5 w_6).

By Rodrigues each side is ``a cos t + b sin t + c``: two equations
``A_i cos t_1 + B_i sin t_1 + C_i = D_i cos t_5 + E_i sin t_5`` (``D, E`` constants). If the
``(D, E)`` rows are dependent (UR: axes 5 and 6 meet), their left null vector gives one equation in
``t_1`` alone and ``t_5`` follows from the other row. Otherwise ``(cos t_5, sin t_5) = alpha cos t_1
+ beta sin t_1 + gamma`` and ``cos^2 + sin^2 = 1`` is a quartic in ``tan(t_1 / 2)`` (``np.roots``,
real roots polished by Newton's method). Then ``R_6 (R_g^T R_1 h) = R_5^T h`` is SP1 in ``t_6``,
``rot(h, t_2 + t_3 + t_4) = R_1^T R_g R_6^T R_5^T`` gives the sum, and the planar 2R of
``E_2 E_3 r_4 = E_1^-1 g E_6^-1 E_5^-1 r_4`` is SP3 (cosine law) in ``t_3`` then SP1 in ``t_2``.

Every solution returned reproduces the target by :meth:`ScrewChain.fk` to ``1e-9`` (rotation
entries and metres); candidates off by more than ``1e-12`` (least-squares branches of unreachable
targets) or whose angles are uncertain by more than ``1e-9`` (pose error over the Jacobian's
smallest singular value: digits lost near a singularity) get up to two Gauss-Newton steps and are
dropped if still off by more than ``1e-9``.
Angles are wrapped to ``(-pi, pi]``.
"""

from __future__ import annotations

import numpy as np

from catenary_pin.decode import subproblems as sp
from catenary_pin.decode.screw import ScrewChain
from catenary_pin.errors import InvalidArgumentError, UnsupportedStructureError

SPHERICAL_WRIST = "spherical_wrist"
THREE_PARALLEL = "three_parallel"
#: Largest pose error (rotation entries, metres) of a returned solution.
FK_TOL = 1e-9
#: Pose error above which a candidate gets Gauss-Newton steps (near a singularity the closed form
#: loses digits in the ill-conditioned directions; the steps restore them).
POLISH_TOL = 1e-12
#: Angle uncertainty (pose error over the Jacobian's smallest singular value) above which too.
ANGLE_TOL = 1e-9
_NEWTON_STEPS = 2


def wrap(a: np.ndarray) -> np.ndarray:
    """Angles wrapped to ``(-pi, pi]``."""
    return np.pi - np.mod(np.pi - np.asarray(a, dtype=float), 2 * np.pi)


def _cross_norm(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.linalg.norm(np.cross(a, b)))


def _meet(w, r, i: int, j: int) -> tuple[np.ndarray, float]:
    """Midpoint of the common perpendicular of axes ``i, j`` and its length (inf if parallel)."""
    n = np.cross(w[i], w[j])
    nn = n @ n
    if nn < 1e-12:
        return r[i], np.inf
    d = r[j] - r[i]
    pa = r[i] + (np.cross(d, w[j]) @ n / nn) * w[i]
    pb = r[j] + (np.cross(d, w[i]) @ n / nn) * w[j]
    return 0.5 * (pa + pb), float(np.linalg.norm(pa - pb))


def _concurrent(w, r, idx) -> tuple[np.ndarray, float]:
    a, b = np.zeros((3, 3)), np.zeros(3)
    for i in idx:
        p = np.eye(3) - np.outer(w[i], w[i])
        a += p
        b += p @ r[i]
    x = np.linalg.solve(a, b)
    res = max(np.linalg.norm((np.eye(3) - np.outer(w[i], w[i])) @ (x - r[i])) for i in idx)
    return x, float(res)


def _structure(chain: ScrewChain, tol: float) -> tuple[str | None, str, float, float]:
    """(family, shoulder case, defect of the family found, smallest defect of any family)."""
    if chain.n != 6 or not np.all(chain.revolute):
        return None, "", np.inf, np.inf
    w, r = chain.axes, chain.points
    near = []
    # spherical wrist: axes 4, 5, 6 concurrent (and pairwise independent)
    if min(_cross_norm(w[3], w[4]), _cross_norm(w[4], w[5])) > tol:
        _, d_w = _concurrent(w, r, (3, 4, 5))
        shoulder = {"23parallel": _cross_norm(w[1], w[2]) if _cross_norm(w[0], w[1]) > tol
                    else np.inf,
                    "12meet": _meet(w, r, 0, 1)[1], "23meet": _meet(w, r, 1, 2)[1]}
        case = min(shoulder, key=shoulder.get)
        defect = max(d_w, shoulder[case])
        if defect <= tol:
            return SPHERICAL_WRIST, case, defect, defect
        near.append(defect)
    # three parallel axes 2, 3, 4, with axes 1 and 5 off that direction
    if min(_cross_norm(w[0], w[1]), _cross_norm(w[4], w[1])) > tol:
        defect = max(_cross_norm(w[1], w[2]), _cross_norm(w[1], w[3]))
        if defect <= tol:
            return THREE_PARALLEL, "", defect, defect
        near.append(defect)
    return None, "", np.inf, min(near, default=np.inf)


def classify_6r(chain: ScrewChain, tol: float = 1e-9) -> tuple[str | None, float]:
    """The closed-form family of a 6R chain: ``("spherical_wrist" | "three_parallel", defect)``,
    or ``(None, defect)`` with the smallest defect of any family (``inf`` when none is near).

    Defects are the largest miss distance (m) between axes that should meet and the largest sine
    of the angle between axes that should be parallel; ``tol`` bounds both.
    """
    kind, _, defect, nearest = _structure(chain, tol)
    return (kind, defect) if kind is not None else (None, nearest)


def _rot(k, t):
    return sp.rotation_matrix(k, t)


def _mv(m, v):
    return np.einsum("...ij,...j->...i", m, v)


class SixRSolver:
    """All closed-form IK solutions of one 6R chain; constants computed once.

    ``SixRSolver(chain).solve(target)`` returns an (m, 6) array of chain angles, ``m <= 8``
    (``m = 0``: the target is out of reach). Raises ``UnsupportedStructureError`` for a chain
    of neither family (the error names the nearest defect).
    """

    def __init__(self, chain: ScrewChain, tol: float = 1e-9):
        kind, case, defect, nearest = _structure(chain, tol)
        if kind is None:
            raise UnsupportedStructureError(
                f"6R chain with neither a spherical wrist (axes 4-6 meeting) nor axes 2-4 "
                f"parallel within tol={tol:g}; nearest defect {nearest:.3g}")
        self.chain, self.kind, self.case, self.defect = chain, kind, case, defect
        w, r = chain.axes, chain.points
        self._tip_inv = np.linalg.inv(chain.tip)
        if kind == SPHERICAL_WRIST:
            self._wc = _concurrent(w, r, (3, 4, 5))[0]
            self._s = _meet(w, r, 0, 1)[0] if case == "12meet" else _meet(w, r, 1, 2)[0]
        else:
            self._prepare_parallel()
        v = np.cross(w[5], np.eye(3)[np.argmin(np.abs(w[5]))])
        self._v6 = v / np.linalg.norm(v)

    # --- three parallel: constants of the (t_1, t_5) equations ----------------------------------
    def _prepare_parallel(self):
        w, r = self.chain.axes, self.chain.points
        h = w[1] / np.linalg.norm(w[1])
        k1, k5 = w[0], w[4]
        hp = h - (k1 @ h) * k1
        self._h, self._hp, self._hq = h, hp, np.cross(k1, hp)
        # axes 3 and 4 may point against h: rot(w_i, t) = rot(h, sign_i t)
        self._s3, self._s4 = float(np.sign(w[2] @ h)), float(np.sign(w[3] @ h))
        v = np.cross(h, np.eye(3)[np.argmin(np.abs(h))])
        self._hv = v / np.linalg.norm(v)
        self._hu = np.cross(h, self._hv)

        def rhs(u, off):  # h . (R_5 u) + off = D cos t5 + E sin t5 + F
            uu = u - (k5 @ u) * k5
            return np.array([h @ uu, h @ np.cross(k5, uu)]), (k5 @ u) * (h @ k5) + off

        row1, f1 = rhs(r[5] - r[4], h @ r[4])
        row2, f2 = rhs(w[5], 0.0)
        m = np.array([row1, row2])
        self._f = np.array([f1 - h @ r[0], f2])
        u, s, vt = np.linalg.svd(m)
        self._rank1 = s[1] <= 1e-9 * max(s[0], 1e-300)
        if s[0] <= 1e-12:
            raise UnsupportedStructureError("three parallel axes but h . (axis 6) does not "
                                            "depend on joint 5: a degenerate wrist")
        self._m, self._msvd = m, (u, s, vt)
        if not self._rank1:
            self._minv = np.linalg.inv(m)

    def _t1_t5(self, g):
        """Pairs (t_1, t_5) of the two equations, as two (k,) arrays."""
        w, r = self.chain.axes, self.chain.points
        k1 = w[0]
        y1 = g[:3, :3] @ r[5] + g[:3, 3] - r[0]
        y2 = g[:3, :3] @ w[5]
        h = self._h
        ab = np.array([[self._hp @ y1, self._hq @ y1], [self._hp @ y2, self._hq @ y2]])
        c = np.array([(k1 @ h) * (k1 @ y1), (k1 @ h) * (k1 @ y2)]) - self._f
        # L_i(t1) = ab[i, 0] cos t1 + ab[i, 1] sin t1 + c[i] = (D_i, E_i) . (cos t5, sin t5)
        if self._rank1:
            u, s, vt = self._msvd
            n0 = u[:, 1]
            t1, _ = sp.trig(n0 @ ab[:, 0], n0 @ ab[:, 1], -(n0 @ c))
            t1 = t1 if abs(t1[0] - t1[1]) > 0 else t1[:1]
            u0 = u[:, 0]
            lhs = u0 @ ab[:, 0] * np.cos(t1) + u0 @ ab[:, 1] * np.sin(t1) + u0 @ c
            t5, _ = sp.trig(s[0] * vt[0, 0], s[0] * vt[0, 1], lhs)  # (k, 2)
            return np.repeat(t1, 2), t5.reshape(-1)
        al, be, ga = self._minv @ ab[:, 0], self._minv @ ab[:, 1], self._minv @ c
        aa, bb, gg = al @ al, be @ be, ga @ ga - 1.0
        ab_, ag, bg = al @ be, al @ ga, be @ ga
        # (aa c^2 + bb s^2 + 2 ab cs + 2 ag c + 2 bg s + gg)(1 + t^2)^2, c = (1-t^2)/(1+t^2), ...
        poly = np.array([aa - 2 * ag + gg, -4 * ab_ + 4 * bg, -2 * aa + 4 * bb + 2 * gg,
                         4 * ab_ + 4 * bg, aa + 2 * ag + gg])
        roots = np.roots(poly)
        big = np.max(np.abs(poly))
        t1 = 2 * np.arctan(roots.real[np.abs(roots.imag) <= 1e-6 * (1 + np.abs(roots.real))])
        if abs(poly[0]) <= 1e-9 * big:  # t1 = pi is a root
            t1 = np.append(t1, np.pi)
        for _ in range(3):  # Newton on f(t) = |alpha c + beta s + gamma|^2 - 1
            cs, sn = np.cos(t1), np.sin(t1)
            x = np.outer(cs, al) + np.outer(sn, be) + ga
            dx = np.outer(-sn, al) + np.outer(cs, be)
            f = np.einsum("ij,ij->i", x, x) - 1.0
            df = 2 * np.einsum("ij,ij->i", x, dx)
            t1 = t1 - np.divide(f, df, out=np.zeros_like(f), where=np.abs(df) > 1e-12)
        x = np.outer(np.cos(t1), al) + np.outer(np.sin(t1), be) + ga
        return t1, np.arctan2(x[:, 1], x[:, 0])

    def _parallel(self, g):
        w, r = self.chain.axes, self.chain.points
        h = self._h
        t1, t5 = self._t1_t5(g)
        if len(t1) == 0:
            return np.zeros((0, 6))
        rg = g[:3, :3]
        r1, r5 = _rot(w[0], t1), _rot(w[4], t5)
        t6, _ = sp.sp1(w[5], _mv(rg.T, _mv(r1, h)), h @ r5)
        r6 = _rot(w[5], t6)
        x = np.einsum("kji,jl,kml,knm->kin", r1, rg, r6, r5)  # R1^T Rg R6^T R5^T = rot(h, sum)
        v = self._hv
        u = self._hu
        sigma = np.arctan2(_mv(x, v) @ u, _mv(x, v) @ v)
        # x_4 = E_1^-1 g E_6^-1 E_5^-1 r_4
        y = np.einsum("kji,kj->ki", r5, np.broadcast_to(r[3] - r[4], (len(t1), 3))) + r[4]
        y = np.einsum("kji,kj->ki", r6, y - r[5]) + r[5]
        y = y @ rg.T + g[:3, 3]
        x4 = np.einsum("kji,kj->ki", r1, y - r[0]) + r[0]
        t3, _ = sp.sp3(h, r[3] - r[2], r[1] - r[2], np.sqrt(sp._dot(x4 - r[1], x4 - r[1])))
        k = len(t1)
        t3 = t3.reshape(-1)  # about h
        x4 = np.repeat(x4, 2, axis=0)
        x3 = sp.rotate(h, t3, r[3] - r[2]) + r[2]
        t2, _ = sp.sp1(h, x3 - r[1], x4 - r[1])
        rep = np.repeat(np.arange(k), 2)
        t4 = self._s4 * (sigma[rep] - t2 - t3)
        t3 = self._s3 * t3
        return np.stack([t1[rep], t2, t3, t4, t5[rep], t6[rep]], axis=1)

    # --- spherical wrist --------------------------------------------------------------------------
    def _spherical(self, g):
        w, r = self.chain.axes, self.chain.points
        rg, pg = g[:3, :3], g[:3, 3]
        wc = self._wc
        pw = rg @ wc + pg
        if self.case == "23parallel":
            t1, _ = sp.sp4(w[1], w[0], pw - r[0], w[1] @ (wc - r[0]))
            t1 = -t1
            pp = sp.rotate(w[0], -t1, np.broadcast_to(pw - r[0], (2, 3))) + r[0]
            t3, _ = sp.sp3(w[2], wc - r[2], r[1] - r[2], np.linalg.norm(pp - r[1], axis=-1))
            t3 = t3.reshape(-1)
            pp = np.repeat(pp, 2, axis=0)
            x3 = sp.rotate(w[2], t3, wc - r[2]) + r[2]
            t2, _ = sp.sp1(w[1], x3 - r[1], pp - r[1])
            t1 = np.repeat(t1, 2)
        elif self.case == "12meet":
            s = self._s
            t3, _ = sp.sp3(w[2], wc - r[2], s - r[2], np.linalg.norm(pw - s))
            x3 = sp.rotate(w[2], t3, wc - r[2]) + r[2] - s
            t1, t2, _ = sp.sp2(w[0], w[1], x3, pw - s)
            t1, t2, t3 = t1.reshape(-1), t2.reshape(-1), np.repeat(t3, 2)
        else:  # 23meet
            s = self._s
            t1, _ = sp.sp3(w[0], pw - r[0], s - r[0], np.linalg.norm(wc - s))
            t1 = -t1
            pp = sp.rotate(w[0], -t1, np.broadcast_to(pw - r[0], (2, 3))) + r[0]
            t2, t3, _ = sp.sp2(w[1], w[2], np.broadcast_to(wc - s, (2, 3)), pp - s)
            t1, t2, t3 = np.repeat(t1, 2), t2.reshape(-1), t3.reshape(-1)
        r123 = _rot(w[0], t1) @ _rot(w[1], t2) @ _rot(w[2], t3)
        rw = np.swapaxes(r123, -1, -2) @ rg  # R4 R5 R6
        t4, t5, _ = sp.sp2(w[3], w[4], np.broadcast_to(w[5], (len(t1), 3)), _mv(rw, w[5]))
        t4, t5 = t4.reshape(-1), t5.reshape(-1)
        rw = np.repeat(rw, 2, axis=0)
        r45 = _rot(w[3], t4) @ _rot(w[4], t5)
        t6, _ = sp.sp1(w[5], self._v6, _mv(np.swapaxes(r45, -1, -2) @ rw, self._v6))
        rep = np.repeat(np.arange(len(t1)), 2)
        return np.stack([t1[rep], t2[rep], t3[rep], t4, t5, t6], axis=1)

    # --- driver -----------------------------------------------------------------------------------
    def candidates(self, target: np.ndarray) -> np.ndarray:
        """Unverified closed-form candidates (k, 6) (least-squares branches included)."""
        return self._candidates(_check_target(target))

    def _candidates(self, target: np.ndarray) -> np.ndarray:
        g = target @ self._tip_inv
        return self._spherical(g) if self.kind == SPHERICAL_WRIST else self._parallel(g)

    def solve(self, target: np.ndarray) -> np.ndarray:
        """All solutions (m, 6), each reproducing ``target`` by ``fk`` to ``FK_TOL``."""
        target = _check_target(target)
        q = wrap(self._candidates(target))
        if len(q) == 0:
            return q
        ts, jac = self.chain.fk_jacobian_many(q)
        err = _pose_error(ts, target)
        # polish where the pose is off, or where the angles are less certain than the pose error
        # suggests (err / sigma_min: near a singularity the closed form loses digits)
        smin = np.linalg.svd(jac, compute_uv=False)[:, -1]
        polish = (err > max(POLISH_TOL, 20.0 * self.defect)) | (err > ANGLE_TOL * smin)
        bad = np.flatnonzero(polish)
        keep = ~polish
        for i in bad:
            qi, ok = _newton(self.chain, q[i], target)
            q[i], keep[i] = wrap(qi), ok
        return _unique(q[keep])


def _check_target(target) -> np.ndarray:
    t = np.asarray(target, dtype=float)
    if t.shape != (4, 4):
        raise InvalidArgumentError("target", f"expected a 4x4 transform, got shape {t.shape}")
    if not np.all(np.isfinite(t)):
        raise InvalidArgumentError("target", "contains NaN or infinite values")
    rt = t[:3, :3]
    if np.max(np.abs(rt.T @ rt - np.eye(3))) > 1e-6 or np.linalg.det(rt) < 0:
        raise InvalidArgumentError("target", "its 3x3 block is not a rotation")
    return t


def _pose_error(ts: np.ndarray, target: np.ndarray) -> np.ndarray:
    return np.max(np.abs(ts[:, :3, :] - target[:3, :]).reshape(len(ts), -1), axis=1)


def _newton(chain: ScrewChain, q: np.ndarray, target: np.ndarray) -> tuple[np.ndarray, bool]:
    """Up to ``_NEWTON_STEPS`` Gauss-Newton steps on the pose error; (q, within FK_TOL)."""
    for _ in range(_NEWTON_STEPS):
        t = chain.fk(q)
        re = target[:3, :3] @ t[:3, :3].T
        ang = np.arccos(np.clip((np.trace(re) - 1) / 2, -1, 1))
        if ang > 0.5:  # far off (a least-squares branch): not a solution nearby
            return q, False
        vee = 0.5 * np.array([re[2, 1] - re[1, 2], re[0, 2] - re[2, 0], re[1, 0] - re[0, 1]])
        s = np.sinc(ang / np.pi)
        e = np.concatenate([target[:3, 3] - t[:3, 3], vee / s])
        q = q + np.linalg.lstsq(chain.jacobian(q), e, rcond=None)[0]
    return q, bool(_pose_error(chain.fk(q)[None], target)[0] <= FK_TOL)


def _unique(q: np.ndarray, tol: float = 1e-8) -> np.ndarray:
    if len(q) < 2:
        return q
    d = np.max(np.abs(wrap(q[:, None, :] - q[None, :, :])), axis=-1)
    dup = np.any(np.triu(d < tol, 1), axis=0)
    return q[~dup]


def solve_6r(chain: ScrewChain, target: np.ndarray, tol: float = 1e-9) -> np.ndarray:
    """All IK solutions (m, 6) of a 6R chain of a closed-form family (see :class:`SixRSolver`)."""
    return SixRSolver(chain, tol).solve(target)
