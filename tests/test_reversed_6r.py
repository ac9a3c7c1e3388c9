"""A spherical shoulder (Centauro): the 6R solved from its tip, the 7-DOF arm around it.

Centauro's arm joints 1-3 meet at the shoulder and joints 5-6 meet; no three axes meet at the
wrist, so the 6R has no closed form read from the base. Read from the tip
(:mod:`catenary_pin.decode.reversed_6r`) it is a spherical wrist with meeting shoulder axes, and
the torso's yaw ahead of it is searched.
"""

from __future__ import annotations

import numpy as np
import pytest
from conftest import fk_consistency

import catenary_pin as cp
from catenary_pin.decode.reversed_6r import ReversedSixRSolver, reversed_chain
from catenary_pin.decode.screw import ScrewChain
from catenary_pin.decode.six_r import wrap
from catenary_pin.robots.model import example_robot_data_dir

FRAME = "ball1_tip"
needs_erd = pytest.mark.skipif(example_robot_data_dir() is None,
                               reason="example-robot-data's robots are not installed")


def _unit(v):
    return v / np.linalg.norm(v)


def _shoulder_chain(rng) -> ScrewChain:
    """A random 6R: axes 1-3 through the origin, axes 5 and 6 through one point."""
    axes = np.array([_unit(rng.normal(size=3)) for _ in range(6)])
    pts = np.zeros((6, 3))
    pts[3], pts[4:] = rng.normal(size=3) * 0.3, rng.normal(size=3) * 0.5
    tip = np.eye(4)
    tip[:3, 3] = rng.normal(size=3) * 0.3
    return ScrewChain(axes, pts, np.ones(6, dtype=bool), tip)


def test_the_reversed_chain_reaches_the_inverse_at_the_negated_reversed_angles():
    rng = np.random.default_rng(1)
    ch = _shoulder_chain(rng)
    rc = reversed_chain(ch)
    for q in rng.uniform(-np.pi, np.pi, (50, 6)):
        assert np.allclose(rc.fk(-q[::-1]), np.linalg.inv(ch.fk(q)), atol=1e-12)


def test_every_solution_reproduces_its_pose_and_the_original_is_found():
    rng = np.random.default_rng(2)
    for _ in range(5):
        ch = _shoulder_chain(rng)
        solver = ReversedSixRSolver(ch)
        Q = rng.uniform(-np.pi, np.pi, (80, 6))
        for q, sols in zip(Q, solver.solve_many(ch.fk_many(Q)), strict=True):
            assert len(sols) <= 8
            assert np.abs(ch.fk_many(sols)[:, :3, :] - ch.fk(q)[:3, :]).max() <= 1e-9
            assert np.min(np.max(np.abs(wrap(sols - q)), axis=1)) < 1e-6


def test_a_chain_without_a_spherical_shoulder_is_refused():
    ch = _shoulder_chain(np.random.default_rng(3))
    bent = ScrewChain(ch.axes, ch.points + np.array([0, 0, 0.02]) * (np.arange(6) == 1)[:, None],
                      ch.revolute, ch.tip)
    with pytest.raises(cp.UnsupportedStructureError):
        ReversedSixRSolver(bent)


@pytest.fixture(scope="module")
def centauro():
    return cp.load_robot("centauro", ee_frame=FRAME)


@needs_erd
def test_centauro_loads_as_a_searched_yaw_ahead_of_a_spherical_shoulder(centauro):
    assert centauro.kind == "searched_six_r" and not centauro.approximate
    assert centauro.chain_names == ["torso_yaw", "j_arm1_1", "j_arm1_2", "j_arm1_3", "j_arm1_4",
                                    "j_arm1_5", "j_arm1_6"]
    assert centauro.structure.groups == ((1, 2, 3),)
    # its other arm's neutral 0 is outside that arm's limits: configurations built from the
    # chain's angles hold it inside them
    m = centauro.model
    lo, hi = centauro.chain_limits()
    q = centauro.configuration(np.clip(np.zeros(7), lo, hi))
    assert np.all(q >= m.lowerPositionLimit) and np.all(q <= m.upperPositionLimit)


@needs_erd
@pytest.mark.parametrize("mode", ["pose", "position"])
def test_centauro_fk_targets_are_solved_inside_every_limit(centauro, mode):
    s = cp.IKSolver(centauro)
    rng = np.random.default_rng(7)
    m = centauro.model
    for _ in range(12):
        M = centauro.ee_pose(centauro.random_configuration(rng))
        res = s.solve(M.translation, M.rotation if mode == "pose" else None)
        assert res.success, res.message
        F = centauro.ee_pose(res.q)
        assert np.linalg.norm(F.translation - M.translation) <= 1e-6
        if mode == "pose":
            assert np.linalg.norm(F.rotation - M.rotation) <= 1e-6
        # the whole configuration, the other arm and the legs included
        assert np.all(res.q >= m.lowerPositionLimit - 1e-9)
        assert np.all(res.q <= m.upperPositionLimit + 1e-9)


@needs_erd
@pytest.mark.slow
@pytest.mark.parametrize("mode", ["pose", "position"])
def test_centauro_thousand_targets(centauro, mode):
    """The issue's target: at least 99.5 % of 1,000 random in-limit FK targets, each success
    confirmed on the requested frame by Pinocchio FK (1e-6 m, 1e-6 rad)."""
    ok, ep, er = fk_consistency(centauro, mode, 1000, 11)
    print(f"centauro {mode}: {ok}/1000, worst {ep:.2g} m, {er:.2g}")
    assert ok >= 995 and ep <= 1e-6 and er <= 1e-6


LEG = ("alexander_v1.lowerBodyOnly", "LEFT_FOOT_IMU_LINK")


@pytest.fixture(scope="module")
def leg():
    if example_robot_data_dir() is None:
        pytest.skip("example-robot-data's robots are not installed")
    return cp.load_robot(LEG[0], ee_frame=LEG[1])


def test_a_leg_with_three_parallel_axes_at_the_hip_end_is_a_6r_read_from_its_tip(leg):
    """Alexander's leg: no three axes meet and axes 1-3 do not, but hip pitch, knee and ankle
    pitch are parallel: read from the foot, axes 2-4 parallel (the UR family's quartic)."""
    assert leg.kind == "six_r" and not leg.approximate
    assert leg.structure.groups == ((2, 3, 4),)
    s = cp.IKSolver(leg)
    assert isinstance(s.strategy.solver, ReversedSixRSolver)
    assert s.strategy.solver.reversed.kind == "three_parallel"
    assert s.strategy.kernel is not None  # the compiled full pose


@pytest.mark.parametrize("mode", ["pose", "position"])
def test_leg_fk_targets(leg, mode):
    ok, ep, er = fk_consistency(leg, mode, 60, 5)
    assert ok == 60 and ep <= 1e-6 and er <= 1e-6


@pytest.mark.slow
@pytest.mark.parametrize("mode", ["pose", "position"])
def test_leg_thousand_targets(leg, mode):
    """The issue's target on the leg, as on Centauro."""
    ok, ep, er = fk_consistency(leg, mode, 1000, 11)
    print(f"alexander leg {mode}: {ok}/1000, worst {ep:.2g} m, {er:.2g}")
    assert ok >= 995 and ep <= 1e-6 and er <= 1e-6
