"""ScrewChain (product of exponentials) against Pinocchio, and the Paden-Kahan subproblems."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from catenary_pin.decode import subproblems as sp
from catenary_pin.decode.screw import ScrewChain, model_configuration
from catenary_pin.errors import InvalidArgumentError
from catenary_pin.robots.model import example_robot_data_dir

# (file under example-robot-data's robots/, tip frame, number of chain joints from joint 1)
ARMS = {
    "ur3": ("ur_description/urdf/ur3_robot.urdf", "tool0"),
    "ur5": ("ur_description/urdf/ur5_robot.urdf", "tool0"),
    "ur10": ("ur_description/urdf/ur10_robot.urdf", "tool0"),
    "kinova": ("kinova_description/robots/kinova.urdf", "j2s6s200_end_effector"),
    "z1": ("z1_description/urdf/z1.urdf", "link06"),
}


def arm_model(name: str) -> tuple[pin.Model, list[int], int]:
    """Pinocchio model of an example-robot-data arm, its six chain joints and tip frame id."""
    root = example_robot_data_dir()
    if root is None:
        pytest.skip("example-robot-data is not installed (its wheel ships the arm URDFs)")
    rel, tip = ARMS[name]
    model = pin.buildModelFromUrdf(str(root / rel))
    return model, list(range(1, 7)), model.getFrameId(tip)


def random_unit(rng, *shape):
    v = rng.normal(size=shape + (3,))
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


@pytest.mark.parametrize("name", sorted(ARMS))
def test_fk_matches_pinocchio(name):
    model, joints, fid = arm_model(name)
    chain = ScrewChain.from_model(model, joints, fid)
    data = model.createData()
    rng = np.random.default_rng(1)
    angles = rng.uniform(-np.pi, np.pi, size=(50, 6))
    many = chain.fk_many(angles)
    for a, t in zip(angles, many, strict=True):
        q = model_configuration(model, joints, a)
        pin.framesForwardKinematics(model, data, q)
        ref = data.oMf[fid].homogeneous
        assert np.max(np.abs(chain.fk(a) - ref)) < 1e-12
        assert np.max(np.abs(t - ref)) < 1e-12


def test_jacobian_matches_pinocchio():
    model, joints, fid = arm_model("kinova")
    chain = ScrewChain.from_model(model, joints, fid)
    data = model.createData()
    a = np.random.default_rng(2).uniform(-np.pi, np.pi, 6)
    q = model_configuration(model, joints, a)
    j = pin.computeFrameJacobian(model, data, q, fid, pin.LOCAL_WORLD_ALIGNED)
    assert np.max(np.abs(chain.jacobian(a) - j)) < 1e-12


def test_prismatic_joint_translates_along_its_axis():
    chain = ScrewChain(np.array([[0.0, 0, 1], [1.0, 0, 0]]), np.array([[0.0, 0, 0], [0, 1.0, 0]]),
                       np.array([False, True]), np.eye(4))
    t = chain.fk(np.array([0.5, np.pi / 2]))
    # the origin turns about the x line through (0, 1, 0) to (0, 1, -1), then slides 0.5 along z
    assert np.allclose(t[:3, 3], [0, 1, -0.5])
    assert np.allclose(t[:3, :3], sp.rotation_matrix(np.array([1.0, 0, 0]), np.pi / 2))


def test_bad_chains_raise_typed_errors():
    eye = np.eye(4)
    with pytest.raises(InvalidArgumentError, match="axes"):
        ScrewChain(np.array([[0.0, 0, 2]]), np.zeros((1, 3)), np.array([True]), eye)
    with pytest.raises(InvalidArgumentError, match="points"):
        ScrewChain(np.array([[0.0, 0, 1]]), np.zeros((2, 3)), np.array([True]), eye)
    with pytest.raises(InvalidArgumentError, match="tip"):
        ScrewChain(np.array([[0.0, 0, 1]]), np.zeros((1, 3)), np.array([True]), 2 * eye)
    chain = ScrewChain(np.array([[0.0, 0, 1]]), np.zeros((1, 3)), np.array([True]), eye)
    with pytest.raises(InvalidArgumentError, match="angles"):
        chain.fk(np.zeros(2))


# --- subproblems ----------------------------------------------------------------------------------
N = 500


def test_rotation_matrix_matches_rotate():
    rng = np.random.default_rng(3)
    k, p, t = random_unit(rng, N), rng.normal(size=(N, 3)), rng.uniform(-4, 4, N)
    r = sp.rotation_matrix(k, t)
    assert np.allclose(np.einsum("nij,nj->ni", r, p), sp.rotate(k, t, p), atol=1e-14)
    assert np.allclose(np.einsum("nji,njk->nik", r, r), np.eye(3), atol=1e-14)
    ref = np.array([pin.exp3(ki * ti) for ki, ti in zip(k, t, strict=True)])
    assert np.allclose(r, ref, atol=1e-14)


def test_sp1_exact_and_least_squares():
    rng = np.random.default_rng(4)
    k, p, t = random_unit(rng, N), rng.normal(size=(N, 3)), rng.uniform(-np.pi, np.pi, N)
    q = sp.rotate(k, t, p)
    got, ls = sp.sp1(k, p, q)
    assert not ls.any()
    assert np.allclose(np.angle(np.exp(1j * (got - t))), 0, atol=1e-9)
    # a q off the circle: flagged, and the angle minimises the distance
    q2 = q + 0.3 * random_unit(rng, N)
    got2, ls2 = sp.sp1(k, p, q2)
    assert ls2.all()
    best = np.linalg.norm(sp.rotate(k, got2, p) - q2, axis=-1)
    for dt in (-1e-4, 1e-4):
        assert np.all(np.linalg.norm(sp.rotate(k, got2 + dt, p) - q2, axis=-1) >= best - 1e-12)


def test_sp2_all_solutions():
    rng = np.random.default_rng(5)
    k1, k2, p = random_unit(rng, N), random_unit(rng, N), rng.normal(size=(N, 3))
    t1, t2 = rng.uniform(-np.pi, np.pi, N), rng.uniform(-np.pi, np.pi, N)
    q = sp.rotate(k1, t1, sp.rotate(k2, t2, p))
    s1, s2, ls = sp.sp2(k1, k2, p, q)
    assert not ls.any()
    for b in range(2):
        assert np.allclose(sp.rotate(k1, s1[:, b], sp.rotate(k2, s2[:, b], p)), q, atol=1e-9)
    hit = np.min(np.abs(np.angle(np.exp(1j * (s1 - t1[:, None])))
                        + np.abs(np.angle(np.exp(1j * (s2 - t2[:, None]))))), axis=1)
    assert np.all(hit < 1e-7)
    # |q| != |p|: no exact solution, flagged
    assert sp.sp2(k1, k2, p, 1.5 * q)[2].all()
    with pytest.raises(ValueError, match="parallel"):
        sp.sp2(k1[:1], k1[:1], p[:1], q[:1])


def test_sp3_all_solutions():
    rng = np.random.default_rng(6)
    k, p, q = random_unit(rng, N), rng.normal(size=(N, 3)), rng.normal(size=(N, 3))
    t = rng.uniform(-np.pi, np.pi, N)
    d = np.linalg.norm(q - sp.rotate(k, t, p), axis=-1)
    got, ls = sp.sp3(k, p, q, d)
    assert not ls.any()
    for b in range(2):
        assert np.allclose(np.linalg.norm(q - sp.rotate(k, got[:, b], p), axis=-1), d, atol=1e-9)
    assert np.all(np.min(np.abs(np.angle(np.exp(1j * (got - t[:, None])))), axis=1) < 1e-6)
    far, ls_far = sp.sp3(k, p, q, d + 10.0)
    assert ls_far.all()
    assert np.allclose(far[:, 0], far[:, 1])


def test_sp4_all_solutions():
    rng = np.random.default_rng(7)
    h, k, p = random_unit(rng, N), random_unit(rng, N), rng.normal(size=(N, 3))
    t = rng.uniform(-np.pi, np.pi, N)
    d = np.einsum("ni,ni->n", h, sp.rotate(k, t, p))
    got, ls = sp.sp4(h, k, p, d)
    assert not ls.any()
    for b in range(2):
        assert np.allclose(np.einsum("ni,ni->n", h, sp.rotate(k, got[:, b], p)), d, atol=1e-9)
    assert np.all(np.min(np.abs(np.angle(np.exp(1j * (got - t[:, None])))), axis=1) < 1e-6)
    assert sp.sp4(h, k, p, d + 2 * np.linalg.norm(p, axis=-1) + 1.0)[1].all()


def test_trig_equation():
    rng = np.random.default_rng(8)
    a, b, t = rng.normal(size=N), rng.normal(size=N), rng.uniform(-np.pi, np.pi, N)
    c = a * np.cos(t) + b * np.sin(t)
    got, ls = sp.trig(a, b, c)
    assert not ls.any()
    assert np.allclose(a[:, None] * np.cos(got) + b[:, None] * np.sin(got), c[:, None], atol=1e-9)
    got2, ls2 = sp.trig(a, b, np.hypot(a, b) + 1.0)
    assert ls2.all()
    assert np.allclose(got2[:, 0], np.arctan2(b, a))


def test_fk_jacobian_many_matches_single_calls():
    model, joints, fid = arm_model("z1")
    chain = ScrewChain.from_model(model, joints, fid)
    angles = np.random.default_rng(9).uniform(-np.pi, np.pi, size=(5, 6))
    ts, js = chain.fk_jacobian_many(angles)
    for a, t, j in zip(angles, ts, js, strict=True):
        assert np.max(np.abs(t - chain.fk(a))) < 1e-14
        assert np.max(np.abs(j - chain.jacobian(a))) < 1e-14
