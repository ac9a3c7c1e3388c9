"""The compiled full-pose path (catenary_pin.decode.kernel) gives what the numpy decoders give.

The reference is the same solver with the kernel switched off: the general closed-form path
(elbow_closed_form, SRSDecoder.candidates over the 8 branches, the vectorised circle search)."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from conftest import robot

import catenary_pin as cp
from catenary_pin.decode import kernel as sk
from catenary_pin.ik.batch import solve_srs_batch


def _pair(r, **options):
    fast = cp.IKSolver(r, backend="closed_form", **options)
    general = cp.IKSolver(r, backend="closed_form", **options)
    general._kernel = None
    assert fast._kernel is not None
    return fast, general


def _poses(r, n, seed):
    rng = np.random.default_rng(seed)
    return [r.ee_pose(r.random_configuration(rng)) for _ in range(n)]


@pytest.mark.parametrize("name", ["pa10", "iiwa14", "dlr7", "iiwa14_drake.urdf"])
def test_kernel_equals_general_path(name):
    r = robot(name)
    fast, general = _pair(r)
    turned = 0
    for M in _poses(r, 400, 11):
        a, b = fast.solve(M.translation, M.rotation), general.solve(M.translation, M.rotation)
        assert a.success and b.success
        assert a.backend == b.backend == "closed_form"
        np.testing.assert_allclose(a.q, b.q, atol=1e-9)
        assert a.elbow_rotation == pytest.approx(b.elbow_rotation, abs=1e-12)
        np.testing.assert_allclose(a.extras["node_solution"][:3], b.extras["node_solution"][:3],
                                   atol=1e-9)
        np.testing.assert_allclose(a.nodes, r.nodes(a.q), atol=1e-12)  # computed on demand
        turned += a.elbow_rotation != 0
    # Some targets need the elbow turned into the limits: the scan is exercised.
    assert turned > 0


@pytest.mark.parametrize("name", ["pa10", "iiwa14_drake.urdf"])
def test_fast_path_takes_every_layout_and_owns_its_result(name):
    """The single-target path reads float64 arrays in place (row- or column-major rotations)
    and converts anything else; its slacks, node points and configuration belong to the result,
    not to the kernel's buffers, which the next solve overwrites."""
    r = robot(name)
    fast, general = _pair(r)
    poses = _poses(r, 40, 5)
    first = None
    for M in poses:
        p, R = M.translation, M.rotation  # Pinocchio: R column-major
        ref = general.solve(p, R)
        variants = [(p, R), (p.copy(), np.ascontiguousarray(R)), (list(p), R.tolist()),
                    (np.repeat(p, 2)[::2], np.asfortranarray(R))]
        for pp, RR in variants:
            a = fast.solve(pp, RR)
            assert a.success and a.status == "success"
            np.testing.assert_allclose(a.q, ref.q, atol=1e-9)
            np.testing.assert_allclose(a.link_slack, ref.link_slack, atol=1e-9)
            nodes = a.extras["node_solution"]
            np.testing.assert_allclose(nodes[:3], ref.extras["node_solution"][:3], atol=1e-9)
            np.testing.assert_array_equal(nodes[3], np.asarray(pp, dtype=float))
            if first is None:
                first = (a, a.q.copy(), a.link_slack.copy(), nodes.copy(), a.nodes.copy())
        a = fast.solve(p.astype(np.float32), R)  # converted: the target as float32 gives it
        assert a.success
        np.testing.assert_array_equal(a.extras["node_solution"][3], p.astype(np.float32))
    a, q, slack, nodes, fk_nodes = first
    np.testing.assert_array_equal(a.q, q)
    np.testing.assert_array_equal(a.link_slack, slack)
    np.testing.assert_array_equal(a.extras["node_solution"], nodes)
    a.q[:] = 0.0  # the user's copy: the nodes were taken from the solver's own
    np.testing.assert_array_equal(a.nodes, fk_nodes)


def test_kernel_follows_q_prev_and_field():
    r = robot("iiwa14")
    fast, general = _pair(r)
    rng = np.random.default_rng(2)
    for M in _poses(r, 100, 3):
        q_prev = r.random_configuration(rng)
        field = rng.normal(size=3)
        a = fast.solve(M.translation, M.rotation, q_prev=q_prev, field=field)
        b = general.solve(M.translation, M.rotation, q_prev=q_prev, field=field)
        assert a.success == b.success
        np.testing.assert_allclose(a.q, b.q, atol=1e-9)


