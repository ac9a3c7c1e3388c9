"""Obstacles and the paper's local collision constraints (Section 3.2), on coal's GJK distances.

* :mod:`~catenary_pin.obstacles.shapes`: :class:`Box`, :class:`Sphere`, :class:`Capsule`,
  :class:`ConvexMesh` in world coordinates, each with its coal geometry.
* :mod:`~catenary_pin.obstacles.distance`: capsule-around-a-link to obstacle distances and
  witness points (:func:`link_distance`, :func:`min_distance`).
* :mod:`~catenary_pin.obstacles.local`: the balls and separating planes of eqs. (33)-(48) that keep
  the next node problem convex and collision-free (:func:`local_constraints`).

Workspace half-spaces are node constraints, not obstacles: :class:`HalfSpace` lives in
:mod:`catenary_pin.nodes.constraints` and is re-exported here for convenience.
"""

from catenary_pin.nodes.constraints import (
    INACTIVE_OFFSET,
    INACTIVE_RADIUS,
    HalfSpace,
    halfplane,
    halfspace_from_dict,
    halfspace_violation,
)
from catenary_pin.obstacles.distance import Witness, link_distance, min_distance
from catenary_pin.obstacles.local import LocalConstraints, local_constraints
from catenary_pin.obstacles.shapes import (
    Box,
    Capsule,
    ConvexMesh,
    Obstacle,
    Sphere,
    box_2d,
    obstacle_from_dict,
)

__all__ = [
    "INACTIVE_OFFSET",
    "INACTIVE_RADIUS",
    "Box",
    "Capsule",
    "ConvexMesh",
    "HalfSpace",
    "LocalConstraints",
    "Obstacle",
    "Sphere",
    "Witness",
    "box_2d",
    "halfplane",
    "halfspace_from_dict",
    "halfspace_violation",
    "link_distance",
    "local_constraints",
    "min_distance",
    "obstacle_from_dict",
]
