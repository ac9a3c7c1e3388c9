"""Closed-form 6R inverse kinematics: every solution, on example-robot-data arms and synthetic
chains of each family and shoulder case."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from test_screw import ARMS, arm_model

from catenary_pin.decode.screw import ScrewChain, model_configuration
from catenary_pin.decode.six_r import (
    FK_TOL,
    SPHERICAL_WRIST,
    THREE_PARALLEL,
    SixRSolver,
    classify_6r,
    solve_6r,
    wrap,
)
from catenary_pin.errors import InvalidArgumentError, UnsupportedStructureError

FAMILY = {"ur3": THREE_PARALLEL, "ur5": THREE_PARALLEL, "ur10": THREE_PARALLEL,
          "z1": THREE_PARALLEL, "kinova": SPHERICAL_WRIST}
SAMPLES = 200


def pose_error(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.max(np.abs(a[:3, :] - b[:3, :])))


def check_all_solutions(chain: ScrewChain, solver: SixRSolver, rng, samples: int = SAMPLES,
                        model=None, frame=None):
    """Random angles: the original is among the solutions, every solution reproduces the target
    (by the chain's FK and, given a model, by Pinocchio's)."""
    data = None if model is None else model.createData()
    counts = []
    for _ in range(samples):
        a = rng.uniform(-np.pi, np.pi, 6)
        target = chain.fk(a)
        sols = solver.solve(target)
        counts.append(len(sols))
        assert 1 <= len(sols) <= 8
        assert np.all(sols > -np.pi) and np.all(sols <= np.pi)
        assert np.min(np.max(np.abs(wrap(sols - a)), axis=1)) < 1e-7, a
        for s in sols:
            assert pose_error(chain.fk(s), target) <= FK_TOL
            if model is not None:
                q = model_configuration(model, chain.joints, s)
                pin.framesForwardKinematics(model, data, q)
                assert pose_error(data.oMf[frame].homogeneous, target) <= FK_TOL
    return np.array(counts)


@pytest.mark.parametrize("name", sorted(ARMS))
def test_every_solution_of_random_poses(name):
    model, joints, fid = arm_model(name)
    chain = ScrewChain.from_model(model, joints, fid)
    kind, defect = classify_6r(chain)
    assert kind == FAMILY[name]
    assert defect < 1e-9
    counts = check_all_solutions(chain, SixRSolver(chain), np.random.default_rng(10), model=model,
                                 frame=fid)
    assert counts.max() == 8  # generic poses of these arms have 8 answers


def _chain(axes, points, tip=None):
    axes = np.asarray(axes, dtype=float)
    axes = axes / np.linalg.norm(axes, axis=1, keepdims=True)
    return ScrewChain(axes, np.asarray(points, dtype=float), np.ones(len(axes), bool),
                      np.eye(4) if tip is None else tip)


def _kinova_like(**change):
    model, joints, fid = arm_model("kinova")
    base = ScrewChain.from_model(model, joints, fid)
    axes, points = base.axes.copy(), base.points.copy()
    for i, (w, p) in change.items():
        axes[int(i[1:])], points[int(i[1:])] = w, p
    return _chain(axes, points, base.tip)


def test_spherical_wrist_with_a_shoulder_offset():
    # axis 1 moved off axis 2 (PUMA with a shoulder offset): axes 2, 3 parallel carry the wrist
    chain = _kinova_like(j0=((0, 0, -1), (0.0, 0.04, 0.0)))
    solver = SixRSolver(chain)
    assert (solver.kind, solver.case) == (SPHERICAL_WRIST, "23parallel")
    assert check_all_solutions(chain, solver, np.random.default_rng(11), 100).max() == 8


def test_spherical_wrist_with_axes_2_3_meeting():
    chain = _kinova_like(j0=((0, 0, -1), (0.0, 0.04, 0.0)), j2=((0, 0.6, 0.8), (0.1, 0, 0.2755)))
    solver = SixRSolver(chain)
    assert (solver.kind, solver.case) == (SPHERICAL_WRIST, "23meet")
    assert check_all_solutions(chain, solver, np.random.default_rng(12), 100).max() >= 4


def test_three_parallel_with_independent_rows_takes_the_quartic():
    # z1 with axis 6 moved off axis 5: t_5 cannot be eliminated linearly, a quartic in t_1
    model, joints, fid = arm_model("z1")
    base = ScrewChain.from_model(model, joints, fid)
    points = base.points.copy()
    points[5] += (0.0, 0.05, 0.03)
    chain = ScrewChain(base.axes, points, base.revolute, base.tip)
    solver = SixRSolver(chain)
    assert solver.kind == THREE_PARALLEL and not solver._rank1
    assert check_all_solutions(chain, solver, np.random.default_rng(13), 100).max() >= 4


def test_three_parallel_with_antiparallel_axes():
    # UR5 with axis 3 pointing the other way: its angle changes sign, the solutions follow
    model, joints, fid = arm_model("ur5")
    base = ScrewChain.from_model(model, joints, fid)
    axes = base.axes.copy()
    axes[2] *= -1
    chain = ScrewChain(axes, base.points, base.revolute, base.tip)
    check_all_solutions(chain, SixRSolver(chain), np.random.default_rng(14), 50)


def test_generic_6r_is_rejected():
    rng = np.random.default_rng(15)
    for _ in range(20):
        chain = _chain(rng.normal(size=(6, 3)), rng.normal(size=(6, 3)))
        kind, defect = classify_6r(chain)
        assert kind is None and defect > 1e-3
        with pytest.raises(UnsupportedStructureError, match="nearest defect"):
            SixRSolver(chain)


def test_unreachable_target_has_no_solution():
    model, joints, fid = arm_model("ur5")
    chain = ScrewChain.from_model(model, joints, fid)
    target = np.eye(4)
    target[:3, 3] = (3.0, 0.0, 0.0)  # UR5 reaches about 0.95 m
    assert solve_6r(chain, target).shape == (0, 6)
    model, joints, fid = arm_model("kinova")
    chain = ScrewChain.from_model(model, joints, fid)
    assert solve_6r(chain, target).shape == (0, 6)


def test_bad_targets_raise_typed_errors():
    model, joints, fid = arm_model("ur5")
    solver = SixRSolver(ScrewChain.from_model(model, joints, fid))
    with pytest.raises(InvalidArgumentError, match="target"):
        solver.solve(np.eye(3))
    bad = np.eye(4)
    bad[0, 0] = np.nan
    with pytest.raises(InvalidArgumentError, match="target"):
        solver.solve(bad)
    bad = np.eye(4)
    bad[:3, :3] *= 2.0
    with pytest.raises(InvalidArgumentError, match="rotation"):
        solver.solve(bad)


@pytest.mark.parametrize("name", ["ur5", "kinova"])
def test_from_robot_solves_through_the_robot(name):
    import catenary_pin as cp

    robot = cp.load_robot(name)
    chain = ScrewChain.from_robot(robot)
    solver = SixRSolver(chain)
    rng = np.random.default_rng(16)
    for _ in range(20):
        a = rng.uniform(-np.pi, np.pi, 6)
        target = robot.ee_pose(robot.configuration(a)).homogeneous
        sols = solver.solve(target)
        assert np.min(np.max(np.abs(wrap(sols - a)), axis=1)) < 1e-7
        for s in sols:
            assert pose_error(robot.ee_pose(robot.configuration(s)).homogeneous, target) <= FK_TOL
