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

from catenary_pin._lazy import lazy

_EXPORTS = {
    "Box": "catenary_pin.obstacles.shapes",
    "Capsule": "catenary_pin.obstacles.shapes",
    "CapsuleChain": "catenary_pin.obstacles.capsules",
    "CircleSearch": "catenary_pin.obstacles.search",
    "Clearance": "catenary_pin.obstacles.capsules",
    "ConvexMesh": "catenary_pin.obstacles.shapes",
    "GeometryClearance": "catenary_pin.obstacles.robot_geometry",
    "HalfSpace": "catenary_pin.nodes.constraints",
    "INACTIVE_OFFSET": "catenary_pin.nodes.constraints",
    "INACTIVE_RADIUS": "catenary_pin.nodes.constraints",
    "LocalConstraints": "catenary_pin.obstacles.local",
    "Obstacle": "catenary_pin.obstacles.shapes",
    "Pose": "catenary_pin.obstacles.scene",
    "RobotGeometry": "catenary_pin.obstacles.robot_geometry",
    "Scene": "catenary_pin.obstacles.scene",
    "Sphere": "catenary_pin.obstacles.shapes",
    "UrdfCertifier": "catenary_pin.obstacles.certify",
    "UrdfClearance": "catenary_pin.obstacles.certify",
    "Witness": "catenary_pin.obstacles.distance",
    "box_2d": "catenary_pin.obstacles.shapes",
    "halfplane": "catenary_pin.nodes.constraints",
    "halfspace_from_dict": "catenary_pin.nodes.constraints",
    "halfspace_violation": "catenary_pin.nodes.constraints",
    "link_distance": "catenary_pin.obstacles.distance",
    "load_path": "catenary_pin.obstacles.scene",
    "load_scene": "catenary_pin.obstacles.scene",
    "local_constraints": "catenary_pin.obstacles.local",
    "min_distance": "catenary_pin.obstacles.distance",
    "obstacle_from_dict": "catenary_pin.obstacles.shapes",
    "save_scene": "catenary_pin.obstacles.scene",
    "search_circle": "catenary_pin.obstacles.search",
    "separating_constraints": "catenary_pin.obstacles.repair",
}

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

__getattr__, __dir__ = lazy(__name__, _EXPORTS)
