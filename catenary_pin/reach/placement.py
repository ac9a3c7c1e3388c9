"""Base placement from a reachability map, in the manner of an inverse reachability map.

Vahrenkamp, Asfour and Dillmann (2013) invert a reachability map to score base poses for a
grasp. With a set of task poses and a grid of candidate bases on the floor, the same score is
read directly: for each candidate base :math:`B = (\\mathrm{Rot}_z(\\psi), b)` the task poses
are expressed in the robot's base frame, :math:`T' = B^{-1} T`, and each is looked up in the map
(its voxel, and the nearest of the map's attitudes), or solved by the batch kernel when asked.
The candidates are ranked by the fraction of task poses reachable.
"""

from __future__ import annotations

import os
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from catenary_pin import IKSolver, InvalidArgumentError, solve_srs_batch

from .engine import ReachMap, RobotSpec, cached_robot
from .orientations import nearest_orientation


@dataclass
class Placement:
    """Candidate bases ranked by the fraction of task poses reachable (best first).

    Attributes
    ----------
    bases : (C, 3) ndarray
        Base translations, world frame.
    yaws : (C,) ndarray
        Base rotation about the world z axis, radians.
    score : (C,) ndarray
        Fraction of the task poses reachable from the base.
    index_score : (C,) ndarray
        Mean reachability index of the voxels the task points fall in (0 outside the map):
        breaks ties between bases of equal ``score``, preferring dexterous regions.
    reachable : (C, T) bool ndarray
        Which task poses are reachable from each base.
    orientation_error : (C, T) ndarray
        Lookup: angle from each task attitude to the nearest attitude of the map (radians; the
        map's angular resolution shows here), NaN for position tasks and when solving.
    method : str
        ``"lookup"`` or ``"solve"``.
    q : (C, T, nq) ndarray or None
        With ``method="solve"``: the configurations found, NaN where unreachable.
    """

    bases: np.ndarray
    yaws: np.ndarray
    score: np.ndarray
    index_score: np.ndarray
    reachable: np.ndarray
    orientation_error: np.ndarray
    method: str
    q: np.ndarray | None = None

    @property
    def best(self) -> tuple[np.ndarray, float, float]:
        """``(base translation, yaw, score)`` of the best candidate."""
        return self.bases[0], float(self.yaws[0]), float(self.score[0])

    def table(self, rows: int = 5) -> str:
        """The first ``rows`` candidates as text."""
        lines = ["rank  base x    base y    base z    yaw (deg)  reachable  mean index"]
        for i in range(min(rows, len(self.score))):
            b = self.bases[i]
            lines.append(f"{i + 1:>4}  {b[0]:+.3f}    {b[1]:+.3f}    {b[2]:+.3f}    "
                         f"{np.degrees(self.yaws[i]):>7.1f}    {100 * self.score[i]:6.1f} %   "
                         f"{self.index_score[i]:.3f}")
        return "\n".join(lines)


def base_placement(map: ReachMap | str | os.PathLike, task_poses, floor_grid, *,
                   yaws=(0.0,), solve: bool = False) -> Placement:
    """Rank candidate base placements by the fraction of ``task_poses`` reachable.

    Parameters
    ----------
    map : ReachMap or path of its ``.npz``
        The robot's reachability map (its frame is the robot's base frame).
    task_poses : (T, 4, 4) homogeneous matrices, sequence of ``pinocchio.SE3``, or (T, 3) points
        Task poses in the world frame. Points are position tasks: reachable when their voxel has
        a reachable attitude (or, when solving, when the point is reachable).
    floor_grid : (C, 2) or (C, 3) array
        Candidate base translations (``x, y`` on the floor, ``z = 0``; or full translations).
    yaws : sequence of float
        Base rotations about z tried at every translation (radians); candidates are the product.
    solve : bool
        Solve every transformed task pose with ``solve_srs_batch`` (exact, slower) instead of
        looking it up in the map (the voxel of its position and the nearest map attitude).

    Returns
    -------
    Placement
        Sorted by ``score``, then ``index_score``, both decreasing (ties keep the candidate
        order: the ranking is deterministic).

    Notes
    -----
    For a base :math:`(\\mathrm{Rot}_z(\\psi), b)` a world pose :math:`(R, p)` is
    :math:`(\\mathrm{Rot}_z(\\psi)^\\top R,\\ \\mathrm{Rot}_z(\\psi)^\\top (p - b))` in the base
    frame. A lookup is as good as the map: a pose counts as reachable when the map reached the
    nearest attitude at the nearest voxel centre, which errs near the workspace boundary by up to
    half a voxel and half the attitude spacing.
    """
    m = map if isinstance(map, ReachMap) else ReachMap.load(map)
    P, R = _task_poses(task_poses)
    B = _floor(floor_grid)
    psi = _yaws(yaws)
    T, Y = len(P), len(psi)
    # Candidates: every translation at every yaw, translation-major.
    bases = np.repeat(B, Y, axis=0)
    cand_yaw = np.tile(psi, len(B))
    C = len(bases)
    c, s = np.cos(cand_yaw), np.sin(cand_yaw)
    Rz = np.zeros((C, 3, 3))
    Rz[:, 0, 0], Rz[:, 0, 1], Rz[:, 1, 0], Rz[:, 1, 1], Rz[:, 2, 2] = c, -s, s, c, 1.0
    # Task points in each candidate's base frame: (C, T, 3).
    local_p = np.einsum("cji,ctj->cti", Rz, P[None, :, :] - bases[:, None, :])
    voxel = m.grid.lookup(local_p.reshape(-1, 3)).reshape(C, T)
    index = np.where(voxel >= 0, m.reachability[np.maximum(voxel, 0)], 0.0)
    err = np.full((C, T), np.nan)
    q = None
    if solve:
        ok, q = _solve(m, local_p, Rz, R)
        method = "solve"
    else:
        method = "lookup"
        if R is None or m.position_only:
            ok = index > 0
        else:
            # The nearest attitude depends on the yaw and the task only: Y * T look-ups.
            local_R = np.einsum("yji,tjk->ytik", Rz[:Y], R).reshape(-1, 3, 3)
            k, angle = nearest_orientation(local_R, m.orientations)
            k = np.tile(k.reshape(Y, T), (len(B), 1))
            err = np.tile(angle.reshape(Y, T), (len(B), 1))
            ok = (voxel >= 0) & m.reachable[np.maximum(voxel, 0), k]
    score = ok.mean(axis=1) if T else np.zeros(C)
    index_score = index.mean(axis=1) if T else np.zeros(C)
    order = np.lexsort((-index_score, -score))
    return Placement(bases[order], cand_yaw[order], score[order], index_score[order], ok[order],
                     err[order], method, None if q is None else q[order])


