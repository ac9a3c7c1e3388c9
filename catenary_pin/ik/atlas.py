"""Attitudes that reach near a point inside the joint limits: a position target's first guesses.

A position target leaves the tool's attitude free. The 6R and searched arms try sampled
attitudes one after the other, each a full pose solved exactly (:mod:`catenary_pin.ik.six_r`),
until two of them have a solution inside the limits. The lattice of attitudes knows nothing of
the arm: on arms with tight limits most of its attitudes have no solution inside them at a given
point (Romeo and Centauro ended two position targets in three in the Gauss-Newton repair).

The atlas holds the tip poses of ``n`` configurations drawn inside the limits once, from a fixed
seed. The attitudes of the ``k`` whose tips lie nearest the target come right after the
reference's own attitude: each is an attitude that the arm holds inside its limits a few
centimetres away, and mostly holds at the target too. The compiled position scan
(:func:`catenary_pin.decode.searched_pose.solve_position_w`) picks the same ``k``, in the same
order (squared distances, ties to the lower index), from the same arrays.
"""

from __future__ import annotations

import numpy as np

#: Configurations drawn, attitudes taken per target, and the seed.
SIZE, NEAREST, SEED = 1024, 6, 20261225


class Atlas:
    """Tip positions ``tips`` (n, 3) and rotations ``rotations`` (n, 3, 3) of ``n``
    configurations drawn uniformly inside ``[lo, hi]`` (a turn's infinite limits as
    ``[-pi, pi]``) of ``chain`` (a :class:`~catenary_pin.decode.screw.ScrewChain` whose tip is
    the frame solved)."""

    def __init__(self, chain, lo, hi, n: int = SIZE, k: int = NEAREST, seed: int = SEED):
        lo = np.where(np.isfinite(lo), lo, -np.pi)
        hi = np.where(np.isfinite(hi), hi, np.pi)
        a = np.random.default_rng(seed).uniform(lo, hi, size=(n, chain.n))
        T = chain.fk_many(a)
        self.tips = np.ascontiguousarray(T[:, :3, 3])
        self.rotations = np.ascontiguousarray(T[:, :3, :3])
        self.k = min(int(k), n)

    def nearest(self, position) -> np.ndarray:
        """Indices of the ``k`` tips nearest ``position``, nearest first (ties: lower index)."""
        d = self.tips - np.asarray(position, dtype=float)
        d2 = d[:, 0] * d[:, 0] + d[:, 1] * d[:, 1] + d[:, 2] * d[:, 2]
        return np.argsort(d2, kind="stable")[:self.k]

    def attitudes(self, position) -> np.ndarray:
        """The attitudes (k, 3, 3) of the ``k`` tips nearest ``position``, nearest first."""
        return self.rotations[self.nearest(position)]

    def packed(self) -> np.ndarray:
        """``n``, ``k``, the tips and the rotations (row-major) in one array, as the compiled
        position scan reads them."""
        n = len(self.tips)
        return np.concatenate([[n, self.k], self.tips.ravel(), self.rotations.reshape(n, 9)
                               .ravel()])
