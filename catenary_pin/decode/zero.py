"""The neutral configuration's axes and nodes: the reference every decoder reads angles from."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from catenary_pin.robots.structure import axis_lines


@dataclass
class ZeroGeometry:
    """Axes and nodes at the neutral configuration, the reference of every decoding."""

    axes: np.ndarray  # (n, 3) unit axis (or translation) directions
    points: np.ndarray  # (n, 3) axis points
    nodes: np.ndarray  # (n_nodes, 3)
    ee: pin.SE3
    q0: np.ndarray


def zero_geometry(robot) -> ZeroGeometry:
    q0 = robot.neutral()
    lines = axis_lines(robot.model, robot.model.createData(), q0, robot.structure.joints)
    return ZeroGeometry(
        axes=np.array([ln.direction for ln in lines]),
        points=np.array([ln.point for ln in lines]),
        nodes=robot.nodes(q0),
        ee=robot.ee_pose(q0),
        q0=robot.chain_angles(q0),
    )
