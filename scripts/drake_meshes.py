"""Drake's ``InverseKinematics`` on a robot's own collision meshes (the Panda benchmark's peer).

The URDF is parsed by Drake (``package://example-robot-data`` mapped to the installed
example-robot-data), the base link welded to the world, the scene's obstacles registered on the
world body. Drake represents a collision mesh by its convex hull in distance queries, as the
catenary solver does. Self-collision: every pair of robot bodies Drake does not filter (it
filters bodies joined by a joint) minus the pairs the SRDF disables. The program:
``with_joint_limits=True``, a position constraint with equal bounds, an orientation constraint
with ``theta_bound = 0`` for a full pose, the fingers fixed at the target configuration's
values, ``AddMinimumDistanceLowerBoundConstraint(margin)``, SNOPT with major feasibility and
optimality tolerances 1e-9.
"""

from __future__ import annotations

import tempfile
from pathlib import Path

import numpy as np
import pinocchio as pin

import catenary_pin as cp

SNOPT_TOL = 1e-9


class DrakeUnavailable(Exception):
    pass


def stl_to_obj(stl: Path, obj: Path) -> None:
    """A binary STL as an OBJ (Drake's convex hulls read .obj, not .stl)."""
    raw = stl.read_bytes()
    n = int(np.frombuffer(raw[80:84], dtype="<u4")[0])
    if len(raw) < 84 + 50 * n:
        raise DrakeUnavailable(f"{stl} is not a binary STL")
    rec = np.frombuffer(raw[84: 84 + 50 * n], dtype=np.dtype([("n", "<f4", 3),
                                                              ("v", "<f4", (3, 3)),
                                                              ("a", "<u2")]))
    v = rec["v"].reshape(-1, 3).astype(float)
    lines = [f"v {x:.9g} {y:.9g} {z:.9g}" for x, y, z in v]
    lines += [f"f {3 * i + 1} {3 * i + 2} {3 * i + 3}" for i in range(n)]
    obj.write_text("\n".join(lines) + "\n")


def obj_urdf(urdf: Path, folder: Path) -> Path:
    """A copy of ``urdf`` whose STL collision meshes are OBJ files in ``folder`` (absolute
    paths; ``package://example-robot-data/`` resolved)."""
    import re

    erd = next((a for a in urdf.parents if a.name == "example-robot-data"), None)
    text = urdf.read_text()

    def repl(m):
        name = m.group(1)
        path = Path(name.replace("package://example-robot-data", str(erd))) if erd else \
            (urdf.parent / name)
        if path.suffix.lower() != ".stl":
            return m.group(0)
        obj = folder / f"{path.parent.name}_{path.stem}.obj"
        if not obj.exists():
            stl_to_obj(path, obj)
        return f'filename="{obj}"'

    text = re.sub(r'filename="([^"]+)"', repl, text)
    out = folder / urdf.name
    out.write_text(text)
    return out


def srdf_pairs(srdf: Path) -> list[tuple[str, str]]:
    import xml.etree.ElementTree as ET

    root = ET.parse(srdf).getroot()
    return [(e.get("link1"), e.get("link2")) for e in root.iter("disable_collisions")]


def add_obstacles(plant, obstacles, folder: Path) -> None:
    """Register catenary_pin's ``obstacles`` as collision geometry of the world body of Drake's
    ``plant`` (a ``ConvexMesh`` through an OBJ file of its hull in ``folder``)."""
    from pydrake.geometry import Box, Capsule, Convex, Sphere
    from pydrake.math import RigidTransform, RotationMatrix
    from pydrake.multibody.plant import CoulombFriction

    friction = CoulombFriction(0.5, 0.5)
    for k, o in enumerate(obstacles):
        R = RotationMatrix(np.asarray(getattr(o, "rotation", np.eye(3))))
        if isinstance(o, cp.Box):
            shape, X = Box(*(2 * o.half_extents)), RigidTransform(R, o.center)
        elif isinstance(o, cp.Sphere):
            shape, X = Sphere(o.radius), RigidTransform(o.center)
        elif isinstance(o, cp.Capsule):
            shape, X = Capsule(o.radius, 2 * o.half_length), RigidTransform(R, o.center)
        else:
            obj = folder / f"mesh{k}.obj"
            obj.write_text("".join(f"v {x} {y} {z}\n" for x, y, z in o.hull_vertices))
            shape, X = Convex(str(obj)), RigidTransform()
        plant.RegisterCollisionGeometry(plant.world_body(), X, shape, f"obstacle{k}", friction)


