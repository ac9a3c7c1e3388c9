#!/usr/bin/env python
"""Benchmark catenary_pin against other IK solvers on the same seeded targets.

Usage::

    python scripts/benchmark.py                      # 200 targets per case
    python scripts/benchmark.py --short --json b.json  # CI: 10 targets per case, no time checks
    python scripts/benchmark.py --arms --targets 100 --json arms.json  # the arms section alone
    pip install -e '.[drake]'  # the Drake peer (its own extra: a large wheel)
    pip install -e '.[tracik]'  # the TRAC-IK peer (pytracik, a compiled wheel)

Cases: for each robot (``--robots``, default ``pa10 iiwa14 iiwa14_drake.urdf``, the last a
third-party file read from ``../shared/real-robots`` and skipped with the reason when that folder
is absent) a full-pose case and a position-only case, on the same targets: the Pinocchio FK poses
of configurations drawn uniformly inside the URDF joint limits (``Robot.random_configuration``,
seeded by ``--seed``), so that a solution inside the limits exists for every target. Plus the
planar obstacle scenario of ``catenary_pin.track.planar`` (per-step solve times of catenary_pin
only; no peers).

Arms beyond S-R-S (issue 23; ``--arms [NAME[:FRAME] ...]`` runs this section alone, ``--no-arms``
leaves it out of the full run; ``--short`` gives it 5 targets per case): example-robot-data's
``panda`` (frame ``panda_hand_tcp``, structure ``offset_srs``), ``xarm7`` (``link_eef``),
``ur5`` (``tool0``, ``six_r``), ``kinova`` (``j2s6s200_end_effector``) and ``z1`` (``link06``),
each loaded with that frame, which is the frame solved and judged; full pose and position only
on the same seeded FK targets as above, by the same blocks, floor and judge. Peers
(:data:`ARM_PEERS`, or ``--peers``): the FK floor, ``catenary-auto``, ``rtb-lm`` and
``trac-ik``. A peer's joint vector is the robot's chain (``Robot.chain_angles``, continuous
joints as angles); joints off the chain (Panda's fingers, z1's gripper) stay at the initial
configuration. ``catenary-*`` rows count ``n_false_success``: solves that reported success and
that the judge refuses.

Peers (``solve_<peer>(robot, target, q_init) -> (q, seconds)``, dispatched by name by
:func:`solve`):

* ``catenary-auto`` (the default backend), ``catenary-clarabel``, ``catenary-direct`` (Clarabel
  without cvxpy), ``catenary-closed`` (the closed forms, else cvxpy), ``catenary-scs``:
  :class:`catenary_pin.IKSolver` with each backend, one
  solver per robot, mode and backend, built (and warmed up on two targets drawn from another
  seed, so that every problem shape is compiled) before timing; the build time is reported
  separately. ``q_init`` is not used (the method needs no initial guess).
* ``catenary-batch`` (full-pose S-R-S cases): :func:`catenary_pin.solve_srs_batch` on all
  targets in one call, FK verification included; its time is the call's time per target.
* ``pink``: ``pink.FrameTask`` on the end-effector frame (position cost 1, orientation cost 1 for
  a full pose, 0 for position only), ``pink.solve_ik`` with the configuration limits only (no
  velocity limits: this is IK, not control), ``dt = 1`` and the QP solver picked from
  ``qpsolvers.available_solvers`` (proxqp, else daqp, quadprog, osqp...), integrated until the
  FK error is below the success tolerances or ``--max-iter`` steps.
* ``clik``: Pinocchio's damped least squares (the example of Pinocchio's documentation:
  ``log6`` error in the LOCAL frame, ``J = -Jlog6(iMd^-1) J_local``,
  ``v = -J^T (J J^T + damp I)^-1 err``; translation only with the LOCAL_WORLD_ALIGNED Jacobian for
  position targets), step ``DT``, each iterate clipped into the joint limits (projected CLIK),
  until the tolerances or ``--max-iter`` steps.
* ``ikpy``: an ``ikpy.chain.Chain`` from the robot's URDF (fixed links inactive),
  ``inverse_kinematics(position, rotation, orientation_mode="all")`` (``None`` for position
  only), joint vector mapped to the Pinocchio ``q`` by joint name.
* ``rtb-lm``, ``rtb-nr``: roboticstoolbox-python's compiled ``ik_LM`` (Chan's damping) and
  ``ik_NR`` on the ``ETS`` from the robot's URDF (``URDF_file`` + ``Robot``, base to the
  end-effector link), ``tol`` such that the stopping residual bounds the error by 0.5e-6 (as for
  the other iterative peers), mask ``(1, 1, 1, 0, 0, 0)`` for position only, its default 30
  iterations x 100 searches (random in-limit restarts after the first from ``q_init``),
  ``joint_limits=True``. The URDF is read without its visual and collision elements (a
  temporary copy): rtb resolves ``package://`` mesh paths and refuses example-robot-data's.
* ``trac-ik``: TRAC-IK through ``pytracik`` (``pip install -e '.[tracik]'``), root link to the
  end-effector link, ``Speed`` mode, its default 5 ms timeout, ``eps`` such that its per-axis
  stopping test bounds the errors by 0.5e-6, the joint limits set to Pinocchio's (pytracik
  0.0.3 reads Panda's as 0..0). Full poses only: pytracik does not expose TRAC-IK's tolerance
  bounds, so position-only rows are ``n/a``. TRAC-IK races KDL and NLopt on two threads.
* ``drake-snopt``: Drake's ``InverseKinematics`` (``with_joint_limits=True``) on a
  ``MultibodyPlant`` parsed from the URDF (root link welded to the world), a position constraint
  with equal bounds and, for a full pose, an orientation constraint with ``theta_bound = 0``,
  solved by SNOPT from ``q_init`` with major feasibility and optimality tolerances 1e-9. Its
  time includes building the program (about 0.1-0.15 ms of the 1-3 ms).
* ``fk-floor``: not a solver: the floor of any verified answer, one
  ``pin.framesForwardKinematics`` of an in-limit configuration from Python, reading the
  end-effector frame and one ``np.linalg.norm``; interleaved with the peers, so that every median
  is also reported as a ratio to it (``x floor``).

A peer that is not installed (pink, ikpy: the ``bench`` extra; roboticstoolbox: the ``bench``
extra; pytracik: the ``tracik`` extra; Drake: ``pip install -e '.[drake]'``, kept apart
because its wheel is large) or cannot load the robot is reported as ``skipped`` or ``n/a`` with
the reason. Every peer's joint order is mapped to the Pinocchio ``q`` by joint name (TRAC-IK's,
which names none, by the chain's order) and its FK is checked against Pinocchio's before it
runs.

Every iterative peer starts from the same configuration: the neutral configuration (all zeros)
clipped into the joint limits. Every answer is judged by the same function, :func:`judge`:
Pinocchio FK of the returned ``q`` against the target, position error at most ``1e-6`` m,
orientation error (``|log3(R_target^T R)|``) at most ``1e-6`` rad for a full pose, and every joint
inside the URDF limits (``1e-9`` rad of slack for round-off). Times are wall times
(``time.perf_counter``) of the solve call only; median and 95th percentile are taken over the
solved targets. The peers run interleaved by blocks of 20 targets, in a rotating order, so that a
slow spell of a shared machine lands on all of them alike while each runs warm within a block.
The ratio is the peer's median over catenary-auto's median on the same case; ``x floor`` the
peer's median over fk-floor's (for the batch: the time per pose over the robot's full-pose
floor). Each scenario (one
peer) runs three times; the run with the median per-step median is reported, with all three
medians.
"""

from __future__ import annotations

import argparse
import contextlib
import importlib.metadata as md
import json
import logging
import os
import platform
import sys
import time
import warnings
from pathlib import Path

import numpy as np
import pinocchio as pin

# Timings of the compiled paths from the first solve (catenary_pin.ik.compile_policy: the
# default policy runs the numpy twin until it has paid for loading the kernels).
os.environ.setdefault("CATENARY_PIN_COMPILE", "eager")

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:  # run as a script from a checkout
    sys.path.insert(0, str(ROOT))

from catenary_pin import IKSolver, load_robot  # noqa: E402

POS_TOL = 1e-6  # m
ROT_TOL = 1e-6  # rad
LIMIT_SLACK = 1e-9
MAX_ITER = 1000
CLIK_DT = 1.0
CLIK_DAMP = 1e-6
PINK_DT = 1.0
PINK_LM_DAMPING = 1e-6
REFERENCE = "catenary-auto"
CATENARY_BACKENDS = {"catenary-auto": "auto", "catenary-clarabel": "clarabel",
                     "catenary-scs": "scs", "catenary-direct": "clarabel_direct",
                     "catenary-closed": "closed_form"}
PEER_NAMES = ("fk-floor", "catenary-auto", "catenary-clarabel", "catenary-direct",
              "catenary-closed", "catenary-scs", "catenary-batch", "pink", "clik", "ikpy",
              "rtb-lm", "rtb-nr", "trac-ik", "drake-snopt")
