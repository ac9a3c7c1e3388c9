"""Loading robots: bundled DH robots, example-robot-data robots and any URDF file."""

from __future__ import annotations

import math
import os
import re
import sysconfig
import threading
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pinocchio as pin

from catenary_pin.errors import (
    InvalidArgumentError,
    RobotNotFoundError,
    UnsupportedStructureError,
    URDFError,
)
from catenary_pin.robots.structure import NodeStructure, analyse, axis_lines
from catenary_pin.validate import finite_real, real_array

#: Structure defect accepted without a tolerance (relative to the joint placements' scale).
ROUNDING = 1e-6

#: Largest accepted joint value: beyond it a float cannot resolve a fraction of a turn.
Q_BOUND = 1e6


def _robots_dir() -> Path:
    """The bundled URDFs: package data in an installed wheel, the checkout's ``robots/`` in an
    editable install (pyproject maps that folder to ``catenary_pin/robots/data`` in the wheel)."""
    here = Path(__file__).resolve().parent
    for candidate in (here / "data", here.parent.parent / "robots"):
        if (candidate / "pa10.urdf").is_file():
            return candidate
    return here / "data"


ROBOTS_DIR = _robots_dir()
BUNDLED = ("planar7", "cart9", "dlr7", "pa10", "iiwa14")

# example-robot-data ships URDFs only; these names map to the files users expect.
_ERD_ALIASES = {
    "double_pendulum": "double_pendulum_description/urdf/double_pendulum.urdf",
    "double_pendulum_continuous":
        "double_pendulum_description/urdf/double_pendulum_continuous.urdf",
    "double_pendulum_simple": "double_pendulum_description/urdf/double_pendulum_simple.urdf",
    "asr_twodof": "asr_twodof_description/urdf/TwoDofs.urdf",
    "panda": "panda_description/urdf/panda.urdf",
    "ur3": "ur_description/urdf/ur3_robot.urdf",
    "ur5": "ur_description/urdf/ur5_robot.urdf",
    "ur10": "ur_description/urdf/ur10_robot.urdf",
    "xarm7": "xarm_description/urdf/xarm7.urdf",
    "so100": "so_arm_description/urdf/so100.urdf",
    "so101": "so_arm_description/urdf/so101.urdf",
    "kinova": "kinova_description/robots/kinova.urdf",
    "tiago": "tiago_description/robots/tiago.urdf",
    "tiago_no_hand": "tiago_description/robots/tiago_no_hand.urdf",
    "tiago_dual": "tiago_description/robots/tiago_dual.urdf",
    "tiago_pro": "tiago_pro_description/robots/tiago_pro.urdf",
    "talos": "talos_data/robots/talos_reduced.urdf",
    "talos_left_arm": "talos_data/robots/talos_left_arm.urdf",
    "panda_collision": "panda_description/urdf/panda_collision.urdf",
}

# Joints of a hand, not of the arm: the default tip stops before them (a finger or a jaw is
# never the arm's flange).
_TIP_WORDS = ("tcp", "tool", "end_effector", "endpoint", "flange", "gripper_base", "hand")
_HAND_WORDS = ("finger", "gripper", "jaw", "thumb", "knuckle", "palm", "hand_")


def example_robot_data_dir() -> Path | None:
    """Folder of example-robot-data's robots, as installed by its wheel (``cmeel.prefix``)."""
    env = os.environ.get("EXAMPLE_ROBOT_DATA_MODEL_DIR")
    candidates = [Path(env)] if env else []
    for key in ("purelib", "platlib"):
        candidates.append(
            Path(sysconfig.get_paths()[key]) / "cmeel.prefix/share/example-robot-data/robots"
        )
    for c in candidates:
        if c.is_dir():
            return c
    return None


