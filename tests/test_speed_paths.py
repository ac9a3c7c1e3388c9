"""The compiled paths of the obstacle, half-space and cart solves against the convex problem.

* :func:`catenary_pin.nodes.chain_stage.constrained_stage` (the chain's dual when its optimum
  meets the constraints, else the certified active-set dual) against
  :class:`~catenary_pin.nodes.clarabel_problem.DirectNodeProblem` on random planar problems with
  half-spaces, balls and planes, infeasible ones included (where it must decline);
* :func:`catenary_pin.nodes.chain_track.track_equilibrium` (the sliding cart's dual) against the
  track problem, with bounds that bind and a floor where the closed form must hand over;
* whole solves of ``planar7`` and ``cart9`` (backend ``auto``, compiled paths) against the same
  solves with ``clarabel_direct`` (the convex problem only): same status, same configuration.
"""

from __future__ import annotations

import numpy as np
import pytest

import catenary_pin as cp
import catenary_pin.obstacles as col
from catenary_pin.decode.angles import nearest_equivalent
from catenary_pin.nodes import chain_active as ca
from catenary_pin.nodes import chain_angles, chain_stage
from catenary_pin.nodes import chain_track as ct
from catenary_pin.nodes import equilibrium as eq
from catenary_pin.nodes.clarabel_problem import DirectNodeProblem
from catenary_pin.nodes.shape import ProblemShape

L7 = (10.0,) * 7


def _objective(field, nodes):
    return float(np.sum(field[1:-1] * nodes[1:-1]))


def _random_planar(rng, infeasible=False):
    """A 7-link planar problem: base at 0, a target in reach, a field, half-planes, balls and
    planes around a reference chain (the local constraints of Section 3.2 look like that)."""
    m = 8
    ref = np.zeros((m, 2))
    ang = np.cumsum(rng.normal(0.0, 0.5, m - 1)) + rng.uniform(0, 2 * np.pi)
    ref[1:] = np.cumsum(10.0 * np.c_[np.cos(ang), np.sin(ang)], axis=0)
    target = ref[-1]
    th = rng.uniform(0, 2 * np.pi)
    field = np.tile([np.cos(th), np.sin(th)], (m, 1))
    hs_n, hs_o = [], []
    for _ in range(rng.integers(0, 4)):
        n = rng.normal(size=2)
        n /= np.linalg.norm(n)
        hs_n.append([n[0], n[1], 0.0])
        hs_o.append(float(np.max(ref @ n)) + rng.uniform(0.05, 3.0))  # the reference inside
    lc = ref.copy()
    lr = np.full(m, 1e6)
    ln = np.zeros((m, 2, 2))
    lo = np.ones((m, 2))
    for i in range(1, m - 1):
        if rng.random() < 0.5:
            lr[i] = rng.uniform(0.5, 6.0)
        if rng.random() < 0.5:
            n = rng.normal(size=2)
            n /= np.linalg.norm(n)
            ln[i, 0] = n
            lo[i, 0] = ref[i] @ n + rng.uniform(0.0, 2.0)
    if infeasible:  # a half-plane that cuts every node near the target off: no solution
        n = (target - ref[0]) / np.linalg.norm(target - ref[0])
        hs_n.append([n[0], n[1], 0.0])
        hs_o.append(float(target @ n) - 15.0)
    return (field, ref, target, np.array(hs_n).reshape(-1, 3), np.array(hs_o), lc, lr, ln, lo)


def _clarabel(field, target, hs_n, hs_o, lc, lr, ln, lo, local=True):
    p = DirectNodeProblem(ProblemShape(2, L7, n_halfspaces=4, obstacle_slots=local))
    p.set_halfspaces(hs_n[:, :2], hs_o)
    if local:
        p.set_local(lc, lr, ln, lo)
    return p, p.solve(field, np.zeros(2), target)


