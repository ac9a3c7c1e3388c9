"""Solvers in several threads that share one ``Robot`` (issue 27, item 8).

Each :class:`~catenary_pin.IKSolver` owns its Pinocchio ``Data``, and ``robot.nodes`` /
``robot.ee_pose`` use one ``Data`` per thread, so neither a second solver nor a thread that only
calls ``robot.ee_pose`` can overwrite a solver's forward kinematics between its FK call and the
read of its result. The thread switch interval is set to 10 us so that the threads interleave
inside every solve (the race once reported colliding poses as successes and reachable ones as
``infeasible``).
"""

from __future__ import annotations

import sys
import threading

import numpy as np
import pytest

import catenary_pin as cp
from catenary_pin.obstacles import box_2d

THREADS = 3


@pytest.fixture
def fast_switching():
    old = sys.getswitchinterval()
    sys.setswitchinterval(1e-5)
    try:
        yield
    finally:
        sys.setswitchinterval(old)


def _targets(robot: cp.Robot, n: int, seed: int, rotation: bool):
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(n):
        M = robot.ee_pose(robot.random_configuration(rng))
        # some targets miss, some collide
        p = M.translation.copy() + rng.normal(scale=0.02 * robot.reach, size=3)
        if robot.kind == "planar":
            p = p[:2]
        out.append((p, M.rotation.copy() if rotation else None))
    return out


def _run(solver: cp.IKSolver, targets) -> list[cp.IKResult]:
    return [solver.solve(p, R) for p, R in targets]


def _same(a: cp.IKResult, b: cp.IKResult, where: str) -> None:
    assert a.status == b.status, (where, a.status, b.status, a.message, b.message)
    np.testing.assert_array_equal(a.q, b.q, err_msg=where)
    np.testing.assert_array_equal(a.nodes, b.nodes, err_msg=where)
    np.testing.assert_equal(a.min_distance, b.min_distance, err_msg=where)  # NaN: no obstacles


CASES = {
    "pa10 full pose": ("pa10", True, {}),
    "pa10 position": ("pa10", False, {}),
    "pa10 obstacles": ("pa10", True, {"obstacles": [cp.Sphere([0.35, 0.0, 0.45], 0.12)],
                                      "link_radius": 0.04}),
    "planar7 obstacles": ("planar7", False, {"obstacles": [box_2d([30.0, 20.0], [3.0, 4.0]),
                                                           box_2d([-4.0, 30.0], [3.0, 3.0])],
                                             "link_radius": 0.5}),
    "cart9": ("cart9", False, {}),
}


@pytest.mark.parametrize("case", list(CASES))
def test_solvers_sharing_a_robot_answer_as_one_thread(case, fast_switching):
    name, rotation, options = CASES[case]
    robot = cp.load_robot(name)
    per_thread = [_targets(robot, 25, seed=k, rotation=rotation) for k in range(THREADS)]
    # Reference: each sequence on a fresh solver, one thread, nothing else running.
    reference = [_run(cp.IKSolver(robot, **options), t) for t in per_thread]
    assert any(r.success for rs in reference for r in rs)

    solvers = [cp.IKSolver(robot, **options) for _ in range(THREADS)]
    answers: list = [None] * THREADS
    errors: list = []
    stop = threading.Event()
    rng = np.random.default_rng(99)
    qs = [robot.random_configuration(rng) for _ in range(16)]
    fk = [(robot.ee_pose(q).homogeneous.copy(), robot.nodes(q).copy()) for q in qs]
    fk_mismatch: list = []

    def solve(k):
        try:
            answers[k] = _run(solvers[k], per_thread[k])
        except BaseException as e:  # reported by the main thread
            errors.append(e)

    def meddle():  # a thread that only reads the robot's FK
        i = 0
        while not stop.is_set():
            j = i % len(qs)
            M, P = robot.ee_pose(qs[j]).homogeneous, robot.nodes(qs[j])
            if not (np.array_equal(M, fk[j][0]) and np.array_equal(P, fk[j][1])):
                fk_mismatch.append(j)
            i += 1

    workers = [threading.Thread(target=solve, args=(k,)) for k in range(THREADS)]
    other = threading.Thread(target=meddle)
    other.start()
    for t in workers:
        t.start()
    for t in workers:
        t.join()
    stop.set()
    other.join()
    assert not errors, errors
    for k in range(THREADS):
        for i, (a, b) in enumerate(zip(answers[k], reference[k], strict=True)):
            _same(a, b, f"{case}: thread {k}, target {i}")
    assert not fk_mismatch, f"robot.ee_pose / robot.nodes read another thread's FK: {fk_mismatch}"
