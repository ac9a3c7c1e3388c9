"""The trajectory ``track ... --interpolate N`` writes is checked like the run (issue 27, 8b).

A sample that took several Proposition 5 steps went around an obstacle; recording only its last
configuration let the interpolated trajectory cut the corner through the obstacle (14 of 461
written configurations penetrated by up to 2 mm while the run reported a positive clearance).
The intermediate configurations are knots of the trajectory, and every configuration written
is checked with the run's own clearance.
"""

from __future__ import annotations

import numpy as np
import pytest

import catenary_pin as cp
from catenary_pin.track.interpolate import interpolate
from catenary_pin.track.result import TrackResult


def _detour_run(with_via: bool) -> TrackResult:
    """A PA-10 swinging joint 1 from -0.6 to 0.6 rad, around a sphere that the direct swing
    hits: the recorded detour lifts the arm (joint 2) over it."""
    robot = cp.load_robot("pa10")
    base = np.array([0.0, 0.6, 0.0, 1.2, 0.0, 0.4, 0.0])
    a, b = base.copy(), base.copy()
    a[0], b[0] = -0.6, 0.6
    up = base.copy()
    up[1] = -0.2  # the arm raised, far above the sphere
    qa, qb, qu = (robot.configuration(x) for x in (a, b, up))
    tip = robot.nodes(robot.configuration(base))[-1]  # where the direct swing passes
    obstacle = cp.Sphere(tip, 0.08)
    solver = cp.IKSolver(robot, obstacles=[obstacle], link_radius=0.03)

    def clearance(q):
        return solver.collision.check(np.asarray(q, dtype=float))[0].distance

    assert clearance(qa) > 0 and clearance(qb) > 0 and clearance(qu) > 0
    steps = []
    for i, q in enumerate((qa, qb)):
        steps.append({"index": i, "q": q.tolist(), "success": True, "status": "success",
                      "ee_position": robot.ee_pose(q).translation.tolist(),
                      "target_position": robot.ee_pose(q).translation.tolist(),
                      "via": [qu.tolist()] if (with_via and i == 1) else []})
    return TrackResult("scene", {"name": "pa10"}, steps=steps, model=robot,
                       extra={"margin": 0.0}, clearance=clearance)


def test_the_trajectory_goes_through_the_recorded_detour():
    run = _detour_run(with_via=True)
    traj = interpolate(run, 8)
    qu = np.asarray(run.steps[1]["via"][0])
    assert np.min(np.abs(traj.q - qu).max(axis=1)) < 1e-12  # a knot of the trajectory
    assert traj.min_clearance > 0 and traj.colliding == 0


def test_a_trajectory_through_an_obstacle_is_reported():
    """Without the detour the straight swing hits the sphere: the configurations written are
    counted as colliding with the run's clearance (the CLI then exits with status 1)."""
    traj = interpolate(_detour_run(with_via=False), 8)
    assert traj.min_clearance < 0 and traj.colliding > 0
    doc = traj.to_dict()
    assert doc["colliding"] == traj.colliding and doc["min_clearance"] == traj.min_clearance


@pytest.mark.parametrize("per_interval", [1, 5])
def test_runs_without_obstacles_carry_no_clearance(per_interval):
    from catenary_pin.track import run_scenario

    traj = interpolate(run_scenario("ellipse", samples=6), per_interval)
    assert traj.min_clearance is None and traj.colliding == 0
