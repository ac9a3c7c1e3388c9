"""Linear fields on the nodes: each contributes an (m, dim) block of cost coefficients.

A field :math:`c_i` on node :math:`p_i` adds :math:`c_i^\\top p_i` to the cost: the node is pulled
along :math:`-c_i`, as the paper's :math:`(\\cos\\theta, \\sin\\theta)` pulls the planar chain.
"""

from __future__ import annotations

import math

import numpy as np

from catenary_pin.errors import InvalidArgumentError
from catenary_pin.geometry import perpendicular, sphere_circle, unit
from catenary_pin.validate import as_field, real_array


def common_field(m: int, vector: np.ndarray) -> np.ndarray:
    """The same field on every node ((1) and (5) with :math:`c_i = c`); a per-node field
    ``(M, d)`` (Remark 1) gives its first ``m`` rows."""
    v = np.asarray(vector, dtype=float)
    if v.ndim == 2:
        return v[:m].copy()
    return np.tile(v, (m, 1))


def as_node_field(value, name: str, dim: int, n_nodes: int, free) -> np.ndarray:
    """A field as given to a solve: one vector (the common field), or (Remark 1) an array with
    one row per node of ``robot.nodes(q)``, each the field on that node.

    Rows of nodes that a solve holds are ignored there. When the rows of the nodes ``free``
    (those no solve of this robot holds) are all equal, the common field of that row is returned,
    so that equal rows give exactly the single-field answer (closed forms included); otherwise the
    ``(n_nodes, dim)`` array. A field that is zero on every free node is refused."""
    arr = real_array(value, name, "field")
    if arr.ndim < 2:
        return as_field(value, name, dim)
    if arr.shape != (n_nodes, dim):
        raise InvalidArgumentError(name, f"expected a {dim}-vector or one row per node, shape "
                                   f"({n_nodes}, {dim}), got {arr.shape}")
    arr = np.array(arr, dtype=float)
    if not np.all(np.isfinite(arr)):
        raise InvalidArgumentError(name, "contains NaN or infinite values")
    rows = arr[list(free)]
    if not np.any(rows):
        raise InvalidArgumentError(name, "is zero on every free node: the node problem has no "
                                   "unique optimum")
    if np.all(rows == rows[0]):
        return rows[0].copy()
    return arr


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
    dist = math.sqrt(float(z @ z))
    if m == 4 and dist > 1e-12:  # the position S-R-S chain's case, on its compiled path
        out[1] = z / dist
        out[2] = -out[1]
        return out
    pull = -np.asarray(common, dtype=float)
    p = unit(z) if dist > 1e-12 else perpendicular(common if np.any(common) else np.eye(d)[0])
    if m == 4:  # no node between the second and the last but one: no h
        out[1], out[2] = p, -p
        return out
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


def pull_direction(field: np.ndarray, free) -> np.ndarray:
    """One vector that stands for a field in the auxiliary forces' construction: the common
    field itself, or the first free node's row when the rows of the free nodes are all equal
    (so that equal rows give exactly the common-field forces), else their mean."""
    f = np.asarray(field, dtype=float)
    if f.ndim == 1:
        return f
    rows = f[list(free)] if len(free) else f
    if np.all(rows == rows[0]):
        return rows[0].copy()
    return rows.mean(axis=0)


def segment_forces(m: int, held: dict[int, np.ndarray], common: np.ndarray,
                   lengths: np.ndarray, remark2: bool = False) -> np.ndarray:
    """Proposition 4's forces (and with ``remark2`` Remark 2's pair) on each stretch of free
    nodes between two consecutive held nodes, as :func:`auxiliary_forces` puts them on the whole
    chain between the base and the target.

    ``held`` maps node indices to points (the base, the target and every held intermediate
    node). A stretch of one free node gets the corner force, of two or more ``p`` / ``-p`` on its
    first and last free node and ``h`` between; a single link between two held nodes gets
    nothing (its length is the distance of its ends).
    """
    keys = sorted(held)
    d = len(held[keys[0]])
    out = np.zeros((m, d))
    lengths = np.asarray(lengths, dtype=float)
    for a, b in zip(keys[:-1], keys[1:], strict=True):
        if b - a < 2:
            continue
        A, B = np.asarray(held[a], dtype=float), np.asarray(held[b], dtype=float)
        n = b - a + 1
        out[a:b + 1] += auxiliary_forces(n, A, B, common, lengths[a:b])
        if remark2 and n >= 6:
            out[a:b + 1] += remark2_forces(n, A, B)
    return out
