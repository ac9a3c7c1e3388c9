r"""The robot's own collision geometry (its URDF's ``<collision>`` elements) against obstacles and
itself: the collision model of ``IKSolver(robot, obstacles=..., geometry="urdf")``.

:class:`RobotGeometry` loads the URDF's collision elements into a Pinocchio ``GeometryModel``
(``pin.buildGeomFromUrdf``; ``package://`` paths are resolved through example-robot-data's
``share`` folder and the folders around the URDF). Every mesh is replaced by its convex hull
(coal, ``buildConvexHull``): a hull contains its mesh, so a hull that is clear certifies the mesh
clear (the fast conservative model). The obstacles are added to the same model as geometries of
the universe, with one collision pair per (robot geometry, obstacle) and one per self pair, so
that one ``pin.computeDistances`` call measures a configuration.

*Self pairs.* Every pair of robot geometries on different bodies, except

* geometries on the same joint (they never move relative to each other);
* *adjacent* ones: a geometry and the geometries of the nearest joint above it that carries any
  geometry (links without geometry in between, such as the iiwa's link 2 between the base column
  and the upper arm, are skipped: the two meet at the joint whatever its angle);
* the pairs an SRDF disables (``<disable_collisions>``): ``srdf=PATH``, or found next to the
  URDF (``NAME.srdf``, or ``../srdf/NAME.srdf`` as example-robot-data lays them out).

A configuration is clear with margin :math:`m` when every robot-obstacle signed distance exceeds
:math:`m` and every self pair is apart (signed distance above 0).

*Extreme points.* :meth:`RobotGeometry.extreme_points` gives, for one geometry, points and an
inflation :math:`r` such that the geometry lies in the union of balls of radius :math:`r` about
the convex hull of the points (vertices of hulls and boxes; the axis ends of cylinders and
capsules, inflated by their radius; a sphere's centre; the local bounding box otherwise). The
largest distance of the geometry from a line or a point is then at most the largest distance of
the points plus :math:`r` (a distance to a line or a point is convex): what the elbow-circle
search needs for its Lipschitz bound.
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

__all__ = ["GeometryClearance", "RobotGeometry", "find_srdf", "fitted_radii",
           "has_collision_geometry", "joint_axis"]

FIT_SAMPLES = 16  # configurations over which the heuristics' capsules are fitted


@dataclass(frozen=True)
class GeometryClearance:
    """The clearance of one configuration.

    ``distance`` is the smallest robot-obstacle signed distance (``inf`` without obstacles),
    attained by geometry ``geometry`` of link ``link`` against obstacle ``obstacle``;
    ``self_distance`` the smallest over the checked self pairs (``inf`` without pairs), attained
    by the links ``self_pair``."""

    distance: float
    geometry: str
    link: str
    obstacle: int
    self_distance: float = math.inf
    self_pair: tuple[str, str] = ("", "")

    def clear(self, margin: float) -> bool:
        return self.distance > margin and self.self_distance > 0.0


def _package_dirs(urdf: Path, extra: Sequence[str | Path] = ()) -> list[str]:
    from catenary_pin.robots.model import example_robot_data_dir

    dirs = [str(p) for p in extra] + [str(urdf.parent), str(urdf.parent.parent)]
    erd = example_robot_data_dir()
    if erd is not None:  # package://example-robot-data/robots/... lives in share/
        dirs += [str(erd.parent.parent), str(erd.parent), str(erd)]
    return dirs


def find_srdf(urdf: str | Path) -> Path | None:
    """The SRDF shipped beside a URDF (``NAME.srdf``, ``../srdf/NAME.srdf``), or None."""
    urdf = Path(urdf)
    for c in (urdf.with_suffix(".srdf"), urdf.parent.parent / "srdf" / f"{urdf.stem}.srdf"):
        if c.is_file():
            return c
    return None


def has_collision_geometry(urdf: str | Path) -> bool:
    """Whether the URDF file declares any ``<collision>`` element."""
    try:
        return "<collision" in Path(urdf).read_text()
    except OSError:
        return False


class RobotGeometry:
    """The collision geometry of ``robot`` (a :class:`~catenary_pin.robots.model.Robot`) and
    ``obstacles`` in one Pinocchio ``GeometryModel`` (see the module docstring).

    Raises :class:`~catenary_pin.InvalidArgumentError` (argument ``geometry``) when the URDF
    has no collision geometry or its meshes cannot be loaded, and (argument ``srdf``) when the
    SRDF cannot be read. One instance serves one thread."""

    def __init__(self, robot, obstacles: Sequence[Obstacle], srdf: str | Path | None = None,
                 package_dirs: Sequence[str | Path] = (), hulls: bool = True):
        urdf = Path(robot.urdf)
        model = robot.model
        try:
            geom = pin.buildGeomFromUrdf(model, str(urdf), pin.GeometryType.COLLISION,
                                         package_dirs=_package_dirs(urdf, package_dirs))
        except (ValueError, RuntimeError, OSError) as e:
            raise InvalidArgumentError("geometry", f"cannot load the collision geometry of "
                                       f"{urdf}: {e}") from None
        if geom.ngeoms == 0:
            raise InvalidArgumentError("geometry", f"{urdf} has no <collision> geometry")
        if hulls:
            for go in geom.geometryObjects:
                g = go.geometry
                if isinstance(g, coal.BVHModelBase):
                    g.buildConvexHull(True, "Qt")
                    go.geometry = g.convex
        self.model, self.data = model, model.createData()
        self.n_robot = geom.ngeoms
        self.names = [g.name for g in geom.geometryObjects]
        self.joints = np.array([g.parentJoint for g in geom.geometryObjects], dtype=int)
        self.links = [model.frames[g.parentFrame].name for g in geom.geometryObjects]
        self.srdf = Path(srdf) if srdf is not None else find_srdf(urdf)
        self.self_pairs = self._self_pairs(geom)
        self.obstacles = _obstacle_list(obstacles)
        for k, o in enumerate(self.obstacles):
            T = o.transform
            geom.addGeometryObject(pin.GeometryObject(
                f"obstacle_{k}", 0, 0, pin.SE3(T.getRotation(), T.getTranslation()), o.geometry))
        n, m = self.n_robot, len(self.obstacles)
        for g in range(n):
            for k in range(m):
                geom.addCollisionPair(pin.CollisionPair(g, n + k))
        for a, b in self.self_pairs:
            geom.addCollisionPair(pin.CollisionPair(int(a), int(b)))
        self.geom = geom
        self.gdata = pin.GeometryData(geom)
        for req in self.gdata.distanceRequests:
            req.enable_signed_distance = True
        self._n_obs_pairs = n * m
        self._req = coal.DistanceRequest()
        self._req.enable_signed_distance = True
        self._res = coal.DistanceResult()
        self._cmargin = math.nan  # the security margin the collision requests hold

    # --- self pairs ---------------------------------------------------------------------------
    def _self_pairs(self, geom: pin.GeometryModel) -> np.ndarray:
        model = self.model
        carrying = set(int(j) for j in self.joints)

        def above(j: int) -> int:
            """The nearest joint above ``j`` that carries geometry (0: the universe)."""
            j = model.parents[j]
            while j > 0 and j not in carrying:
                j = model.parents[j]
            return j

        up = {j: above(j) for j in carrying if j > 0}
        keep = set()
        for a in range(geom.ngeoms):
            for b in range(a + 1, geom.ngeoms):
                ja, jb = int(self.joints[a]), int(self.joints[b])
                if ja == jb or up.get(ja) == jb or up.get(jb) == ja:
                    continue
                keep.add((a, b))
        if self.srdf is not None and keep:
            tmp = pin.GeometryModel()
            for go in geom.geometryObjects:
                tmp.addGeometryObject(go)
            for a, b in sorted(keep):
                tmp.addCollisionPair(pin.CollisionPair(a, b))
            try:
                pin.removeCollisionPairs(model, tmp, str(self.srdf))
            except (ValueError, RuntimeError, OSError) as e:
                raise InvalidArgumentError("srdf", f"cannot read {self.srdf}: {e}") from None
            keep = {(p.first, p.second) for p in tmp.collisionPairs}
        return np.array(sorted(keep), dtype=int).reshape(-1, 2)

    # --- checks -------------------------------------------------------------------------------
    def check(self, q: np.ndarray) -> GeometryClearance:
        """Every robot-obstacle distance and every self pair at configuration ``q``."""
        pin.computeDistances(self.model, self.data, self.geom, self.gdata,
                             np.asarray(q, dtype=float))
        res = self.gdata.distanceResults
        n_obs, m = self._n_obs_pairs, len(self.obstacles)
        best, bi = math.inf, -1
        for i in range(n_obs):
            d = res[i].min_distance
            if d < best:
                best, bi = d, i
        sbest, si = math.inf, -1
        for i in range(n_obs, n_obs + len(self.self_pairs)):
            d = res[i].min_distance
            if d < sbest:
                sbest, si = d, i - n_obs
        pair = ("", "")
        if si >= 0:
            a, b = self.self_pairs[si]
            pair = (self.links[a], self.links[b])
        if bi < 0:
            return GeometryClearance(math.inf, "", "", -1, float(sbest), pair)
        g, k = divmod(bi, m)
        return GeometryClearance(float(best), self.names[g], self.links[g], k, float(sbest),
                                 pair)

    def collides(self, q: np.ndarray, margin: float) -> tuple[bool, tuple[int, ...]]:
        """The quick test of the searches: coal's collision test with a security margin of
        ``margin`` on the robot-obstacle pairs (0 on the self pairs), stopping at the first
        pair that fails: (fails, the robot geometries of the pair that failed: one against an
        obstacle, two for a self pair, none when clear). Clear here is confirmed by
        :meth:`check` before it is reported."""
        if margin != self._cmargin:
            n = self._n_obs_pairs
            for i, req in enumerate(self.gdata.collisionRequests):
                req.security_margin = float(margin) if i < n else 0.0
            self._cmargin = margin
        if not pin.computeCollisions(self.model, self.data, self.geom, self.gdata,
                                     np.asarray(q, dtype=float), True):
            return False, ()
        m = max(1, len(self.obstacles))
        for i, r in enumerate(self.gdata.collisionResults):
            if r.isCollision():  # the pairs before the one that stopped were tested clear
                if i < self._n_obs_pairs:
                    return True, (i // m,)
                a, b = self.self_pairs[i - self._n_obs_pairs]
                return True, (int(a), int(b))
        return True, ()

    def place(self, q: np.ndarray) -> None:
        """Forward kinematics and the geometry placements of ``q`` (``self.gdata.oMg``)."""
        pin.forwardKinematics(self.model, self.data, np.asarray(q, dtype=float))
        pin.updateGeometryPlacements(self.model, self.data, self.geom, self.gdata)

    def placement(self, g: int) -> pin.SE3:
        return self.gdata.oMg[g]

    def distance(self, g: int, M: pin.SE3, which: Sequence[int] | None = None
                 ) -> tuple[float, int]:
        """Smallest signed distance of robot geometry ``g`` placed at ``M`` to the obstacles
        ``which`` (all by default), and the obstacle attaining it."""
        go = self.geom.geometryObjects[g].geometry
        T = coal.Transform3s(M.rotation, M.translation)
        best, arg = math.inf, -1
        for k in (range(len(self.obstacles)) if which is None else which):
            o = self.obstacles[k]
            self._res.clear()  # a DistanceResult keeps the smallest distance it has seen
            d = coal.distance(go, T, o.geometry, o.transform, self._req, self._res)
            if d < best:
                best, arg = d, k
        return best, arg

    def shape_distance(self, shape: coal.CollisionGeometry, T: coal.Transform3s,
                       which: Sequence[int] | None = None) -> tuple[float, int]:
        """Smallest signed distance of a coal ``shape`` at ``T`` to the obstacles ``which``."""
        best, arg = math.inf, -1
        for k in (range(len(self.obstacles)) if which is None else which):
            o = self.obstacles[k]
            self._res.clear()
            d = coal.distance(shape, T, o.geometry, o.transform, self._req, self._res)
            if d < best:
                best, arg = d, k
        return best, arg

    def extreme_points(self, g: int) -> tuple[np.ndarray, float]:
        """Local points and an inflation bounding geometry ``g`` (see the module docstring)."""
        s = self.geom.geometryObjects[g].geometry
        if isinstance(s, coal.Sphere):
            return np.zeros((1, 3)), float(s.radius)
        if isinstance(s, (coal.Cylinder, coal.Capsule)):
            h = float(s.halfLength)
            return np.array([[0.0, 0.0, -h], [0.0, 0.0, h]]), float(s.radius)
        if isinstance(s, coal.Box):
            he = np.asarray(s.halfSide, dtype=float)
            signs = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)])
            return signs * he, 0.0
        if isinstance(s, coal.ConvexBase):
            return np.asarray(s.points(), dtype=float).reshape(-1, 3), 0.0
        s.computeLocalAABB()
        lo, hi = np.asarray(s.aabb_local.min_), np.asarray(s.aabb_local.max_)
        return np.array([[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1])
                         for z in (lo[2], hi[2])]), 0.0

    def world_points(self, g: int, M: pin.SE3 | None = None) -> tuple[np.ndarray, float]:
        """:meth:`extreme_points` of ``g`` in the world, at ``M`` (default: its placement)."""
        P, r = self.extreme_points(g)
        M = self.gdata.oMg[g] if M is None else M
        return P @ M.rotation.T + M.translation, r

    def effective_joint(self, g: int, q: np.ndarray, stop: int = 0) -> int:
        """The lowest joint on the path to geometry ``g`` whose motion still moves it: a
        geometry symmetric about its joint's axis (a sphere centred on it, a coaxial cylinder or
        capsule) occupies the same set whatever that joint's angle, so it counts as carried by
        the joint above (0: the universe). Tested by turning the joint by 1 rad; the walk ends
        at joint ``stop``."""
        model = self.model
        s = self.geom.geometryObjects[g].geometry
        j = int(self.joints[g])
        if not isinstance(s, (coal.Sphere, coal.Cylinder, coal.Capsule)):
            return j
        q = np.asarray(q, dtype=float)
        while j > 0 and j != stop and model.joints[j].nv == 1 and model.joints[j].nq == 1:
            self.place(q)
            M0 = self.gdata.oMg[g].copy()
            q1 = q.copy()
            q1[model.joints[j].idx_q] += 1.0
            self.place(q1)
            M1 = self.gdata.oMg[g]
            tol = 1e-9 * max(1.0, float(np.linalg.norm(M0.translation)))
            same = np.linalg.norm(M1.translation - M0.translation) <= tol
            if same and not isinstance(s, coal.Sphere):
                same = abs(abs(float(M0.rotation[:, 2] @ M1.rotation[:, 2])) - 1.0) <= 1e-12
            if not same:
                return j
            j = model.parents[j]
        return j


def joint_axis(model: pin.Model, j: int) -> np.ndarray:
    """The axis of 1-DOF joint ``j`` in its own frame (the angular part of its motion)."""
    data = model.createData()
    q = pin.neutral(model)
    v = np.zeros(model.nv)
    v[model.joints[j].idx_v] = 1.0
    pin.forwardKinematics(model, data, q, v)
    w = np.asarray(data.v[j].angular, dtype=float)
    n = float(np.linalg.norm(w))
    return w / n if n > 0 else np.array([0.0, 0.0, 1.0])


def _segment_distances(P: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Distances of the points ``P`` to the segment a-b."""
    v = b - a
    vv = float(v @ v)
    t = np.zeros(len(P)) if vv <= 0 else np.clip((P - a) @ v / vv, 0.0, 1.0)
    return np.linalg.norm(P - (a + np.outer(t, v)), axis=1)


def fitted_radii(robot, rg: RobotGeometry, base, n: int) -> tuple:
    """Capsule radii around the node segments that hold the URDF geometry at the neutral and
    ``FIT_SAMPLES`` random in-limit configurations (each geometry goes to the segment it stays
    nearest to): the capsules the heuristics (fields, local constraints) use with
    ``geometry="urdf"``. Not a bound (the real check decides)."""
    rng = np.random.default_rng(0)
    qs = [np.asarray(robot.neutral())] + [robot.random_configuration(rng)
                                          for _ in range(FIT_SAMPLES)]
    radii = np.zeros(n)
    for q in qs:
        nodes = robot.nodes(q)
        pts = nodes if base is None else np.vstack([base, nodes])
        rg.place(q)
        for g in range(rg.n_robot):
            P, r = rg.world_points(g)
            far = [float(np.max(_segment_distances(P, pts[i], pts[i + 1]))) + r
                   for i in range(n)]
            i = int(np.argmin(far))
            radii[i] = max(radii[i], far[i])
    return tuple(float(x) for x in radii)
