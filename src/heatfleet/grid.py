"""Regular grids over the factory floor and exact rasterisation of disks and oriented boxes.

Conventions (DESIGN.md §3): metres, x right, y up. Cell ``(i, j)`` (column ``i``, row ``j``)
covers the half-open square ``[x0 + i*cell, x0 + (i+1)*cell) × [y0 + j*cell, y0 + (j+1)*cell)``.
The flat index is ``k = j*nx + i``: cell 0 is bottom-left, the last cell is top-right. Dense
arrays are ``[ny, nx]`` with row 0 at the bottom.

Overlap is geometric: a shape *overlaps* a cell when their intersection has positive area.
A disk whose rim only touches a cell edge or corner does not count in that cell; a disk centred
exactly on a cell corner counts in all four cells around it.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray


class GridError(ValueError):
    """A grid specification or a rasterisation request is invalid."""


@dataclass(frozen=True)
class GridSpec:
    """An axis-aligned regular grid of square cells.

    Attributes:
        x0: world x of the grid's left edge (metres).
        y0: world y of the grid's bottom edge (metres).
        cell: side length of one square cell (metres, > 0).
        nx: number of columns (> 0).
        ny: number of rows (> 0).
    """

    x0: float
    y0: float
    cell: float
    nx: int
    ny: int

    def __post_init__(self) -> None:
        for name in ("x0", "y0", "cell"):
            value = getattr(self, name)
            if not isinstance(value, int | float) or not math.isfinite(value):
                raise GridError(f"grid.{name} must be a finite number, got {value!r}")
        if self.cell <= 0:
            raise GridError(f"grid.cell must be > 0, got {self.cell}")
        for name in ("nx", "ny"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int | np.integer) or value <= 0:
                raise GridError(f"grid.{name} must be a positive integer, got {value!r}")
        object.__setattr__(self, "x0", float(self.x0))
        object.__setattr__(self, "y0", float(self.y0))
        object.__setattr__(self, "cell", float(self.cell))
        object.__setattr__(self, "nx", int(self.nx))
        object.__setattr__(self, "ny", int(self.ny))

    @property
    def n_cells(self) -> int:
        """Number of cells, ``nx * ny``."""
        return self.nx * self.ny

    @property
    def shape(self) -> tuple[int, int]:
        """Shape of a dense array over the grid, ``(ny, nx)``."""
        return (self.ny, self.nx)

    @property
    def x1(self) -> float:
        """World x of the grid's right edge."""
        return self.x0 + self.nx * self.cell

    @property
    def y1(self) -> float:
        """World y of the grid's top edge."""
        return self.y0 + self.ny * self.cell

    @property
    def extent(self) -> tuple[float, float, float, float]:
        """``(x0, x1, y0, y1)``, as matplotlib's ``imshow(extent=…, origin="lower")`` wants."""
        return (self.x0, self.x1, self.y0, self.y1)

    def to_dict(self) -> dict[str, Any]:
        """JSON-friendly mapping of the five fields."""
        return asdict(self)

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> GridSpec:
        """Build a grid from a mapping with keys ``x0, y0, cell, nx, ny``."""
        missing = [k for k in ("x0", "y0", "cell", "nx", "ny") if k not in data]
        if missing:
            raise GridError(f"grid spec lacks {', '.join(missing)}; got keys {sorted(data)}")
        return cls(x0=data["x0"], y0=data["y0"], cell=data["cell"], nx=data["nx"], ny=data["ny"])

    @classmethod
    def covering(cls, xmin: float, ymin: float, xmax: float, ymax: float, cell: float) -> GridSpec:
        """The smallest grid of ``cell``-sized cells, aligned to multiples of ``cell``, that
        covers the rectangle ``[xmin, xmax] × [ymin, ymax]``."""
        if not (xmax >= xmin and ymax >= ymin):
            raise GridError(f"empty rectangle x[{xmin}, {xmax}] y[{ymin}, {ymax}]")
        x0 = math.floor(xmin / cell) * cell
        y0 = math.floor(ymin / cell) * cell
        nx = max(1, math.ceil((xmax - x0) / cell - 1e-9))
        ny = max(1, math.ceil((ymax - y0) / cell - 1e-9))
        return cls(x0=x0, y0=y0, cell=cell, nx=nx, ny=ny)

    def flat(self, i: ArrayLike, j: ArrayLike) -> NDArray[np.int64]:
        """Flat index ``j*nx + i`` of cells ``(i, j)``; no bounds check."""
        return np.asarray(j, dtype=np.int64) * self.nx + np.asarray(i, dtype=np.int64)

    def unflat(self, k: ArrayLike) -> tuple[NDArray[np.int64], NDArray[np.int64]]:
        """Column and row ``(i, j)`` of flat indices ``k``."""
        k = np.asarray(k, dtype=np.int64)
        return k % self.nx, k // self.nx

    def cell_of(self, x: ArrayLike, y: ArrayLike) -> tuple[NDArray[np.int64], NDArray[np.int64]]:
        """Column and row of the cells containing world points; may lie outside the grid."""
        i = np.floor((np.asarray(x, dtype=np.float64) - self.x0) / self.cell).astype(np.int64)
        j = np.floor((np.asarray(y, dtype=np.float64) - self.y0) / self.cell).astype(np.int64)
        return i, j

    def cell_at(self, x: float, y: float) -> tuple[int, int]:
        """Column and row of the cell containing one world point (scalar :meth:`cell_of`)."""
        return math.floor((x - self.x0) / self.cell), math.floor((y - self.y0) / self.cell)

    def contains(self, i: ArrayLike, j: ArrayLike) -> NDArray[np.bool_]:
        """Whether cells ``(i, j)`` lie inside the grid."""
        i = np.asarray(i)
        j = np.asarray(j)
        return (i >= 0) & (i < self.nx) & (j >= 0) & (j < self.ny)

    def cell_centers(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """World coordinates of all cell centres, two arrays of shape ``[ny, nx]``."""
        xs = self.x0 + (np.arange(self.nx) + 0.5) * self.cell
        ys = self.y0 + (np.arange(self.ny) + 0.5) * self.cell
        return np.meshgrid(xs, ys)


def _as_1d(name: str, value: ArrayLike) -> NDArray[np.float64]:
    arr = np.atleast_1d(np.asarray(value, dtype=np.float64))
    if arr.ndim != 1:
        raise GridError(f"{name} must be a scalar or a 1-D array, got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise GridError(f"{name} holds NaN or infinite values")
    return arr


def _stencil(extent: float, cell: float) -> NDArray[np.int64]:
    """Offsets 0..m-1 covering any interval of length ``extent`` starting inside a cell."""
    return np.arange(math.floor(extent / cell) + 2, dtype=np.int64)


def disk_cells(
    grid: GridSpec, x: ArrayLike, y: ArrayLike, radius: ArrayLike
) -> tuple[NDArray[np.int64], NDArray[np.int64]]:
    """Every (disk, cell) pair where a disk overlaps a cell with positive area.

    Compiled (:mod:`heatfleet.disks`): each disk is tested on a fixed stencil of candidate cells.

    Args:
        grid: the grid.
        x, y: disk centres, shape ``[D]`` (or scalars).
        radius: disk radii, a scalar or shape ``[D]``, each > 0.

    Returns:
        ``(disk, cell)``: two int64 arrays of equal length ``[P]``, the disk index and the flat
        cell index of every overlapping pair, sorted by disk then cell. Cells outside the grid
        are dropped.
    """
    xs = _as_1d("x", x)
    ys = _as_1d("y", y)
    if xs.shape != ys.shape:
        raise GridError(f"x and y differ in shape: {xs.shape} vs {ys.shape}")
    rs = np.broadcast_to(_as_1d("radius", radius), xs.shape)
    if xs.size == 0:
        empty = np.zeros(0, dtype=np.int64)
        return empty, empty
    if np.any(rs <= 0):
        raise GridError("radius must be > 0")
    from heatfleet.disks import disk_pairs  # compiled: numba loads on the first call

    m = len(_stencil(2.0 * float(rs.max()), grid.cell))
    xs, ys, rs = (np.ascontiguousarray(a, dtype=np.float64) for a in (xs, ys, rs))
    spec = (float(grid.x0), float(grid.y0), float(grid.cell), int(grid.nx), int(grid.ny))
    return disk_pairs(spec, xs, ys, rs, m)


def count_disks(
    grid: GridSpec, x: ArrayLike, y: ArrayLike, radius: ArrayLike
) -> NDArray[np.uint16]:
    """Per-cell number of disks overlapping each cell (the heatmap count).

    Returns:
        uint16 array ``[ny, nx]``.
    """
    _, cells = disk_cells(grid, x, y, radius)
    counts = np.bincount(cells, minlength=grid.n_cells)
    if counts.size and counts.max() > np.iinfo(np.uint16).max:
        raise GridError("more than 65535 disks in one cell")
    return counts.astype(np.uint16).reshape(grid.shape)


BOX_EPS = 1e-9
"""Overlaps thinner than this (metres) do not count for boxes: float rounding of footprints
that were meant to end on a cell line must not spill into the next cell."""


def _cos_sin(yaw_deg: float) -> tuple[float, float]:
    """cos and sin of an angle in degrees, exact at multiples of 90° (walls are axis-aligned)."""
    quarter, rest = divmod(float(yaw_deg), 90.0)
    if rest == 0.0:
        return ((1.0, 0.0), (0.0, 1.0), (-1.0, 0.0), (0.0, -1.0))[int(quarter) % 4]
    a = math.radians(yaw_deg)
    return math.cos(a), math.sin(a)


def box_corners(cx: float, cy: float, sx: float, sy: float, yaw_deg: float) -> NDArray[np.float64]:
    """Corners of a ``sx × sy`` box centred at ``(cx, cy)`` and turned by ``yaw_deg``
    (counter-clockwise), shape ``[4, 2]``, in counter-clockwise order."""
    ca, sa = _cos_sin(yaw_deg)
    hx, hy = sx / 2.0, sy / 2.0
    local = np.array([[-hx, -hy], [hx, -hy], [hx, hy], [-hx, hy]], dtype=np.float64)
    rot = np.array([[ca, -sa], [sa, ca]], dtype=np.float64)
    return local @ rot.T + np.array([cx, cy], dtype=np.float64)


def box_cells(
    grid: GridSpec, cx: float, cy: float, sx: float, sy: float, yaw_deg: float
) -> NDArray[np.int64]:
    """Flat indices of the cells an oriented box overlaps with positive area (more than
    :data:`BOX_EPS` deep), sorted.

    Exact test by the separating-axis theorem on the four candidate axes (the cell's two
    axes and the box's two), vectorised over the cells of the box's bounding rectangle.

    Args:
        grid: the grid.
        cx, cy: box centre (metres).
        sx, sy: box side lengths along its own x and y (metres, > 0).
        yaw_deg: rotation of the box about its centre, degrees counter-clockwise.
    """
    for name, v in (("cx", cx), ("cy", cy), ("sx", sx), ("sy", sy), ("yaw_deg", yaw_deg)):
        if not math.isfinite(v):
            raise GridError(f"box {name} must be finite, got {v}")
    if sx <= 0 or sy <= 0:
        raise GridError(f"box sides must be > 0, got {sx} × {sy}")
    corners = box_corners(cx, cy, sx, sy, yaw_deg)
    c = grid.cell
    bx0, by0 = corners.min(axis=0)
    bx1, by1 = corners.max(axis=0)
    i_lo = max(math.floor((bx0 - grid.x0) / c), 0)
    j_lo = max(math.floor((by0 - grid.y0) / c), 0)
    i_hi = min(math.floor((bx1 - grid.x0) / c), grid.nx - 1)
    j_hi = min(math.floor((by1 - grid.y0) / c), grid.ny - 1)
    if i_lo > i_hi or j_lo > j_hi:
        return np.zeros(0, dtype=np.int64)
    ii, jj = (m.ravel() for m in np.meshgrid(np.arange(i_lo, i_hi + 1), np.arange(j_lo, j_hi + 1)))
    xlo = grid.x0 + ii * c
    ylo = grid.y0 + jj * c
    # Cell axes: the box's projection [bx0, bx1] must overlap the cell's open interval by more
    # than BOX_EPS, so boxes whose edges lie on cell lines up to rounding keep to their cells.
    e = BOX_EPS
    hit = (bx1 > xlo + e) & (bx0 < xlo + c - e) & (by1 > ylo + e) & (by0 < ylo + c - e)
    # Box axes: project cell corners on the box's unit axes.
    ca, sa = _cos_sin(yaw_deg)
    for ux, uy, half in ((ca, sa, sx / 2), (-sa, ca, sy / 2)):
        centre = cx * ux + cy * uy
        # Projection of the cell square onto the axis is [min, max] over its four corners.
        p0 = xlo * ux + ylo * uy
        ex = c * ux
        ey = c * uy
        pmin = p0 + np.minimum(ex, 0.0) + np.minimum(ey, 0.0)
        pmax = p0 + np.maximum(ex, 0.0) + np.maximum(ey, 0.0)
        hit &= (pmax > centre - half + e) & (pmin < centre + half - e)
    return np.sort(grid.flat(ii[hit], jj[hit]))


def dilate_by_disk(grid: GridSpec, blocked: NDArray[np.bool_], radius: float) -> NDArray[np.bool_]:
    """Cells whose centre is too close to a blocked cell for a disk of ``radius``.

    Args:
        grid: the grid.
        blocked: ``[ny, nx]`` True for blocked cells.
        radius: disk radius (m), > 0.

    Returns:
        ``[ny, nx]`` True where a disk centred on the cell centre overlaps a blocked cell
        (blocked cells included): the configuration-space obstacles of a round body.
    """
    blocked = np.asarray(blocked, dtype=bool)
    if blocked.shape != grid.shape:
        raise GridError(f"blocked must have the grid's shape {grid.shape}, got {blocked.shape}")
    xs, ys = (a.ravel() for a in grid.cell_centers())
    disk, cells = disk_cells(grid, xs, ys, radius)
    out = np.zeros(grid.n_cells, dtype=bool)
    np.logical_or.at(out, disk, blocked.reshape(-1)[cells])
    return out.reshape(grid.shape) | blocked
