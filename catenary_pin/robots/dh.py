"""Denavit-Hartenberg tables: the single source of the bundled robots.

A table row follows the standard (distal) convention of Siciliano et al., *Robotics: Modelling,
Planning and Control*, with the homogeneous transform of link ``i``

.. math::  A_i = R_z(\\vartheta_i)\\,T_z(d_i)\\,T_x(a_i)\\,R_x(\\alpha_i).

A ``revolute`` row has the variable :math:`\\vartheta_i = \\vartheta^0_i + q_i`; a ``prismatic_x``
row (the cart of the paper's Table 1) has the variable :math:`a_i = a^0_i + q_i`. The URDF written
by :func:`urdf_from_table` places every joint so that the URDF configuration *is* the vector of DH
joint variables, which :func:`dh_forward` computes independently of Pinocchio.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from catenary_pin.errors import InvalidArgumentError
from catenary_pin.geometry import perpendicular

JOINT_TYPES = ("revolute", "prismatic_x")


@dataclass(frozen=True)
class DHRow:
    name: str
    type: str
    a: float = 0.0
    alpha: float = 0.0
    d: float = 0.0
    theta: float = 0.0
    lower: float = -np.pi
    upper: float = np.pi


@dataclass(frozen=True)
class DHTable:
    name: str
    rows: tuple[DHRow, ...]
    radius: float
    description: str = ""
    source: str = ""
    tip: str = "tool"
    extra: dict = field(default_factory=dict)

    @property
    def nq(self) -> int:
        return len(self.rows)

    @property
    def lower(self) -> np.ndarray:
        return np.array([r.lower for r in self.rows])

    @property
    def upper(self) -> np.ndarray:
        return np.array([r.upper for r in self.rows])


def load_table(path: str | Path) -> DHTable:
    """Read a ``*.dh.json`` table (angles in degrees in the file, radians in memory)."""
    data = json.loads(Path(path).read_text())
    rows = []
    for r in data["joints"]:
        if r["type"] not in JOINT_TYPES:
            raise InvalidArgumentError("joints.type", f"{r['type']!r} is not one of {JOINT_TYPES}")
        rows.append(
            DHRow(
                name=r["name"],
                type=r["type"],
                a=float(r.get("a", 0.0)),
                alpha=float(np.deg2rad(r.get("alpha_deg", 0.0))),
                d=float(r.get("d", 0.0)),
                theta=float(np.deg2rad(r.get("theta_deg", 0.0))),
                lower=float(r["lower"]) if "lower" in r else float(np.deg2rad(r["lower_deg"])),
                upper=float(r["upper"]) if "upper" in r else float(np.deg2rad(r["upper_deg"])),
            )
        )
    return DHTable(
        name=data["name"],
        rows=tuple(rows),
        radius=float(data["radius"]),
        description=data.get("description", ""),
        source=data.get("source", ""),
        tip=data.get("tip", "tool"),
    )


def _rz(t: float) -> np.ndarray:
    c, s = np.cos(t), np.sin(t)
    m = np.eye(4)
    m[:2, :2] = [[c, -s], [s, c]]
    return m


def _rx(t: float) -> np.ndarray:
    c, s = np.cos(t), np.sin(t)
    m = np.eye(4)
    m[1:3, 1:3] = [[c, -s], [s, c]]
    return m


def _tz(d: float) -> np.ndarray:
    m = np.eye(4)
    m[2, 3] = d
    return m


def _tx(a: float) -> np.ndarray:
    m = np.eye(4)
    m[0, 3] = a
    return m


def dh_transform(row: DHRow, q: float) -> np.ndarray:
    """Homogeneous transform of one row at joint value ``q``."""
    theta, a = row.theta, row.a
    if row.type == "revolute":
        theta = theta + q
    else:
        a = a + q
    return _rz(theta) @ _tz(row.d) @ _tx(a) @ _rx(row.alpha)


def dh_forward(table: DHTable, q: np.ndarray) -> list[np.ndarray]:
    """Frames ``[A_1, A_1 A_2, ..., A_1...A_n]`` (base frame = world) at configuration ``q``."""
    q = np.asarray(q, dtype=float)
    if q.shape != (table.nq,):
        raise InvalidArgumentError("q", f"expected shape ({table.nq},), got {q.shape}")
    frames, t = [], np.eye(4)
    for row, qi in zip(table.rows, q, strict=True):
        t = t @ dh_transform(row, qi)
        frames.append(t.copy())
    return frames


# --- URDF writer -----------------------------------------------------------------------------


def _rpy(r: np.ndarray) -> tuple[float, float, float]:
    """Roll-pitch-yaw with URDF's convention R = Rz(yaw) Ry(pitch) Rx(roll)."""
    pitch = np.arctan2(-r[2, 0], np.hypot(r[0, 0], r[1, 0]))
    if np.hypot(r[0, 0], r[1, 0]) < 1e-12:  # gimbal lock: put everything in yaw
        return 0.0, float(pitch), float(np.arctan2(-r[0, 1], r[1, 1]))
    return float(np.arctan2(r[2, 1], r[2, 2])), float(pitch), float(np.arctan2(r[1, 0], r[0, 0]))


