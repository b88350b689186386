"""The compiled kernel of :func:`heatfleet.grid.disk_cells`: which cells each disk overlaps
with positive area, one disk after another, each one's cells in increasing index.

It lives apart from :mod:`heatfleet.grid` so that importing the grid does not load numba (the
command line starts without it); ``disk_cells`` imports it on first use.
"""

from __future__ import annotations

import math

import numba
import numpy as np
from numpy.typing import NDArray

Grid = tuple[float, float, float, int, int]
"""A grid as the kernel takes it: ``(x0, y0, cell, nx, ny)``."""


@numba.njit(cache=True)
def disk_pairs(
    grid: Grid, xs: NDArray[np.float64], ys: NDArray[np.float64], rs: NDArray[np.float64], m: int
) -> tuple[NDArray[np.int64], NDArray[np.int64]]:
    """``(disk, cell)`` pairs ``[P]`` of the disks ``(xs, ys, rs)`` ``[D]`` on ``grid``, each
    disk tested on the ``m × m`` cells from the one holding its lower-left bounding-box
    corner: a cell counts when its nearest point lies strictly inside the disk."""
    x0, y0, cell, nx, ny = grid
    n = xs.shape[0]
    disk = np.empty(n * m * m, dtype=np.int64)
    flat = np.empty(n * m * m, dtype=np.int64)
    k = 0
    for d in range(n):
        px, py, r = xs[d], ys[d], rs[d]
        i0 = math.floor((px - r - x0) / cell)
        j0 = math.floor((py - r - y0) / cell)
        r2 = r * r
        for oj in range(m):
            jj = j0 + oj
            if jj < 0 or jj >= ny:
                continue
            ylo = y0 + jj * cell
            dy = max(max(ylo - py, py - (ylo + cell)), 0.0)
            for oi in range(m):
                ii = i0 + oi
                if ii < 0 or ii >= nx:
                    continue
                xlo = x0 + ii * cell
                dx = max(max(xlo - px, px - (xlo + cell)), 0.0)
                if dx * dx + dy * dy < r2:
                    disk[k] = d
                    flat[k] = jj * nx + ii
                    k += 1
    return disk[:k], flat[:k]