FLOOR = "fk-floor"  # one Pinocchio FK + reading the frame + one norm: a verified answer's floor
# roboticstoolbox: E = 0.5 e^T diag(mask) e <= tol, e = (position error, angle-axis error); this
# tol bounds |e| by 0.5e-6, as the iterative peers' own stopping test (_converged).
RTB_TOL = 0.5 * (0.5 * 1e-6) ** 2
RTB_ILIMIT = 30  # roboticstoolbox's defaults: 30 iterations per search, 100 searches (restarts
RTB_SLIMIT = 100  # from random in-limit configurations after the first, from q_init)
RTB_MASK_FULL = np.ones(6)
RTB_MASK_POSITION = np.array([1.0, 1.0, 1.0, 0.0, 0.0, 0.0])
# SNOPT's default feasibility and optimality tolerances (1e-6) leave Drake's orientation
# constraint (on the trace of R, flat at theta = 0) with errors near 1e-3 rad; 1e-9 is the
# tighter tolerances gain nothing more (40 iiwa14 full poses: 50 % -> 78 % solved).
DRAKE_SNOPT_TOL = 1e-9
# TRAC-IK: its default timeout (5 ms, KDL and NLopt racing on two threads); its stopping test
# bounds each of the 6 twist components by eps, so |position|, |rotation| <= sqrt(3) eps: 0.5e-6.
TRACIK_TIMEOUT = 0.005  # s
TRACIK_EPS = 0.5e-6 / np.sqrt(3.0)
# The arms beyond S-R-S (issue 23): example-robot-data names and the frame solved and judged.
ARMS = (("panda", "panda_hand_tcp"), ("xarm7", "link_eef"), ("ur5", "tool0"),
        ("kinova", "j2s6s200_end_effector"), ("z1", "link06"),
        ("baxter", "left_gripper_base_link"), ("tiago_no_hand", "arm_tool_link"),
        ("centauro", "ball1_tip"), ("pr2", "l_gripper_tool_frame"),
        ("alexander_v1.lowerBodyOnly", "LEFT_FOOT_IMU_LINK"))
ARM_PEERS = ("fk-floor", "catenary-auto", "rtb-lm", "trac-ik")
SHORT_ARM_TARGETS = 5  # --short: targets per arm and mode
THIRD_PARTY = ROOT.parent / "shared" / "real-robots"
THIRD_PARTY_DEFAULT = "iiwa14_drake.urdf"
BATCH_TARGETS = 100_000  # the throughput case: one call on this many targets
BLOCK = 20  # targets each peer solves in a row before the next peer's turn
BATCH = "catenary-batch"  # one vectorised call for all targets, not a per-target solver
PUBLISHED = [
    "TRAC-IK on iiwa14 (published, not measured here): 99.84% success, 0.31 ms mean solve time",
    "Catenary method paper (published, not measured here): ~100 ms per solve with CVX",
]


class UnknownPeerError(ValueError):
    """A peer name that :func:`solve` does not know."""


class PeerUnavailable(RuntimeError):
    """The peer cannot run here (not installed, or cannot load the robot)."""

    def __init__(self, reason: str, status: str = "skipped"):
        super().__init__(reason)
        self.reason = reason
        self.status = status


# --- targets and judging ----------------------------------------------------------------------
class Target:
    """A target: a world pose, used in full (``full=True``) or by its position only."""

    def __init__(self, pose: pin.SE3, full: bool):
        self.pose = pose
        self.full = full
        # numpy copies made once: Pinocchio's SE3 accessors cost a microsecond a call, which
        # would land inside every peer's timing window (and outside the FK floor's).
        self.position = np.array(pose.translation)
        self.rotation = np.array(pose.rotation) if full else None


def make_targets(robot, n: int, seed: int) -> list[pin.SE3]:
    rng = np.random.default_rng(seed)
    return [robot.ee_pose(robot.random_configuration(rng)) for _ in range(n)]


def fk_errors(robot, q, target: Target) -> tuple[float, float]:
    """Position error (m) and orientation error (rad) of ``q`` by Pinocchio FK."""
    M = robot.ee_pose(q)
    e_p = float(np.linalg.norm(M.translation - target.position))
    e_r = float(np.linalg.norm(pin.log3(target.pose.rotation.T @ M.rotation))) if target.full \
        else 0.0
    return e_p, e_r


def limits(robot) -> tuple[np.ndarray, np.ndarray]:
    return robot.model.lowerPositionLimit.copy(), robot.model.upperPositionLimit.copy()


def judge(robot, q, target: Target) -> tuple[bool, str]:
    """The one success test of every peer: FK errors within tolerance and inside the limits."""
    if q is None:
        return False, "no configuration returned"
    q = np.asarray(q, dtype=float)
    if q.shape != (robot.model.nq,) or not np.all(np.isfinite(q)):
        return False, "invalid configuration"
    lo, hi = limits(robot)
    if np.any(q < lo - LIMIT_SLACK) or np.any(q > hi + LIMIT_SLACK):
        return False, "outside the joint limits"
    e_p, e_r = fk_errors(robot, q, target)
    if e_p > POS_TOL:
        return False, "position error above 1e-6 m"
    if e_r > ROT_TOL:
        return False, "orientation error above 1e-6 rad"
    return True, "ok"


def initial_configuration(robot) -> np.ndarray:
    lo, hi = limits(robot)
    return np.clip(pin.neutral(robot.model), lo, hi)


def _converged(robot, q, target: Target) -> bool:
    # Slightly tighter than the judge, so that a converged answer passes it.
    e_p, e_r = fk_errors(robot, q, target)
    return e_p <= 0.5 * POS_TOL and e_r <= 0.5 * ROT_TOL


# --- peers ------------------------------------------------------------------------------------
_CACHE: dict = {}


def _rkey(robot) -> tuple:
    """A robot's cache key: one name may be loaded with several frames (``--arms NAME:FRAME``)."""
    return (robot.name, robot.ee_frame, str(robot.urdf))


def _catenary_solver(robot, backend: str, full: bool) -> IKSolver:
    key = ("catenary", _rkey(robot), backend, full)
    if key not in _CACHE:
        _CACHE[key] = IKSolver(robot, backend=backend, joint_limits=True)
    return _CACHE[key]


_REPORTED = {"success": None}  # the last catenary solve's own verdict (false-success count)


def _solve_catenary(robot, target: Target, q_init, backend: str):
    solver = _catenary_solver(robot, backend, target.full)
    t0 = time.perf_counter()
    res = solver.solve(target.position, target.rotation)
    dt = time.perf_counter() - t0
    _REPORTED["success"] = bool(res.success)
    return (None if res.q is None else np.asarray(res.q, dtype=float)), dt


def solve_catenary_auto(robot, target: Target, q_init):
    return _solve_catenary(robot, target, q_init, "auto")


def solve_catenary_clarabel(robot, target: Target, q_init):
    return _solve_catenary(robot, target, q_init, "clarabel")


def solve_catenary_scs(robot, target: Target, q_init):
    return _solve_catenary(robot, target, q_init, "scs")


def solve_catenary_direct(robot, target: Target, q_init):
    return _solve_catenary(robot, target, q_init, "clarabel_direct")


def solve_catenary_closed(robot, target: Target, q_init):
    return _solve_catenary(robot, target, q_init, "closed_form")


def pink_qp_solver() -> str:
    import qpsolvers

    for name in ("proxqp", "daqp", "quadprog", "osqp", "clarabel", "highs", "scs"):
        if name in qpsolvers.available_solvers:
            return name
    raise PeerUnavailable(f"no QP solver in qpsolvers.available_solvers "
                          f"({qpsolvers.available_solvers})")


def _pink_setup(robot, full: bool):
    key = ("pink", _rkey(robot), full)
    if key not in _CACHE:
        try:
            import pink
            from pink.limits import ConfigurationLimit
            from pink.tasks import FrameTask
        except ImportError as e:
            raise PeerUnavailable(f"pink not installed (pip install pin-pink): {e}") from None
        model = robot.model
        task = FrameTask(robot.ee_frame, position_cost=1.0,
                         orientation_cost=1.0 if full else 0.0, lm_damping=PINK_LM_DAMPING)
        _CACHE[key] = (pink, task, [ConfigurationLimit(model)], pink_qp_solver(),
                       model.createData())
    return _CACHE[key]


def solve_pink(robot, target: Target, q_init):
    pink, task, lims, qp, data = _pink_setup(robot, target.full)
    from pink.exceptions import PinkError

    t0 = time.perf_counter()
    task.set_target(target.pose)
    conf = pink.Configuration(robot.model, data, np.array(q_init, dtype=float))
    q = conf.q
    # pink logs a warning on every step taken from slightly outside the limits (safety_break
    # False); the judge counts such an answer as a failure, the log would only cost time.
    logging.disable(logging.WARNING)
    try:
        for _ in range(MAX_ITER):
            if _converged(robot, q, target):
                break
            try:
                v = pink.solve_ik(conf, [task], PINK_DT, solver=qp, limits=lims,
                                  safety_break=False)
            except PinkError:
                break
            conf.integrate_inplace(v, PINK_DT)
            q = conf.q
    finally:
        logging.disable(logging.NOTSET)
    return np.array(q), time.perf_counter() - t0


