"""The full-pose S-R-S node problem in closed form: the field's elbow on its circle."""

from __future__ import annotations

import numpy as np

from catenary_pin.geometry import perpendicular, sphere_circle
from catenary_pin.nodes.shape import NodeSolution


def elbow_closed_form(S, W, lengths, field, prev_elbow=None) -> NodeSolution:
    """The full-pose S-R-S node problem without a convex solver.

    With S and W held, the admissible elbows form the circle where the spheres
    :math:`|E - S| = r_1` and :math:`|W - E| = r_2` meet (:func:`~catenary_pin.geometry.
    sphere_circle`): centre :math:`S + h z`, radius :math:`\\rho`. The minimiser of the linear
    field :math:`c^\\top E` over it is :math:`S + h z - \\rho\\,c_\\perp/|c_\\perp|`, with
    :math:`c_\\perp` the part of :math:`c` orthogonal to :math:`z` (the point the convex problem
    reaches once the auxiliary force has made it admissible). A field parallel to :math:`z` leaves
    the elbow undetermined: it keeps the previous elbow's direction.

    A node-specific field (Remark 1, one row per node S, E, W, ...) acts here through the elbow's
    row only: S and W are held, so the cost is :math:`c_E^\top E` exactly.
    """
    r1, r2 = float(lengths[0]), float(lengths[1])
    c = np.asarray(field, dtype=float)
    if c.ndim == 2:
        c = c[1]
    d = float(np.linalg.norm(W - S))
    if d < 1e-12 and abs(r1 - r2) <= 1e-12 * max(r1, 1.0):
        # Wrist on the shoulder with equal links: the arm folds; the field picks the elbow.
        u = -c / np.linalg.norm(c) if np.linalg.norm(c) > 0 else np.array([0.0, 0.0, 1.0])
        E = S + r1 * u
        return NodeSolution("optimal", np.array([S, E, W]), np.zeros(2), 0.0, float(c @ E), 0.0,
                            "closed_form")
    # A stretched or folded elbow lands a few ulps outside: on the boundary, not beyond it.
    circle = sphere_circle(S, W, r1, r2, slack=1e-12 * (r1 + r2))
    if circle is None:
        where = "beyond the reach" if d > r1 + r2 else "inside the unreachable inner region"
        return NodeSolution("infeasible", None, None, np.nan, np.nan, 0.0, "closed_form",
                            f"wrist {d:.6g} from the shoulder: {where} "
                            f"[{abs(r1 - r2):.6g}, {r1 + r2:.6g}]")
    centre, z, rho = circle
    cp_ = c - (c @ z) * z
    if np.linalg.norm(cp_) < 1e-12:
        # the previous elbow side, or the fixed rule of geometry.perpendicular
        cp_ = perpendicular(z) if prev_elbow is None else -perpendicular(z, prev_elbow - S)
    E = centre - rho * cp_ / np.linalg.norm(cp_)
    nodes = np.array([S, E, W])
    slack = np.array(lengths[:2]) - np.linalg.norm(np.diff(nodes, axis=0), axis=1)
    return NodeSolution("optimal", nodes, slack, 0.0, float(c @ E), 0.0, "closed_form")
