"""The cart's gravity modes (issue 13, item 5; paper Section 4.2.1, Figs. 20-21).

* With the floor on (the paper's (18), ``z_i >= 0``), every mode and concavity completes the 51
  steps from (30, 0, 10) to (20, 20, 30); ``--horizontal none --concavity up`` used to fail
  steps 11-20 as inadmissible (the chain resting on the floor).
* The horizontal field points from the cart towards the target in the arm's plane: ``forward``
  leans the arm towards the target (at the start and at (20, 20, 30) alike) and drags the cart
  towards the target, never past half way to the target's foot on the track, never to its track
  limit; ``backward`` leans it away and pushes the cart back. Qualitatively as in Fig. 20: the
  three modes order the lean and the cart forward > none > backward.
"""

from __future__ import annotations

import numpy as np
import pytest
from conftest import robot

from catenary_pin.track.cart import CART_TARGET, cart_shape, run_cart

MODES = ("forward", "none", "backward")


@pytest.fixture(scope="module")
def runs():
    return {(h, c): run_cart(horizontal=h, concavity=c) for h in MODES for c in ("up", "down")}


def _cart(step):
    return float(step["q"][0])


def _lean(step):
    nodes = np.asarray(step["nodes"])
    return cart_shape(nodes, [0.0, 0.0, 1.0], [0.0, 1.0, 0.0])["lean_towards_target"]


def test_every_mode_completes_with_the_floor(runs):
    for key, r in runs.items():
        assert r.ok and r.summary["failed"] == 0 and len(r.steps) == 51, (key, r.failure_message())
        assert np.allclose(r.steps[-1]["nodes"][-1], CART_TARGET, atol=1e-6), key
        # The floor holds on the node solution; FK nodes meet it within the error bound n * eps.
        assert min(np.asarray(s["nodes"])[:, 2].min() for s in r.steps) >= -7 * 8e-5, key


def test_none_up_is_stretched_on_the_floor_by_the_fallback(runs):
    """The steps that used to fail are settled by the admissibility fallback (cart held where the
    relaxed optimum puts it, then held nodes), not by dropping the floor."""
    r = runs["none", "up"]
    floor = [s for s in r.steps if np.isclose(np.asarray(s["nodes"])[1:-1, 2], 0.0,
                                              atol=1e-6).any()]
    assert floor, "the chain should rest on the floor for part of the path"


def test_forward_leans_towards_the_target(runs):
    for c in ("up", "down"):
        lean = {h: runs[h, c].summary["lean_towards_target"] for h in MODES}
        assert lean["forward"] > lean["none"] + 0.1 > lean["backward"] + 0.1, (c, lean)
        # Already at the start, where the old field (from the track's zero) pulled the arm away.
        start = {h: _lean(runs[h, c].steps[0]) for h in MODES}
        assert start["forward"] > max(start["none"], start["backward"]), (c, start)
        # Leaning forward: the joints are, on average, past the middle towards the target.
        assert lean["forward"] > 0.5, (c, lean)


def test_the_cart_moves_with_the_mode(runs):
    foot = CART_TARGET[0]  # the track point nearest to the target (20, 20, 30)
    for c in ("up", "down"):
        cart = {h: runs[h, c].summary["cart_position"] for h in MODES}
        assert cart["forward"] > cart["none"] > cart["backward"], (c, cart)
        fwd, none, back = (runs[h, c].steps for h in MODES)
        for f, n, b in zip(fwd, none, back, strict=True):
            x = float(f["target_position"][0])  # the target's foot on the track (y = 0 line)
            # Forward: ahead of the natural cart, at most half way to the target's foot.
            assert _cart(n) - 1e-6 <= _cart(f) <= _cart(n) + 0.5 * (x - _cart(n)) + 1e-6
            assert _cart(b) <= _cart(n) + 1e-6  # backward: behind it
            assert abs(_cart(f)) < 40 - 1  # never parked at the track limit
        assert _cart(fwd[-1]) < foot


def test_forward_fast_mode_and_no_floor_complete():
    for kw in ({"mode": "fast"}, {"floor": False}, {"concavity": "up", "mode": "fast"}):
        r = run_cart(horizontal="forward", **kw)
        assert r.ok, (kw, r.failure_message())


def test_horizontal_field_is_along_the_arm_plane():
    """In the arm's plane the horizontal field's direction is the plane's own horizontal axis
    (towards the target): ``cart_field`` of that axis, which the stage-2 problem reads."""
    from catenary_pin.ik.solver import IKSolver

    r = robot("cart9")
    fwd = IKSolver(r, horizontal="forward")
    back = IKSolver(r, horizontal="backward")
    u = np.array([0.0, 1.0, 0.0])
    assert fwd.cart_field(u) @ u < 0 < back.cart_field(u) @ u  # nodes pulled along minus it
    res = fwd.solve(CART_TARGET)
    assert res.success
    nodes = res.nodes
    d = nodes[-1] - nodes[0]
    d[2] = 0.0
    # Pulled towards the target: the joints' horizontal projections lie ahead of the cart.
    ahead = (nodes[1:-1] - nodes[0]) @ (d / np.linalg.norm(d))
    assert ahead.mean() > 0.5 * np.linalg.norm(d)
