"""Gauss-Newton polish under Pinocchio FK, kept inside the joint limits (ProxSuite box QP)."""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from catenary_pin.robots.model import Robot


def refine(robot: Robot, q: np.ndarray, position, rotation=None,
           iterations: int = 30) -> np.ndarray:
    """Polish ``q`` towards the target with Gauss-Newton steps kept inside the joint limits.

    Each step is the box-constrained least-squares problem
    :math:`\\min_{\\delta} \\|J\\delta - e\\|^2` s.t.
    :math:`q_{lo} - q \\le \\delta \\le q_{hi} - q`
    on the chain joints, solved by ProxSuite's dense QP (the box is why a QP, not a pseudo-inverse,
    is the right tool). Used when the activity tolerance or an approximate structure left an error
    above the tolerance; the catenary solution is the warm start.
    """
    from proxsuite import proxqp

    model, data = robot.model, robot.data
    fid = robot.ee_frame_id
    q = q.copy()
    if len(position) == 2:
        position = robot.structure.plane.to_world(position)
    target = pin.SE3(rotation if rotation is not None else np.eye(3), np.asarray(position))
    vidx = np.array([model.joints[j].idx_v for j in robot.structure.joints])
    lo, hi = robot.chain_limits()
    lo = np.where(np.isfinite(lo), lo, -1e20)
    hi = np.where(np.isfinite(hi), hi, 1e20)
    n = len(vidx)
    qp = proxqp.dense.QP(n, 0, 0, True)
    qp.settings.eps_abs = 1e-12
    qp.settings.verbose = False
    initialised = False
    for _ in range(iterations):
        pin.framesForwardKinematics(model, data, q)
        pin.computeJointJacobians(model, data, q)
        M = data.oMf[fid]
        if rotation is not None:
            err = pin.log6(M.actInv(target)).vector
            J = pin.getFrameJacobian(model, data, fid, pin.LOCAL)[:, vidx]
        else:
            err = target.translation - M.translation
            J = pin.getFrameJacobian(model, data, fid, pin.LOCAL_WORLD_ALIGNED)[:3, vidx]
        if np.linalg.norm(err) < 1e-14:
            break
        a = robot.chain_angles(q)
        # Levenberg-Marquardt damping, small once close: near a stretched arm J is singular.
        H = J.T @ J + min(1e-3, float(err @ err)) * np.eye(n) + 1e-12 * np.eye(n)
        g = -J.T @ err
        box_lo, box_hi = np.minimum(lo - a, 0.0), np.maximum(hi - a, 0.0)
        if initialised:
            qp.update(H, g, None, None, None, None, None, box_lo, box_hi)
        else:
            qp.init(H, g, None, None, None, None, None, box_lo, box_hi)
            initialised = True
        qp.solve()
        dv = np.zeros(model.nv)
        dv[vidx] = np.clip(qp.results.x, box_lo, box_hi)
        q = pin.integrate(model, q, dv)
    return q