def _stage(field, target, hs_n, hs_o, lc, lr, ln, lo, local=True, try_chain=True):
    m = len(field)
    held = np.zeros(m, dtype=bool)
    held[0] = held[-1] = True
    P = np.zeros((m, 2))
    P[-1] = target
    nodes, slack = np.empty((m, 2)), np.empty(m - 1)
    loc = (lc, lr, ln, lo) if local else (np.zeros((0, 2)), np.zeros(0), np.zeros((0, 2, 2)),
                                          np.zeros((0, 2)))
    code = chain_stage.constrained_stage(field, held, P, np.array(L7), hs_n, hs_o,
                                np.eye(3)[:, :2].copy(), np.zeros(3), *loc, try_chain, nodes,
                                slack)
    return code, nodes, slack


@pytest.mark.parametrize("seed", range(6))
def test_constrained_stage_matches_clarabel(seed):
    rng = np.random.default_rng(seed)
    compared = 0
    for _ in range(25):
        args = _random_planar(rng)
        field, ref, target, hs_n, hs_o, lc, lr, ln, lo = args
        prob, sol = _clarabel(field, target, hs_n, hs_o, lc, lr, ln, lo)
        # held intermediate nodes (try_chain False): no compiled solve, Clarabel decides
        assert _stage(field, target, hs_n, hs_o, lc, lr, ln, lo, try_chain=False)[0] != eq.TAUT
        code, nodes, slack = _stage(field, target, hs_n, hs_o, lc, lr, ln, lo)
        if sol.status != "optimal":
            assert code != eq.TAUT
            continue
        if code != eq.TAUT:  # declined: allowed, the convex solver answers
            continue
        compared += 1
        # feasible to the convex solver's own accuracy, no worse objective, same optimum
        assert prob.violation(nodes) <= 1e-7
        assert np.all(slack >= -1e-7)
        f_fast, f_cl = _objective(field, nodes), _objective(field, sol.nodes)
        assert f_fast <= f_cl + 1e-6 * max(1.0, abs(f_cl))
        assert np.max(np.abs(nodes - sol.nodes)) < 2e-3
        assert np.allclose(slack, L7 - np.linalg.norm(np.diff(nodes, axis=0), axis=1))
    # the chain's dual or the active set certifies some; a binding ball goes to Clarabel
    assert compared >= 1


def test_constrained_stage_declines_infeasible():
    """An infeasible problem is never answered by the compiled path: Clarabel's certificate
    stands."""
    rng = np.random.default_rng(7)
    for _ in range(20):
        field, ref, target, hs_n, hs_o, lc, lr, ln, lo = _random_planar(rng, infeasible=True)
        _, sol = _clarabel(field, target, hs_n, hs_o, lc, lr, ln, lo)
        assert sol.status == "infeasible"
        code, _, _ = _stage(field, target, hs_n, hs_o, lc, lr, ln, lo)
        assert code != eq.TAUT


def test_constrained_stage_declines_violated_inactive_slot():
    """A plane slot with a zero normal and a negative offset (0 <= o false): declined."""
    field, ref, target, hs_n, hs_o, lc, lr, ln, lo = _random_planar(np.random.default_rng(3))
    lo = lo.copy()
    ln = ln.copy()
    ln[2, 1] = 0.0
    lo[2, 1] = -1.0
    code, _, _ = _stage(field, target, hs_n, hs_o, lc, lr, ln, lo)
    assert code == chain_stage.DECLINED



def _active_set(field, target, hs_n, hs_o, lc, lr, ln, lo, dup=False):
    """:func:`ca.active_set_chain` on a problem's rows (those of
    :func:`chain_stage.constrained_stage`), from the chain's optimum; ``dup``: every row
    twice (a singular active set)."""
    m = len(field)
    held = np.zeros(m, dtype=bool)
    held[0] = held[-1] = True
    P = np.zeros((m, 2))
    P[-1] = target
    L = np.array(L7)
    ok, _, ln_, la, lo_, bn, bc, br = chain_stage.stage_rows(held, P, L, hs_n, hs_o,
                                                    np.eye(3)[:, :2].copy(), np.zeros(3), lc,
                                                    lr, ln, lo, 2)
    assert ok
    if dup:
        ln_, la, lo_ = np.r_[ln_, ln_], np.r_[la, la], np.r_[lo_, lo_]
    start, tau = np.empty((m, 2)), np.empty(2)
    if eq.equilibrium_tau(field, P[0], P[-1], L, start, tau)[0] != eq.TAUT:
        return None, None
    nodes = np.empty((m, 2))
    return ca.active_set_chain(field, P, L, ln_, la, lo_, bn, bc, br, tau, start, nodes), nodes


