"""The vectorised full-pose S-R-S batch agrees with the scalar solver and is FK-confirmed."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from conftest import robot

import catenary_pin as cp
from catenary_pin.ik.batch import solve_srs_batch
from catenary_pin.ik.result import STATUSES


@pytest.mark.parametrize("name", ["pa10", "iiwa14", "iiwa14_drake.urdf"])
def test_batch_matches_scalar_and_fk(name):
    r = robot(name)
    rng = np.random.default_rng(4)
    poses = [r.ee_pose(r.random_configuration(rng)) for _ in range(600)]
    P = np.array([M.translation for M in poses])
    R = np.array([M.rotation for M in poses])
    solver = cp.IKSolver(r, backend="closed_form")
    res = solve_srs_batch(r, P, R, solver=solver)
    print(f"{name}: {len(P)} targets, {res.rate:.0f} targets/s, {res.fallback.sum()} settled "
          "one by one")
    assert res.success.all()
    lo, hi = r.chain_limits()
    for i in range(0, len(P), 7):
        M = r.ee_pose(res.q[i])
        assert np.linalg.norm(M.translation - P[i]) <= 1e-6
        assert np.linalg.norm(pin.log3(M.rotation.T @ R[i])) <= 1e-6
        a = r.chain_angles(res.q[i])
        assert np.all(a >= lo - 1e-9) and np.all(a <= hi + 1e-9)
        np.testing.assert_allclose(res.q[i], solver.solve(P[i], R[i]).q, atol=1e-9)


def test_threaded_batch_matches_one_thread():
    """The kernel threads claim chunks from an atomic counter and publish them by flags: the
    rows come out exactly as one thread writes them, whatever order the chunks were taken in,
    with unreachable and out-of-limit targets mixed in."""
    r = robot("iiwa14")
    rng = np.random.default_rng(11)
    poses = [r.ee_pose(r.random_configuration(rng)) for _ in range(2000)]
    P = np.array([M.translation for M in poses])
    R = np.array([M.rotation for M in poses])
    P[::97] += 5.0  # unreachable
    # Targets outside the joint limits: configurations past joint 2's limit.
    q = r.random_configuration(rng)
    q[1] = r.model.upperPositionLimit[1] + 0.3
    M = r.ee_pose(q)
    P[5::211], R[5::211] = M.translation, M.rotation
    P, R = np.tile(P, (3, 1)), np.tile(R, (3, 1, 1))  # 6000 rows: up to 3 threads
    solver = cp.IKSolver(r, backend="closed_form")
    one = solve_srs_batch(r, P, R, solver=solver, threads=1)
    assert one.threads == 1 and 0 < one.success.sum() < len(P)
    for k in (2, 3):
        res = solve_srs_batch(r, P, R, solver=solver, threads=k)
        assert res.threads == k
        np.testing.assert_array_equal(res.q, one.q)
        np.testing.assert_array_equal(res.status, one.status)
        np.testing.assert_array_equal(res.success, one.success)
        np.testing.assert_array_equal(res.fallback, one.fallback)
        np.testing.assert_array_equal(res.position_error, one.position_error)


def test_batch_reports_unreachable():
    r = robot("pa10")
    S = r.nodes(r.neutral())[0]
    P = np.array([S + [5.0, 0, 0], S + [0.3, 0.2, 0.3]])
    R = np.tile(np.eye(3), (2, 1, 1))
    res = solve_srs_batch(r, P, R)
    assert not res.success[0] and res.status[0] == "infeasible"


def test_batch_bad_input():
    r = robot("pa10")
    with pytest.raises(cp.InvalidArgumentError, match="positions"):
        solve_srs_batch(r, np.zeros((3, 2)), np.tile(np.eye(3), (3, 1, 1)))
    with pytest.raises(cp.InvalidArgumentError, match="rotations"):
        solve_srs_batch(r, np.zeros((2, 3)), np.ones((2, 3, 3)))
    with pytest.raises(cp.UnsupportedStructureError):
        solve_srs_batch(robot("planar7"), np.zeros((1, 3)), np.eye(3)[None])


def test_batch_respects_the_solvers_halfspaces():
    r = robot("pa10")
    rng = np.random.default_rng(9)
    poses = [r.ee_pose(r.random_configuration(rng)) for _ in range(60)]
    P = np.array([M.translation for M in poses])
    R = np.array([M.rotation for M in poses])
    n = np.array([0.0, 1.0, 0.0])
    solver = cp.IKSolver(r, backend="closed_form", halfspaces=[(n, 0.05)])
    res = solve_srs_batch(r, P, R, solver=solver)
    for i in range(len(P)):
        one = solver.solve(P[i], R[i])
        assert res.success[i] == one.success and res.status[i] == one.status
        if res.success[i]:
            assert np.max(r.nodes(res.q[i]) @ n) <= 0.05 + 1e-6


def test_batch_argument_errors():
    r = robot("pa10")
    R = np.tile(np.eye(3), (2, 1, 1))
    with pytest.raises(cp.InvalidArgumentError, match="positions"):
        solve_srs_batch(r, "abc", R)
    with pytest.raises(cp.InvalidArgumentError, match="rotations"):
        solve_srs_batch(r, np.zeros((2, 3)), [[["x"] * 3] * 3] * 2)
    with pytest.raises(cp.InvalidArgumentError, match="solver"):
        solve_srs_batch(r, np.zeros((2, 3)), R, solver="x")
    with pytest.raises(cp.InvalidArgumentError, match="threads"):
        solve_srs_batch(r, np.zeros((2, 3)), R, threads=True)
    res = solve_srs_batch(r, np.zeros((2, 3)), R, threads=np.int64(2))
    assert len(res.q) == 2


def test_batch_refuses_non_finite_and_non_rotations_by_name():
    """One compiled pass checks the rotations (finite entries, orthonormal, proper); a huge
    finite entry is a bad rotation, not a NaN."""
    r = cp.load_robot("pa10")
    P, R = np.zeros((3, 3)), np.tile(np.eye(3), (3, 1, 1))
    for bad, match in ((np.nan, "NaN or infinite"), (np.inf, "NaN or infinite"),
                       (1e308, "proper rotation"), (2.0, "proper rotation")):
        Rb = R.copy()
        Rb[1, 0, 0] = bad
        with pytest.raises(cp.InvalidArgumentError, match=match) as e:
            cp.solve_srs_batch(r, P, Rb)
        assert e.value.argument == "rotations"
    Rb = R.copy()
    Rb[2] = np.diag([1.0, 1.0, -1.0])  # a reflection
    with pytest.raises(cp.InvalidArgumentError, match="proper rotation"):
        cp.solve_srs_batch(r, P, Rb)
    res = cp.solve_srs_batch(r, P, R)
    assert res.status.dtype.kind == "U" and set(res.status) <= set(STATUSES)


@pytest.mark.parametrize("which", ["positions", "rotations"])
@pytest.mark.parametrize("kind", ["numeric strings", "complex", "bools"])
def test_batch_refuses_what_the_scalar_solver_refuses(which, kind):
    """Numeric strings, complex numbers (the imaginary part would be dropped) and bools are
    refused by name, as IKSolver.solve refuses them."""
    r = robot("pa10")
    P, R = np.zeros((2, 3)), np.tile(np.eye(3), (2, 1, 1))
    bad = {"numeric strings": lambda a: a.astype(str).tolist(),
           "complex": lambda a: a.astype(complex),
           "bools": lambda a: (a != 0).tolist()}[kind]
    args = (bad(P), R) if which == "positions" else (P, bad(R))
    with pytest.raises(cp.InvalidArgumentError, match=which) as e:
        solve_srs_batch(r, *args)
    assert e.value.argument == which
    with pytest.raises(cp.InvalidArgumentError):
        cp.IKSolver(r).solve(*(bad(P[0]) if which == "positions" else P[0],
                               bad(R[0]) if which == "rotations" else R[0]))


@pytest.mark.parametrize("name", ["pa10", "iiwa14"])
def test_mixed_targets_are_decided_in_the_kernel_as_the_scalar_solver_decides(name):
    """Poses of a reachability map (about half unreachable): the kernel decides every row
    (no scalar fallback for the unreachable ones), and a sample of each status agrees with
    IKSolver.solve (default options: the scan, the 8 branches, the limit-boundary search);
    every success is FK-confirmed."""
    from catenary_pin.reach import plan_map

    r = robot(name)
    plan = plan_map(name, 0.2, 12)
    c, O = plan.grid.centers, plan.orientations
    P, R = np.repeat(c, len(O), axis=0), np.tile(O, (len(c), 1, 1))
    res = solve_srs_batch(r, P, R)
    assert 0.2 < res.success.mean() < 0.8
    assert res.fallback.sum() <= 0.01 * len(P)
    assert {"infeasible", "joint_limits"} <= set(res.status)
    solver = cp.IKSolver(r)
    rng = np.random.default_rng(0)
    for status in ("success", "infeasible", "joint_limits"):
        rows = np.flatnonzero(res.status == status)
        for i in rng.choice(rows, size=min(15, len(rows)), replace=False):
            one = solver.solve(P[i], R[i])
            assert one.success == (status == "success"), (status, i, one.status)
            if status == "success":
                M = r.ee_pose(res.q[i])
                assert np.linalg.norm(M.translation - P[i]) <= solver.pos_tol
