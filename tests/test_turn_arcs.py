"""The whole-circle certificates that end the elbow scan and the limit-boundary search early
(:func:`catenary_pin.decode.scan.any_turn_may_fit`,
:func:`catenary_pin.decode.boundary._may_accept`) never reject a turn that the per-turn tests
accept, and leave the searches' answers unchanged."""

from __future__ import annotations

import math

import numpy as np
import pytest

import catenary_pin as cp
from catenary_pin.decode import boundary as bd
from catenary_pin.decode.branches import _joint4
from catenary_pin.decode.compiled import LIMITS
from catenary_pin.decode.pose import solve_pose
from catenary_pin.decode.scan import (
    _arcs,
    _arcs_meet,
    _turn_filter,
    _turn_may_fit,
    _turn_terms,
    any_turn_may_fit,
)
from catenary_pin.ik.batch import _kernel_of

TURNS = np.radians(np.arange(-180.0, 180.0, 0.25))


def _in_arcs(arcs, psi):
    n, s1, l1, s2, l2 = arcs
    if n != 2:
        return n == 1
    return _arcs_meet(s1, l1, psi, 0.0) or _arcs_meet(s2, l2, psi, 0.0)


def test_arcs_hold_exactly_the_turns_inside_the_interval():
    rng = np.random.default_rng(3)
    for _ in range(300):
        k0, k1, k2 = rng.normal(size=3) * rng.choice([1e-3, 1.0, 10.0])
        lo = rng.normal()
        hi = lo + abs(rng.normal()) * rng.choice([0.0, 0.1, 1.0])
        A = rng.choice([0.0, 1e-6, 0.1])
        t = (k0, k1, k2, lo, hi, 1e-6 * (abs(lo) + abs(hi) + abs(k0) + abs(k1) + abs(k2)),
             abs(rng.normal()) + 0.1)
        arcs = _arcs(t, A)
        amp = math.hypot(k1, k2)
        for psi in TURNS:
            v = k0 + k1 * math.cos(psi) + k2 * math.sin(psi)
            inside = t[3] - t[5] - A * t[6] <= v <= t[4] + t[5] + A * t[6]
            if inside:
                assert _in_arcs(arcs, psi), (t, A, psi)
            # well outside (by more than the widening): not in an arc either
            gap = max(t[3] - t[5] - A * t[6] - v, v - t[4] - t[5] - A * t[6])
            if gap > 1e-3 * (amp + 1.0):
                assert not _in_arcs(arcs, psi), (t, A, psi)


def _rejected_rows(name, n, seed):
    """Map-like poses of ``name`` whose field's elbow decodes outside the limits (the scan's
    and the boundary search's input), with the kernel's constants."""
    robot = cp.load_robot(name)
    kernel, _, _ = _kernel_of(robot, None)
    G, L = kernel.with_field(np.array([0.0, 0.0, -1.0])), kernel.L
    rng = np.random.default_rng(seed)
    out = np.empty(13)
    rows = []
    while len(rows) < n:
        M = robot.ee_pose(robot.random_configuration(rng))
        p = M.translation + rng.normal(scale=0.15 * robot.reach, size=3)
        R = _random_rotation(rng)
        code, _ = solve_pose(p, R, G, L, out)
        if code == LIMITS:
            rows.append((p, R, out.copy()))
    return G, L, rows


def _random_rotation(rng):
    q, r = np.linalg.qr(rng.normal(size=(3, 3)))
    q = q * np.sign(np.diag(r))
    return q if np.linalg.det(q) > 0 else -q


def _frame_of(G, L, R, out):
    S = G[0]
    E, W = tuple(out[7:10]), tuple(out[10:13])
    sw = np.asarray(W) - S
    d = float(np.linalg.norm(sw))
    ok, j4a, j4b = _joint4(d, G, L)
    return ok, E, W, tuple(R.ravel()), tuple(sw / d), j4a, j4b


@pytest.mark.parametrize("name", ["pa10", "iiwa14"])
def test_scan_certificate_rejects_only_turns_the_filter_rejects(name):
    G, L, rows = _rejected_rows(name, 150, 11)
    certified = 0
    for _, R, out in rows:
        ok, E, W, Rt, z, j4a, j4b = _frame_of(G, L, R, out)
        if not ok:
            continue
        fa = _turn_filter(E, W, Rt, W, True, z, j4a, G, L)
        fb = _turn_filter(E, W, Rt, W, True, z, j4b, G, L)
        may = any_turn_may_fit(fa, 0.0) or any_turn_may_fit(fb, 0.0)
        certified += not may
        if not may:
            for psi in TURNS:
                c, s = math.cos(psi), math.sin(psi)
                assert not (_turn_may_fit(fa, c, s) or _turn_may_fit(fb, c, s)), psi
    assert certified > 0  # the certificate does settle rows (what it is for)


@pytest.mark.parametrize("name", ["pa10", "iiwa14"])
def test_boundary_certificate_keeps_the_search_answer(name, monkeypatch):
    """Where the certificate says LIMITS, the exact v(psi) exceeds ACCEPT on a dense grid; and
    the search without the certificate (its Python body over the compiled helpers) gives the
    compiled search's code, turn and angles on every row."""
    G, L, rows = _rejected_rows(name, 120, 12)
    may_accept = bd._may_accept  # the compiled certificate
    compiled = []
    for _, R, out in rows:
        o = out.copy()
        compiled.append((bd.boundary_pose(R, G, L, o), o[:7].copy()))
    monkeypatch.setattr(bd, "_may_accept", lambda f, x4, L: True)  # the py_func's global
    ang = np.empty(7)
    certified = 0
    for (_, R, out), ((code, psi), q) in zip(rows, compiled, strict=True):
        ok, E, W, Rt, z, j4a, j4b = _frame_of(G, L, R, out)
        if not ok:
            continue
        fa = _turn_terms(E, W, Rt, W, True, z, j4a, G, L)
        fb = _turn_terms(E, W, Rt, W, True, z, j4b, G, L)
        o = out.copy()
        assert bd.limit_boundary.py_func(E, W, Rt, z, j4a, j4b, W, G, L, o) == (code, psi)
        if code != LIMITS:
            np.testing.assert_array_equal(o[:7], q)
        if not (may_accept(fa, j4a[0], L) or may_accept(fb, j4b[0], L)):
            certified += 1
            for p in TURNS:
                assert bd._score(p, E, W, Rt, z, j4a, j4b, fa, fb, G, L, ang,
                                 math.inf) > bd.ACCEPT
    assert certified > 0