def test_kernel_hands_singular_and_inexact_cases_to_the_general_path():
    r = robot("pa10")
    fast, _ = _pair(r)
    k = fast._kernel
    S = fast.srs.S
    # A field along S-W leaves the elbow undetermined: SINGULAR, and the solver still answers.
    M = r.ee_pose(r.configuration(np.array([0.2, 0.5, 0.1, 1.0, 0.3, 0.6, 0.2])))
    W = fast.srs.wrist_point(M.translation, M.rotation)
    code, _ = k.solve(M.translation, M.rotation, k.with_field(W - S))
    assert code == sk.SINGULAR
    res = fast.solve(M.translation, M.rotation, field=W - S)
    assert res.success
    # A rotation orthonormal to 1e-8 only: the general path re-orthonormalises it.
    R = M.rotation + 1e-8 * np.array([[0, 1, 0], [0, 0, 0], [0, 0, 0]])
    assert k.solve(M.translation, R)[0] == sk.UNCHECKED
    assert fast.solve(M.translation, R).success
    # Beyond the reach: the general path reports it.
    far = S + np.array([5.0, 0.0, 0.0])
    assert k.solve(far, np.eye(3))[0] == sk.UNREACHABLE
    res = fast.solve(far, np.eye(3))
    assert not res.success and res.status == "infeasible"
    with pytest.raises(cp.InvalidArgumentError, match="rotation"):
        fast.solve(M.translation, [[1.0, 0.0], [0.0, 1.0]])
    with pytest.raises(cp.InvalidArgumentError, match="position"):
        fast.solve([np.nan, 0.0, 0.0], M.rotation)


def test_kernel_success_is_confirmed_by_pinocchio():
    r = robot("iiwa14")
    fast, _ = _pair(r)
    lo, hi = r.chain_limits()
    for M in _poses(r, 50, 8):
        res = fast.solve(M.translation, M.rotation)
        Mq = r.ee_pose(res.q)
        assert np.linalg.norm(Mq.translation - M.translation) <= fast.pos_tol
        assert np.linalg.norm(pin.log3(Mq.rotation.T @ M.rotation)) <= 1e-7
        assert res.position_error == pytest.approx(np.linalg.norm(Mq.translation
                                                                  - M.translation), abs=1e-15)
        a = r.chain_angles(res.q)
        assert np.all(a >= lo - 1e-9) and np.all(a <= hi + 1e-9)


def test_approximate_robots_keep_the_general_path():
    r = robot("lbr_iiwa_14_r820_rosi.urdf", tolerance=1e-3)  # skips without ../shared/real-robots
    assert r.approximate
    assert cp.IKSolver(r, backend="closed_form")._kernel is None


def test_batch_threads_agree():
    r = robot("iiwa14")
    poses = _poses(r, 5000, 21)
    P = np.array([M.translation for M in poses])
    R = np.array([M.rotation for M in poses])
    one = solve_srs_batch(r, P, R, threads=1)
    two = solve_srs_batch(r, P, R, threads=2)
    assert one.success.all() and two.success.all()
    np.testing.assert_array_equal(one.q, two.q)
    with pytest.raises(cp.InvalidArgumentError, match="threads"):
        solve_srs_batch(r, P, R, threads=0)


def test_near_singular_elbow_goes_to_the_general_path():
    """A stretched elbow (joint 4 at zero) leaves the shoulder roll free: the general path's
    previous-value rules decide, so both paths agree, with or without q_prev."""
    r = robot("iiwa14")
    fast, general = _pair(r)
    lo, hi = r.chain_limits()
    rng = np.random.default_rng(5)
    for _ in range(100):
        a = rng.uniform(lo, hi)
        a[3] = 0.0
        M = r.ee_pose(r.configuration(a))
        q_prev = r.random_configuration(rng)
        for prev in (None, q_prev):
            x = fast.solve(M.translation, M.rotation, q_prev=prev)
            y = general.solve(M.translation, M.rotation, q_prev=prev)
            assert x.success == y.success
            np.testing.assert_allclose(x.q, y.q, atol=1e-9)


def test_joint_limits_off_is_honoured():
    """Joint 2 of the PA-10 past its limit: found with joint_limits=False, pose and position."""
    r = robot("pa10")
    a = np.array([0.3, 2.0, 0.2, 1.0, 0.2, 0.3, 0.1])
    M = r.ee_pose(r.configuration(a))
    free = cp.IKSolver(r, joint_limits=False)
    assert free._kernel is None
    for rot in (M.rotation, None):
        res = free.solve(M.translation, rot)
        assert res.success, res.message
        assert cp.IKSolver(r).solve(M.translation, rot).status == "joint_limits"