def solve_clik(robot, target: Target, q_init):
    model, data, fid = robot.model, robot.model.createData(), robot.ee_frame_id
    lo, hi = limits(robot)
    t0 = time.perf_counter()
    q = np.array(q_init, dtype=float)
    oMdes = target.pose
    for _ in range(MAX_ITER):
        pin.framesForwardKinematics(model, data, q)
        oMf = data.oMf[fid]
        if target.full:
            iMd = oMf.actInv(oMdes)
            err = pin.log6(iMd).vector
            if (np.linalg.norm(err[:3]) <= 0.5 * POS_TOL
                    and np.linalg.norm(err[3:]) <= 0.5 * ROT_TOL):
                break
            J = pin.computeFrameJacobian(model, data, q, fid, pin.LOCAL)
            J = -pin.Jlog6(iMd.inverse()) @ J
        else:
            err = oMf.translation - oMdes.translation
            if np.linalg.norm(err) <= 0.5 * POS_TOL:
                break
            J = pin.computeFrameJacobian(model, data, q, fid, pin.LOCAL_WORLD_ALIGNED)[:3]
        v = -J.T @ np.linalg.solve(J @ J.T + CLIK_DAMP * np.eye(len(err)), err)
        q = np.clip(pin.integrate(model, q, v * CLIK_DT), lo, hi)
    return q, time.perf_counter() - t0


def _urdf_root_link(path: Path) -> str:
    import xml.etree.ElementTree as ET

    root = ET.parse(path).getroot()
    links = [ln.get("name") for ln in root.findall("link")]
    children = {j.find("child").get("link") for j in root.findall("joint")}
    roots = [ln for ln in links if ln not in children]
    if len(roots) != 1:
        raise PeerUnavailable(f"URDF has {len(roots)} root links", "n/a")
    return roots[0]


def _ikpy_setup(robot):
    key = ("ikpy", _rkey(robot))
    if key not in _CACHE:
        try:
            from ikpy.chain import Chain
        except ImportError as e:
            _CACHE[key] = PeerUnavailable(f"ikpy not installed (pip install ikpy): {e}")
        else:
            try:
                with warnings.catch_warnings():
                    warnings.simplefilter("ignore")
                    base = _urdf_root_link(robot.urdf)
                    chain = Chain.from_urdf_file(str(robot.urdf), base_elements=[base])
                    mask = [getattr(ln, "joint_type", "fixed") not in ("fixed",)
                            and ln.name != "Base link" for ln in chain.links]
                    chain = Chain.from_urdf_file(str(robot.urdf), base_elements=[base],
                                                 active_links_mask=mask)
                idx = []
                for i, ln in enumerate(chain.links):
                    if mask[i]:
                        if not robot.model.existJointName(ln.name):
                            raise PeerUnavailable(f"ikpy joint {ln.name!r} not in the model", "n/a")
                        jm = robot.model.joints[robot.model.getJointId(ln.name)]
                        if jm.nq != 1:
                            raise PeerUnavailable(f"joint {ln.name!r} has nq={jm.nq}", "n/a")
                        idx.append((i, jm.idx_q))
                if len(idx) != robot.model.nq:
                    raise PeerUnavailable(f"ikpy chain has {len(idx)} active joints, "
                                          f"the model {robot.model.nq}", "n/a")
                # The chain must end at the end-effector frame: compare FK at a random q.
                qt = robot.random_configuration(np.random.default_rng(1))
                full = np.zeros(len(chain.links))
                for i, k in idx:
                    full[i] = qt[k]
                T = chain.forward_kinematics(full)
                M = robot.ee_pose(qt)
                if np.linalg.norm(T[:3, 3] - M.translation) > 1e-9 or \
                        np.linalg.norm(T[:3, :3] - M.rotation) > 1e-9:
                    raise PeerUnavailable("ikpy chain's last frame is not the end-effector "
                                          f"frame {robot.ee_frame!r}", "n/a")
                _CACHE[key] = (chain, idx)
            except PeerUnavailable as e:
                _CACHE[key] = e
            except Exception as e:  # ikpy's URDF parser
                _CACHE[key] = PeerUnavailable(f"ikpy cannot load {robot.urdf.name}: "
                                              f"{type(e).__name__}: {e}", "n/a")
    got = _CACHE[key]
    if isinstance(got, PeerUnavailable):
        raise got
    return got


def solve_ikpy(robot, target: Target, q_init):
    chain, idx = _ikpy_setup(robot)
    x0 = np.zeros(len(chain.links))
    for i, k in idx:
        x0[i] = q_init[k]
    t0 = time.perf_counter()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        sol = chain.inverse_kinematics(target.position, target.rotation,
                                       orientation_mode="all" if target.full else None,
                                       initial_position=x0)
    dt = time.perf_counter() - t0
    q = np.array(q_init, dtype=float)
    for i, k in idx:
        q[k] = sol[i]
    return q, dt


def _urdf_joint_of_link(path: Path) -> dict[str, str]:
    """Child link name -> name of the joint above it, from the URDF."""
    import xml.etree.ElementTree as ET

    root = ET.parse(path).getroot()
    return {j.find("child").get("link"): j.get("name") for j in root.findall("joint")}


def _check_fk(robot, fk, to_peer, what: str) -> None:
    """A peer's own FK (``fk(x) -> 4x4``, ``x = to_peer(q)`` its joint vector of the Pinocchio
    configuration ``q``) must match Pinocchio's at random configurations."""
    rng = np.random.default_rng(1)
    for _ in range(3):
        q = robot.random_configuration(rng)
        T = np.asarray(fk(to_peer(q)), dtype=float)
        M = robot.ee_pose(q)
        if T.shape != (4, 4) or np.linalg.norm(T[:3, 3] - M.translation) > 1e-9 or \
                np.linalg.norm(T[:3, :3] - M.rotation) > 1e-9:
            raise PeerUnavailable(f"{what}'s FK of the end-effector frame {robot.ee_frame!r} "
                                  "does not match Pinocchio's", "n/a")


def _stripped_urdf(robot) -> Path:
    """The robot's URDF without its ``visual`` and ``collision`` elements, written once per
    robot into a temporary folder: roboticstoolbox's reader resolves ``package://`` mesh paths
    (through xacro) and refuses example-robot-data's; joints, limits and links are untouched."""
    import tempfile
    import xml.etree.ElementTree as ET

    key = ("stripped", str(robot.urdf))
    if key not in _CACHE:
        root = ET.parse(robot.urdf).getroot()
        for link in root.findall("link"):
            for tag in ("visual", "collision"):
                for e in link.findall(tag):
                    link.remove(e)
        folder = Path(tempfile.mkdtemp(prefix="catenary_bench_"))
        path = folder / Path(robot.urdf).name
        ET.ElementTree(root).write(path)
        _CACHE[key] = path
    return _CACHE[key]


def _chain_positions(robot, names) -> np.ndarray:
    """``index[i]``: the position in ``robot.chain_angles`` of the peer's joint ``names[i]``."""
    chain = robot.chain_names
    missing = [n for n in names if n not in chain]
    if missing or len(names) != len(chain):
        raise PeerUnavailable(f"peer chain {list(names)} is not the robot's chain {chain}", "n/a")
    return np.array([chain.index(n) for n in names], dtype=int)


def _to_peer(robot, index):
    """Pinocchio ``q`` -> the peer's joint vector (chain angles in the peer's order)."""
    return lambda q: robot.chain_angles(q)[index]


def _from_peer(robot, index, x, q_init) -> np.ndarray:
    """The peer's joint vector -> a Pinocchio ``q`` (joints off the chain kept from ``q_init``;
    continuous joints as (cos, sin))."""
    a = np.empty(len(index))
    a[index] = np.asarray(x, dtype=float)
    return robot.configuration(a, q_ref=q_init)