def _fmt(v) -> str:
    return " ".join(f"{float(x):.17g}" if abs(x) > 1e-15 else "0" for x in v)


def _origin(t: np.ndarray) -> str:
    return f'<origin xyz="{_fmt(t[:3, 3])}" rpy="{_fmt(_rpy(t[:3, :3]))}"/>'


def _cylinder(start: np.ndarray, end: np.ndarray, radius: float) -> str:
    """Visual and collision cylinder from ``start`` to ``end`` (link-frame points)."""
    v = end - start
    length = float(np.linalg.norm(v))
    if length < 1e-9:
        return ""
    z = v / length
    x = perpendicular(z)
    t = np.eye(4)
    t[:3, :3] = np.column_stack([x, np.cross(z, x), z])
    t[:3, 3] = (start + end) / 2
    geom = f'<geometry><cylinder radius="{radius:.17g}" length="{length:.17g}"/></geometry>'
    return (
        f"    <visual>{_origin(t)}{geom}<material name=\"grey\"/></visual>\n"
        f"    <collision>{_origin(t)}{geom}</collision>\n"
    )


def _link(name: str, body: str = "") -> str:
    inertial = (
        '    <inertial><mass value="1"/><origin xyz="0 0 0" rpy="0 0 0"/>'
        '<inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial>\n'
    )
    return f'  <link name="{name}">\n{inertial}{body}  </link>\n'


def urdf_from_table(table: DHTable) -> str:
    """URDF text whose configuration equals the DH joint variables of ``table``."""
    r = table.radius
    out = [
        '<?xml version="1.0"?>\n',
        f"<!-- Generated by scripts/generate_robots.py from robots/{table.name}.dh.json;"
        " do not edit by hand. -->\n",
        f"<!-- {table.description} -->\n" if table.description else "",
        f"<!-- Source of the figures: {table.source} -->\n" if table.source else "",
        f'<robot name="{table.name}">\n',
        '  <material name="grey"><color rgba="0.6 0.6 0.65 1"/></material>\n',
        _link("base_link"),
    ]
    parent, tail = "base_link", np.eye(4)
    for i, row in enumerate(table.rows):
        child = f"link{i + 1}"
        body = ""
        if row.type == "revolute":
            origin = tail @ _rz(row.theta) @ _tz(row.d)
            axis = "0 0 1"
            tail = _tx(row.a) @ _rx(row.alpha)
            # The d offset lies along the joint axis, below the child frame; a along its x.
            body += _cylinder(np.array([0, 0, -row.d]), np.zeros(3), r)
            body += _cylinder(np.zeros(3), np.array([row.a, 0, 0]), r)
            jtype = "revolute"
        else:
            origin = tail @ _rz(row.theta) @ _tz(row.d) @ _tx(row.a) @ _rx(row.alpha)
            axis = "1 0 0"
            tail = np.eye(4)
            body += (
                f"    <visual><origin xyz=\"0 0 0\" rpy=\"0 0 0\"/><geometry><box size=\""
                f"{4 * r:.17g} {4 * r:.17g} {2 * r:.17g}\"/></geometry>"
                '<material name="grey"/></visual>\n'
                f"    <collision><origin xyz=\"0 0 0\" rpy=\"0 0 0\"/><geometry><box size=\""
                f"{4 * r:.17g} {4 * r:.17g} {2 * r:.17g}\"/></geometry></collision>\n"
            )
            jtype = "prismatic"
        out.append(_link(child, body))
        out.append(
            f'  <joint name="{row.name}" type="{jtype}">\n'
            f'    <parent link="{parent}"/><child link="{child}"/>\n'
            f"    {_origin(origin)}\n"
            f'    <axis xyz="{axis}"/>\n'
            f'    <limit lower="{row.lower:.17g}" upper="{row.upper:.17g}" effort="100"'
            ' velocity="2"/>\n'
            "  </joint>\n"
        )
        parent = child
    out.append(_link(table.tip))
    out.append(
        f'  <joint name="{table.tip}_joint" type="fixed">\n'
        f'    <parent link="{parent}"/><child link="{table.tip}"/>\n'
        f"    {_origin(tail)}\n"
        "  </joint>\n"
    )
    out.append("</robot>\n")
    return "".join(out)