@pytest.mark.parametrize("seed", range(4))
def test_active_set_chain_matches_clarabel(seed):
    """The certified active-set dual (tried when the chain's optimum violates a row): where it
    certifies, Clarabel's optimum (objective to 1e-7 relative);
    wherever it does not, it says so (Clarabel then runs). Planes only (the
    planar tracker's local constraints), balls, and every row twice (a singular active set)."""
    rng = np.random.default_rng(100 + seed)
    certified = declined = 0
    for k in range(40):
        field, ref, target, hs_n, hs_o, lc, lr, ln, lo = _random_planar(rng)
        if k % 2 == 0:
            lr = np.full(len(field), 1e6)
        code, nodes = _active_set(field, target, hs_n, hs_o, lc, lr, ln, lo, dup=k % 5 == 4)
        if code is None:
            continue
        prob, sol = _clarabel(field, target, hs_n, hs_o, lc, lr, ln, lo)
        if code != ca.AS_CERTIFIED:
            declined += 1
            continue
        certified += 1
        assert sol.status == "optimal"
        assert prob.violation(nodes) <= 1e-9 * 70
        assert np.all(np.abs(np.linalg.norm(np.diff(nodes, axis=0), axis=1) - 10.0) <= 1e-9 * 70)
        f, f_cl = _objective(field, nodes), _objective(field, sol.nodes)
        assert f <= f_cl + 1e-8 * max(1.0, abs(f_cl))
        assert abs(f - f_cl) <= 1e-7 * max(1.0, abs(f_cl))
    assert certified >= 10


def test_active_set_chain_declines_what_it_cannot_certify():
    """Infeasible problems, a start that violates nothing, and a tracker step whose optimum has
    a slack link (the dual's tensions vanish there): never certified."""
    rng = np.random.default_rng(11)
    for _ in range(20):
        args = _random_planar(rng, infeasible=True)
        code, _ = _active_set(*args[:1], *args[2:])
        assert code != ca.AS_CERTIFIED
    # nothing violated: no row to start from
    field, ref, target = _random_planar(rng)[:3]
    none = (np.zeros((0, 3)), np.zeros(0), np.zeros((0, 2)), np.zeros(0), np.zeros((0, 2, 2)),
            np.zeros((0, 2)))
    code, _ = _active_set(field, target, *none)
    assert code == ca.AS_UNCERTIFIED
    # a floor under node 2 and a wall at node 3: the link between them goes slack
    th = 5 * np.pi / 8
    field = np.tile([np.cos(th), np.sin(th)], (8, 1))
    target = np.array([20.0, 10.0])
    hs_n = np.array([[0.0, -1.0, 0.0], [1.0, -0.5, 0.0]])
    hs_o = np.array([3.0, 12.0])
    code, nodes = _active_set(field, target, hs_n, hs_o, *none[2:])
    _, sol = _clarabel(field, target, hs_n, hs_o, *none[2:], local=False)
    assert sol.status == "optimal"
    assert np.max(10.0 - np.linalg.norm(np.diff(sol.nodes, axis=0), axis=1)) > 1.0
    assert code == ca.AS_STALLED


def test_redundant_rows_left_out_keep_the_optimum():
    """Half-planes far out of reach change nothing (they are left out of the solve)."""
    rng = np.random.default_rng(11)
    compared = 0
    for _ in range(20):
        field, ref, target, hs_n, hs_o, lc, lr, ln, lo = _random_planar(rng)
        lr = np.full(len(field), 1e6)  # planes only: the compiled path certifies most
        far_n = np.vstack([hs_n, [[0.0, 1.0, 0.0]]])
        far_o = np.concatenate([hs_o, [1e3]])
        a = _stage(field, target, hs_n, hs_o, lc, lr, ln, lo)
        b = _stage(field, target, far_n, far_o, lc, lr, ln, lo)
        assert a[0] == b[0]
        if a[0] == eq.TAUT:
            compared += 1
            assert np.max(np.abs(a[1] - b[1])) < 1e-6
    assert compared >= 3


