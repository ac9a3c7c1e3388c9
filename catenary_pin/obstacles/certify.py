"""A second check of a configuration with the URDF's own collision geometry (Pinocchio + coal).

The solver's collision model is the chain of capsules around the node segments; a URDF usually
describes the links by other shapes (cylinders, meshes). :class:`UrdfCertifier` loads the URDF's
``<collision>`` elements into a Pinocchio ``GeometryModel`` (the shapes are coal geometries),
places them by forward kinematics and measures each against every obstacle with coal's signed
distance: a configuration is certified when every one is clear. Capsules that contain the URDF
shapes make the two checks agree; thinner capsules let the certifier catch what they miss.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import coal
import numpy as np
import pinocchio as pin

from catenary_pin.errors import InvalidArgumentError
from catenary_pin.obstacles.distance import _obstacle_list
from catenary_pin.obstacles.shapes import Obstacle

__all__ = ["UrdfCertifier", "UrdfClearance"]


@dataclass(frozen=True)
class UrdfClearance:
    """Smallest signed distance of the URDF collision geometry to the obstacles: ``geometry``
    (the Pinocchio geometry name, e.g. ``link5_0``), ``link`` (its URDF link) and ``obstacle``
    (index) attain it; ``distance`` is ``inf`` without obstacles."""

    distance: float
    geometry: str
    link: str
    obstacle: int

    @property
    def clear(self) -> bool:
        return self.distance > 0.0


class UrdfCertifier:
    """The collision geometry of ``urdf`` on ``model`` (a Pinocchio model built from it), checked
    against ``obstacles``.

    Raises :class:`~catenary_pin.InvalidArgumentError` (argument ``certify``) when the URDF has no
    collision geometry or its meshes cannot be loaded."""

    def __init__(self, model: pin.Model, urdf: str | Path, obstacles: Sequence[Obstacle],
                 package_dirs: Sequence[str | Path] = ()):
        urdf = Path(urdf)
        dirs = [str(p) for p in package_dirs] + [str(urdf.parent), str(urdf.parent.parent)]
        try:
            geom = pin.buildGeomFromUrdf(model, str(urdf), pin.GeometryType.COLLISION,
                                         package_dirs=dirs)
        except (ValueError, RuntimeError, OSError) as e:
            raise InvalidArgumentError("certify", f"cannot load the collision geometry of "
                                       f"{urdf}: {e}") from None
        if geom.ngeoms == 0:
            raise InvalidArgumentError("certify", f"{urdf} has no <collision> geometry to "
                                       "certify with")
        self.model = model
        self.data = model.createData()
        self.geom = geom
        self.gdata = pin.GeometryData(geom)
        self.obstacles = _obstacle_list(obstacles)
        self.names = [g.name for g in geom.geometryObjects]
        self.links = [model.frames[g.parentFrame].name for g in geom.geometryObjects]
        self._req = coal.DistanceRequest()
        self._req.enable_signed_distance = True
        self._res = coal.DistanceResult()

    def check(self, q: np.ndarray) -> UrdfClearance:
        """The URDF geometry's clearance at configuration ``q``."""
        pin.forwardKinematics(self.model, self.data, np.asarray(q, dtype=float))
        pin.updateGeometryPlacements(self.model, self.data, self.geom, self.gdata)
        best = (math.inf, -1, -1)
        for g, go in enumerate(self.geom.geometryObjects):
            M = self.gdata.oMg[g]
            T = coal.Transform3s(M.rotation, M.translation)
            for k, o in enumerate(self.obstacles):
                self._res.clear()  # a DistanceResult keeps the smallest distance it has seen
                d = coal.distance(go.geometry, T, o.geometry, o.transform, self._req, self._res)
                if d < best[0]:
                    best = (d, g, k)
        if best[1] < 0:
            return UrdfClearance(math.inf, "", "", -1)
        return UrdfClearance(float(best[0]), self.names[best[1]], self.links[best[1]], best[2])
