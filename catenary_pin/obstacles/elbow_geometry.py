r"""The robot's real collision geometry along the S-R-S elbow circle: the clearance function and
its Lipschitz bound for :func:`~catenary_pin.obstacles.search.search_circle`.

With S, W (and for a full pose the tip and attitude) held, the arm angle :math:`\psi` turns the
triangle S-E-W rigidly about the axis :math:`u` through S and W, and with it the frames of the
links after joints 3 and 4: :math:`R_{03}(\psi) = \mathrm{rot}(u, \psi) R_{03}(0)` (the S-R-S
arm-angle parametrisation, Shimizu et al. 2008). The robot's geometries fall in four groups:

* **fixed**: geometries above the chain (the base) and, for a full pose, those carried by the
  last chain joint and beyond (hand, fingers): their placement does not depend on :math:`\psi`,
  so they are measured once per pose (a hand that collides is a certificate by itself);
* **rigid**: geometries on the links after joints 3 and 4, or further out but symmetric about
  every joint axis in between (the iiwa's forearm cylinder on joint 5, coaxial with it): their
  placement at :math:`\psi` is :math:`\mathrm{rot}(u, \psi)` applied to the one at 0. A point at
  distance :math:`\rho_g` from the axis moves by the chord :math:`2\rho_g\sin(|\Delta\psi|/2)
  \le \rho_g |\Delta\psi|`, so the rigid geometries' smallest signed distance :math:`d(\psi)`
  satisfies :math:`|d(\psi') - d(\psi)| \le \rho |\psi' - \psi|` with
  :math:`\rho = \max_g \rho_g` (the Hausdorff argument of :mod:`~catenary_pin.obstacles.capsules`):
  one coal distance certifies an arc of :math:`|d|/\rho` clear or colliding;
* **shoulder / wrist**: the links after joints 1-2 and 5-6 turn about S (joint 1 about its own
  axis) and W, at rates that grow without bound near singular elbows. Their *envelopes* do not
  depend on :math:`\psi`: the cylinder about joint 1's axis that holds joint 1's link turned by
  any angle, and balls about S and W. An envelope clear of the obstacles by the margin certifies
  its geometries clear for every :math:`\psi`; otherwise they are checked at the samples.

Self-collision and the geometries whose envelope is not clear are checked on the actual decoded
configuration at every sample of the search (with the joint limits): an answer is always the
full check of a real configuration. The collision certificate (every elbow angle collides) is
exact for the rigid part of the reference branch; the other branches turn a link about its own
S-E or E-W axis, which leaves geometry symmetric about that axis (the bundled robots' coaxial
cylinders) in the same place.
"""

from __future__ import annotations

import math

import coal
import numpy as np
import pinocchio as pin

from catenary_pin.geometry import rot, unit
from catenary_pin.obstacles.robot_geometry import RobotGeometry

__all__ = ["ElbowGeometry", "arm_groups"]


def arm_groups(rg: RobotGeometry, chain: tuple[int, ...], q: np.ndarray, full_pose: bool
               ) -> dict[str, list[int]]:
    """The robot geometries of an S-R-S arm by group (see the module docstring): ``fixed``,
    ``rigid``, ``joint1``, ``shoulder``, ``wrist``."""
    model = rg.model
    index = {j: i for i, j in enumerate(chain)}

    def chain_index(j: int) -> int:
        """Index of the deepest chain joint on the path to ``j`` (-1 above the chain)."""
        while j > 0 and j not in index:
            j = model.parents[j]
        return index.get(j, -1)

    out: dict[str, list[int]] = {k: [] for k in ("fixed", "rigid", "joint1", "shoulder",
                                                 "wrist")}
    for g in range(rg.n_robot):
        k = chain_index(int(rg.joints[g]))
        if k < 0 or (full_pose and k >= 6):
            out["fixed"].append(g)
            continue
        if k >= 2:  # the links after joint 3 are rigid with the arm triangle
            e = chain_index(rg.effective_joint(g, q, stop=chain[2]))
            out["rigid" if e in (2, 3) else "wrist"].append(g)
            continue
        e = chain_index(rg.effective_joint(g, q))
        if e < 0:
            out["fixed"].append(g)
        elif e == 0:
            out["joint1"].append(g)
        else:
            out["shoulder"].append(g)
    return out