def resolve_urdf(name_or_path: str | os.PathLike) -> tuple[str, Path]:
    """Map a bundled name, an example-robot-data name or a path to ``(name, urdf_path)``."""
    if not isinstance(name_or_path, (str, os.PathLike)):
        raise InvalidArgumentError(
            "name_or_path", f"expected a robot name or a URDF path, got {type(name_or_path)!r}"
        )
    text = os.fspath(name_or_path)
    if text in BUNDLED:
        return text, ROBOTS_DIR / f"{text}.urdf"
    erd = example_robot_data_dir()
    if erd is not None and not text.endswith(".urdf"):
        rel = _ERD_ALIASES.get(text, f"{text}_description/urdf/{text}.urdf")
        if (erd / rel).is_file():
            return text, erd / rel
        # a plain file name only: "*" or "ur?" would glob some other robot
        plain = re.fullmatch(r"[\w.\-]+", text) is not None
        found = sorted(erd.glob(f"*/*/{text}.urdf")) if plain else []
        if found:  # any other robot example-robot-data ships, by its file's name
            return text, found[0]
    path = Path(text)
    if path.is_file():
        return path.stem, path
    if path.suffix == ".urdf" or os.sep in text:
        raise RobotNotFoundError(f"URDF file not found: {text}")
    shipped = sorted(p.stem for p in erd.glob("*/*/*.urdf")) if erd is not None else []
    known = ", ".join(dict.fromkeys(BUNDLED + tuple(_ERD_ALIASES) + tuple(shipped)))
    raise RobotNotFoundError(
        f"unknown robot {text!r}: not a bundled robot, an example-robot-data robot or a file. "
        f"Known names: {known}"
    )


