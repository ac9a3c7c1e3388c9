"""Linear fields on the nodes: each contributes an (m, dim) block of cost coefficients.

A field :math:`c_i` on node :math:`p_i` adds :math:`c_i^\\top p_i` to the cost: the node is pulled
along :math:`-c_i`, as the paper's :math:`(\\cos\\theta, \\sin\\theta)` pulls the planar chain.
"""

from __future__ import annotations

import numpy as np

from catenary_pin.geometry import perpendicular, sphere_circle, unit


def common_field(m: int, vector: np.ndarray) -> np.ndarray:
    """The same field on every node ((1) and (5) with :math:`c_i = c`)."""
    return np.tile(np.asarray(vector, dtype=float), (m, 1))


def auxiliary_forces(m: int, base: np.ndarray, target: np.ndarray, common: np.ndarray,
                     lengths: np.ndarray) -> np.ndarray:
    r"""Proposition 4's forces: :math:`p` on the second node, :math:`-p` on the last but one and
    :math:`h \perp p` on the nodes between.

    :math:`p` is the unit vector from the base to the target, so the first and last links are
    pulled straight; :math:`h` (along the common pull's part orthogonal to :math:`p`, or any
    orthogonal direction when the pull is parallel to it) keeps the middle of the chain bowed,
    which the proposition needs (:math:`h \ne 0`). With a single free node (two links: a
    full-pose S-R-S arm, a 2-link planar arm) :math:`p` and :math:`-p` would cancel; the force is
    then the sum of the two links' outward normals at the admissible point on the field's side,
    which lies in the normal cone of the relaxed feasible set there, so that point is the optimum.
    """
    d = len(base)
    out = np.zeros((m, d))
    z = target - base
    dist = float(np.linalg.norm(z))
    pull = -np.asarray(common, dtype=float)
    p = unit(z) if dist > 1e-12 else perpendicular(common if np.any(common) else np.eye(d)[0])
    w = perpendicular(p, pull)
    if m == 3:
        # The admissible corner on the field's side of the circle |x - base| = r1, |x - t| = r2.
        r1, r2 = float(lengths[0]), float(lengths[1])
        circle = sphere_circle(base, target, r1, r2, clamp=True)
        centre, rho = (circle[0], circle[2]) if circle is not None else (base, 0.0)
        corner = centre + rho * w
        n1, n2 = unit(corner - base), unit(corner - target)
        out[1] = -unit(n1 + n2)
        return out
    out[1] += p
    out[m - 2] -= p
    out[2 : m - 2] -= 0.5 * w
    return out


def remark2_forces(m: int, base: np.ndarray, target: np.ndarray) -> np.ndarray:
    """Remark 2's extra pair on the third node and the third from the end (C and D of Fig. 6),
    for a long link that the first pair cannot stretch."""
    d = len(base)
    out = np.zeros((m, d))
    if m < 6:
        return out
    p = unit(target - base) if np.linalg.norm(target - base) > 1e-12 else np.eye(d)[0]
    out[2] += p
    out[m - 3] -= p
    return out