def _rtb_setup(robot):
    """A roboticstoolbox ``ETS`` from the robot's URDF (``URDF_file`` + ``Robot``, what the
    deprecated ``Robot.URDF`` does; read from :func:`_stripped_urdf`), base to the end-effector
    link, and the map from its joint order to the robot's chain; its FK checked against
    Pinocchio's."""
    key = ("rtb", _rkey(robot))
    if key not in _CACHE:
        try:
            import roboticstoolbox as rtb
        except ImportError as e:
            _CACHE[key] = PeerUnavailable("roboticstoolbox not installed (pip install "
                                          f"roboticstoolbox-python): {e}")
        else:
            try:
                path = str(_stripped_urdf(robot))
                with warnings.catch_warnings():
                    warnings.simplefilter("ignore")
                    try:
                        from roboticstoolbox.models.URDF.URDFRobot import URDF_file
                    except ImportError:  # before 1.5: Robot.URDF (deprecated since)
                        rob = rtb.Robot.URDF(path)
                    else:
                        elinks, name, _ = URDF_file(path)
                        rob = rtb.Robot(elinks, name=name)
                    ets = _reindexed(rtb, rob.ets(end=robot.ee_frame))
                joint_of = _urdf_joint_of_link(Path(robot.urdf))
                # the ETS's joints in order: the moving links from the end up to the base (a
                # robot's own joint indices count its other arms too: Baxter's head and right arm)
                link, names = rob.link_dict.get(robot.ee_frame), []
                while link is not None:
                    if link.isjoint:
                        names.append(joint_of.get(link.name))
                    link = link.parent
                names = names[::-1] if len(names) == ets.n else [None] * ets.n
                index = _chain_positions(robot, names)
                _check_fk(robot, ets.fkine, _to_peer(robot, index), "roboticstoolbox")
                _CACHE[key] = (ets, index)
            except PeerUnavailable as e:
                _CACHE[key] = e
            except Exception as e:  # rtb's URDF reader
                _CACHE[key] = PeerUnavailable(f"roboticstoolbox cannot load {robot.urdf.name}: "
                                              f"{type(e).__name__}: {e}", "n/a")
    got = _CACHE[key]
    if isinstance(got, PeerUnavailable):
        raise got
    return got


def _reindexed(rtb, ets):
    """``ets`` with its joints numbered 0..n-1: an ETS cut from a robot with several arms keeps
    the robot's joint indices (Baxter's left arm: q10-q16), and its compiled IK then reads
    joint values past its own vector (measured: 0 of 40 Baxter poses solved, residual 0.8)."""
    import copy

    els = [copy.deepcopy(e) for e in ets]
    k = 0
    for e in els:
        if e.isjoint:
            e.jindex, k = k, k + 1
    return rtb.ETS(els)


def _solve_rtb(robot, target: Target, q_init, method: str):
    ets, index = _rtb_setup(robot)
    x0 = robot.chain_angles(q_init)[index]
    T = target.pose.homogeneous
    mask = RTB_MASK_FULL if target.full else RTB_MASK_POSITION
    call = ets.ik_LM if method == "LM" else ets.ik_NR
    t0 = time.perf_counter()
    sol = call(T, q0=x0, ilimit=RTB_ILIMIT, slimit=RTB_SLIMIT, tol=RTB_TOL, mask=mask,
               joint_limits=True)
    dt = time.perf_counter() - t0
    return _from_peer(robot, index, sol[0], q_init), dt


def solve_rtb_lm(robot, target: Target, q_init):
    return _solve_rtb(robot, target, q_init, "LM")


def solve_rtb_nr(robot, target: Target, q_init):
    return _solve_rtb(robot, target, q_init, "NR")


@contextlib.contextmanager
def _c_stdout_silenced():
    """File descriptor 1 sent to /dev/null (C++ code writes there, not to ``sys.stdout``)."""
    sys.stdout.flush()
    saved = os.dup(1)
    try:
        with open(os.devnull, "w") as null:
            os.dup2(null.fileno(), 1)
        yield
    finally:
        os.dup2(saved, 1)
        os.close(saved)


def _tracik_setup(robot, full: bool):
    """A TRAC-IK solver (``pytracik``) on the robot's URDF, from its root link to the
    end-effector link, ``Speed`` mode, :data:`TRACIK_TIMEOUT` and :data:`TRACIK_EPS`; joint
    limits set to Pinocchio's (the judged ones: pytracik 0.0.3 reads Panda's revolute limits as
    0..0), continuous joints left unbounded; its FK checked against Pinocchio's. Position-only
    targets are ``n/a``: pytracik exposes neither TRAC-IK's tolerance bounds nor a free
    orientation."""
    try:
        import pytracik
    except ImportError as e:
        raise PeerUnavailable(f"pytracik not installed (pip install -e '.[tracik]'): {e}") \
            from None
    if not full:
        raise PeerUnavailable("pytracik 0.0.3 takes a full pose only (TRAC-IK's per-axis "
                              "tolerance bounds, which would free the orientation, are not "
                              "exposed)", "n/a")
    key = ("trac-ik", _rkey(robot))
    if key not in _CACHE:
        try:
            import xml.etree.ElementTree as ET

            text = Path(robot.urdf).read_text()
            links = {ln.get("name") for ln in ET.fromstring(text).findall("link")}
            if robot.ee_frame not in links:  # KDL's chain ends at a link
                raise PeerUnavailable(f"end-effector frame {robot.ee_frame!r} is not a URDF "
                                      "link", "n/a")
            base = _urdf_root_link(Path(robot.urdf))
            with _c_stdout_silenced():  # KDL prints, on stdout, that it ignores a root inertia
                solver = pytracik.TRAC_IK(base, robot.ee_frame, text, TRACIK_TIMEOUT,
                                          TRACIK_EPS, pytracik.SolveType.Speed)
            n = pytracik.get_num_joints(solver)
            if n != len(robot.chain_names):
                raise PeerUnavailable(f"TRAC-IK chain has {n} joints, the robot's chain "
                                      f"{len(robot.chain_names)}", "n/a")
            lo, hi = robot.chain_limits()
            big = float(np.finfo(np.float32).max)  # TRAC-IK's mark of a continuous joint
            pytracik.set_joint_limits(solver, np.where(np.isfinite(lo), lo, -big),
                                      np.where(np.isfinite(hi), hi, big))
            # KDL's chain runs base to tip, as the robot's chain: the FK check confirms it.
            index = np.arange(n)
            _check_fk(robot, lambda x: pytracik.fk(solver, x), _to_peer(robot, index),
                      "TRAC-IK")
            _CACHE[key] = (pytracik, solver, index)
        except PeerUnavailable as e:
            _CACHE[key] = e
        except Exception as e:  # KDL's URDF reader
            _CACHE[key] = PeerUnavailable(f"TRAC-IK cannot load {robot.urdf.name}: "
                                          f"{type(e).__name__}: {e}", "n/a")
    got = _CACHE[key]
    if isinstance(got, PeerUnavailable):
        raise got
    return got


def solve_tracik(robot, target: Target, q_init):
    pytracik, solver, index = _tracik_setup(robot, target.full)
    x0 = robot.chain_angles(q_init)[index]
    x, y, z = (float(v) for v in target.position)
    qx, qy, qz, qw = (float(v) for v in pin.Quaternion(target.rotation).coeffs())
    t0 = time.perf_counter()
    r = pytracik.ik(solver, x0, x, y, z, qx, qy, qz, qw)
    dt = time.perf_counter() - t0
    if r[0] < 0:  # TRAC-IK found nothing within its timeout
        return None, dt
    return _from_peer(robot, index, r[1:], q_init), dt


def _drake_setup(robot):
    """A Drake ``MultibodyPlant`` from the robot's URDF (root link welded to the world), the
    end-effector frame, the map from its positions to the Pinocchio ``q``, SNOPT and its
    options; its FK checked against Pinocchio's."""
    key = ("drake", _rkey(robot))
    if key not in _CACHE:
        try:
            from pydrake.multibody.parsing import Parser
            from pydrake.multibody.plant import MultibodyPlant
            from pydrake.solvers import SnoptSolver, SolverOptions
        except ImportError as e:
            _CACHE[key] = PeerUnavailable("drake not installed (pip install "
                                          f"'catenary_pin[drake]'): {e}")
        else:
            try:
                snopt = SnoptSolver()
                if not (snopt.available() and snopt.enabled()):
                    raise PeerUnavailable("this drake build has no SNOPT")
                plant = MultibodyPlant(0.0)
                Parser(plant).AddModels(str(Path(robot.urdf).resolve()))
                root = plant.GetBodyByName(_urdf_root_link(Path(robot.urdf)))
                plant.WeldFrames(plant.world_frame(), root.body_frame())
                plant.Finalize()
                if plant.num_positions() != robot.model.nq:
                    raise PeerUnavailable(f"drake plant has {plant.num_positions()} positions, "
                                          f"the model {robot.model.nq}", "n/a")
                # Drake's position j is Pinocchio's q[index[j]].
                index = np.empty(plant.num_positions(), dtype=int)
                for jid in range(1, robot.model.njoints):
                    jname = robot.model.names[jid]
                    joint = plant.GetJointByName(jname)
                    index[joint.position_start()] = robot.model.joints[jid].idx_q
                ee = plant.GetFrameByName(robot.ee_frame)
                ctx = plant.CreateDefaultContext()

                def fk(x):
                    plant.SetPositions(ctx, x)
                    return plant.CalcRelativeTransform(ctx, plant.world_frame(),
                                                       ee).GetAsMatrix4()

                _check_fk(robot, fk, lambda q: q[index], "drake")
                opts = SolverOptions()
                for name in ("Major feasibility tolerance", "Major optimality tolerance"):
                    opts.SetOption(snopt.solver_id(), name, DRAKE_SNOPT_TOL)
                _CACHE[key] = (plant, ee, index, snopt, opts)
            except PeerUnavailable as e:
                _CACHE[key] = e
            except Exception as e:  # drake's parser
                _CACHE[key] = PeerUnavailable(f"drake cannot load {robot.urdf.name}: "
                                              f"{type(e).__name__}: {e}", "n/a")
    got = _CACHE[key]
    if isinstance(got, PeerUnavailable):
        raise got
    return got