def test_results_pickle_with_their_nodes():
    import copy
    import pickle

    r = robot("pa10")
    cp.solve_ik(r, [0.3, 0.2, 0.6], halfspaces=[((0, 0, 1), 5.0)])  # a Clarabel problem cached
    M = r.ee_pose(r.configuration(np.array([0.2, 0.5, 0.1, 1.0, 0.3, 0.6, 0.2])))
    res = cp.solve_ik(r, M.translation, M.rotation)
    blob = pickle.dumps(res)
    assert len(blob) < 20_000  # the node points, not the robot
    back = pickle.loads(blob)
    np.testing.assert_allclose(back.nodes, r.nodes(res.q), atol=1e-12)
    np.testing.assert_allclose(copy.deepcopy(res).nodes, back.nodes, atol=0)


def test_compiled_results_read_like_constructed_ones():
    """A compiled success holds only what it sets; every other field reads the dataclass's
    default, and the dataclass tools (fields, replace, repr, pickling) see a whole result."""
    import dataclasses
    import pickle

    r = robot("iiwa14")
    fast, _ = _pair(r)
    M = _poses(r, 1, 8)[0]
    res = fast.solve(M.translation, M.rotation)
    assert res.success and res.backend == "closed_form"
    built = cp.IKResult(**{f.name: getattr(res, f.name) for f in dataclasses.fields(res)})
    for f in dataclasses.fields(cp.IKResult):
        a, b = getattr(res, f.name), getattr(built, f.name)
        if f.default is not dataclasses.MISSING and f.name not in res.__dict__:
            assert a is f.default or (a != a and f.default != f.default), f.name
        assert a is b or np.array_equal(a, b, equal_nan=isinstance(a, float)), f.name
    assert res.message == "" and res.refined is False and res.reached_fraction == 1.0
    changed = dataclasses.replace(res, message="x")
    assert changed.message == "x" and res.message == "" and changed.solve_time == res.solve_time
    text = repr(res)  # one line: the status, q and the errors (issue 27's short repr)
    assert "\n" not in text and "success" in text and "position_error" in text
    back = pickle.loads(pickle.dumps(res))
    assert back.solve_time == res.solve_time and back.refined is False
    np.testing.assert_array_equal(back.q, res.q)


def test_huge_numbers_are_named():
    r = robot("pa10")
    with pytest.raises(cp.InvalidArgumentError, match="position"):
        cp.solve_ik(r, [10**400, 0, 0], np.eye(3))
    with pytest.raises(cp.InvalidArgumentError, match="position"):
        cp.solve_ik(r, [10**400, 0, 0])


@pytest.mark.parametrize("name", ["pa10", "iiwa14", "dlr7"])
def test_stretched_elbow_is_reachable(name):
    """Joint 4 at zero puts |W - S| a few ulps beyond r1 + r2: on the boundary, not beyond it
    (found by review: these targets were reported infeasible)."""
    r = robot(name)
    lo, hi = r.chain_limits()
    rng = np.random.default_rng(0)
    P, R = [], []
    for _ in range(60):
        a = rng.uniform(lo, hi)
        a[3] = 0.0
        M = r.ee_pose(r.configuration(a))
        P.append(M.translation.copy())
        R.append(M.rotation.copy())
        assert cp.solve_ik(r, M.translation, M.rotation).success
    assert solve_srs_batch(r, np.array(P), np.array(R)).success.all()


def test_far_and_huge_inputs_are_reported():
    r = robot("pa10")
    res = cp.solve_ik(r, [1e308, 1e308, 1e308])
    assert res.status == "infeasible" and "beyond the reach" in res.message
    for option in ("alpha", "eps", "beta_max", "orientation_tolerance"):
        with pytest.raises(cp.InvalidArgumentError, match=option):
            cp.IKSolver(r, **{option: 10**400})
    with pytest.raises(cp.InvalidArgumentError, match="tolerance"):
        cp.load_robot("pa10", tolerance=10**400)


@pytest.mark.parametrize("name", ["pa10", "iiwa14", "dlr7"])
def test_position_path_equals_general_path(name):
    """Position targets: the compiled admissibility loop and decoding against the Python loop
    (solve_chain per beta) and the numpy decoders, with and without q_prev and a field."""
    r = robot(name)
    fast, general = _pair(r)
    rng = np.random.default_rng(13)
    compiled = 0
    for i, M in enumerate(_poses(r, 200, 17)):
        kw = {} if i % 2 else {"q_prev": r.random_configuration(rng), "field": rng.normal(size=3)}
        a, b = fast.solve(M.translation, **kw), general.solve(M.translation, **kw)
        assert a.success == b.success and a.status == b.status
        np.testing.assert_allclose(a.q, b.q, atol=1e-9)
        assert (a.beta, a.solves) == (b.beta, b.solves)
        compiled += a.backend == "equilibrium" and not a.extras.get("wrist_fixed")
    assert compiled > 150  # most targets take the compiled path