def _track_case(rng, floor=False):
    m = 8
    v = rng.normal(size=3)
    v[2] = 0.0
    v /= np.linalg.norm(v)
    base0 = rng.normal(size=3) * 2
    base0[2] = 0.0
    target = base0 + rng.normal(size=3) * 20
    target[2] = abs(target[2]) if floor else target[2]
    c = np.array([0.0, 0.0, -1.0 if rng.random() < 0.5 else 1.0]) + 0.3 * rng.normal(size=3)
    field = np.tile(c, (m, 1))
    gamma = float(rng.uniform(0.0, 0.5))
    bounds = (-30.0, 30.0) if rng.random() < 0.6 else (float(rng.uniform(-8, 0)),
                                                       float(rng.uniform(0, 8)))
    return field, base0, v, target, gamma, bounds


@pytest.mark.parametrize("seed", range(4))
def test_track_equilibrium_matches_clarabel(seed):
    rng = np.random.default_rng(100 + seed)
    prob = DirectNodeProblem(ProblemShape(3, L7, base="track"))
    compared = 0
    for _ in range(60):
        field, base0, v, target, gamma, bounds = _track_case(rng)
        sol = prob.solve(field, base0, target, track_direction=v, centring=gamma,
                         track_bounds=bounds)
        fast = ct.solve_track_chain(field, base0, v, target, np.array(L7), gamma, bounds)
        if sol.status != "optimal":
            assert fast is None or np.max(fast.link_slack) >= -1e-9  # never a false answer
            assert sol.status != "infeasible" or fast is None
            continue
        if fast is None:
            continue
        compared += 1

        def obj(nodes, s, field=field, gamma=gamma):
            return float(np.sum(field * nodes)) + gamma * abs(s)
        assert bounds[0] - 1e-9 <= fast.track <= bounds[1] + 1e-9
        assert np.allclose(fast.nodes[0], base0 + fast.track * v)
        assert np.allclose(fast.nodes[-1], target)
        assert np.all(fast.link_slack >= -1e-9)
        f_cl = obj(sol.nodes, sol.track)
        assert obj(fast.nodes, fast.track) <= f_cl + 1e-6 * max(1.0, abs(f_cl))
        assert np.max(np.abs(fast.nodes - sol.nodes)) < 3e-3
        assert abs(fast.track - sol.track) < 3e-3
    assert compared >= 45


def test_track_equilibrium_out_of_reach_declines():
    rng = np.random.default_rng(5)
    field, base0, v, target, gamma, _ = _track_case(rng)
    far = base0 + np.array([0.0, 0.0, 500.0])
    assert ct.solve_track_chain(field, base0, v, far, np.array(L7), gamma, (-5, 5)) is None


def test_nearest_angles_matches_nearest_equivalent():
    rng = np.random.default_rng(2)
    for _ in range(200):
        n = 5
        lo = rng.uniform(-4, 0, n)
        hi = lo + rng.uniform(0.5, 7, n)
        rev = rng.random(n) < 0.8
        a = rng.uniform(-10, 10, n)
        ref = rng.uniform(-4, 4, n)
        ref[0] = a[0] + np.pi  # a tie of the rounding
        want = nearest_equivalent(a, ref, lo, hi, rev)
        got = chain_angles.nearest_angles(a, ref, lo, hi, rev, 0.0)
        assert np.allclose(got, want, atol=1e-12)


def _planar_solvers(**kw):
    robot = cp.load_robot("planar7")
    return (robot, cp.IKSolver(robot, backend="auto", **kw),
            cp.IKSolver(robot, backend="clarabel_direct", **kw))


def _same(a, b, robot, tol=2e-3):
    assert a.status == b.status, (a.status, b.status, a.message, b.message)
    if a.success:
        assert np.max(np.abs(robot.chain_angles(a.q) - robot.chain_angles(b.q))) < tol
        assert a.position_error <= 1e-6 * max(1.0, robot.reach)