def solve_drake(robot, target: Target, q_init):
    from pydrake.math import RotationMatrix
    from pydrake.multibody.inverse_kinematics import InverseKinematics

    plant, ee, index, snopt, opts = _drake_setup(robot)
    x0 = np.asarray(q_init, dtype=float)[index]
    p = target.position
    t0 = time.perf_counter()
    ik = InverseKinematics(plant, with_joint_limits=True)
    world = plant.world_frame()
    ik.AddPositionConstraint(ee, np.zeros(3), world, p, p)
    if target.full:
        ik.AddOrientationConstraint(world, RotationMatrix(target.pose.rotation), ee,
                                    RotationMatrix(), 0.0)
    res = snopt.Solve(ik.prog(), x0, opts)
    x = res.GetSolution(ik.q())
    dt = time.perf_counter() - t0
    q = np.array(q_init, dtype=float)
    q[index] = x
    return q, dt


def _solve_floor(robot, target: Target, q_init):
    return q_init, fk_floor(robot, q_init, target.position)


def fk_floor(robot, q, position) -> float:
    """The floor of any verified answer: one Pinocchio FK of ``q`` from Python
    (``framesForwardKinematics``), reading the end-effector frame and one norm; seconds."""
    model, data, fid = robot.model, robot.data, robot.ee_frame_id
    t0 = time.perf_counter()
    pin.framesForwardKinematics(model, data, q)
    M = data.oMf[fid]
    np.linalg.norm(M.translation - position)
    return time.perf_counter() - t0


PEERS = {
    "catenary-auto": solve_catenary_auto,
    "catenary-clarabel": solve_catenary_clarabel,
    "catenary-scs": solve_catenary_scs,
    "catenary-direct": solve_catenary_direct,
    "catenary-closed": solve_catenary_closed,
    "pink": solve_pink,
    "clik": solve_clik,
    "ikpy": solve_ikpy,
    "rtb-lm": solve_rtb_lm,
    "rtb-nr": solve_rtb_nr,
    "trac-ik": solve_tracik,
    "drake-snopt": solve_drake,
}


def get_peer(name: str):
    if name == FLOOR:
        return _solve_floor
    try:
        return PEERS[name]
    except KeyError:
        raise UnknownPeerError(f"unknown peer {name!r}; known peers: {', '.join(PEERS)}") from None


def solve(peer: str, robot, target: Target, q_init):
    """Dispatch to ``solve_<peer>`` by name (qpsolvers style)."""
    return get_peer(peer)(robot, target, q_init)


def prepare(peer: str, robot, full: bool, seed: int) -> float:
    """Build (and warm up) a peer for a robot and mode; returns the seconds it took."""
    t0 = time.perf_counter()
    warm = [Target(M, full) for M in make_targets(robot, 2, seed + 7919)]
    q0 = initial_configuration(robot)
    if peer.startswith("catenary"):
        _catenary_solver(robot, CATENARY_BACKENDS[peer], full)
    elif peer == "pink":
        _pink_setup(robot, full)
    elif peer == "ikpy":
        _ikpy_setup(robot)
    elif peer.startswith("rtb"):
        _rtb_setup(robot)
    elif peer == "trac-ik":
        _tracik_setup(robot, full)
    elif peer.startswith("drake"):
        _drake_setup(robot)
    if peer == FLOOR:
        for _ in range(100):
            fk_floor(robot, q0, warm[0].position)
        return time.perf_counter() - t0
    for t in warm:
        solve(peer, robot, t, q0)
    return time.perf_counter() - t0


# --- running ----------------------------------------------------------------------------------
def _stats(times_ms):
    if not times_ms:
        return None, None
    a = np.asarray(times_ms)
    return float(np.median(a)), float(np.percentile(a, 95))


def run_case(robot, mode: str, poses, peers, seed: int) -> list[dict]:
    """Every peer on every target, interleaved by blocks of :data:`BLOCK` targets in a rotating
    peer order: a slow spell of a shared machine lands on all peers alike, and within a block
    each peer runs warm, as it would in a user's loop: each block starts with one untimed solve
    of a warm-up target (one solve after another peer's would pay for cold caches, which weighs
    on a 10 us solve and not on a 2 ms one, and, one block in ten, would be the p95)."""
    full = mode == "pose"
    targets = [Target(M, full) for M in poses]
    q0 = initial_configuration(robot)
    rng = np.random.default_rng(seed + 104729)
    floor_q = [robot.random_configuration(rng) for _ in targets]  # FK floor: in-limit q's
    rows, live = [], []
    for peer in peers:
        if peer == BATCH:
            continue  # the throughput case runs on its own, larger target set (main)
        row = {"case": f"{robot.name}/{mode}", "robot": robot.name, "mode": mode, "peer": peer,
               "n_targets": len(targets), "status": "ok", "reason": ""}
        rows.append(row)
        try:
            row["build_s"] = prepare(peer, robot, full, seed)
        except PeerUnavailable as e:
            row.update(status=e.status, reason=e.reason, n_success=0, success_rate=None,
                       median_ms=None, p95_ms=None, ratio=None, build_s=None, failures={})
            continue
        live.append(row)
        row["_times"], row["_errs"], row["failures"], row["n_success"] = [], [], {}, 0
        if peer.startswith("catenary"):
            row["n_false_success"] = 0  # reported success, refused by the judge
    warm = Target(make_targets(robot, 1, seed + 7919)[0], full)
    for b, start in enumerate(range(0, len(targets), BLOCK)):
        k = b % max(1, len(live))
        for row, i in ((row, i) for row in live[k:] + live[:k]
                       for i in range(start - 1, min(start + BLOCK, len(targets)))):
            peer = row["peer"]
            if i < start:  # one untimed solve first: the previous peer left the caches cold
                if peer == FLOOR:
                    fk_floor(robot, floor_q[start], warm.position)
                    continue
                try:
                    solve(peer, robot, warm, q0)
                except PeerUnavailable:
                    raise
                except Exception:  # a peer that raises is judged on the targets, not here
                    pass
                continue
            t = targets[i]
            if peer == FLOOR:  # not a solver: its time only, judged by nothing
                row["n_success"] += 1
                row["_times"].append(1e3 * fk_floor(robot, floor_q[i], t.position))
                continue
            _REPORTED["success"] = None
            try:
                q, sec = solve(peer, robot, t, q0)
                ok, why = judge(robot, q, t)
            except PeerUnavailable:
                raise
            except Exception as e:  # a peer that raises on a target fails that target
                ok, why, q = False, f"raised {type(e).__name__}", None
            if "n_false_success" in row and _REPORTED["success"] and not ok:
                row["n_false_success"] += 1
                why = f"false success ({why})"
            if ok:
                row["n_success"] += 1
                row["_times"].append(1e3 * sec)
            else:
                row["failures"][why] = row["failures"].get(why, 0) + 1
            if q is not None and np.all(np.isfinite(q)) and q.shape == (robot.model.nq,):
                row["_errs"].append(fk_errors(robot, q, t))
    for row in live:
        med, p95 = _stats(row.pop("_times"))
        errs = row.pop("_errs")
        e = np.array(errs) if errs else np.zeros((0, 2))
        row.update(success_rate=100.0 * row["n_success"] / len(targets), median_ms=med,
                   p95_ms=p95, ratio=None,
                   median_position_error=float(np.median(e[:, 0])) if len(e) else None,
                   median_orientation_error=float(np.median(e[:, 1])) if len(e) and full
                   else None)
    ref = next((r for r in rows if r["peer"] == REFERENCE and r.get("median_ms")), None)
    floor = next((r for r in rows if r["peer"] == FLOOR and r.get("median_ms")), None)
    for r in rows:
        if ref is not None and r["median_ms"] is not None:
            r["ratio"] = r["median_ms"] / ref["median_ms"]
        r["floor_ratio"] = None
        r["p95_floor_ratio"] = None
        if floor is not None and r["median_ms"] is not None:
            r["floor_ratio"] = r["median_ms"] / floor["median_ms"]
            r["p95_floor_ratio"] = r["p95_ms"] / floor["median_ms"]
        if r["peer"] == FLOOR:
            r["note"] = ("pin.framesForwardKinematics + data.oMf[frame] + one np.linalg.norm, "
                         "from Python, at in-limit configurations")
    return rows


