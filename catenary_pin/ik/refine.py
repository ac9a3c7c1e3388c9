"""Gauss-Newton polish under Pinocchio FK, kept inside the joint limits (ProxSuite box QP)."""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from catenary_pin.ik.box_lstsq import box_lstsq
from catenary_pin.robots.model import Robot


def _setup(robot: Robot, q, position, rotation):
    """What both polishes read: the model, this thread's data (:meth:`Robot.fk_data`), the
    end-effector frame, a copy of ``q``, the target placement (planar positions mapped to the
    world), the chain's velocity indices and its limits (infinite ones as +-1e20, which the box
    solvers take)."""
    model = robot.model
    if len(position) == 2:
        position = robot.structure.plane.to_world(position)
    target = pin.SE3(rotation if rotation is not None else np.eye(3), np.asarray(position))
    vidx = np.array([model.joints[j].idx_v for j in robot.structure.joints])
    lo, hi = robot.chain_limits()
    lo = np.where(np.isfinite(lo), lo, -1e20)
    hi = np.where(np.isfinite(hi), hi, 1e20)
    return model, robot.fk_data(), robot.ee_frame_id, q.copy(), target, vidx, lo, hi


def _error_and_jacobian(model, data, fid, q, target, full: bool, vidx):
    """The end effector's error to ``target`` at ``q`` and its Jacobian on the chain joints:
    ``log6`` in the local frame for a full pose (``full``), the world position error otherwise."""
    pin.framesForwardKinematics(model, data, q)
    pin.computeJointJacobians(model, data, q)
    M = data.oMf[fid]
    if full:
        return (pin.log6(M.actInv(target)).vector,
                pin.getFrameJacobian(model, data, fid, pin.LOCAL)[:, vidx])
    return (target.translation - M.translation,
            pin.getFrameJacobian(model, data, fid, pin.LOCAL_WORLD_ALIGNED)[:3, vidx])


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

    model, data, fid, q, target, vidx, lo, hi = _setup(robot, q, position, rotation)
    n = len(vidx)
    qp = proxqp.dense.QP(n, 0, 0, True)
    qp.settings.eps_abs = 1e-12
    qp.settings.verbose = False
    initialised = False
    for _ in range(iterations):
        err, J = _error_and_jacobian(model, data, fid, q, target, rotation is not None, vidx)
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


def refine_bounded(robot: Robot, q: np.ndarray, position, rotation=None,
                   iterations: int = 40) -> tuple[np.ndarray, float]:
    """Gauss-Newton steps inside the joint limits with each box-constrained step solved exactly
    (:func:`box_lstsq`); returns the best iterate and its error norm.

    The fallback polish of a near-S-R-S arm with joint 4 at its limit: the other six joints then
    have finitely many solutions, and the arm's (nearly) free elbow turn leaves the Jacobian
    with one singular value of 1e-5 or less. The iterative QP of :func:`refine` stops on its
    residual before it solves that direction, and the polish stalls 1e-7-1e-4 from the target;
    the exact step (damped by ``min(1e-3, |e|^2)`` only, so that it converges quadratically)
    goes on to it. The error may rise on the way (the valley is curved): the best iterate is
    kept, and the caller confirms it by FK."""
    model, data, fid, q, target, vidx, lo, hi = _setup(robot, q, position, rotation)
    n = len(vidx)
    best_q, best = q, np.inf
    dv = np.zeros(model.nv)
    for _ in range(iterations):
        err, J = _error_and_jacobian(model, data, fid, q, target, rotation is not None, vidx)
        e2 = float(err @ err)
        if e2 < best:
            best_q, best = q, e2
        if e2 < 1e-30:
            break
        a = robot.chain_angles(q)
        box_lo, box_hi = np.minimum(lo - a, 0.0), np.maximum(hi - a, 0.0)
        damping = np.sqrt(min(1e-3, e2) + 1e-18)
        step = box_lstsq(np.vstack([J, damping * np.eye(n)]),
                         np.concatenate([err, np.zeros(n)]), box_lo, box_hi)
        if np.max(np.abs(step)) < 1e-16:
            break
        dv[vidx] = step
        q = pin.integrate(model, q, dv)
    if best > 1e-30:  # the last step's result is measured too
        pin.framesForwardKinematics(model, data, q)
        M = data.oMf[fid]
        err = (pin.log6(M.actInv(target)).vector if rotation is not None
               else target.translation - M.translation)
        if float(err @ err) < best:
            best_q, best = q, float(err @ err)
    return best_q, float(np.sqrt(best))
