"""Obstacles and the paper's local collision constraints (Section 3.2), on coal's GJK distances.

* :mod:`~catenary_pin.obstacles.shapes`: :class:`Box`, :class:`Sphere`, :class:`Capsule`,
  :class:`ConvexMesh` in world coordinates, each with its coal geometry.
* :mod:`~catenary_pin.obstacles.distance`: capsule-around-a-link to obstacle distances and
  witness points (:func:`link_distance`, :func:`min_distance`).
* :mod:`~catenary_pin.obstacles.local`: the balls and separating planes of eqs. (33)-(48) that keep
  the next node problem convex and collision-free (:func:`local_constraints`).
* :mod:`~catenary_pin.obstacles.repair`: the same from a configuration that may collide
  (:func:`separating_constraints`), for single-query solves.
* :mod:`~catenary_pin.obstacles.capsules`: a capsule chain against the obstacles with reused coal
  objects (:class:`CapsuleChain`), the collision check of ``IKSolver(obstacles=...)``.
* :mod:`~catenary_pin.obstacles.search`: the exact elbow-circle search (:func:`search_circle`).
* :mod:`~catenary_pin.obstacles.certify`: the URDF's collision geometry as a second check
  (:class:`UrdfCertifier`).
* :mod:`~catenary_pin.obstacles.robot_geometry`: the URDF's collision geometry (meshes as convex
  hulls) against obstacles and itself (:class:`RobotGeometry`), the model of
  ``IKSolver(obstacles=..., geometry="urdf")``; :mod:`~catenary_pin.obstacles.elbow_geometry`:
  that geometry along the S-R-S elbow circle, with its Lipschitz bound.
* :mod:`~catenary_pin.obstacles.scene`: scenes as JSON files (:func:`load_scene`).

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
from catenary_pin.obstacles.capsules import CapsuleChain, Clearance
from catenary_pin.obstacles.certify import UrdfCertifier, UrdfClearance
from catenary_pin.obstacles.distance import Witness, link_distance, min_distance
from catenary_pin.obstacles.local import LocalConstraints, local_constraints
from catenary_pin.obstacles.repair import separating_constraints
from catenary_pin.obstacles.robot_geometry import GeometryClearance, RobotGeometry
from catenary_pin.obstacles.scene import Pose, Scene, load_path, load_scene, save_scene
from catenary_pin.obstacles.search import CircleSearch, search_circle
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
    "CapsuleChain",
    "CircleSearch",
    "Clearance",
    "ConvexMesh",
    "GeometryClearance",
    "HalfSpace",
    "LocalConstraints",
    "Obstacle",
    "Pose",
    "RobotGeometry",
    "Scene",
    "Sphere",
    "UrdfCertifier",
    "UrdfClearance",
    "Witness",
    "box_2d",
    "halfplane",
    "halfspace_from_dict",
    "halfspace_violation",
    "link_distance",
    "load_path",
    "load_scene",
    "local_constraints",
    "min_distance",
    "obstacle_from_dict",
    "save_scene",
    "search_circle",
    "separating_constraints",
]