class ElbowGeometry:
    r"""The real geometry on the elbow circle of one held S, W (see the module docstring).

    Args:
        rg: the robot geometry with the obstacles.
        groups: :func:`arm_groups` for the target kind.
        q_ref: a configuration with the elbow at :math:`\psi = 0` (any branch, limits ignored).
        S, W: shoulder and wrist; ``axis1``: (point, direction) of joint 1's axis.
        margin: the clearance asked for.
    """

    def __init__(self, rg: RobotGeometry, groups: dict[str, list[int]], q_ref: np.ndarray,
                 S: np.ndarray, W: np.ndarray, axis1: tuple[np.ndarray, np.ndarray],
                 margin: float):
        self.rg, self.S, self.margin = rg, np.asarray(S, dtype=float), margin
        self.u = unit(np.asarray(W, dtype=float) - self.S)
        rg.place(q_ref)
        self.rigid = list(groups["rigid"])
        self.M0 = [rg.placement(g).copy() for g in self.rigid]
        rho = 0.0
        for g, M in zip(self.rigid, self.M0, strict=True):
            P, r = rg.world_points(g, M)
            rel = P - self.S
            perp = rel - np.outer(rel @ self.u, self.u)
            rho = max(rho, float(np.max(np.linalg.norm(perp, axis=1))) + r)
        self.rho = rho
        # fixed geometries: one distance per pose
        self.fixed = (math.inf, -1, -1)
        for g in groups["fixed"]:
            d, k = rg.distance(g, rg.placement(g))
            if d < self.fixed[0]:
                self.fixed = (d, g, k)
        # envelopes of the shoulder and wrist groups
        self.unbounded: list[int] = []  # geometries whose envelope is not clear
        for g in groups["joint1"]:
            if self._cylinder_about(g, *axis1) <= margin:
                self.unbounded.append(g)
        for name, c in (("shoulder", self.S), ("wrist", np.asarray(W, dtype=float))):
            for g in groups[name]:
                if self._ball_about(g, c) <= margin:
                    self.unbounded.append(g)
        # obstacles within reach of the rigid part (the rest cannot come nearer than rho + ...)
        self.near = None

    def _ball_about(self, g: int, c: np.ndarray) -> float:
        P, r = self.rg.world_points(g)
        R = float(np.max(np.linalg.norm(P - c, axis=1))) + r
        return self.rg.shape_distance(coal.Sphere(max(R, 1e-12)), coal.Transform3s(np.eye(3),
                                                                                     c))[0]

    def _cylinder_about(self, g: int, p: np.ndarray, a: np.ndarray) -> float:
        P, r = self.rg.world_points(g)
        a = unit(a)
        t = (P - p) @ a
        perp = (P - p) - np.outer(t, a)
        radius = float(np.max(np.linalg.norm(perp, axis=1))) + r
        lo, hi = float(t.min()) - r, float(t.max()) + r
        z = a
        x = unit(np.cross(z, [1.0, 0, 0] if abs(z[0]) < 0.9 else [0, 1.0, 0]))
        T = coal.Transform3s(np.column_stack([x, np.cross(z, x), z]), p + 0.5 * (lo + hi) * a)
        return self.rg.shape_distance(coal.Cylinder(max(radius, 1e-12), max(hi - lo, 1e-12)),
                                      T)[0]

    @property
    def certified(self) -> bool:
        """Whether every moving geometry's clearance is covered by the bound or an envelope."""
        return not self.unbounded

    def clearance(self, psi: float) -> tuple[float, int, int]:
        """(smallest signed distance of the rigid geometries at ``psi`` minus the margin, the
        geometry, the obstacle)."""
        R = rot(self.u, psi)
        turn = pin.SE3(R, self.S - R @ self.S)
        best = (math.inf, -1, -1)
        for g, M in zip(self.rigid, self.M0, strict=True):
            d, k = self.rg.distance(g, turn * M)
            if d < best[0]:
                best = (d, g, k)
        return best[0] - self.margin, best[1], best[2]