def test_planar_tracker_steps_match_clarabel():
    """The planar scenario's steps (half-planes and local constraints, with the safety margins)
    solved by the compiled path and by Clarabel alone: the same configurations."""
    from catenary_pin.track import planar
    from catenary_pin.track.safe_tracker import SafeTracker

    boxes, hs = planar.default_scene()
    hs_in = [col.HalfSpace(h.normal, h.offset - 0.05) for h in hs]
    robot, fast, slow = _planar_solvers(theta=planar.THETA, halfspaces=hs_in)
    tracker = SafeTracker(fast, boxes, hs, link_radius=0.5, activation_distance=4.0,
                          safety=0.1, halfspace_safety=0.05)
    calls = []
    solve = fast.solve

    def record(*a, **k):
        res = solve(*a, **k)
        calls.append((a, k, res))
        return res
    fast.solve = record
    q = fast.solve(np.array([10.0, 45.0, 0.0])).q
    for move in planar.DEFAULT_MOVES[:60]:
        goal = robot.nodes(q)[-1] + 0.75 * np.array([*planar.MOVES[move], 0.0])
        q = tracker.step(q, goal).q
    fast.solve = solve
    assert len(calls) > 60
    backends = set()
    for a, k, res in calls:
        _same(res, slow.solve(*a, **k), robot)
        backends.add(res.backend)
    assert chain_stage.STAGE_BACKEND in backends  # the constrained steps took the compiled path


@pytest.mark.parametrize("concavity", ["down", "up"])
@pytest.mark.parametrize("horizontal", ["none", "forward", "backward"])
def test_cart_path_matches_clarabel(concavity, horizontal):
    """The cart scenario's path (floor on): compiled track and planar stages against Clarabel
    alone. With the concavity up the chain rests on the floor for part of the path: there the
    closed forms must hand over."""
    from catenary_pin.track.cart import CART_START, CART_TARGET

    robot = cp.load_robot("cart9")
    up = robot.structure.turn_axis
    opts = dict(vertical=1.0 if concavity == "up" else -1.0, horizontal=horizontal,
                halfspaces=(((-up).tolist(), 0.0),))
    fast = cp.IKSolver(robot, **opts)
    slow = cp.IKSolver(robot, backend="clarabel_direct", **opts)
    start, target = np.array(CART_START), np.array(CART_TARGET)
    q_prev = None
    for t in np.linspace(0.0, 1.0, 21):
        p = start + t * (target - start)
        a = fast.solve(p, q_prev=q_prev)
        b = slow.solve(p, q_prev=q_prev)
        # the track problem is flat along the track (objectives agree to 1e-9 relative while
        # Clarabel's cart position is off by up to ~1e-3): compare at that accuracy
        _same(a, b, robot, tol=1e-2)
        if a.success:
            assert float(np.min(robot.nodes(a.q)[:, 2] * np.sign(up[2]))) >= -1e-6
        q_prev = a.q


def test_planar_random_targets_with_halfspaces_match_clarabel():
    rng = np.random.default_rng(4)
    hs = [col.HalfSpace([0.0, 1.0, 0.0], 30.0), col.HalfSpace([1.0, -0.5, 0.0], 35.0)]
    robot, fast, slow = _planar_solvers(halfspaces=hs)
    lo, hi = robot.chain_limits()
    n = 0
    for _ in range(40):
        q = robot.configuration(rng.uniform(lo, hi))
        p = robot.ee_pose(q).translation
        a, b = fast.solve(p), slow.solve(p)
        _same(a, b, robot)
        n += a.success
    assert n >= 10


def test_planar_attitude_targets_with_halfspaces_match_clarabel():
    """A planar attitude holds the last-but-one node: the interior-point solve with an
    intermediate held node (no dual shortcut) against Clarabel."""
    rng = np.random.default_rng(9)
    hs = [col.HalfSpace([0.0, 1.0, 0.0], 35.0)]
    robot, fast, slow = _planar_solvers(halfspaces=hs)
    lo, hi = robot.chain_limits()
    n = 0
    for _ in range(30):
        q = robot.configuration(rng.uniform(lo, hi))
        M = robot.ee_pose(q)
        a, b = fast.solve(M.translation, M.rotation), slow.solve(M.translation, M.rotation)
        _same(a, b, robot)
        n += a.success
    assert n >= 5


