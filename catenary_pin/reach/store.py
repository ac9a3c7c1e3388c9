"""Reachability maps streamed to a Zarr store, chunk by chunk, by the workers themselves.

Layout (Zarr v3, one group):

==================  ===============  =========================================================
``centers``         (M, 3) float64   voxel centres
``orientations``    (K, 3, 3)        the attitudes tried at every voxel
``reachable``       (M, K) bool      pose solved, inside the limits, confirmed by FK
``q``               (M, K, nq) f32   configurations (NaN where unreachable), each confirmed by
                                     Pinocchio FK after rounding to float32
``reachability``    (M,) float64     the reachability index of each voxel
``manipulability``  (M,) float64     optional: mean Yoshikawa manipulability
==================  ===============  =========================================================

and the metadata as group attributes. The arrays are chunked along the voxels exactly as the
map's tasks are cut (``voxels_per_chunk``), so that each task writes whole Zarr chunks of its
own and no two tasks touch the same file; nothing is gathered by the client. The store is
written under a temporary name beside the target (``NAME.partial-PID``) and renamed when every
chunk is in (the attribute ``complete`` is set just before): an interrupted or failed run
leaves no store under the target name, and :func:`remove_partial` deletes the temporary one.
"""

from __future__ import annotations

import os
import shutil
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from catenary_pin import InvalidArgumentError

FORMAT = "catenary_pin.reach/1"


def is_zarr_path(path) -> bool:
    return os.fspath(path).rstrip("/\\").endswith(".zarr")


@dataclass(frozen=True)
class StoreWriter:
    """What a task needs to write its chunk: the temporary store's path and the chunking.

    Picklable (a path and two numbers), so that Dask sends it to the workers, which open the
    store themselves; the workers must see the same file system (local workers, or a shared
    folder)."""

    path: str
    voxels_per_chunk: int
    manipulability: bool

    def write(self, index: int, reachable: np.ndarray, q: np.ndarray, w: np.ndarray | None):
        import zarr

        g = zarr.open_group(self.path, mode="r+")
        a = index * self.voxels_per_chunk
        b = a + len(reachable)
        g["reachable"][a:b] = reachable
        g["q"][a:b] = q
        K = reachable.shape[1]
        g["reachability"][a:b] = reachable.sum(axis=1) / K
        if self.manipulability:
            count = reachable.sum(axis=1)
            total = np.where(reachable, w, 0.0).sum(axis=1)
            manip = np.full(len(count), np.nan)
            np.divide(total, count, out=manip, where=count > 0)
            g["manipulability"][a:b] = manip


def partial_path(target: Path) -> Path:
    return target.with_name(f"{target.name}.partial-{os.getpid()}")


def create(target, centers, orientations, K: int, nq: int, voxels_per_chunk: int,
           manipulability: bool, attrs: dict) -> StoreWriter:
    """Create the temporary store for ``target`` with its metadata and empty arrays."""
    import zarr

    target = Path(target)
    if not target.parent.is_dir():
        raise InvalidArgumentError("out", f"no folder {os.fspath(target.parent)!r}")
    tmp = partial_path(target)
    if tmp.exists():
        shutil.rmtree(tmp)
    g = zarr.open_group(str(tmp), mode="w")
    M = len(centers)
    c = max(1, int(voxels_per_chunk))
    g.create_array("centers", data=np.asarray(centers, dtype=float))
    g.create_array("orientations", data=np.asarray(orientations, dtype=float).reshape(-1, 3, 3))
    g.create_array("reachable", shape=(M, K), chunks=(c, K), dtype=bool, fill_value=False)
    g.create_array("q", shape=(M, K, nq), chunks=(c, K, nq), dtype=np.float32,
                   fill_value=np.nan)
    g.create_array("reachability", shape=(M,), chunks=(c,), dtype=float, fill_value=0.0)
    if manipulability:
        g.create_array("manipulability", shape=(M,), chunks=(c,), dtype=float,
                       fill_value=np.nan)
    g.attrs.update({**attrs, "format": FORMAT, "complete": False})
    return StoreWriter(str(tmp), c, bool(manipulability))


def finish(writer: StoreWriter, target, extra_attrs: dict) -> Path:
    """Mark the store complete and move it to ``target`` (replacing what is there)."""
    import zarr

    target = Path(target)
    g = zarr.open_group(writer.path, mode="r+")
    g.attrs.update({**extra_attrs, "complete": True})
    if target.exists() or target.is_symlink():
        if target.is_dir() and not target.is_symlink():
            shutil.rmtree(target)
        else:
            target.unlink()
    os.replace(writer.path, target)
    return target


def drain_io(timeout: float = 30.0) -> None:
    """Wait for the reads and writes zarr still runs on its IO thread's event loop. A write
    that a Ctrl-C interrupted in the calling thread goes on there, and would put files back into
    a store removed meanwhile (seen: a partial store left after Ctrl-C in process); a pending
    read would be reported destroyed at exit."""
    import asyncio

    try:
        from zarr.core import sync as zsync
    except ImportError:  # another zarr layout: nothing known to wait for
        return
    loop = zsync.loop[0]
    if loop is None or not loop.is_running():
        return

    async def pending():
        me = asyncio.current_task()
        await asyncio.gather(*[t for t in asyncio.all_tasks() if t is not me],
                             return_exceptions=True)

    try:
        asyncio.run_coroutine_threadsafe(pending(), loop).result(timeout)
    except Exception:  # a timeout or a closed loop: remove what is there anyway
        pass


def remove_partial(writer: StoreWriter | None) -> None:
    """Delete the temporary store of an interrupted or failed run, once zarr's pending writes
    into it have ended."""
    if writer is None:
        return
    drain_io()
    if os.path.isdir(writer.path):
        shutil.rmtree(writer.path, ignore_errors=True)


def open_store(path):
    """The group of a complete store written by :func:`finish`."""
    import zarr

    try:
        g = zarr.open_group(os.fspath(path), mode="r")
    except Exception as e:  # zarr raises several kinds for a missing or foreign folder
        raise InvalidArgumentError("map", f"cannot read {os.fspath(path)!r}: {e}") from None
    if g.attrs.get("format") != FORMAT:
        raise InvalidArgumentError("map", f"{os.fspath(path)!r} is not a reachability map")
    if not g.attrs.get("complete", False):
        raise InvalidArgumentError("map", f"{os.fspath(path)!r} is incomplete (an interrupted "
                                   f"run)")
    return g