def test_slack_chain_holds_the_wrist():
    """Position targets whose chain Proposition 4's forces leave slack: the wrist is held on its
    sphere about the tip (the held-node stage), every link stretched, confirmed by FK; the
    general path (no kernel) holds the same wrist and gives the same configuration."""
    from catenary_pin.nodes.equilibrium import SLACK
    from catenary_pin.nodes.equilibrium import admissible as chain_admissible
    from catenary_pin.nodes.fields import auxiliary_forces

    r = robot("iiwa14")
    fast, general = _pair(r)
    ctx, o = fast.ctx, fast.options
    S = fast.strategy.dec.S
    c = np.asarray(fast.strategy.default_field, dtype=float)
    held = 0
    for M in _poses(r, 300, 23):
        p = M.translation.copy()
        a = fast.solve(p)
        assert a.success
        if a.extras.get("admissibility", {}).get("stage") != "held_nodes":
            continue
        held += 1
        nodes, slack = np.empty((4, 3)), np.empty(3)
        code, _, _ = chain_admissible(c, auxiliary_forces(4, S, p, c, ctx.lengths), S, p,
                                      ctx.lengths, float(o.alpha), float(o.beta_step),
                                      float(o.beta_max), ctx.eps, nodes, slack)
        assert code == SLACK  # the forces alone do not stretch it: the hold is needed
        W = a.extras["admissibility"]["held"][2]
        np.testing.assert_allclose(np.linalg.norm(a.nodes - np.roll(a.nodes, -1, 0), axis=1)[:3],
                                   ctx.lengths, atol=1e-6)  # every link stretched
        np.testing.assert_allclose(np.linalg.norm(W - p), ctx.lengths[2], atol=1e-6)
        b = general.solve(p)
        assert b.extras["admissibility"]["stage"] == "held_nodes"
        np.testing.assert_allclose(a.q, b.q, atol=1e-9)
    assert held >= 3  # about 4 % of random targets on this arm


@pytest.mark.parametrize("name", ["iiwa14", "pa10", "iiwa14_drake.urdf"])
def test_turn_filter_never_rejects_a_turn_that_decodes(name):
    """The elbow-circle scan skips a turn when the closed-form test of joints 2 and 6
    (kernel._turn_filter) says no branch can be inside the limits: it must be a necessary
    condition. Every turn that _best_branch decodes inside the limits passes it, for full poses
    and position targets (a wrist on the sphere around the tip), on a grid of turns."""
    r = robot(name)
    k = cp.IKSolver(r, backend="closed_form")._kernel
    G, L = k.G, k.L
    S, r1, r2 = G[0], np.linalg.norm(G[1]), np.linalg.norm(G[2])
    rng = np.random.default_rng(5)
    out = np.empty(27)
    decoded = rejected = 0
    for t, M in enumerate(_poses(r, 60, 9)):
        p, R = M.translation.copy(), np.ascontiguousarray(M.rotation)
        full = t % 2 == 0
        if full:
            W = p + R @ G[16]
        else:
            d = rng.normal(size=3)
            W = p + np.linalg.norm(G[17]) * d / np.linalg.norm(d)
        z = W - S
        dd = np.linalg.norm(z)
        z = z / dd
        ok, j4a, j4b = sk._joint4(dd, G, L)
        if not ok or not abs(r1 - r2) < dd < r1 + r2:
            continue
        h = (r1 * r1 - r2 * r2 + dd * dd) / (2 * dd)
        e = np.cross(z, rng.normal(size=3))
        E = S + h * z + np.sqrt(max(r1 * r1 - h * h, 0.0)) * e / np.linalg.norm(e)
        args = (tuple(E), tuple(W), tuple(R.ravel()), tuple(p), full, tuple(z))
        fa = sk._turn_filter(*args, j4a, G, L)
        fb = sk._turn_filter(*args, j4b, G, L)
        for psi in np.linspace(-np.pi, np.pi, 181):
            Rz = np.array(sk._rodrigues(tuple(z), psi)).reshape(3, 3)
            Er = tuple(S + Rz @ (E - S))
            found = sk._best_branch(Er, tuple(W), tuple(R.ravel()), tuple(p), full, j4a, j4b,
                                    G, L, False, out) < np.inf
            passes = (sk._turn_may_fit(fa, np.cos(psi), np.sin(psi))
                      or sk._turn_may_fit(fb, np.cos(psi), np.sin(psi)))
            assert passes or not found, (t, psi)
            decoded += found
            rejected += not passes
    assert decoded > 0 and rejected > 0  # both sides of the test are exercised


