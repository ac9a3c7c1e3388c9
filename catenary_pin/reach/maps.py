"""A reachability map in memory or on disk: :class:`ReachMap`, its ``.npz`` file and its Zarr
store (:mod:`catenary_pin.reach.store`), and :class:`RunStats`, how it was computed."""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from catenary_pin import InvalidArgumentError, __version__

from .grid import VoxelGrid

DEFAULT_CHUNK_POSES = 4000
"""Poses per chunk: milliseconds of kernel work, so that Dask's per-task overhead stays small
and a lost worker costs little."""

NPZ_KEYS = ("centers", "orientations", "reachable", "q", "reachability", "robot", "resolution",
            "version")


# --- the map ---------------------------------------------------------------------------------
@dataclass
class RunStats:
    """How a map was computed (not part of the map: these vary from run to run)."""

    engine: str  # "in-process", "local processes", "local threads" or the scheduler address
    workers: int  # Dask workers (0 in process)
    elapsed: float  # wall time of the solves, seconds (cluster start-up excluded)
    chunk_seconds: np.ndarray  # compute time of each chunk in its worker
    startup: float = 0.0  # cluster start or connection, seconds

    @property
    def cpu_seconds(self) -> float:
        return float(np.sum(self.chunk_seconds))


@dataclass
class ReachMap:
    """A reachability map: which of ``K`` attitudes the tool takes at each voxel.

    Attributes
    ----------
    robot : str
        The robot argument (anything :func:`catenary_pin.load_robot` accepts).
    resolution, center, radius
        The :class:`~catenary_pin.reach.grid.VoxelGrid`: voxel side, shoulder point, reach.
    centers : (M, 3) ndarray
        Voxel centres, world (robot base) frame.
    orientations : (K, 3, 3) ndarray
        The attitudes tried at every voxel; ``(0, 3, 3)`` for a position-only map.
    reachable : (M, K) bool ndarray
        Pose solved and confirmed by Pinocchio FK, inside the joint limits (``K = 1`` column for
        a position-only map).
    q : (M, K, nq) float32 array
        The configuration found, NaN where unreachable; confirmed by Pinocchio FK after its
        rounding to float32 (to ``FLOAT32_TOL`` of :mod:`catenary_pin.ik.batch`). For a map
        loaded from a Zarr store, the store's array itself (read on indexing).
    reachability : (M,) ndarray
        The reachability index :math:`D(v) = |\\{k : (v, R_k)\\ \\text{reachable}\\}| / K`
        (Zacharias et al. 2007); 0 or 1 for a position-only map.
    manipulability : (M,) ndarray or None
        Mean Yoshikawa manipulability over the reachable poses of each voxel (NaN where none).
    """

    robot: str
    resolution: float
    center: np.ndarray
    radius: float
    centers: np.ndarray
    orientations: np.ndarray
    reachable: np.ndarray
    q: np.ndarray
    reachability: np.ndarray
    manipulability: np.ndarray | None = None
    position_only: bool = False
    tool_axis: np.ndarray | None = None
    version: str = __version__
    chunk_poses: int = DEFAULT_CHUNK_POSES
    stats: RunStats | None = field(default=None, compare=False)

    @property
    def grid(self) -> VoxelGrid:
        g = self.__dict__.get("_grid")
        if g is None:
            g = VoxelGrid.around(self.center, self.radius, self.resolution)
            if not np.array_equal(g.centers, self.centers):
                raise InvalidArgumentError("map", "its voxel centres are not those of its grid")
            self.__dict__["_grid"] = g
        return g

    @property
    def poses(self) -> int:
        return int(self.reachable.size)

    @property
    def reachable_fraction(self) -> float:
        return float(self.reachable.mean()) if self.reachable.size else 0.0

    def arrays(self) -> dict[str, np.ndarray]:
        """The ``.npz`` contents (see :meth:`save`)."""
        out = {
            "centers": self.centers, "orientations": self.orientations,
            "reachable": np.asarray(self.reachable), "q": np.asarray(self.q[...]),
            "reachability": self.reachability,
            "robot": np.array(self.robot), "resolution": np.array(float(self.resolution)),
            "version": np.array(self.version), "center": self.center,
            "radius": np.array(float(self.radius)),
            "position_only": np.array(bool(self.position_only)),
            "tool_axis": (np.full(3, np.nan) if self.tool_axis is None
                          else np.asarray(self.tool_axis, dtype=float)),
            "chunk_poses": np.array(int(self.chunk_poses)),
        }
        if self.manipulability is not None:
            out["manipulability"] = self.manipulability
        if self.stats is not None:
            out["workers"] = np.array(int(self.stats.workers))
            out["elapsed"] = np.array(float(self.stats.elapsed))
            out["chunk_seconds"] = np.asarray(self.stats.chunk_seconds, dtype=float)
        return out

    def save(self, path: str | os.PathLike) -> Path:
        """Write the map as a compressed ``.npz`` (no pickles: strings are numpy unicode), under
        a temporary name renamed when complete (an interruption leaves no partial file)."""
        path = Path(path)
        tmp = path.with_name(f"{path.name}.partial-{os.getpid()}")
        try:
            with open(tmp, "wb") as f:  # a file object: numpy would append ".npz" to a name
                np.savez_compressed(f, **self.arrays())
            os.replace(tmp, path)
        finally:
            if tmp.exists():
                tmp.unlink()
        return path

    @classmethod
    def load(cls, path: str | os.PathLike) -> ReachMap:
        """Read a map written by :meth:`save` (``.npz``) or streamed to a Zarr store
        (``--out map.zarr``, :mod:`catenary_pin.reach.store`). From a store, ``reachable`` and
        the per-voxel arrays are read into memory and ``q`` stays on disk (a Zarr array)."""
        from .store import is_zarr_path

        if is_zarr_path(path) or os.path.isdir(path):
            return cls.from_store(path)
        try:
            with np.load(path, allow_pickle=False) as z:
                d = {k: z[k] for k in z.files}
        except (OSError, ValueError) as e:
            raise InvalidArgumentError("map", f"cannot read {os.fspath(path)!r}: {e}") from None
        missing = [k for k in NPZ_KEYS + ("center", "radius") if k not in d]
        if missing:
            raise InvalidArgumentError("map", f"{os.fspath(path)!r} is not a reachability map "
                                       f"(missing {', '.join(missing)})")
        axis = d.get("tool_axis")
        stats = None
        if "chunk_seconds" in d:
            stats = RunStats("file", int(d["workers"]), float(d["elapsed"]), d["chunk_seconds"])
        return cls(
            robot=str(d["robot"]), resolution=float(d["resolution"]), center=d["center"],
            radius=float(d["radius"]), centers=d["centers"], orientations=d["orientations"],
            reachable=d["reachable"], q=d["q"], reachability=d["reachability"],
            manipulability=d.get("manipulability"),
            position_only=bool(d.get("position_only", False)),
            tool_axis=None if axis is None or np.isnan(axis).all() else axis,
            version=str(d["version"]),
            chunk_poses=int(d.get("chunk_poses", DEFAULT_CHUNK_POSES)), stats=stats,
        )

    @classmethod
    def from_store(cls, path: str | os.PathLike) -> ReachMap:
        """The map of a complete Zarr store (:func:`catenary_pin.reach.store.open_store`)."""
        from .store import open_store

        g = open_store(path)
        a = g.attrs
        stats = None
        if "elapsed" in a:
            stats = RunStats(str(a.get("engine", "file")), int(a.get("workers", 0)),
                             float(a["elapsed"]), np.asarray(a.get("chunk_seconds", [])))
        axis = a.get("tool_axis")
        manip = g["manipulability"][...] if "manipulability" in g else None
        return cls(
            robot=str(a["robot"]), resolution=float(a["resolution"]),
            center=np.asarray(a["center"], dtype=float), radius=float(a["radius"]),
            centers=g["centers"][...], orientations=g["orientations"][...],
            reachable=g["reachable"][...], q=g["q"], reachability=g["reachability"][...],
            manipulability=manip, position_only=bool(a.get("position_only", False)),
            tool_axis=None if axis is None else np.asarray(axis, dtype=float),
            version=str(a.get("version", "")),
            chunk_poses=int(a.get("chunk_poses", DEFAULT_CHUNK_POSES)), stats=stats)

    def metadata(self) -> dict:
        """The scalar fields, as JSON-able values (a Zarr store's attributes)."""
        return {"robot": self.robot, "resolution": float(self.resolution),
                "center": [float(x) for x in self.center], "radius": float(self.radius),
                "position_only": bool(self.position_only),
                "tool_axis": None if self.tool_axis is None else
                [float(x) for x in self.tool_axis],
                "version": self.version, "chunk_poses": int(self.chunk_poses)}

    def same_map(self, other: ReachMap) -> bool:
        """True when every array of the map proper is equal bit for bit (NaN equal to NaN)."""
        a, b = self.arrays(), other.arrays()
        skip = {"workers", "elapsed", "chunk_seconds", "chunk_poses"}  # how, not what
        if set(a) - skip != set(b) - skip:
            return False
        return all(_same_bits(a[k], b[k]) for k in a if k not in skip)


def _same_bits(x: np.ndarray, y: np.ndarray) -> bool:
    x, y = np.asarray(x), np.asarray(y)
    if x.shape != y.shape or x.dtype != y.dtype:
        return False
    if x.dtype.kind in "fc":
        return x.tobytes() == y.tobytes()
    return bool(np.array_equal(x, y))


