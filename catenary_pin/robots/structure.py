"""Node structure of a serial chain, read off its joint axis lines.

The catenary method works on *nodes*: points whose mutual positions are constrained only by
constant distances. They are found from where the joint axes lie, not from where a URDF puts its
joint frames, so any description of the same mechanism gives the same nodes:

* **planar** -- every joint is revolute and all axes are parallel. The nodes are the axes'
  intersections with the motion plane, followed by the end-effector point.
* **cart** -- a prismatic joint (the track), a revolute joint whose axis is orthogonal to the track
  (the turn axis), then revolute joints with parallel axes orthogonal to the turn axis, their plane
  of motion containing the turn axis (Table 1 of the paper). The nodes are those of the planar part.
* **srs** -- seven revolute joints whose axes meet three at a time: (1, 2, 3) at the shoulder
  S, (3, 4, 5) at the elbow E and (5, 6, 7) at the wrist W (DLR, PA-10, KUKA iiwa; Table 2).
  The nodes are S, E, W and the end-effector point T.
* **offset_srs** -- seven revolute joints, axes 1, 2, 3 meeting at S, axes 5 and 6 meeting at W,
  axis 4 offset from axes 3 and 5, the tip on axis 7 (Franka Panda, xArm7). The nodes are S, the
  point E of axis 4 nearest axis 3, W and T: each pair is fixed in one link, so the distances
  are constant (:mod:`catenary_pin.decode.offset_srs`).
* **six_r** -- six revolute joints with a spherical wrist (axes 4, 5, 6 meet; Kinova j2s6s200)
  or three parallel axes 2, 3, 4 (UR3/5/10, Unitree z1): finitely many solutions, all in closed
  form (:mod:`catenary_pin.decode.six_r`). The nodes are points of consecutive axes (the feet of
  their common perpendiculars) and the tip: constant distances, for the field's choice among
  the solutions, the capsules and the pictures.
* **searched_six_r** -- one or two joints (a torso's slide or turn) ahead of such a 6R arm
  (Tiago's arm: its last six joints have a spherical wrist and meeting shoulder axes), or of a
  6R whose axes meet in pairs 1-2, 3-4, 5-6 (Baxter's; :mod:`catenary_pin.decode.paired_6r`),
  or of a 6R with a spherical shoulder (Centauro's: axes 1-3 meeting, solved from the tip by
  :mod:`catenary_pin.decode.reversed_6r`): the first joints are searched, each value solved in
  closed form or by a 1-D search.

Each test is run at several configurations; a residual (a miss distance between axes that should
meet, a change of a link length) above ``tolerance`` rejects the structure with an error naming the
joints and the offset, unless the caller raises ``tolerance``, which marks the robot approximate.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin

from catenary_pin.errors import UnsupportedStructureError
from catenary_pin.geometry import perpendicular

KINDS = ("planar", "cart", "srs", "offset_srs", "six_r", "searched_six_r")
_ANGLE_TOL = 1e-7


@dataclass(frozen=True)
class AxisLine:
    """Joint axis in the world frame: a revolute axis through ``point`` along ``direction``, or a
    prismatic joint translating along ``direction`` (``point`` is then the joint origin)."""

    joint: int
    name: str
    revolute: bool
    point: np.ndarray
    direction: np.ndarray


@dataclass(frozen=True)
class Plane:
    """Motion plane: ``origin`` and orthonormal ``ex``, ``ey``, with ``normal = ex x ey``."""

    origin: np.ndarray
    ex: np.ndarray
    ey: np.ndarray
    normal: np.ndarray

    def to_plane(self, p: np.ndarray) -> np.ndarray:
        d = np.asarray(p, dtype=float) - self.origin
        if d.ndim == 1:  # one point (a solve's target): no stacking
            return np.array((d @ self.ex, d @ self.ey))
        return np.stack([d @ self.ex, d @ self.ey], axis=-1)

    def to_world(self, uv: np.ndarray) -> np.ndarray:
        uv = np.asarray(uv, dtype=float)
        return self.origin + uv[..., :1] * self.ex + uv[..., 1:2] * self.ey


@dataclass(frozen=True)
class NodeStructure:
    """What the node problem needs to know about a chain.

    Attributes:
        kind: ``"planar"``, ``"cart"`` or ``"srs"``.
        joints: Pinocchio joint ids of the chain, base to tip.
        node_frames: for each node, the Pinocchio joint id whose frame carries it (``None`` for the
            end-effector point, carried by the end-effector frame).
        node_local: node coordinates in their carrying frame (constant by construction).
        link_lengths: distances between consecutive nodes.
        residual: largest geometric defect found (0 for an exact structure).
        approximate: True when ``residual`` exceeds the default tolerance but was accepted.
        plane: motion plane (planar: fixed in the world; cart: at the neutral configuration).
        groups: for srs, the chain indices (0-based) of the joints meeting at S, E and W.
    """

    kind: str
    joints: tuple[int, ...]
    node_frames: tuple[int | None, ...]
    node_local: np.ndarray
    link_lengths: np.ndarray
    residual: float
    approximate: bool
    tolerance: float
    plane: Plane | None = None
    track_direction: np.ndarray | None = None
    turn_axis: np.ndarray | None = None
    groups: tuple[tuple[int, ...], ...] = ()
    defects: dict = field(default_factory=dict)

    @property
    def n_nodes(self) -> int:
        return len(self.node_frames)

    @property
    def reach(self) -> float:
        return float(np.sum(self.link_lengths))


def axis_lines(model: pin.Model, data: pin.Data, q: np.ndarray, joints) -> list[AxisLine]:
    """Axis lines of ``joints`` at ``q`` from the world-frame joint Jacobian columns.

    A revolute column is ``[v; w]`` with ``v = p x w`` for any point ``p`` of the axis, so the
    axis point closest to the world origin is ``w x v / |w|^2``.
    """
    pin.computeJointJacobians(model, data, q)
    lines = []
    for j in joints:
        col = np.asarray(data.J).reshape(6, model.nv)[:, model.joints[j].idx_v]  # (6,) when nv = 1
        v, w = col[:3], col[3:]
        nw = np.linalg.norm(w)
        if nw > 1e-9:
            w = w / nw
            lines.append(AxisLine(j, model.names[j], True, np.cross(w, v / nw), w))
        else:
            lines.append(
                AxisLine(j, model.names[j], False, data.oMi[j].translation.copy(),
                         v / np.linalg.norm(v))
            )
    return lines


def closest_points(a: AxisLine, b: AxisLine) -> tuple[np.ndarray, np.ndarray, float]:
    """Closest points of two lines and their distance (``inf`` for parallel lines)."""
    n = np.cross(a.direction, b.direction)
    nn = n @ n
    if nn < _ANGLE_TOL**2:
        return a.point, b.point, np.inf
    d = b.point - a.point
    ta = np.cross(d, b.direction) @ n / nn
    tb = np.cross(d, a.direction) @ n / nn
    pa, pb = a.point + ta * a.direction, b.point + tb * b.direction
    return pa, pb, float(np.linalg.norm(pa - pb))


def concurrent_point(lines: list[AxisLine]) -> tuple[np.ndarray, float]:
    """Least-squares meeting point of lines and the largest distance from it to any of them."""
    a = np.zeros((3, 3))
    b = np.zeros(3)
    for ln in lines:
        p = np.eye(3) - np.outer(ln.direction, ln.direction)
        a += p
        b += p @ ln.point
    x = np.linalg.lstsq(a, b, rcond=None)[0]
    res = max(
        np.linalg.norm((np.eye(3) - np.outer(ln.direction, ln.direction)) @ (x - ln.point))
        for ln in lines
    )
    return x, float(res)


def sample_configurations(model: pin.Model, count: int, seed: int = 0) -> list[np.ndarray]:
    """Neutral configuration plus ``count - 1`` random ones inside the limits (``[-pi, pi]``
    where a limit is missing); continuous joints get ``(cos, sin)`` of a random angle."""
    rng = np.random.default_rng(seed)
    qs = [pin.neutral(model)]
    for _ in range(count - 1):
        q = pin.neutral(model)
        for jm in model.joints[1:]:
            i = jm.idx_q
            if jm.nq == 1:
                lo, hi = model.lowerPositionLimit[i], model.upperPositionLimit[i]
                lo = max(lo, -np.pi) if np.isfinite(lo) else -np.pi
                hi = min(hi, np.pi) if np.isfinite(hi) else np.pi
                q[i] = rng.uniform(lo, hi) if hi > lo else lo
            elif jm.nq == 2 and jm.nv == 1:
                a = rng.uniform(-np.pi, np.pi)
                q[i], q[i + 1] = np.cos(a), np.sin(a)
        qs.append(q)
    return qs


def _perpendicular_basis(normal: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    # World x projected on the plane (world y when the normal is near x): a planar robot in the
    # world's xy plane gets plane coordinates equal to its world coordinates.
    e = np.eye(3)
    ex = perpendicular(normal, e[0] if np.linalg.norm(e[0] - normal[0] * normal) > 0.5 else e[1])
    return ex, np.cross(normal, ex)


class _Analysis:
    """Runs the structure tests over sampled configurations."""

    def __init__(self, model, ee_frame_id, chain, tolerance, default_tolerance, samples):
        self.model, self.data = model, model.createData()
        self.ee = ee_frame_id
        self.chain = chain
        self.tol = tolerance
        self.default_tol = default_tolerance
        self.qs = sample_configurations(model, samples)
        self.lines = [axis_lines(self.model, self.data, q, chain) for q in self.qs]
        self.ee_points = []
        for q in self.qs:
            pin.framesForwardKinematics(self.model, self.data, q)
            self.ee_points.append(self.data.oMf[ee_frame_id].translation.copy())
        names = [model.names[j] for j in chain]
        self.names = names

    # --- helpers -------------------------------------------------------------------------------
    def _local(self, joint: int | None, world: np.ndarray, k: int) -> np.ndarray:
        pin.framesForwardKinematics(self.model, self.data, self.qs[k])
        m = self.data.oMf[self.ee] if joint is None else self.data.oMi[joint]
        return m.actInv(world)

    def _finish(self, kind, node_frames, nodes_per_q, residual, defects, **extra):
        """Check that nodes are rigid in their frames and lengths constant; build the result."""
        locals_ = [self._local(f, nodes_per_q[0][i], 0) for i, f in enumerate(node_frames)]
        lengths = np.linalg.norm(np.diff(nodes_per_q[0], axis=0), axis=1)
        for k, nodes in enumerate(nodes_per_q):
            for i, f in enumerate(node_frames):
                drift = np.linalg.norm(self._local(f, nodes[i], k) - locals_[i])
                residual = max(residual, drift)
            dl = np.abs(np.linalg.norm(np.diff(nodes, axis=0), axis=1) - lengths)
            residual = max(residual, float(dl.max()))
        short = np.flatnonzero(lengths < max(self.tol, 1e-9))
        if short.size:
            raise UnsupportedStructureError(
                f"{kind} structure has a zero-length link between nodes {short[0]} and "
                f"{short[0] + 1} (joints {self.names}); merged joints are not supported"
            )
        if residual > self.tol:
            raise UnsupportedStructureError(
                f"{kind} structure: node points are not rigid (defect {residual:.3g} > "
                f"tolerance {self.tol:.3g})"
            )
        return NodeStructure(
            kind=kind,
            joints=tuple(self.chain),
            node_frames=tuple(node_frames),
            node_local=np.array(locals_),
            link_lengths=lengths,
            residual=residual,
            approximate=residual > self.default_tol,
            tolerance=self.tol,
            defects=defects,
            **extra,
        )

    # --- the three kinds -----------------------------------------------------------------------
    def parallel_defect(self, start: int) -> float:
        worst = 0.0
        for lines in self.lines:
            d0 = lines[start].direction
            for ln in lines[start + 1:]:
                worst = max(worst, float(np.linalg.norm(np.cross(d0, ln.direction))))
        return worst

    def planar(self) -> NodeStructure:
        nodes_per_q = []
        for lines, ee in zip(self.lines, self.ee_points, strict=True):
            n = lines[0].direction
            pts = [ln.point - ((ln.point - ee) @ n) * n for ln in lines] + [ee]
            nodes_per_q.append(np.array(pts))
        n0 = self.lines[0][0].direction
        ex, ey = _perpendicular_basis(n0)
        plane = Plane(nodes_per_q[0][0], ex, ey, n0)
        frames = list(self.chain) + [None]
        return self._finish("planar", frames, nodes_per_q, 0.0, {}, plane=plane)

    def cart(self) -> NodeStructure:
        defects = {}
        residual = 0.0
        for lines, ee in zip(self.lines, self.ee_points, strict=True):
            track, turn, arm = lines[0], lines[1], lines[2:]
            n = arm[0].direction
            defects["turn_vs_track"] = max(
                defects.get("turn_vs_track", 0.0), abs(track.direction @ turn.direction)
            )
            defects["arm_vs_turn"] = max(
                defects.get("arm_vs_turn", 0.0), abs(n @ turn.direction)
            )
            # The turn axis must lie in the motion plane (the plane through ee normal to n).
            defects["turn_axis_off_plane"] = max(
                defects.get("turn_axis_off_plane", 0.0), abs((turn.point - ee) @ n)
            )
            # The first arm node must sit on the turn axis so that turning keeps it in place.
            p = arm[0].point - ((arm[0].point - ee) @ n) * n
            off = p - turn.point - ((p - turn.point) @ turn.direction) * turn.direction
            defects["shoulder_off_turn_axis"] = max(
                defects.get("shoulder_off_turn_axis", 0.0), float(np.linalg.norm(off))
            )
        residual = max(defects.values())
        if residual > self.tol:
            worst = max(defects, key=defects.get)
            raise UnsupportedStructureError(
                f"arm-on-cart structure rejected: {worst.replace('_', ' ')} by "
                f"{defects[worst]:.4g} (tolerance {self.tol:.3g}); joints {self.names}"
            )
        nodes_per_q = []
        for lines, ee in zip(self.lines, self.ee_points, strict=True):
            n = lines[2].direction
            pts = [ln.point - ((ln.point - ee) @ n) * n for ln in lines[2:]] + [ee]
            nodes_per_q.append(np.array(pts))
        lines0 = self.lines[0]
        n0 = lines0[2].direction
        plane = Plane(nodes_per_q[0][0], np.cross(lines0[1].direction, n0), lines0[1].direction, n0)
        frames = list(self.chain[2:]) + [None]
        return self._finish(
            "cart", frames, nodes_per_q, residual, defects, plane=plane,
            track_direction=lines0[0].direction, turn_axis=lines0[1].direction,
        )

    def srs(self) -> NodeStructure:
        groups = ((0, 1, 2), (2, 3, 4), (4, 5, 6))
        labels = ("shoulder", "elbow", "wrist")
        defects: dict[str, float] = {}
        nodes_per_q = []
        for lines, ee in zip(self.lines, self.ee_points, strict=True):
            pts = []
            for label, g in zip(labels, groups, strict=True):
                x, res = concurrent_point([lines[i] for i in g])
                key = f"{label} ({', '.join(self.names[i] for i in g)})"
                defects[key] = max(defects.get(key, 0.0), res)
                pts.append(x)
            pts.append(ee)
            nodes_per_q.append(np.array(pts))
        worst = max(defects, key=defects.get)
        residual = defects[worst]
        if residual > self.tol:
            g = groups[[k.split(" ")[0] for k in defects].index(worst.split(" ")[0])]
            raise UnsupportedStructureError(
                f"not a spherical-revolute-spherical arm: the {worst} axes do not meet in one "
                f"point ({self.group_report(g)}; model units, metres for most URDFs; "
                f"{residual:.4g} from the best common point); tolerance {self.tol:.3g}. Pass "
                "load_robot(..., tolerance=...) above the defect to accept it as approximate."
            )
        # Nodes ride on the last joint of their group: S on joint 3, E on joint 5, W on joint 7.
        frames = [self.chain[2], self.chain[4], self.chain[6], None]
        return self._finish("srs", frames, nodes_per_q, residual, defects, groups=groups)

    def offset_srs(self) -> NodeStructure:
        defects: dict[str, float] = {}

        def record(key, value):
            defects[key] = max(defects.get(key, 0.0), float(value))

        nodes_per_q = []
        n = self.names
        for lines, ee in zip(self.lines, self.ee_points, strict=True):
            S, res = concurrent_point(lines[0:3])
            record(f"shoulder ({n[0]}, {n[1]}, {n[2]}) miss", res)
            _, E, d34 = closest_points(lines[2], lines[3])
            if not np.isfinite(d34):  # parallel axes 3 and 4: no elbow point
                record(f"{n[2]} parallel to {n[3]}", np.inf)
                E = lines[3].point
            pa, pb, d56 = closest_points(lines[4], lines[5])
            record(f"wrist ({n[4]}, {n[5]}) miss", d56 if np.isfinite(d56) else np.inf)
            W = 0.5 * (pa + pb)
            ax = lines[6]
            record(f"tip off axis {n[6]}", np.linalg.norm(np.cross(ee - ax.point, ax.direction)))
            nodes_per_q.append(np.array([S, E, W, ee]))
        worst = max(defects, key=defects.get)
        residual = defects[worst]
        if residual > self.tol:
            raise UnsupportedStructureError(
                f"not an offset S-R-S arm either: {worst} by {residual:.4g} (tolerance "
                f"{self.tol:.3g})")
        frames = [self.chain[2], self.chain[3], self.chain[5], None]
        return self._finish("offset_srs", frames, nodes_per_q, residual, defects,
                            groups=((0, 1, 2), (3,), (4, 5)))

    def six_r(self, kind: str = "six_r") -> NodeStructure:
        """A 6R closed-form family in the last six joints (all of them for ``six_r``; for
        ``searched_six_r`` the joints before them, a revolute joint and optionally a prismatic
        torso ahead of it, are searched)."""
        defects: dict[str, float] = {}
        o = len(self.chain) - 6
        n = self.names[o:]
        for lines in self.lines:
            sub = lines[o:]
            _, res = concurrent_point(sub[3:6])
            defects["spherical wrist"] = max(defects.get("spherical wrist", 0.0), res)
            par = max(np.linalg.norm(np.cross(sub[1].direction, ln.direction))
                      for ln in sub[2:4])
            defects["parallel 2-4"] = max(defects.get("parallel 2-4", 0.0), float(par))
            # axes 3-5 parallel: the reversed chain's three parallel axes (a leg's hip)
            par = max(np.linalg.norm(np.cross(sub[2].direction, ln.direction))
                      for ln in sub[3:5])
            defects["parallel 3-5"] = max(defects.get("parallel 3-5", 0.0), float(par))
            if kind == "searched_six_r":  # pairs meeting: a 1-D search per searched value
                pair = max(closest_points(sub[i], sub[i + 1])[2] for i in (0, 2, 4))
                defects["paired"] = max(defects.get("paired", 0.0), float(pair))
            # axes 1-3 meeting, 4-5 or 5-6 meeting: the reversed chain's closed form
            _, res = concurrent_point(sub[0:3])
            tail = min(closest_points(sub[i], sub[i + 1])[2] for i in (3, 4))
            defects["spherical shoulder"] = max(defects.get("spherical shoulder", 0.0),
                                                float(res), float(tail))
        # A closed form before the paired family's search, where both fit.
        family = min(defects, key=lambda k: (defects[k] > self.tol, k == "paired", defects[k]))
        if defects[family] > self.tol:
            paired = (f", nor axes meeting in pairs ({n[0]}-{n[1]}, {n[2]}-{n[3]}, "
                      f"{n[4]}-{n[5]}: miss {defects['paired']:.4g})" if "paired" in defects
                      else "")
            paired += (f", nor a spherical shoulder ({n[0]}, {n[1]}, {n[2]} meeting and "
                       f"{n[3]}-{n[4]} or {n[4]}-{n[5]}: miss "
                       f"{defects['spherical shoulder']:.4g}), nor parallel axes {n[2]}, "
                       f"{n[3]}, {n[4]} (sine {defects['parallel 3-5']:.4g})")
            raise UnsupportedStructureError(
                f"6R chain with neither a spherical wrist ({n[3]}, {n[4]}, {n[5]} meeting: miss "
                f"{defects['spherical wrist']:.4g}) nor parallel axes {n[1]}, {n[2]}, {n[3]} "
                f"(sine {defects['parallel 2-4']:.4g}){paired}; tolerance {self.tol:.3g}")
        r0 = 0 if self.lines[0][0].revolute else 1  # a torso's slide carries no node
        nodes_per_q = []
        for lines, ee in zip(self.lines, self.ee_points, strict=True):
            lines = lines[r0:]
            pts = []
            for i, ln in enumerate(lines):
                other = lines[1] if i == 0 else lines[i - 1]
                pa, pb, d = closest_points(ln, other)
                if np.isfinite(d):
                    pts.append(pa)
                else:  # parallel: the previous node's foot on this axis
                    prev = pts[-1] if pts else ln.point
                    pts.append(ln.point + ((prev - ln.point) @ ln.direction) * ln.direction)
            pts.append(ee)
            nodes_per_q.append(np.array(pts))
        # Coincident consecutive nodes (axes that meet) are one node.
        first = nodes_per_q[0]
        keep = [0] + [i for i in range(1, len(first))
                      if np.linalg.norm(first[i] - first[i - 1]) > max(self.tol, 1e-9)]
        chain = self.chain[r0:]
        frames = [chain[i] if i < len(chain) else None for i in keep]
        nodes_per_q = [p[keep] for p in nodes_per_q]
        g = {"spherical wrist": ((3, 4, 5),), "parallel 2-4": ((1, 2, 3),),
             "paired": ((0, 1), (2, 3), (4, 5)), "spherical shoulder": ((0, 1, 2),),
             "parallel 3-5": ((2, 3, 4),)}[family]
        return self._finish(kind, frames, nodes_per_q, defects[family], defects,
                            groups=tuple(tuple(o + i for i in gi) for gi in g))

    def offsets_report(self) -> str:
        """Consecutive axis pairs that neither meet nor coincide, for error messages."""
        bad = []
        lines = self.lines[0]
        for a, b in zip(lines[:-1], lines[1:], strict=True):
            if not (a.revolute and b.revolute):
                continue
            _, _, d = closest_points(a, b)
            if np.isfinite(d):
                if d > self.tol:
                    bad.append(f"{a.name}-{b.name} skew, miss by {d:.4g}")
            else:
                sep = np.linalg.norm(np.cross(b.point - a.point, a.direction))
                if sep > self.tol:
                    bad.append(f"{a.name}-{b.name} parallel, {sep:.4g} apart")
        return "; ".join(bad) if bad else "none"

    def group_report(self, group: tuple[int, ...]) -> str:
        """How the axes of a group that should meet at one point fail to."""
        worst_miss, worst_pair, spread = 0.0, None, 0.0
        for lines in self.lines:
            mids = []
            for i, j in ((group[0], group[1]), (group[1], group[2])):
                pa, pb, d = closest_points(lines[i], lines[j])
                if np.isfinite(d):
                    mids.append((pa + pb) / 2)
                    if d > worst_miss:
                        worst_miss, worst_pair = d, (self.names[i], self.names[j])
            if len(mids) == 2:
                spread = max(spread, float(np.linalg.norm(mids[0] - mids[1])))
        parts = []
        if worst_pair is not None and worst_miss > self.tol:
            parts.append(f"{worst_pair[0]} and {worst_pair[1]} miss each other by {worst_miss:.4g}")
        if spread > self.tol:
            parts.append(f"consecutive crossings are {spread:.4g} apart")
        return "; ".join(parts)


def analyse(
    model: pin.Model,
    ee_frame_id: int,
    chain: list[int],
    tolerance: float,
    default_tolerance: float,
    samples: int = 6,
) -> NodeStructure:
    """Classify ``chain`` (joint ids, base to tip) and compute its node structure."""
    an = _Analysis(model, ee_frame_id, chain, tolerance, default_tolerance, samples)
    revolute = [ln.revolute for ln in an.lines[0]]
    n = len(chain)
    if n >= 2 and all(revolute) and an.parallel_defect(0) <= _ANGLE_TOL:
        return an.planar()
    if n >= 4 and not revolute[0] and all(revolute[1:]) and an.parallel_defect(2) <= _ANGLE_TOL:
        return an.cart()
    if n == 7 and all(revolute):
        # An exact structure first (an exact offset arm beats an approximate S-R-S one), then
        # the near-structures the caller's tolerance accepts.
        # The closed forms (the caller's tolerance accepting a near one) before the searched
        # joint of an exact or near 6R remainder (slower, and sampled).
        errors = []
        tols = tuple(dict.fromkeys((min(tolerance, default_tolerance), tolerance)))
        tries = [(t, k) for t in tols for k in (an.srs, an.offset_srs)]
        tries += [(t, lambda: an.six_r("searched_six_r")) for t in tols]
        for tol, kind in tries:
            an.tol = tol
            try:
                return kind()
            except UnsupportedStructureError as e:
                errors.append(str(e))
        raise UnsupportedStructureError("; ".join(errors[-3:]))
    if n == 6 and all(revolute):
        return an.six_r()
    if n in (7, 8) and all(revolute[1:]):
        # One or two joints (a torso's slide or turn) ahead of a 6R arm: searched (Tiago's arm,
        # Romeo's trunk and shoulder).
        try:
            return an.six_r("searched_six_r")
        except UnsupportedStructureError:
            pass  # the message below names the offsets
    kinds = "".join("R" if r else "P" for r in revolute)
    raise UnsupportedStructureError(
        f"unsupported structure: chain {kinds} ({', '.join(an.names)}) is neither a planar chain, "
        f"an arm on a cart nor a spherical-revolute-spherical 7-DOF arm; offset axes "
        f"(model units): "
        f"{an.offsets_report()}"
    )
