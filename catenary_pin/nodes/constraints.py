"""Convex constraints on the nodes: workspace half-spaces (Section 3.1, eq. (30)-(31)).

One type, :class:`HalfSpace`, everywhere: options, scenarios, trackers. The node problems read
them stacked (:func:`stack_halfspaces`) into fixed-size parameter slots.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from catenary_pin.errors import InvalidArgumentError
from catenary_pin.validate import as_array, as_points, embed3, frozen

#: Ball radius of a node that no obstacle constrains (finite so that solvers accept it).
INACTIVE_RADIUS = 1e6
#: Offset of an unused plane slot: the normal is zero, so the slot reads ``0 <= 1``.
INACTIVE_OFFSET = 1.0


@dataclass(frozen=True, eq=False)
class HalfSpace:
    r"""The set :math:`\{x : n^\top x \le o\}`, with ``normal`` scaled to unit length.

    A 2-D normal describes a half-plane (the paper's (30)); applied to 3-D points it is the vertical
    half-space ``(n_x, n_y, 0)``. A 3-D normal applied to 2-D points reads them as ``(x, y, 0)``.
    """

    normal: NDArray[np.float64]
    offset: float

    def __post_init__(self) -> None:
        n = as_array(self.normal, "normal", (None,))
        if n.shape[0] not in (2, 3):
            raise InvalidArgumentError("normal", f"must have 2 or 3 components, got {n.shape[0]}")
        if isinstance(self.offset, bool):
            raise InvalidArgumentError("offset", "expected a number, got a bool")
        try:
            o = float(self.offset)
        except (TypeError, ValueError, OverflowError):
            problem = f"expected a number, got {self.offset!r}"
            raise InvalidArgumentError("offset", problem) from None
        if not math.isfinite(o):
            raise InvalidArgumentError("offset", "must be finite")
        norm = float(np.linalg.norm(n))
        if norm < 1e-12:
            raise InvalidArgumentError("normal", "is (numerically) zero")
        object.__setattr__(self, "normal", frozen(n / norm))
        object.__setattr__(self, "offset", o / norm)

    @property
    def dim(self) -> int:
        return int(self.normal.shape[0])

    def values(self, points: ArrayLike) -> NDArray[np.float64] | float:
        r""":math:`n^\top p - o` for one point ``(dim,)`` or many ``(k, dim)`` (<= 0 inside)."""
        p = np.asarray(points, dtype=float)
        single = p.ndim == 1
        p2 = as_points(p[None, :] if single else p, "points")
        n = self.normal
        if p2.shape[1] != n.shape[0]:
            # Pad the shorter side with zeros: planar points sit at z = 0, half-planes are vertical.
            p2, n = embed3(p2), embed3(n)
        v = p2 @ n - self.offset
        return float(v[0]) if single else v

    def contains(self, points: ArrayLike, tol: float = 0.0) -> NDArray[np.bool_] | bool:
        r"""Whether :math:`n^\top p \le o + tol` (a bool, or a bool array for ``(k, dim)``)."""
        v = self.values(points)
        return bool(v <= tol) if isinstance(v, float) else v <= tol

    def to_dict(self) -> dict[str, Any]:
        return {"type": "halfspace", "normal": self.normal.tolist(), "offset": self.offset}

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, HalfSpace):
            return NotImplemented
        return self.to_dict() == other.to_dict()

    def __hash__(self) -> int:
        return hash(repr(self.to_dict()))


def halfplane(a: float, b: float, c: float) -> HalfSpace:
    r"""The paper's (30): :math:`\{(x, y) : a x + b y + c \le 0\}` as a normalised half-space."""
    return HalfSpace([a, b], -c)


def halfspace_from_dict(data: dict[str, Any]) -> HalfSpace:
    try:
        return HalfSpace(data["normal"], data["offset"])
    except (KeyError, TypeError):
        raise InvalidArgumentError("data", "expected {'normal': [...], 'offset': o}") from None


def halfspace_violation(nodes: ArrayLike, halfspaces: Iterable[HalfSpace]) -> float:
    r""":math:`\max_{i,j} (n_j^\top p_i - o_j)`: <= 0 when every node is in every half-space.

    Since the admissible region (30) is convex, nodes inside it keep the whole links inside
    (constraint (31)); ``-inf`` when there are no half-spaces.
    """
    P = as_points(nodes, "nodes")
    worst = -math.inf
    for h in halfspaces:
        if not isinstance(h, HalfSpace):
            raise InvalidArgumentError("halfspaces", f"expected HalfSpace, got {type(h).__name__}")
        worst = max(worst, float(np.max(h.values(P))))
    return worst



def as_halfspaces(value) -> tuple[HalfSpace, ...]:
    """Half-spaces from :class:`HalfSpace` objects or ``(normal, offset)`` pairs, each meaning
    ``normal . x <= offset``; the error names the entry that is wrong."""
    if value is None:
        return ()
    if isinstance(value, HalfSpace) or (hasattr(value, "normal") and hasattr(value, "offset")):
        raise InvalidArgumentError("halfspaces", "expected a list of half-spaces, got one "
                                   "half-space (wrap it in a list)")
    if isinstance(value, (str, bytes)) or not hasattr(value, "__iter__"):
        raise InvalidArgumentError("halfspaces", f"expected a list of (normal, offset), got "
                                   f"{type(value).__name__}")
    out = []
    for k, h in enumerate(value):
        if isinstance(h, HalfSpace):
            out.append(h)
            continue
        if hasattr(h, "normal") and hasattr(h, "offset"):
            n, o = h.normal, h.offset
        else:
            try:
                n, o = h
            except (TypeError, ValueError, OverflowError):
                raise InvalidArgumentError(f"halfspaces[{k}]",
                                           "expected (normal, offset)") from None
        try:
            out.append(HalfSpace(n, o))
        except InvalidArgumentError as e:
            raise InvalidArgumentError(f"halfspaces[{k}].{e.argument}", e.problem) from None
    return tuple(out)


def stack_halfspaces(halfspaces) -> tuple[np.ndarray, np.ndarray]:
    """Normals ``(k, 3)`` (2-D normals padded with a zero) and offsets ``(k,)``."""
    normals = np.zeros((len(halfspaces), 3))
    for i, h in enumerate(halfspaces):
        normals[i, : h.dim] = h.normal
    return normals, np.array([h.offset for h in halfspaces], dtype=float)


def slot_violation(P: np.ndarray, hs=None, local=None) -> float:
    """Largest violation by the free nodes ``P`` of the stacked half-spaces ``hs = (A, h)`` and of
    the local slots ``local = (centres, radii, normals, offsets)``; at most 0 when all hold."""
    worst = -np.inf
    if hs is not None and len(hs[1]):
        worst = max(worst, float(np.max(P @ hs[0].T - hs[1])))
    if local is not None:
        centres, radii, normals, offsets = local
        d = np.linalg.norm(P - centres, axis=1) - radii
        planes = np.einsum("nkd,nd->nk", normals, P) - offsets
        worst = max(worst, float(np.max(d)), float(np.max(planes)))
    return worst
