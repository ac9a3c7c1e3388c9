"""The voxel grid of a reachability map: cubes of side ``resolution`` over the reachable ball."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from catenary_pin import InvalidArgumentError


@dataclass(frozen=True)
class VoxelGrid:
    """Cubic voxels of side ``resolution`` that meet the ball of ``radius`` about ``center``.

    The lattice is anchored on the centre (the shoulder point), so that one voxel is centred on it
    and the slices through the shoulder are lattice planes. Voxel :math:`(i, j, k)` has centre
    :math:`c + h\\,(i, j, k)` with :math:`h` the resolution; it is kept when its cube meets the
    ball, i.e. when :math:`h\\,|(i, j, k)| \\le \\rho + h\\sqrt3/2`. Voxels are listed in C order
    of :math:`(i, j, k)`, so the grid is the same on every machine and for every worker count.

    Attributes
    ----------
    center : numpy.ndarray
        Ball centre, world frame (3,).
    resolution : float
        Voxel side :math:`h`.
    radius : float
        Ball radius :math:`\\rho` (the arm's reach from the shoulder).
    index : numpy.ndarray
        Integer lattice coordinates ``(M, 3)`` of the kept voxels.
    """

    center: np.ndarray
    resolution: float
    radius: float
    index: np.ndarray = field(repr=False)

    @classmethod
    def around(cls, center, radius: float, resolution: float) -> VoxelGrid:
        """The voxels meeting the ball of ``radius`` about ``center`` (see the class)."""
        h = _positive(resolution, "resolution")
        rho = _positive(radius, "radius")
        c = np.asarray(center, dtype=float).reshape(3)
        n = int(np.ceil(rho / h + np.sqrt(3.0) / 2.0))
        if (2 * n + 1) ** 3 > 2**31 - 1 or cls.estimate(rho, h) > 2**31 - 1:
            raise InvalidArgumentError("resolution", f"{h:g} gives more than 2^31 lattice cells "
                                       f"over a ball of radius {rho:g}")
        # Slab by slab (i fixed): the work arrays are one plane of the lattice, not its cube.
        ax = np.arange(-n, n + 1)
        jj, kk = np.meshgrid(ax, ax, indexing="ij")
        jk = np.stack([jj.ravel(), kk.ravel()], axis=1)
        r2 = (jk.astype(float) ** 2).sum(axis=1)
        bound = rho + h * np.sqrt(3.0) / 2.0
        slabs = []
        for i in ax:
            keep = h * np.sqrt(i * i + r2) <= bound  # the exact integers of |(i, j, k)|^2
            if keep.any():
                sel = jk[keep]
                slabs.append(np.column_stack([np.full(len(sel), i), sel]))
        ijk = np.concatenate(slabs) if slabs else np.zeros((0, 3), dtype=np.int64)
        return cls(c, h, rho, ijk.astype(np.int64))

    @staticmethod
    def estimate(radius: float, resolution: float) -> int:
        """An upper bound of the voxel count of :meth:`around`, before building anything: the
        lattice points in the ball of radius :math:`\\rho/h + \\sqrt3/2 + 1`."""
        h = _positive(resolution, "resolution")
        rho = _positive(radius, "radius")
        r = rho / h + np.sqrt(3.0) / 2.0 + 1.0
        return int(min(4.0 / 3.0 * np.pi * r**3 + 1.0, 2.0**62))

    @property
    def centers(self) -> np.ndarray:
        """Voxel centres ``(M, 3)``, world frame."""
        return self.center + self.resolution * self.index

    def __len__(self) -> int:
        return len(self.index)

    @property
    def half_width(self) -> int:
        """Largest lattice coordinate in absolute value (the lattice spans ``[-n, n]^3``)."""
        return int(np.abs(self.index).max()) if len(self.index) else 0

    def lookup(self, points) -> np.ndarray:
        """Voxel number of each point (``(N,)``, -1 outside the grid).

        A point belongs to the voxel whose centre is nearest: :math:`\\mathrm{round}((p - c)/h)`.
        """
        p = np.asarray(points, dtype=float).reshape(-1, 3)
        n = self.half_width
        table = self._table()
        ijk = np.rint((p - self.center) / self.resolution)
        inside = np.all(np.abs(ijk) <= n, axis=1) & np.all(np.isfinite(ijk), axis=1)
        out = np.full(len(p), -1, dtype=np.int64)
        a = ijk[inside].astype(np.int64) + n
        out[inside] = table[a[:, 0], a[:, 1], a[:, 2]]
        return out

    def _table(self) -> np.ndarray:
        """Dense ``(2n+1)^3`` array of voxel numbers (-1 where none), built once."""
        table = self.__dict__.get("_lookup")
        if table is None:
            n = self.half_width
            table = np.full((2 * n + 1,) * 3, -1, dtype=np.int64)
            a = self.index + n
            table[a[:, 0], a[:, 1], a[:, 2]] = np.arange(len(self.index))
            object.__setattr__(self, "_lookup", table)  # a cache on a frozen dataclass
        return table


def _positive(value, name: str) -> float:
    try:
        v = float(value)
    except (TypeError, ValueError, OverflowError):
        raise InvalidArgumentError(name, f"must be a positive number, got {value!r}") from None
    if isinstance(value, bool) or not np.isfinite(v) or v <= 0:
        raise InvalidArgumentError(name, f"must be a positive finite number, got {value!r}")
    return v