@pytest.mark.parametrize("name", ["pa10", "iiwa14", "iiwa14_drake.urdf"])
def test_batch_fk_applies_the_frame_as_pinocchio_does(name):
    """The batch confirms each pose by ``pin.forwardKinematics`` of the frame's parent joint and
    the frame's fixed placement (confirm_joint_frames): the same errors as Pinocchio's own frame
    placement (framesForwardKinematics), including a frame offset from its joint, and a row
    whose code is not FOUND is left alone."""
    r = robot(name)
    k = cp.IKSolver(r, backend="closed_form")._kernel
    rng = np.random.default_rng(3)
    Q = np.array([r.random_configuration(rng) for _ in range(50)])
    n = len(Q)
    P, Rs = rng.normal(size=(n, 3)), np.array([pin.exp3(rng.normal(size=3)) for _ in range(n)])
    J = k.fk_joint_frames(Q)
    codes = np.full(n, sk.FOUND)
    codes[7] = sk.LIMITS
    pos, rot, ok = np.full(n, -1.0), np.full(n, -1.0), np.zeros(n, dtype=bool)
    sk.confirm_joint_frames(J, k.frame_in_joint, 0, codes, P, Rs, 1e-6, 1e-6, pos, rot, ok)
    d = r.model.createData()
    for i, q in enumerate(Q):
        if i == 7:
            assert pos[i] == rot[i] == -1.0
            continue
        pin.framesForwardKinematics(r.model, d, q)
        M = d.oMf[r.ee_frame_id]
        assert abs(pos[i] - np.linalg.norm(M.translation - P[i])) < 1e-12
        assert abs(rot[i] - np.linalg.norm(pin.log3(M.rotation.T @ Rs[i]))) < 1e-9
    # The poses themselves, confirmed.
    Ms = [r.ee_pose(q) for q in Q]
    P2, R2 = np.array([M.translation for M in Ms]), np.array([M.rotation for M in Ms])
    sk.confirm_joint_frames(J, k.frame_in_joint, 0, codes, P2, R2, 1e-9, 1e-9, pos, rot, ok)
    assert ok.sum() == n - 1 and not ok[7]


@pytest.mark.parametrize("axes", [((0, 0, 1), (0, 1, 0), (0, 0, 1)),  # z-y-z: the closed pair
                                  ((0, 0, 1), (0, 1, 0), (1, 0, 0)),  # z-y-x: two splits
                                  ((1, 0, 0), (0, 0.6, 0.8), (1, 0, 0))])
def test_both_davenport_splits_rebuild_the_rotation(axes):
    """The second split of proper Euler axes comes from the first, (a + pi, -b, c + pi), without
    trigonometry; both splits rebuild the rotation, for those axes as for general ones."""
    w1, w2, w3 = (tuple(np.asarray(w, dtype=float)) for w in axes)
    x3 = tuple(cp.geometry.perpendicular(np.array(w3)))
    rng = np.random.default_rng(21)

    def rot(w, a):
        return np.array(sk._rodrigues(w, a)).reshape(3, 3)

    n = 0
    for _ in range(300):
        R = rot(w1, rng.uniform(-np.pi, np.pi)) @ rot(w2, rng.uniform(-np.pi, np.pi)) \
            @ rot(w3, rng.uniform(-np.pi, np.pi))
        ok, s1, s2 = sk._split(tuple(R.ravel()), w1, w2, w3, x3, 1e-12)
        if not ok:
            continue
        n += 1
        for a, b, c in (s1, s2):
            np.testing.assert_allclose(rot(w1, a) @ rot(w2, b) @ rot(w3, c), R, atol=1e-12)
        assert not np.allclose(s1, s2)  # two distinct solutions
        # The second split as the general formula computes it, up to 2 pi.
        mid = sk._middle(tuple(R.ravel()), w1, w2, w3)
        ok2, g2 = sk._split1(w1, w2, w3, x3, tuple(R @ w3), tuple(R @ x3), mid[2], 1e-12)
        assert ok2
        np.testing.assert_allclose(np.angle(np.exp(1j * (np.array(g2) - s2))), 0.0, atol=1e-9)
    assert n > 250
