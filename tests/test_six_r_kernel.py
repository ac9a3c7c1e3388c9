"""The compiled 6R solve (decode.six_r_kernel) against its reference, SixRSolver: the same
solution sets on 200 random poses of each example-robot-data arm (loaded as users load them)
and on the synthetic chains of each family and shoulder case; node points and the choice."""

from __future__ import annotations

import numpy as np
import pytest
from test_six_r import _kinova_like, arm_model

import catenary_pin as cp
from catenary_pin.decode.angles import nearest_equivalent
from catenary_pin.decode.screw import ScrewChain
from catenary_pin.decode.six_r import SixRSolver, wrap
from catenary_pin.decode.six_r_kernel import SixRKernel, choose
from catenary_pin.errors import InvalidArgumentError
from catenary_pin.ik.six_r import robot_kernel

POSES = 200


def same_sets(a: np.ndarray, b: np.ndarray, tol: float = 1e-7) -> bool:
    if a.shape != b.shape:
        return False
    if len(a) == 0:
        return True
    d = np.max(np.abs(wrap(a[:, None, :] - b[None, :, :])), axis=-1)
    return bool(np.all(d.min(axis=0) < tol) and np.all(d.min(axis=1) < tol))


def compare(chain: ScrewChain, rng, poses: int = POSES, targets=None) -> np.ndarray:
    """Kernel and reference on FK targets of random angles (and ``targets``); the counts."""
    ref = SixRSolver(chain)
    ker = SixRKernel(ref)
    ts = list(chain.fk_many(rng.uniform(-np.pi, np.pi, (poses, 6)))) + list(targets or [])
    counts = []
    for T in ts:
        a, b = ref.solve(T), ker.solve(T[:3, 3], T[:3, :3])
        assert same_sets(a, b), (T, a, b)
        for q in b:
            assert np.max(np.abs(chain.fk(q)[:3] - T[:3])) <= 1e-9
        counts.append(len(b))
    return np.array(counts)


@pytest.mark.parametrize("name", ["ur3", "ur5", "ur10", "kinova", "z1"])
def test_loaded_arms_match_the_reference(name):
    robot = cp.load_robot(name)
    assert robot.kind == "six_r"
    chain = ScrewChain.from_robot(robot)
    far = np.eye(4)
    far[:3, 3] = (3.0, 0.0, 0.0)  # out of reach: both empty
    counts = compare(chain, np.random.default_rng(20), targets=[far])
    assert counts[-1] == 0 and counts[:-1].max() == 8


def test_synthetic_chains_match_the_reference():
    shoulder = _kinova_like(j0=((0, 0, -1), (0.0, 0.04, 0.0)))
    meet23 = _kinova_like(j0=((0, 0, -1), (0.0, 0.04, 0.0)),
                          j2=((0, 0.6, 0.8), (0.1, 0, 0.2755)))
    model, joints, fid = arm_model("z1")
    base = ScrewChain.from_model(model, joints, fid)
    points = base.points.copy()
    points[5] += (0.0, 0.05, 0.03)
    quartic = ScrewChain(base.axes, points, base.revolute, base.tip)
    model, joints, fid = arm_model("ur5")
    base = ScrewChain.from_model(model, joints, fid)
    axes = base.axes.copy()
    axes[2] *= -1
    anti = ScrewChain(axes, base.points, base.revolute, base.tip)
    assert SixRSolver(shoulder).case == "23parallel" and SixRSolver(meet23).case == "23meet"
    assert not SixRSolver(quartic)._rank1 and SixRSolver(anti)._s3 == -1.0
    for i, chain in enumerate((shoulder, meet23, quartic, anti)):
        assert compare(chain, np.random.default_rng(30 + i), 100).max() >= 4


def test_singular_poses_keep_every_solution_of_the_reference():
    # Wrist and elbow singular configurations (t5 or t3 at 0, or 1e-3..1e-12 off). There the
    # Gauss-Newton steps can lose a candidate that was within 1e-9 (the reference then drops it;
    # the kernel keeps it unpolished), and a double root splits by the square root of the
    # rounding, and a singular wrist trades t4 against t6 (the steps drift along that by up
    # to 2e-4 here): so every reference solution is within 1e-3 of one of the kernel's, and
    # every kernel solution reproduces the pose.
    robot = cp.load_robot("ur5")
    chain = ScrewChain.from_robot(robot)
    ref = SixRSolver(chain)
    ker = SixRKernel(ref)
    rng = np.random.default_rng(40)
    for k in range(60):
        a = rng.uniform(-np.pi, np.pi, 6)
        a[4 if k % 2 else 2] = 10.0 ** -rng.uniform(3, 12) * (k % 3 - 1)
        T = chain.fk(a)
        x, y = ref.solve(T), ker.solve(T[:3, 3], T[:3, :3])
        # t5 exactly 0 (axis 6 parallel to axes 2-4): a one-parameter family of solutions, of
        # which SixRSolver's t6 = 0 may miss the elbow's reach; the kernel follows it (reported)
        assert len(y) >= 1 or len(x) == 0
        for q in y:
            assert np.max(np.abs(chain.fk(q)[:3] - T[:3])) <= 1e-9
        if len(x) and k % 3 != 1:  # exactly singular (0): the reference's set is chaotic there
            d = np.max(np.abs(wrap(x[:, None, :] - y[None, :, :])), axis=-1)
            assert np.all(d.min(axis=1) < 1e-3), (a, x, y)