@dataclass
class Robot:
    """A Pinocchio model with the node structure the catenary method works on.

    Attributes:
        name: robot name (bundled name, example-robot-data name or URDF file stem).
        urdf: path of the URDF used.
        model, data: the Pinocchio model and a data buffer for the caller's own Pinocchio calls
            (one thread). :meth:`nodes` and :meth:`ee_pose` use one ``Data`` per thread
            (:meth:`fk_data`) and each :class:`~catenary_pin.IKSolver` owns its own, so a Robot
            may be shared by solvers and readers in several threads.
        ee_frame: name of the end-effector frame; ``ee_frame_id`` its Pinocchio id.
        structure: the :class:`~catenary_pin.robots.structure.NodeStructure`.
    """

    name: str
    urdf: Path
    model: pin.Model
    data: pin.Data
    ee_frame: str
    ee_frame_id: int
    structure: NodeStructure
    notes: list[str] = field(default_factory=list)
    solvers: dict = field(default_factory=dict, repr=False, compare=False)  # solve_ik's cache

    @property
    def kind(self) -> str:
        return self.structure.kind

    @property
    def nq(self) -> int:
        return self.model.nq

    @property
    def approximate(self) -> bool:
        return self.structure.approximate

    @property
    def chain_names(self) -> list[str]:
        return [self.model.names[j] for j in self.structure.joints]

    @property
    def revolute(self) -> np.ndarray:
        """Per chain joint, whether it turns (True) or slides (False); read once from the axes."""
        mask = self.__dict__.get("_revolute")
        if mask is None:
            lines = axis_lines(self.model, self.model.createData(), self.neutral(),
                               self.structure.joints)
            mask = self.__dict__["_revolute"] = np.array([ln.revolute for ln in lines])
        return mask

    @property
    def link_lengths(self) -> np.ndarray:
        return self.structure.link_lengths

    @property
    def reach(self) -> float:
        return self.structure.reach

    def neutral(self) -> np.ndarray:
        """Pinocchio's neutral configuration, each 1-DOF joint off the chain moved into its
        limits (the chain's joints at 0)."""
        return self._chain_slots()[2].copy()

    def fk_data(self) -> pin.Data:
        """This thread's Pinocchio ``Data`` for the robot's own FK (:meth:`nodes`,
        :meth:`ee_pose`), created on the thread's first call: another thread's FK can never
        land between an FK call and the read of its result (about 0.1 us a call, where a lock
        costs as much and a ``Data`` per call 45 us)."""
        local = self.__dict__.get("_fk_local")
        if local is None:
            local = self.__dict__.setdefault("_fk_local", threading.local())  # atomic
        data = getattr(local, "data", None)
        if data is None:
            data = local.data = self.model.createData()
        return data

    def nodes(self, q: np.ndarray) -> np.ndarray:
        """Node points (world frame, shape (n_nodes, 3)) of configuration ``q``, by Pinocchio."""
        q = self.check_q(q)
        data = self.fk_data()
        pin.framesForwardKinematics(self.model, data, q)
        s = self.structure
        out = np.empty((s.n_nodes, 3))
        for i, (f, loc) in enumerate(zip(s.node_frames, s.node_local, strict=True)):
            m = data.oMf[self.ee_frame_id] if f is None else data.oMi[f]
            out[i] = m.act(loc)
        return out

    def ee_pose(self, q: np.ndarray) -> pin.SE3:
        """End-effector placement in the world frame (Pinocchio FK)."""
        q = self.check_q(q)
        data = self.fk_data()
        pin.framesForwardKinematics(self.model, data, q)
        return data.oMf[self.ee_frame_id].copy()

    def __getstate__(self):  # the per-thread buffers and cached solvers stay behind
        state = dict(self.__dict__)
        state.pop("_fk_local", None)
        state["solvers"] = {}
        return state

    # --- joint-space helpers --------------------------------------------------------------------
    def check_q(self, q, name: str = "q") -> np.ndarray:
        """``q`` as a finite configuration vector; the error names ``name``."""
        if isinstance(q, np.ndarray) and q.dtype == np.float64 and q.shape == (self.model.nq,):
            v = q  # the common case, checked without a conversion
        else:
            v = real_array(q, name)
        if v.shape != (self.model.nq,):
            raise InvalidArgumentError(name, f"expected shape ({self.model.nq},), got {v.shape}")
        big = float(np.abs(v).max()) if v.size else 0.0  # NaN when an entry is NaN
        if not math.isfinite(big):
            raise InvalidArgumentError(name, "contains NaN or infinite values")
        if big > Q_BOUND:
            raise InvalidArgumentError(name, f"values beyond {Q_BOUND:g}: no joint angle or "
                                       "position that far keeps float precision")
        return v

    def _chain_slots(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``idx_q`` of each chain joint, which of them are continuous (cos, sin), the neutral
        configuration: computed once (model.joints from Python costs microseconds a call)."""
        slots = self.__dict__.get("_slots")
        if slots is None:
            joints = [self.model.joints[j] for j in self.structure.joints]
            slots = (np.array([jm.idx_q for jm in joints], dtype=int),
                     np.array([jm.nq == 2 for jm in joints], dtype=bool),
                     _neutral_inside(self.model, self.structure.joints))
            self.__dict__["_slots"] = slots
        return slots

    def chain_angles(self, q: np.ndarray) -> np.ndarray:
        """Chain joint values (angle or displacement) of a Pinocchio configuration."""
        idx, two, _ = self._chain_slots()
        q = np.asarray(q, dtype=float)
        out = q[idx]
        if two.any():  # continuous joint stored as (cos, sin)
            out[two] = np.arctan2(q[idx[two] + 1], q[idx[two]])
        return out

    def configuration(self, angles: np.ndarray, q_ref: np.ndarray | None = None) -> np.ndarray:
        """Pinocchio configuration with the chain joints set to ``angles`` (others from q_ref)."""
        idx, two, q0 = self._chain_slots()
        q = q0.copy() if q_ref is None else np.array(q_ref, dtype=float)
        a = np.asarray(angles, dtype=float)
        if a.shape != idx.shape:
            raise InvalidArgumentError("angles", f"expected {len(idx)} chain values, got shape "
                                       f"{a.shape}")
        if two.any():
            q[idx[~two]] = a[~two]
            q[idx[two]], q[idx[two] + 1] = np.cos(a[two]), np.sin(a[two])
        else:
            q[idx] = a
        return q

    def configurations(self, angles: np.ndarray) -> np.ndarray:
        """Pinocchio configurations (N, nq) of chain values (N, n), one per row."""
        idx, two, q0 = self._chain_slots()
        a = np.asarray(angles, dtype=float)
        if a.ndim != 2 or a.shape[1] != len(idx):
            raise InvalidArgumentError("angles", f"expected shape (N, {len(idx)}), got {a.shape}")
        Q = np.tile(q0, (len(a), 1))
        Q[:, idx[~two]] = a[:, ~two]
        if two.any():
            Q[:, idx[two]], Q[:, idx[two] + 1] = np.cos(a[:, two]), np.sin(a[:, two])
        return Q

    def chain_limits(self) -> tuple[np.ndarray, np.ndarray]:
        lo, hi = [], []
        for j in self.structure.joints:
            jm = self.model.joints[j]
            if jm.nq == 2:
                lo.append(-np.inf)
                hi.append(np.inf)
            else:
                lo.append(self.model.lowerPositionLimit[jm.idx_q])
                hi.append(self.model.upperPositionLimit[jm.idx_q])
        return np.array(lo), np.array(hi)

    def random_configuration(self, rng: np.random.Generator) -> np.ndarray:
        """A configuration drawn uniformly inside the chain's limits (``[-pi, pi]`` if none)."""
        lo, hi = self.chain_limits()
        lo = np.where(np.isfinite(lo), lo, -np.pi)
        hi = np.where(np.isfinite(hi), hi, np.pi)
        return self.configuration(rng.uniform(lo, hi))

    def __repr__(self) -> str:
        s = self.structure
        return (
            f"Robot({self.name!r}, kind={s.kind!r}, nq={self.nq}, ee_frame={self.ee_frame!r}, "
            f"links={np.round(s.link_lengths, 6).tolist()}"
            + (f", approximate residual={s.residual:.3g}" if s.approximate else "")
            + ")"
        )


def _neutral_inside(model: pin.Model, chain) -> np.ndarray:
    """The neutral configuration with each 1-DOF joint off ``chain`` moved into its finite
    limits: those joints (Centauro's other arm, whose neutral 0 is outside [-3.43, -0.014]) stay
    there in every returned configuration. The chain's joints keep Pinocchio's neutral, the
    reference of the kernels' placements."""
    q = pin.neutral(model)
    lo, hi = model.lowerPositionLimit, model.upperPositionLimit
    on_chain = set(chain)
    for j, jm in enumerate(model.joints):
        i = jm.idx_q
        if j == 0 or j in on_chain:
            continue
        if jm.nq == 1 and np.isfinite(lo[i]) and np.isfinite(hi[i]) and lo[i] <= hi[i]:
            q[i] = min(max(q[i], lo[i]), hi[i])
    return q


def _chain_to(model: pin.Model, joint: int) -> list[int]:
    chain = []
    while joint > 0:
        chain.append(joint)
        joint = model.parents[joint]
    return chain[::-1]


def _hand_joints(model: pin.Model) -> set[int]:
    """Joints of a hand (by name) and prismatic leaf joints below the arm (fingers). A mimic
    joint of the arm itself stays in it, so that the load refuses it rather than solving a
    shorter arm."""
    hand = set()
    for j in range(1, model.njoints):
        name = model.names[j].lower()
        if model.parents[j] in hand or any(w in name for w in _HAND_WORDS):
            hand.add(j)
    # A prismatic leaf joint after revolute ones is a finger (Panda, Baxter), not a track.
    children = {model.parents[j] for j in range(1, model.njoints)}
    for j in range(1, model.njoints):
        short = model.joints[j].shortname()
        prismatic = "Prismatic" in short or short.startswith("JointModelP")
        if prismatic and j not in children and model.parents[j] > 0:
            hand.add(j)
    return hand


def _body_frame(model: pin.Model, joint: int) -> int | None:
    """The body frame the joint carries that names a tool (TCP, tool, end effector, flange,
    hand), else the last one in URDF order: its link or a fixed child of it."""
    ids = [fid for fid, f in enumerate(model.frames)
           if f.type == pin.FrameType.BODY and f.parentJoint == joint]
    for word in _TIP_WORDS:  # a tool frame if the URDF names one, not a sensor's link
        named = [fid for fid in ids if word in model.frames[fid].name.lower()]
        if named:
            return named[-1]
    return ids[-1] if ids else None


def arm_tips(model: pin.Model) -> tuple[int, list[int], list[int | None]]:
    """The longest chains of arm joints (hand, finger and jaw joints excluded): their length,
    their last joints and the default tip frame of each (None where the joint moves no body)."""
    hand = _hand_joints(model)
    depth = {0: 0}
    for j in range(1, model.njoints):
        depth[j] = depth[model.parents[j]] + (0 if j in hand else 1)
    arm = [j for j in range(1, model.njoints) if j not in hand]
    if not arm:
        raise URDFError("the model has no moving body: no serial chain to solve for")
    deepest = max(depth[j] for j in arm)
    ends = [j for j in arm if depth[j] == deepest]
    return deepest, ends, [_body_frame(model, j) for j in ends]


def _default_ee_frame(model: pin.Model) -> int:
    """The arm's tip: the last body carried by the last joint of the longest chain of arm joints
    (hand, finger and jaw joints excluded: a finger is never the tip). Several arms of
    that length (Baxter) are refused: the caller names one with ``ee_frame``."""
    deepest, ends, tips = arm_tips(model)
    if len(ends) > 1:
        names = [model.frames[f].name for f in tips if f is not None]
        raise InvalidArgumentError(
            "ee_frame", f"the model has {len(ends)} arms of {deepest} joints (ending at "
            f"{[model.names[j] for j in ends]}): pass ee_frame= one of their frames, e.g. "
            f"{names}")
    if tips[0] is None:
        raise URDFError(f"joint {model.names[ends[0]]!r} moves no body frame")
    return tips[0]


def _frame_id(model: pin.Model, name: str, path: Path) -> int:
    """The id of frame ``name``; a name shared by several frames (a fixed joint and its child
    link) is served when they coincide, and refused when they do not."""
    ids = [i for i, f in enumerate(model.frames) if f.name == name]
    if not ids:
        frames = [f.name for f in model.frames]
        raise InvalidArgumentError("ee_frame", f"no frame {name!r} in {path.name}; frames are "
                                   f"{frames}")
    if len(ids) > 1:
        data = model.createData()
        pin.framesForwardKinematics(model, data, pin.neutral(model))
        first = data.oMf[ids[0]]
        same = all(model.frames[i].parentJoint == model.frames[ids[0]].parentJoint
                   and np.allclose((first.inverse() * data.oMf[i]).homogeneous, np.eye(4),
                                   atol=1e-12) for i in ids[1:])
        if not same:
            kinds = [str(model.frames[i].type).split(".")[-1] for i in ids]
            raise InvalidArgumentError(
                "ee_frame", f"{len(ids)} frames of {path.name} are named {name!r} ({kinds}) "
                "and lie at different places: rename one in the URDF")
    return ids[0]


def load_robot(
    name_or_path: str | os.PathLike,
    ee_frame: str | None = None,
    tolerance: float | None = None,
    tip_offset=None,
) -> Robot:
    """Load a robot and analyse its node structure.

    Args:
        name_or_path: a bundled robot (``planar7``, ``cart9``, ``dlr7``, ``pa10``, ``iiwa14``), an
            example-robot-data robot (``double_pendulum``, ``asr_twodof``, ``panda``, ``ur5``...) or
            the path of a URDF file.
        ee_frame: end-effector frame name; by default the tip frame of the deepest chain.
        tolerance: largest accepted geometric defect (axis miss distance, link length change), in
            model units. The default, ``1e-6`` times the chain's scale, accepts exact structures
            and the defects of URDF rounding; a defect above ``1e-9`` times the scale marks the
            robot approximate (its solutions are polished, then confirmed by FK).
        tip_offset: a point in the end-effector frame to use as the tip (adds a frame
            ``catenary_tip``). Without it, a planar chain whose end-effector frame sits on the last
            joint axis (a pendulum described without a tip frame) is given a tip at the last
            body's centre of mass, which ``Robot.notes`` reports.

    Raises:
        RobotNotFoundError: unknown name or missing file.
        URDFError: the file cannot be parsed or holds no serial chain.
        UnsupportedStructureError: the chain is not one the method supports (the message names
            the joints and the offset).
    """
    name, path = resolve_urdf(name_or_path)
    if tolerance is not None:
        if finite_real(tolerance) is None or tolerance <= 0:
            raise InvalidArgumentError("tolerance", f"must be a positive finite number, got "
                                       f"{tolerance!r}")
    try:
        model = pin.buildModelFromUrdf(str(path))
    except Exception as e:  # Pinocchio raises ValueError/RuntimeError with parser messages
        raise URDFError(f"cannot parse URDF {path}: {e}") from None
    if model.njoints <= 1:
        raise URDFError(f"URDF {path} has no moving joint")
    if ee_frame is None:
        fid = _default_ee_frame(model)
    else:
        if not isinstance(ee_frame, str):
            raise InvalidArgumentError("ee_frame", f"expected a frame name, got {ee_frame!r}")
        fid = _frame_id(model, ee_frame, path)
    notes: list[str] = []
    if tip_offset is not None:
        try:
            off = np.asarray(tip_offset, dtype=float)
        except (TypeError, ValueError, OverflowError):
            raise InvalidArgumentError("tip_offset", "must be 3 finite numbers") from None
        if off.shape != (3,) or not np.all(np.isfinite(off)):
            raise InvalidArgumentError("tip_offset", "must be 3 finite numbers")
        fid = _add_tip(model, fid, off)
    chain = _chain_to(model, model.frames[fid].parentJoint)
    _check_limits(path, model, chain)
    _unset_limits(model, chain, notes)
    if not chain:
        raise URDFError(f"frame {model.frames[fid].name!r} is not carried by a moving joint")
    for j in chain:
        if model.joints[j].nv != 1:
            raise URDFError(
                f"joint {model.names[j]!r} has {model.joints[j].nv} degrees of freedom; "
                "only 1-DOF joints (revolute, continuous, prismatic) make a serial chain"
            )
    # A scale from the joint placements, so that unit-free robots get a proportionate tolerance.
    scale = max(1.0, sum(np.linalg.norm(model.jointPlacements[j].translation) for j in chain))
    default_tol = 1e-9 * scale
    # Without a tolerance, defects of URDF rounding (rpy written to 4 or 5 digits: xArm7's
    # shoulder axes miss by 0.5 um) are accepted as approximate; the FK check is 1e-6.
    tolerance = tolerance or ROUNDING * scale
    try:
        structure = analyse(model, fid, chain, tolerance, default_tol)
    except UnsupportedStructureError as e:
        # The default tip of a chain whose last frame lies on its last axis (a pendulum without
        # a tip frame): the last body's centre of mass, which notes report. A requested frame is
        # never replaced.
        tip = _tip_off_axis(model, fid, notes) if ee_frame is None and tip_offset is None \
            else fid
        if tip == fid:
            raise UnsupportedStructureError(
                f"{e}. Try another ee_frame (the arm's flange or tool frame), "
                "tip_offset=(x, y, z) for a point off the last axis, or tolerance= above the "
                "offset to accept a near-structure") from None
        fid = tip
        structure = analyse(model, fid, chain, tolerance, default_tol)
    _refuse_mimic(path, model, chain)  # after the structure: its report names more joints
    return Robot(
        name=name, urdf=path, model=model, data=model.createData(),
        ee_frame=model.frames[fid].name, ee_frame_id=fid, structure=structure, notes=notes,
    )


def _add_tip(model: pin.Model, fid: int, offset: np.ndarray) -> int:
    f = model.frames[fid]
    placement = f.placement * pin.SE3(np.eye(3), offset)
    return model.addFrame(pin.Frame("catenary_tip", f.parentJoint, fid, placement,
                                    pin.FrameType.OP_FRAME))


def _tip_off_axis(model: pin.Model, fid: int, notes: list[str]) -> int:
    """Give a tip to a chain whose end-effector frame lies on its last revolute axis."""
    f = model.frames[fid]
    j = f.parentJoint
    data = model.createData()
    q = pin.neutral(model)
    pin.computeJointJacobians(model, data, q)
    pin.framesForwardKinematics(model, data, q)
    col = np.asarray(data.J).reshape(6, model.nv)[:, model.joints[j].idx_v]  # (6,) when nv = 1
    w = col[3:]
    if np.linalg.norm(w) < 1e-9:
        return fid
    w = w / np.linalg.norm(w)
    p = data.oMf[fid].translation
    axis_point = np.cross(w, col[:3])
    if np.linalg.norm(np.cross(p - axis_point, w)) > 1e-9:
        return fid
    com = model.inertias[j].lever
    com_world = data.oMi[j].act(com)
    if np.linalg.norm(np.cross(com_world - axis_point, w)) < 1e-6:
        return fid
    notes.append(
        f"frame {f.name!r} lies on the last joint axis; using the centre of mass of the last body "
        f"({np.round(com, 6).tolist()} in joint {model.names[j]!r}) as the tip frame 'catenary_tip'"
    )
    frame_in_joint = f.placement
    return _add_tip(model, fid, frame_in_joint.actInv(com))


def _refuse_mimic(path: Path, model: pin.Model, chain: list[int]) -> None:
    """Pinocchio loads a mimic joint as a free joint: a solution would break the relation."""
    import xml.etree.ElementTree as ET

    names = {model.names[j] for j in chain}
    try:
        root = ET.parse(path).getroot()
    except ET.ParseError as e:
        raise URDFError(f"cannot parse URDF {path}: {e}") from None
    for joint in root.iter("joint"):
        name = joint.get("name")
        if name not in names:
            continue
        mimic = joint.find("mimic")
        if mimic is not None:
            raise UnsupportedStructureError(
                f"joint {name!r} mimics {mimic.get('joint')!r}: mimic joints are not supported "
                "(the node problem would move it freely); remove the mimic or fix the joint")


def _check_limits(path: Path, model: pin.Model, chain: list[int]) -> None:
    """Inverted limits leave no admissible value: every solve would say joint_limits."""
    for j in chain:
        jm = model.joints[j]
        for i in range(jm.idx_q, jm.idx_q + jm.nq):
            lo, hi = model.lowerPositionLimit[i], model.upperPositionLimit[i]
            if lo > hi:
                raise URDFError(f"joint {model.names[j]!r} in {path.name}: lower limit {lo:g} is "
                                f"above the upper limit {hi:g}")


def _unset_limits(model: pin.Model, chain: list[int], notes: list[str]) -> None:
    """URDF exporters write lower = upper = 0 for 'no limit'; such a joint could not move."""
    for j in chain:
        jm = model.joints[j]
        if jm.nq != 1 or not jm.shortname().startswith(("JointModelR", "JointModelRevolute")):
            continue
        i = jm.idx_q
        if model.lowerPositionLimit[i] == model.upperPositionLimit[i]:
            # Unlimited, not [-pi, pi]: a tracked angle then unwraps past +-pi instead of
            # jumping by 2 pi (random configurations still sample [-pi, pi]).
            model.lowerPositionLimit[i], model.upperPositionLimit[i] = -np.inf, np.inf
            notes.append(f"joint {model.names[j]!r} has lower = upper limit in the URDF; "
                         "treated as unlimited")