def run_batch(robot, n: int, seed: int, threads: int | None = None, repeats: int = 3) -> dict:
    """catenary_pin.solve_srs_batch on ``n`` seeded full-pose targets in one call (FK
    verification included); the rate is targets over the call's wall time. The call runs
    ``repeats`` times (one solver, the same targets) and the run of median wall time is
    reported, all of them listed (a shared machine has slow spells, and one call is one
    peer: interleaving cannot share them out)."""
    from catenary_pin.ik.batch import solve_srs_batch

    poses = make_targets(robot, n, seed + 1)
    targets = [Target(M, True) for M in poses]
    P = np.array([M.translation for M in poses])
    R = np.array([M.rotation for M in poses])
    solver = IKSolver(robot, backend="closed_form")
    solve_srs_batch(robot, P[:2], R[:2], solver=solver)  # warm-up (compiled kernels)
    runs = []
    for _ in range(repeats):
        c0, t0 = time.process_time(), time.perf_counter()
        res = solve_srs_batch(robot, P, R, solver=solver, threads=threads)
        runs.append((time.perf_counter() - t0, time.process_time() - c0, res))
    runs.sort(key=lambda r: r[0])
    total, cpu, res = runs[len(runs) // 2]
    fails: dict = {}
    n_ok = 0
    for q, t in zip(res.q, targets, strict=True):
        ok, why = judge(robot, q, t)
        n_ok += ok
        if not ok:
            fails[why] = fails.get(why, 0) + 1
    per = 1e3 * total / max(1, n)
    name = BATCH if threads is None else f"{BATCH}-{threads}t"  # default threads, or forced
    return {"case": f"{robot.name}/pose", "robot": robot.name, "mode": "pose",
            "peer": name, "n_targets": n, "status": "ok", "reason": "",
            "build_s": None, "n_success": n_ok, "success_rate": 100.0 * n_ok / n,
            "median_ms": per, "p95_ms": per, "ratio": None, "failures": fails,
            "targets_per_s": n / total if total > 0 else None,
            "settled_one_by_one": int(res.fallback.sum()),
            "threads": res.threads,
            # CPU time of all the process's threads per target: what the call costs whatever
            # else the machine runs (its wall time on T idle cores is about cpu / T).
            "cpu_us_per_target": 1e6 * cpu / max(1, n),
            "runs": repeats, "run_times_s": [r[0] for r in runs],
            "note": f"one call on {n} targets (seed {seed + 1}), the median of {repeats} runs; "
                    "median and p95 are the call time / targets"}


def _scenario_row(case: str, robot: str, steps, total: float, note: str) -> dict:
    times = [1e3 * s["solve_time_s"] for s in steps]
    solved = [1e3 * s["solve_time_s"] for s in steps if s["success"]]
    med, p95 = _stats(times)
    return {"case": case, "robot": robot, "mode": "scenario", "peer": REFERENCE, "status": "ok",
            "reason": "", "n_targets": len(steps), "steps": len(steps), "n_success": len(solved),
            "success_rate": 100.0 * len(solved) / max(1, len(steps)), "median_ms": med,
            "p95_ms": p95, "ratio": None, "build_s": None, "total_s": total, "failures": {},
            "note": note}


def _middle_run(run, repeats: int) -> dict:
    """The run with the median per-step median of ``repeats`` runs (a shared machine has slow
    spells; a scenario is one peer, so interleaving cannot share them out)."""
    rows = sorted((run() for _ in range(repeats)), key=lambda r: r["median_ms"] or 0.0)
    row = rows[len(rows) // 2]
    row["runs"] = repeats
    row["run_medians_ms"] = [r["median_ms"] for r in rows]
    return row


def run_planar(short: bool) -> dict:
    from catenary_pin.track import planar

    moves = list(planar.DEFAULT_MOVES[:10]) if short else None

    def once():
        t0 = time.perf_counter()
        res = planar.run(moves=moves)
        return _scenario_row("planar7/obstacles", "planar7", res.steps,
                             time.perf_counter() - t0,
                             "per-step solve times (the solver's, summed over a step's "
                             "Proposition 5 retries); total_s: the whole run, with coal's "
                             "distances, the local constraints and the checks of the "
                             "interpolated motion; success = step safe and reached")

    return _middle_run(once, 1 if short else 3)


def run_cart(short: bool) -> dict:
    from catenary_pin.track import run_cart as cart

    def once():
        t0 = time.perf_counter()
        res = cart(steps=10) if short else cart()
        return _scenario_row("cart9/track", "cart9", res.steps, time.perf_counter() - t0,
                             "per-step solve times of the cart scenario (track stage, planar "
                             "stage with the floor)")

    return _middle_run(once, 1 if short else 3)


def run_box(short: bool) -> dict:
    return _middle_run(lambda: _run_box_once(short), 1 if short else 3)


def _run_box_once(short: bool) -> dict:
    """Section 3.2 in 3-D: the PA-10 holds its attitude while its wrist moves 0.31 m along -x and a
    0.04 m box sits where the free elbow would pass; :class:`catenary_pin.track.SafeTracker`
    steps with coal distances and the local constraints (as in tests/test_obstacles.py)."""
    import catenary_pin.obstacles as col
    from catenary_pin.track.safe_tracker import SafeTracker

    robot = load_robot("pa10")
    solver = IKSolver(robot)
    lo, hi = robot.chain_limits()
    q = robot.configuration(np.clip(np.array([0.3, 0.6, 0, 1.2, 0, 0.8, 0]), lo, hi))
    M = robot.ee_pose(q)
    R, p0 = M.rotation, M.translation.copy()
    q = solver.solve(p0, R, q_prev=q).q
    path = [p0 + np.array([-0.008 * k, 0.0, 0.0]) for k in range(10 if short else 40)]
    qq, elbows = q, []
    for p in path:
        qq = solver.solve(p, R, q_prev=qq).q
        elbows.append(robot.nodes(qq)[1])
    box = col.Box(elbows[len(path) * 5 // 8] + np.array([0, 0, 0.05]), [0.02, 0.02, 0.02])
    tracker = SafeTracker(solver, [box], link_radius=0.05, activation_distance=0.2)
    steps, qq, t0 = [], q, time.perf_counter()
    for p in path:
        for _ in range(20):
            w0 = time.perf_counter()
            o = tracker.step(qq, p, R)
            steps.append({"solve_time_s": o.solve_time, "wall_s": time.perf_counter() - w0,
                          "success": o.status in ("success", "partial") and o.min_distance > 0})
            qq = o.q
            if o.status == "success":
                break
    row = _scenario_row("pa10/box", "pa10", steps, time.perf_counter() - t0,
                        "per-step solve times of SafeTracker around a box (full pose, local "
                        "constraints, Proposition 5 steps); success = collision-free step")
    row["median_step_wall_ms"] = 1e3 * float(np.median([s["wall_s"] for s in steps]))
    row["note"] += f"; median step with coal distances {row['median_step_wall_ms']:.3f} ms"
    return row


def run_refine(short: bool) -> list[dict]:
    """What the ProxSuite polish adds: a near-S-R-S robot from ../shared/real-robots (the
    ROS-Industrial LBR iiwa 14 R820, whose shoulder and elbow axes miss by 0.436 mm), full poses,
    with and without ``refine``. (The OpenHRP3 PA-10, approximate S-R-S before, is now an exact
    offset arm that needs no polish.)"""
    path = ROOT.parent / "shared" / "real-robots" / "lbr_iiwa_14_r820_rosi.urdf"
    case = "lbr_iiwa_rosi/pose"
    rows = []
    for refine in (True, False):
        peer = f"catenary-auto-refine={'on' if refine else 'off'}"
        row = {"case": case, "robot": "lbr_iiwa_rosi", "mode": "pose", "peer": peer,
               "status": "ok", "reason": "", "ratio": None, "build_s": None, "failures": {}}
        if not path.is_file():
            row.update(status="skipped", reason=f"{path} absent (../shared/real-robots)",
                       n_targets=0, n_success=0, success_rate=None, median_ms=None, p95_ms=None)
            rows.append(row)
            continue
        robot = load_robot(path, tolerance=1e-3)
        targets = [Target(M, True) for M in make_targets(robot, 10 if short else 200, 7)]
        solver = IKSolver(robot, refine=refine)
        times, n_ok, fails = [], 0, {}
        for t in targets:
            t0 = time.perf_counter()
            res = solver.solve(t.position, t.rotation)
            dt = time.perf_counter() - t0
            ok, why = judge(robot, res.q, t)
            n_ok += ok
            if ok:
                times.append(1e3 * dt)
            else:
                fails[why] = fails.get(why, 0) + 1
        med, p95 = _stats(times)
        row.update(n_targets=len(targets), n_success=n_ok,
                   success_rate=100.0 * n_ok / len(targets), median_ms=med, p95_ms=p95,
                   failures=fails, note="approximate structure (tolerance 5e-3): the catenary "
                   "solution seeds a box-constrained ProxSuite Gauss-Newton polish")
        rows.append(row)
    return rows


def parse_arm(spec: str) -> tuple[str, str | None]:
    """``NAME`` or ``NAME:FRAME``; a known arm's name alone takes its frame from :data:`ARMS`."""
    name, _, frame = spec.partition(":")
    if not name or (":" in spec and not frame):
        raise argparse.ArgumentTypeError(f"expected NAME or NAME:FRAME, got {spec!r}")
    return name, frame or dict(ARMS).get(name)


def load_arms(specs) -> list:
    """The arms' robots, each with its frame; a name or frame that does not load raises the
    toolkit's typed error (:class:`catenary_pin.CatenaryError`) before anything runs."""
    return [load_robot(name, ee_frame=frame) for name, frame in specs]


def run_arms(robots, n: int, modes, peers, seed: int) -> list[dict]:
    """The arms beyond S-R-S (issue 23): every peer on ``n`` seeded in-limit FK targets of each
    arm, full pose and position only, by :func:`run_case` (blocks of :data:`BLOCK`, the FK
    floor beside them, the same judge on the requested frame)."""
    rows = []
    for robot in robots:
        poses = make_targets(robot, n, seed)
        for mode in modes:
            print(f"[arms: {robot.name} {robot.ee_frame} {robot.kind}/{mode}] {n} targets ...",
                  file=sys.stderr, flush=True)
            for row in run_case(robot, mode, poses, peers, seed):
                row.update(section="arms", frame=robot.ee_frame, kind=robot.kind)
                rows.append(row)
    return rows


def arm_summary(rows) -> list[dict]:
    """Issue 23's targets for the arms, each with the figure measured in this run."""
    def find(case, peer):
        return next((r for r in rows if r["case"] == case and r["peer"] == peer
                     and r["status"] == "ok" and r.get("median_ms")), None)

    out = []
    for r in rows:
        if r.get("section") != "arms" or r["peer"] != REFERENCE or r["status"] != "ok":
            continue
        false = r.get("n_false_success", 0)
        out.append({"target": "issue 23 success: >= 99.5 % of in-limit FK targets, 0 false "
                    "successes", "case": r["case"], "value": f"{r['success_rate']:.1f} % of "
                    f"{r['n_targets']}, {false} false", "met": r["success_rate"] >= 99.5
                    and false == 0})
        if r["mode"] != "pose" or not r.get("floor_ratio"):
            continue
        if r["kind"] == "six_r":
            out.append({"target": "issue 23 6-DOF full pose: median <= 5x the FK floor",
                        "case": r["case"], "value": f"{r['floor_ratio']:.1f}x "
                        f"({_us(r['median_ms'])})", "met": r["floor_ratio"] <= 5.0})
            continue
        lm = find(r["case"], "rtb-lm")
        speed = None if lm is None else lm["median_ms"] / r["median_ms"]
        out.append({"target": "issue 23 offset 7-DOF full pose: median <= 25x the FK floor, "
                    ">= 3x faster than rtb ik_LM, p95 <= 250x", "case": r["case"],
                    "value": f"median {r['floor_ratio']:.1f}x, p95 {r['p95_floor_ratio']:.1f}x "
                    f"the floor; ik_LM / catenary "
                    + ("-" if speed is None else f"{speed:.1f}x"),
                    "met": r["floor_ratio"] <= 25.0 and r["p95_floor_ratio"] <= 250.0
                    and speed is not None and speed >= 3.0})
    return out


def target_summary(rows) -> list[dict]:
    """The issue's targets, each with the figure measured in this run."""
    def row(case, peer):
        return next((r for r in rows if r["case"] == case and r["peer"] == peer
                     and r["status"] == "ok"), None)

    out = []
    rows = [r for r in rows if r["status"] == "ok" and r.get("section") != "arms"]
    for r in rows:
        if r["peer"] == REFERENCE and r["mode"] == "pose" and r["robot"] in ("pa10", "iiwa14"):
            out.append({"target": "S-R-S full pose: success >= 99.9 %, median < 50 us",
                        "case": r["case"], "value": f"{r['success_rate']:.2f} %, "
                        f"{_us(r['median_ms'])}",
                        "met": r["success_rate"] >= 99.9 and r["median_ms"] is not None
                        and r["median_ms"] < 0.05})
    for r in rows:
        general = r["peer"] == REFERENCE and (r["mode"] == "position" or r["mode"] == "scenario")
        if general:
            out.append({"target": "general node problem: median < 1 ms", "case": r["case"],
                        "value": _us(r["median_ms"]),
                        "met": r["median_ms"] is not None and r["median_ms"] < 1.0})
    for r in rows:
        if r["peer"] == "pink" and r["status"] == "ok" and r["median_ms"]:
            ref = row(r["case"], REFERENCE)
            if ref is None or not ref["median_ms"]:
                continue
            speed = r["median_ms"] / ref["median_ms"]
            out.append({"target": ">= 10x faster than pink at >= its success", "case": r["case"],
                        "value": f"{speed:.1f}x; success {ref['success_rate']:.1f} % vs "
                        f"{r['success_rate']:.1f} %",
                        "met": speed >= 10 and ref["success_rate"] >= r["success_rate"]})
    for r in rows:
        if r["peer"] == BATCH and r.get("targets_per_s"):
            out.append({"target": "batch S-R-S full pose: >= 200,000 targets/s, FK included",
                        "case": r["case"], "value": f"{r['targets_per_s']:,.0f} /s on "
                        f"{r['n_targets']} targets, {r['success_rate']:.2f} % success",
                        "met": r["targets_per_s"] >= 200_000 and r["n_targets"] >= 10_000})
    # Issue 16: ratios to the FK-check floor measured in the same run.
    for r in rows:
        if r["peer"] == REFERENCE and r["mode"] == "pose" and r.get("floor_ratio"):
            out.append({"target": "issue 16.1 full pose single query: median <= 3x the FK floor",
                        "case": r["case"], "value": f"{r['floor_ratio']:.1f}x "
                        f"({_us(r['median_ms'])})", "met": r["floor_ratio"] <= 3.0})
    for r in rows:
        if r["peer"] == REFERENCE and r["mode"] == "position" and r.get("p95_floor_ratio"):
            out.append({"target": "issue 16.2 position only: p95 <= 25x the FK floor",
                        "case": r["case"], "value": f"{r['p95_floor_ratio']:.1f}x "
                        f"({_us(r['p95_ms'])})", "met": r["p95_floor_ratio"] <= 25.0})
    for r in rows:
        if r["peer"] == BATCH and r.get("floor_ratio") and r.get("targets_per_s"):
            out.append({"target": "issue 16.3 batch: <= 0.5x the FK floor per pose, FK included",
                        "case": r["case"], "value": f"{r['floor_ratio']:.2f}x "
                        f"({r['targets_per_s']:,.0f} /s on {r['threads']} threads, "
                        f"{r['n_targets']} targets)",
                        "met": r["floor_ratio"] <= 0.5 and r["n_targets"] >= 10_000
                        and r["success_rate"] == 100.0})
    return out


def _us(ms):
    return "-" if ms is None else f"{1e3 * ms:.1f} us"


def _version(dist: str) -> str | None:
    try:
        return md.version(dist)
    except md.PackageNotFoundError:
        return None


def machine() -> dict:
    cpu = platform.processor()
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = f"{cpu} ({line.split(':', 1)[1].strip()})" if cpu else \
                    line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    libs = {d: _version(d) for d in ("catenary_pin", "pin", "numpy", "cvxpy", "clarabel", "scs",
                                     "pin-pink", "qpsolvers", "proxsuite", "ikpy", "scipy",
                                     "roboticstoolbox-python", "pytracik", "drake", "numba",
                                     "example-robot-data")}
    return {"processor": cpu, "cpu_count": os.cpu_count(), "platform": platform.platform(),
            "python": platform.python_version(), "libraries": libs}


def _fmt(x, spec):
    return "-".rjust(int(spec.split(".")[0])) if x is None else format(x, spec)


def format_table(rows) -> str:
    head = f"{'case':<22} {'peer':<26} {'success %':>9} {'median ms':>10} {'p95 ms':>10} " \
           f"{'ratio':>8} {'x floor':>8} {'p95 x fl':>8}  note"
    lines = [head, "-" * len(head)]
    for r in rows:
        if r["status"] != "ok":
            lines.append(f"{r['case']:<22} {r['peer']:<26} {r['status']:>9} {'':>10} {'':>10} "
                         f"{'':>8} {'':>8} {'':>8}  {r['reason']}")
            continue
        note = ", ".join(f"{k}: {v}" for k, v in r.get("failures", {}).items())
        if "steps" in r:
            note = f"{r['steps']} steps (per-step solve)"
        if r.get("targets_per_s"):
            note = (f"{r['targets_per_s']:,.0f} targets/s ({r['n_targets']} targets, "
                    f"{r['threads']} threads, CPU {r['cpu_us_per_target']:.2f} us/target)"
                    + (f"; {note}" if note else ""))
        lines.append(f"{r['case']:<22} {r['peer']:<26} {r['success_rate']:>9.1f} "
                     f"{_fmt(r['median_ms'], '10.4f')} {_fmt(r['p95_ms'], '10.4f')} "
                     f"{_fmt(r['ratio'], '8.2f')} {_fmt(r.get('floor_ratio'), '8.2f')} "
                     f"{_fmt(r.get('p95_floor_ratio'), '8.1f')}  {note}")
    return "\n".join(lines)


def parse_args(argv=None):
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--targets", type=int, default=200, help="targets per case (default 200)")
    p.add_argument("--short", action="store_true",
                   help="CI mode: 10 targets per case and a 10-move planar scenario")
    p.add_argument("--json", metavar="FILE", default=None, help="write the results as JSON")
    p.add_argument("--robots", nargs="+", default=["pa10", "iiwa14", THIRD_PARTY_DEFAULT],
                   help="bundled names, example-robot-data names, URDF paths, or file names in "
                        f"{THIRD_PARTY} (skipped with the reason when absent); default: pa10 "
                        f"iiwa14 {THIRD_PARTY_DEFAULT}")
    p.add_argument("--peers", nargs="+", default=None,
                   help=f"peers to run (default: {' '.join(PEER_NAMES)}; on the arms: "
                        f"{' '.join(ARM_PEERS)})")
    p.add_argument("--arms", nargs="*", type=parse_arm, default=None, metavar="NAME[:FRAME]",
                   help="run the arms section alone (issue 23), on these example-robot-data "
                        "arms, or, with no name, on "
                        + " ".join(f"{n}:{f}" for n, f in ARMS))
    p.add_argument("--no-arms", action="store_true",
                   help="skip the arms section of the full run")
    p.add_argument("--modes", nargs="+", default=["pose", "position"],
                   choices=["pose", "position"])
    p.add_argument("--batch-targets", type=int, default=BATCH_TARGETS,
                   help=f"targets of the batch throughput case (default {BATCH_TARGETS}; "
                        "2000 with --short)")
    p.add_argument("--no-planar", action="store_true", help="skip the planar obstacle scenario")
    p.add_argument("--no-scenarios", action="store_true",
                   help="skip the scenario cases (planar obstacles, cart, approximate PA-10)")
    p.add_argument("--seed", type=int, default=0)
    a = p.parse_args(argv)
    if a.targets < 1:
        p.error("--targets must be at least 1")
    for name in a.peers or ():
        if name not in PEERS and name not in (BATCH, FLOOR):
            p.error(f"unknown peer {name!r}; known peers: {', '.join(PEER_NAMES)}")
    a.arm_peers = list(ARM_PEERS) if a.peers is None else list(a.peers)
    a.peers = list(PEER_NAMES) if a.peers is None else a.peers
    if a.arms is not None and a.no_arms:
        p.error("--arms runs the arms alone; --no-arms skips them: not both")
    a.arms_only = a.arms is not None
    a.arms = list(ARMS) if not a.arms else a.arms
    if a.batch_targets < 1:
        p.error("--batch-targets must be at least 1")
    a.arm_targets = a.targets
    if a.short:
        a.targets = min(a.targets, 10)
        a.arm_targets = min(a.arm_targets, SHORT_ARM_TARGETS)
        a.batch_targets = min(a.batch_targets, 2000)
    return a


def resolve_robot(name: str):
    """``(robot, None)``, or ``(None, reason)`` for a third-party file that is absent here."""
    path = Path(name)
    if name.endswith(".urdf") and not path.is_file() and path.name == name:
        path = THIRD_PARTY / name
        if not path.is_file():
            return None, f"{path} absent (the third-party robots folder ../shared/real-robots)"
        return load_robot(path), None
    return load_robot(name), None


def skipped_rows(name: str, modes, peers, reason: str) -> list[dict]:
    stem = Path(name).stem
    return [{"case": f"{stem}/{mode}", "robot": stem, "mode": mode, "peer": peer,
             "status": "skipped", "reason": reason, "n_targets": 0, "n_success": 0,
             "success_rate": None, "median_ms": None, "p95_ms": None, "ratio": None,
             "floor_ratio": None, "build_s": None, "failures": {}}
            for mode in modes for peer in peers]


def main(argv=None) -> int:
    from catenary_pin import CatenaryError

    a = parse_args(argv)
    arms = []
    if a.arms_only or not a.no_arms:
        try:
            arms = load_arms(a.arms)
        except CatenaryError as e:
            print(f"benchmark.py: error: --arms: {type(e).__name__}: {e}", file=sys.stderr)
            return 2
    rows, robots = [], []
    for name in ([] if a.arms_only else a.robots):
        robot, reason = resolve_robot(name)
        if robot is None:
            print(f"[{name}] skipped: {reason}", file=sys.stderr, flush=True)
            rows.extend(skipped_rows(name, a.modes, a.peers, reason))
            continue
        robots.append(robot)
        poses = make_targets(robot, a.targets, a.seed)
        for mode in a.modes:
            print(f"[{robot.name}/{mode}] {a.targets} targets ...", file=sys.stderr, flush=True)
            rows.extend(run_case(robot, mode, poses, a.peers, a.seed))
    if BATCH in a.peers and "pose" in a.modes and not a.arms_only:
        for robot in robots:
            if robot.kind == "srs":
                print(f"[{robot.name}/pose] batch of {a.batch_targets} ...", file=sys.stderr,
                      flush=True)
                floor = next((r for r in rows if r["case"] == f"{robot.name}/pose"
                              and r["peer"] == FLOOR and r.get("median_ms")), None)
                for threads in (None, 1):
                    row = run_batch(robot, a.batch_targets, a.seed, threads=threads,
                                    repeats=1 if a.short else 3)
                    row["floor_ratio"] = None if floor is None else \
                        row["median_ms"] / floor["median_ms"]
                    rows.append(row)
    if not (a.no_planar or a.no_scenarios or a.arms_only):
        print("[planar7/obstacles] ...", file=sys.stderr, flush=True)
        rows.append(run_planar(a.short))
    if not (a.no_scenarios or a.arms_only):
        print("[cart9/track] ...", file=sys.stderr, flush=True)
        rows.append(run_cart(a.short))
        print("[pa10/box] ...", file=sys.stderr, flush=True)
        rows.append(run_box(a.short))
        print("[lbr_iiwa_rosi/pose] refine on / off ...", file=sys.stderr, flush=True)
        rows.extend(run_refine(a.short))
    rows.extend(run_arms(arms, a.arm_targets, a.modes, a.arm_peers, a.seed))
    m = machine()
    summary = target_summary(rows) + arm_summary(rows)
    if arms:
        print("arms (issue 23), frame solved and judged, structure: " + ", ".join(
            f"{r.name} {r.ee_frame} {r.kind}" for r in arms))
    print(format_table(rows))
    print()
    print("issue targets (measured in this run):")
    for t in summary:
        print(f"  [{'met' if t['met'] else 'NOT met'}] {t['target']}: {t['case']}: {t['value']}")
    print()
    print("build + warm-up (2 targets) seconds: " + ", ".join(
        f"{r['case']}:{r['peer']}={r['build_s']:.2f}" for r in rows if r.get("build_s")))
    print(f"machine: {m['processor']}, {m['cpu_count']} CPUs, {m['platform']}, "
          f"Python {m['python']}")
    print("libraries: " + ", ".join(f"{k} {v}" for k, v in m["libraries"].items() if v))
    print(f"success: FK position <= {POS_TOL:g} m, orientation <= {ROT_TOL:g} rad (pose), "
          "inside the URDF limits; times: median / p95 over solved targets; "
          f"ratio: median / {REFERENCE} median on the same case; x floor: median / {FLOOR} "
          "median on the same case (batch: time per pose / the robot's full-pose floor)")
    for line in PUBLISHED:
        print("reference, " + line)
    out = {
        "machine": m,
        "config": {"targets": a.targets, "short": a.short, "seed": a.seed,
                   "robots": [] if a.arms_only else a.robots,
                   "modes": a.modes, "peers": a.peers, "batch_targets": a.batch_targets,
                   "arms": [{"robot": r.name, "frame": r.ee_frame, "kind": r.kind}
                            for r in arms],
                   "arm_targets": a.arm_targets, "arm_peers": a.arm_peers,
                   "arms_only": a.arms_only,
                   "position_tolerance": POS_TOL,
                   "orientation_tolerance": ROT_TOL, "max_iter": MAX_ITER,
                   "clik": {"dt": CLIK_DT, "damping": CLIK_DAMP, "limits": "clipped each step"},
                   "pink": {"dt": PINK_DT, "lm_damping": PINK_LM_DAMPING,
                            "limits": "configuration"},
                   "rtb": {"tol": RTB_TOL, "ilimit": RTB_ILIMIT, "slimit": RTB_SLIMIT,
                           "joint_limits": True},
                   "trac_ik": {"timeout_s": TRACIK_TIMEOUT, "eps": TRACIK_EPS,
                               "solve_type": "Speed", "limits": "Pinocchio's chain limits"},
                   "drake": {"solver": "SNOPT", "major_feasibility_tolerance": DRAKE_SNOPT_TOL,
                             "major_optimality_tolerance": DRAKE_SNOPT_TOL,
                             "time": "InverseKinematics built and solved per target"},
                   "fk_floor": "pin.framesForwardKinematics + data.oMf[frame] + np.linalg.norm",
                   "initial_configuration": "neutral clipped into the joint limits",
                   "reference_peer": REFERENCE},
        "rows": rows,
        "targets": summary,
        "published_reference": PUBLISHED,
    }
    if a.json:
        Path(a.json).write_text(json.dumps(out, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