class DrakeMeshes:
    def __init__(self, robot, obstacles, margin: float, srdf: Path | None):
        try:
            from pydrake.geometry import CollisionFilterDeclaration, GeometrySet
            from pydrake.multibody.parsing import Parser
            from pydrake.multibody.plant import AddMultibodyPlantSceneGraph
            from pydrake.solvers import SnoptSolver, SolverOptions
            from pydrake.systems.framework import DiagramBuilder
        except ImportError as e:
            raise DrakeUnavailable(f"drake is not installed ({e}); install it with "
                                   "`pip install drake` (or pip install -e '.[drake]')") from None
        import logging

        logging.getLogger("drake").setLevel(logging.ERROR)  # unsupported URDF tags, mimic
        self.snopt = SnoptSolver()
        if not (self.snopt.available() and self.snopt.enabled()):
            raise DrakeUnavailable("this drake build has no SNOPT")
        self._tmp = tempfile.TemporaryDirectory()
        urdf = Path(robot.urdf).resolve()
        builder = DiagramBuilder()
        plant, sg = AddMultibodyPlantSceneGraph(builder, 0.0)
        parser = Parser(plant)
        for a in urdf.parents:
            if a.name == "example-robot-data":
                parser.package_map().Add("example-robot-data", str(a))
                break
        model = parser.AddModels(str(obj_urdf(urdf, Path(self._tmp.name))))[0]
        base = plant.GetBodyByName(_base_link(robot), model)
        plant.WeldFrames(plant.world_frame(), base.body_frame())
        add_obstacles(plant, obstacles, Path(self._tmp.name))
        plant.Finalize()
        mgr = sg.collision_filter_manager()
        for a, b in (srdf_pairs(srdf) if srdf is not None else []):
            if plant.HasBodyNamed(a, model) and plant.HasBodyNamed(b, model):
                ga = plant.GetCollisionGeometriesForBody(plant.GetBodyByName(a, model))
                gb = plant.GetCollisionGeometriesForBody(plant.GetBodyByName(b, model))
                if ga and gb:
                    mgr.Apply(CollisionFilterDeclaration().ExcludeBetween(GeometrySet(ga),
                                                                          GeometrySet(gb)))
        self.diagram = builder.Build()
        self.context = self.diagram.CreateDefaultContext()
        self.plant = plant
        self.plant_context = plant.GetMyMutableContextFromRoot(self.context)
        self.ee = plant.GetFrameByName(robot.ee_frame)
        self.index = np.empty(plant.num_positions(), dtype=int)
        for jid in range(1, robot.model.njoints):
            joint = plant.GetJointByName(robot.model.names[jid])
            self.index[joint.position_start()] = robot.model.joints[jid].idx_q
        chain = set(int(robot.model.joints[j].idx_q) for j in robot.structure.joints)
        self.fixed = [i for i in range(plant.num_positions()) if int(self.index[i]) not in chain]
        self.opts = SolverOptions()
        for name in ("Major feasibility tolerance", "Major optimality tolerance"):
            self.opts.SetOption(self.snopt.solver_id(), name, SNOPT_TOL)
        self.robot, self.margin = robot, margin
        self._check_fk()

    def _check_fk(self):
        rng = np.random.default_rng(0)
        for _ in range(3):
            q = self.robot.random_configuration(rng)
            self.plant.SetPositions(self.plant_context, q[self.index])
            X = self.plant.CalcRelativeTransform(self.plant_context, self.plant.world_frame(),
                                                 self.ee).GetAsMatrix4()
            if not np.allclose(X, self.robot.ee_pose(q).homogeneous, atol=1e-9):
                raise DrakeUnavailable("drake's FK differs from Pinocchio's")

    def solve(self, p, R, seed, fixed_q) -> tuple[np.ndarray, bool]:
        """One SNOPT solve from ``seed`` (a Pinocchio configuration); the non-chain joints
        (fingers) held at ``fixed_q``'s values."""
        from pydrake.math import RotationMatrix
        from pydrake.multibody.inverse_kinematics import InverseKinematics

        ik = InverseKinematics(self.plant, self.plant_context, with_joint_limits=True)
        world = self.plant.world_frame()
        ik.AddPositionConstraint(self.ee, np.zeros(3), world, p, p)
        if R is not None:
            ik.AddOrientationConstraint(world, RotationMatrix(R), self.ee, RotationMatrix(), 0.0)
        ik.AddMinimumDistanceLowerBoundConstraint(self.margin, self.margin + 0.05)
        qv = ik.q()
        for i in self.fixed:
            v = float(fixed_q[self.index[i]])
            ik.prog().AddBoundingBoxConstraint(v, v, qv[i])
        x0 = np.asarray(seed, dtype=float)[self.index]
        res = self.snopt.Solve(ik.prog(), x0, self.opts)
        x = res.GetSolution(qv)
        q = np.zeros(self.robot.nq)
        q[self.index] = x
        return q, bool(res.is_success())


def _base_link(robot) -> str:
    """The body the first joint hangs from (Pinocchio's frame tree)."""
    model = robot.model
    j1 = robot.structure.joints[0]
    f = model.frames[model.getFrameId(model.names[j1])].parentFrame
    while model.frames[f].type != pin.FrameType.BODY:
        f = model.frames[f].parentFrame
    return model.frames[f].name
