"""A 6R chain solved from its tip: a spherical shoulder is the reversed chain's spherical wrist.

With the product of exponentials :math:`T = E_1(q_1) \\cdots E_6(q_6)\\,M`,

.. math::

    T^{-1} = M^{-1} E_6(-q_6) \\cdots E_1(-q_1)
           = E'_6(-q_6) \\cdots E'_1(-q_1)\\,M^{-1},
    \\qquad E'_i = M^{-1} E_i M,

and :math:`E'_i` is the exponential of joint ``i``'s twist moved by :math:`M^{-1}`: axis
:math:`R_M^T w_i`, point :math:`M^{-1} r_i`. So the reversed chain (axes 6 to 1, tip
:math:`M^{-1}`) reaches :math:`T^{-1}` at angles :math:`(-q_6, \\ldots, -q_1)`. Centauro's arm
(axes 1-3 meeting at the shoulder, axes 5 and 6 meeting) is, reversed, a spherical wrist with
meeting shoulder axes: every solution in closed form (:mod:`catenary_pin.decode.six_r` and its
compiled twin), mapped back.
"""

from __future__ import annotations

import numpy as np

from catenary_pin.decode.screw import ScrewChain
from catenary_pin.decode.six_r import SixRSolver, wrap


def reversed_chain(chain: ScrewChain) -> ScrewChain:
    """The chain read from its tip (see the module docstring): axes, points and tip moved by
    :math:`M^{-1}`, joints in reverse order."""
    m_inv = np.linalg.inv(chain.tip)
    rot = chain.tip[:3, :3]
    return ScrewChain((chain.axes @ rot)[::-1], (chain.points @ rot + m_inv[:3, 3])[::-1],
                      chain.revolute[::-1], m_inv, tuple(chain.joints)[::-1])


def _inverse(targets: np.ndarray) -> np.ndarray:
    """Rigid inverses of placements (m, 4, 4)."""
    out = np.zeros_like(targets)
    rt = np.swapaxes(targets[:, :3, :3], -1, -2)
    out[:, :3, :3] = rt
    out[:, :3, 3] = -np.einsum("kij,kj->ki", rt, targets[:, :3, 3])
    out[:, 3, 3] = 1.0
    return out


class ReversedSixRSolver:
    """Every closed-form solution of a 6R chain whose reversed chain has one (axes 1-3 meeting).

    Same interface as :class:`catenary_pin.decode.paired_6r.PairedSixRSolver`: ``solve_many``
    takes (m, 4, 4) placements and returns ``m`` arrays (k_i, 6) of the chain's own angles.
    Raises ``UnsupportedStructureError`` (from :class:`~catenary_pin.decode.six_r.SixRSolver`)
    when the reversed chain has no closed form either.
    """

    kind = "reversed"

    def __init__(self, chain: ScrewChain, tol: float = 1e-9):
        from catenary_pin.decode.six_r_kernel import SixRKernel

        self.chain = chain
        self.reversed = SixRSolver(reversed_chain(chain), tol=tol)
        self.defect = self.reversed.defect
        self.kernel = SixRKernel(self.reversed, rotation_tol=1e-9)

    def solve_many(self, targets: np.ndarray, unique: bool = True) -> list[np.ndarray]:
        """All solutions, one array (k_i, 6) per target (m, 4, 4), each FK-verified (on the
        reversed chain, the same map); ``unique`` is accepted for the interface (the closed
        form's solutions are distinct already)."""
        inv = _inverse(np.asarray(targets, dtype=float))
        out = []
        for t in inv:
            m = self.kernel.solve_into(np.ascontiguousarray(t[:3, 3]),
                                       np.ascontiguousarray(t[:3, :3]))
            s = self.kernel.q[:m] if m >= 0 else self.reversed.solve(t)
            out.append(wrap(-s[:, ::-1]))
        return out

    def solve(self, target: np.ndarray) -> np.ndarray:
        """All solutions (k, 6) of one target (4, 4)."""
        return self.solve_many(np.asarray(target, dtype=float)[None])[0]