def test_field_mutated_in_place_is_not_taken_from_the_cache():
    """The compiled paths keep the field's node rows between solves; a caller's field array
    changed in place between two solves must give the new field's answer (the cache may skip
    the comparison only for the strategies' own read-only field vectors)."""
    robot = cp.load_robot("planar7")
    solver = cp.IKSolver(robot)
    p = np.array([20.0, 30.0, 0.0])
    f = np.array([0.0, 1.0])
    solver.solve(p, field=f)
    f[:] = (1.0, 0.0)
    a = solver.solve(p, field=f)
    b = cp.IKSolver(robot).solve(p, field=np.array([1.0, 0.0]))
    assert a.success and b.success
    assert np.allclose(robot.chain_angles(a.q), robot.chain_angles(b.q), atol=1e-9)

    cart = cp.load_robot("cart9")
    up = cart.structure.turn_axis
    solver = cp.IKSolver(cart)
    p = np.array([25.0, 10.0, 20.0])
    g = -1.0 * up
    solver.solve(p, field=g)
    g[:] = 0.5 * up + np.array([0.3, 0.0, 0.0]) * (1.0 - abs(up[0]))
    a = solver.solve(p, field=g)
    b = cp.IKSolver(cart).solve(p, field=g.copy())
    assert a.status == b.status
    if a.success:
        assert np.allclose(cart.chain_angles(a.q), cart.chain_angles(b.q), atol=1e-9)


def test_strategy_field_vectors_are_read_only():
    """The field vectors the cache recognises by identity cannot be changed in place."""
    robot = cp.load_robot("planar7")
    solver = cp.IKSolver(robot, theta=0.3)
    f = solver.strategy.field(None)
    assert f is solver.strategy.field(None)
    assert np.allclose(f, [np.cos(0.3), np.sin(0.3)])
    with pytest.raises(ValueError):
        f[0] = 1.0
    cart = cp.load_robot("cart9")
    cs = cp.IKSolver(cart).strategy
    w = cs.ctx.zero.axes[1]
    v = cs._vertical(w)
    assert v is cs._vertical(cs.ctx.zero.axes[1])
    assert np.array_equal(v, cs.ctx.options.vertical * w)
    with pytest.raises(ValueError):
        v[0] = 1.0


def test_local_and_q_checks_still_refuse_non_finite_values():
    """The cheaper checks of the tracking path (one finite sum for the local constraints, one
    reduction for q) refuse what the entry-by-entry checks refused, name the same array, and
    accept huge finite values whose sum overflows."""
    robot = cp.load_robot("planar7")
    solver = cp.IKSolver(robot)
    q = robot.configuration(np.full(7, 0.2))
    nodes = robot.nodes(q)[:, :2]
    box = col.box_2d(0.5 * (nodes[3] + nodes[4]) + [0.0, 2.5], [0.5, 0.5])
    lc = col.local_constraints(nodes, np.full(7, 0.5), [box], 4.0, mode="planes",
                               fixed=(0, 7))
    assert np.any(lc.plane_normal)  # a plane binds
    p = robot.nodes(q)[-1]
    assert solver.solve(p, q_prev=q, local=lc).success
    for name in ("ball_center", "ball_radius", "plane_normal", "plane_offset"):
        for bad in (np.nan, np.inf):
            arr = np.array(getattr(lc, name), dtype=float)
            arr.reshape(-1)[1] = bad
            broken = type(lc)(**{**lc.__dict__, name: arr})
            with pytest.raises(cp.InvalidArgumentError, match=name):
                solver.solve(p, q_prev=q, local=broken)
    huge = np.array(lc.plane_offset, dtype=float)
    huge[huge == huge.max()] = 1e308  # finite, inactive; the sum overflows
    huge.reshape(-1)[0] = 1e308
    with np.errstate(over="ignore"):
        solver.solve(p, q_prev=q, local=type(lc)(**{**lc.__dict__, "plane_offset": huge}))
    for bad, what in ((np.nan, "NaN"), (np.inf, "NaN"), (2e6, "beyond")):
        qq = q.copy()
        qq[2] = bad
        with pytest.raises(cp.InvalidArgumentError, match=what):
            solver.solve(p, q_prev=qq)