def _solve(m: ReachMap, local_p: np.ndarray, Rz: np.ndarray, R: np.ndarray | None):
    """Solve every (candidate, task) pose in the base frame: full poses in one batch call."""
    robot = cached_robot(RobotSpec(m.robot))
    C, T = local_p.shape[:2]
    q = np.full((C, T, robot.nq), np.nan)
    if R is None or m.position_only:
        solver = IKSolver(robot, compile="eager")  # many solves: the kernels at once
        ok = np.zeros((C, T), dtype=bool)
        for c in range(C):
            for t in range(T):
                res = solver.solve(local_p[c, t])
                if res.success:
                    ok[c, t], q[c, t] = True, res.q
        return ok, q
    local_R = np.einsum("cji,tjk->ctik", Rz, R).reshape(-1, 3, 3)
    res = solve_srs_batch(robot, local_p.reshape(-1, 3), local_R, threads=1)
    ok = np.asarray(res.success, dtype=bool).reshape(C, T)
    q[ok] = res.q.reshape(C, T, robot.nq)[ok]
    return ok, q


def _task_poses(poses) -> tuple[np.ndarray, np.ndarray | None]:
    """Task positions (T, 3) and rotations (T, 3, 3), or None for position tasks."""
    if isinstance(poses, pin.SE3):
        poses = [poses]
    if isinstance(poses, (list, tuple)) and poses and all(isinstance(p, pin.SE3) for p in poses):
        return (np.array([p.translation for p in poses], dtype=float),
                np.array([p.rotation for p in poses], dtype=float))
    try:
        a = np.asarray(poses, dtype=float)
    except (TypeError, ValueError, OverflowError):
        raise InvalidArgumentError("task_poses", "expected (T, 4, 4) homogeneous matrices, "
                                   "pinocchio.SE3 poses or (T, 3) points") from None
    if a.ndim == 2 and a.shape == (4, 4):
        a = a[None]
    if a.ndim == 1 and a.shape == (3,):
        a = a[None]
    if not np.all(np.isfinite(a)) or a.size == 0:
        raise InvalidArgumentError("task_poses", "must be finite and not empty")
    if a.ndim == 2 and a.shape[1] == 3:
        return a, None
    if a.ndim == 3 and a.shape[1:] == (4, 4):
        R = a[:, :3, :3]
        dev = np.abs(np.swapaxes(R, 1, 2) @ R - np.eye(3)).max()
        if dev > 1e-6 or np.min(np.linalg.det(R)) < 0:
            raise InvalidArgumentError("task_poses", "rotation blocks are not all proper "
                                       "rotation matrices")
        return a[:, :3, 3].copy(), R.copy()
    raise InvalidArgumentError("task_poses", f"expected (T, 4, 4) or (T, 3), got shape {a.shape}")


def _floor(grid) -> np.ndarray:
    try:
        a = np.asarray(grid, dtype=float)
    except (TypeError, ValueError, OverflowError):
        raise InvalidArgumentError("floor_grid", "expected (C, 2) or (C, 3) numbers") from None
    if a.ndim == 1 and a.shape[0] in (2, 3):
        a = a[None]
    if a.ndim != 2 or a.shape[1] not in (2, 3) or len(a) == 0:
        raise InvalidArgumentError("floor_grid", f"expected (C, 2) or (C, 3), got shape "
                                   f"{a.shape}")
    if not np.all(np.isfinite(a)):
        raise InvalidArgumentError("floor_grid", "contains NaN or infinite values")
    if a.shape[1] == 2:
        a = np.column_stack([a, np.zeros(len(a))])
    return a


def _yaws(yaws) -> np.ndarray:
    try:
        a = np.asarray(yaws, dtype=float).reshape(-1)
    except (TypeError, ValueError, OverflowError):
        raise InvalidArgumentError("yaws", "expected a sequence of angles") from None
    if len(a) == 0 or not np.all(np.isfinite(a)):
        raise InvalidArgumentError("yaws", "expected a non-empty sequence of finite angles")
    return a