@pytest.mark.parametrize("name", ["ur5", "kinova"])
def test_node_points_and_the_choice(name):
    robot = cp.load_robot(name)
    ker = robot_kernel(robot)
    rng = np.random.default_rng(50)
    lo, hi = robot.chain_limits()
    f = np.array([0.0, 0.3, -1.0])
    F = np.tile(f, (robot.structure.n_nodes, 1))
    for _ in range(30):
        T = robot.ee_pose(robot.configuration(rng.uniform(-np.pi, np.pi, 6))).homogeneous
        m = ker.solve_into(T[:3, 3], T[:3, :3])
        for q, nodes in zip(ker.q[:m], ker.nodes[:m], strict=True):
            assert np.max(np.abs(nodes - robot.nodes(robot.configuration(q)))) < 1e-9
        cands = ker.q[:m].copy()
        ref = np.clip(rng.uniform(-np.pi, np.pi, 6), lo, hi)
        best, inside, _ = choose(ker.q, ker.nodes, m, np.array([lo, hi, ref]), F, False)
        a = nearest_equivalent(cands, ref, lo, hi)
        ok = np.all((a >= lo - 1e-9) & (a <= hi + 1e-9), axis=1)
        assert inside == ok.sum()
        np.testing.assert_allclose(ker.q[:m], a, atol=1e-12)
        if inside:
            keys = [np.sum(robot.nodes(robot.configuration(x)) @ f) if o else np.inf
                    for x, o in zip(a, ok, strict=True)]
            assert best == int(np.argmin(keys))
        else:
            assert best == -1


def test_bad_targets_raise_typed_errors():
    ker = SixRKernel(ScrewChain.from_robot(cp.load_robot("ur5")))
    with pytest.raises(InvalidArgumentError, match="target"):
        ker.solve(np.zeros(2), np.eye(3))
    with pytest.raises(InvalidArgumentError, match="target"):
        ker.solve([np.nan, 0, 0], np.eye(3))
    with pytest.raises(InvalidArgumentError, match="rotation"):
        ker.solve(np.zeros(3), 2 * np.eye(3))
    with pytest.raises(InvalidArgumentError, match="rotation"):
        ker.solve(np.zeros(3), -np.eye(3))


def test_the_strategy_chooses_as_with_the_reference_and_pinocchio_nodes():
    """IKSolver on UR5 with the kernel, and with SixRSolver and Robot.nodes (its fallback):
    the same answers for full poses (the default field, another field, q_prev) and positions."""
    r = cp.load_robot("ur5")
    fast, slow = cp.IKSolver(r), cp.IKSolver(r)
    assert fast.strategy.k6 is not None and fast.strategy.kernel is not None
    slow.strategy.k6 = None
    slow._kernel = None  # the setter: the solver stops calling the compiled entry too
    rng = np.random.default_rng(60)
    for i in range(30):
        q = r.random_configuration(rng)
        M = r.ee_pose(q)
        kw = [{}, {"field": (0.0, 0.3, -1.0)}, {"q_prev": q + 0.05}][i % 3]
        a, b = fast.solve(M.translation, M.rotation, **kw), slow.solve(M.translation,
                                                                         M.rotation, **kw)
        assert a.success and a.status == b.status
        np.testing.assert_allclose(a.q, b.q, atol=1e-7)
        for k in ("position_error", "orientation_error", "error_bound", "backend", "beta",
                  "solves", "refined"):
            assert getattr(a, k) == pytest.approx(getattr(b, k), abs=1e-12) or k == "backend"
        assert a.backend == b.backend and a.extras == b.extras
        np.testing.assert_allclose(a.nodes, b.nodes, atol=1e-12)
        np.testing.assert_array_equal(a.link_slack, b.link_slack)
    for _ in range(2):
        M = r.ee_pose(r.random_configuration(rng))
        a, b = fast.solve(M.translation), slow.solve(M.translation)
        assert a.success and a.status == b.status and a.position_error <= 1e-6
        # the same least potential (mirror solutions can tie: rounding then decides)
        assert abs(np.sum(r.nodes(a.q)[:, 2]) - np.sum(r.nodes(b.q)[:, 2])) < 1e-9
