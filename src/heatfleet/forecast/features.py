"""Per-cell inputs of the forecasters: contextual features, the node set, coarser real grids.

Contextual features follow STAR §4.3.1: for every cell, whether a wall, a coffee machine or a
workbench (working station) overlaps it. They are static per layout, ``[C, F]`` float32 with
``C = ny*nx`` in the grid's flat order (DESIGN.md §3).
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from heatfleet.errors import HeatmapFormatError
from heatfleet.grid import GridSpec
from heatfleet.heatmap.frame import CellObjects

FEATURES = ("wall", "coffee", "workbench")
"""Contextual features a model may use, in their canonical order."""
_KIND_OF = {"wall": "wall", "coffee": "coffee", "workbench": "station"}


def check_features(features: Sequence[str]) -> tuple[str, ...]:
    """``features`` in canonical order; raises ``ValueError`` naming an unknown one."""
    unknown = sorted(set(features) - set(FEATURES))
    if unknown:
        raise ValueError(f"unknown contextual feature(s) {unknown}; expected some of {FEATURES}")
    return tuple(f for f in FEATURES if f in features)


def context_features(
    objects: CellObjects | None, n_cells: int, features: Sequence[str]
) -> NDArray[np.float32]:
    """``[C, F]``: 1 where an object of the feature's kind overlaps the cell, else 0.

    ``objects=None`` (a scene without a layout, such as the ETH/UCY recordings) gives zeros.
    """
    names = check_features(features)
    out = np.zeros((n_cells, len(names)), dtype=np.float32)
    if objects is None:
        return out
    if objects.n_cells != n_cells:
        raise ValueError(f"objects list {objects.n_cells} cells, the grid has {n_cells}")
    for f, name in enumerate(names):
        cells = [r.cell for r in objects.rows if r.kind == _KIND_OF[name]]
        out[cells, f] = 1.0
    return out


def reachable_cells(walkable: NDArray[np.bool_]) -> NDArray[np.bool_]:
    """``[ny, nx]``: walkable cells and their 8 neighbours, the cells a worker's body can touch.

    This is the node set of models that must run on a layout without recorded history (the
    transferable STGNN on held-out layouts) and the evaluation mask there.
    """
    w = np.asarray(walkable, dtype=bool)
    padded = np.pad(w, 1)
    out = np.zeros_like(w)
    for dj in (0, 1, 2):
        for di in (0, 1, 2):
            out |= padded[dj : dj + w.shape[0], di : di + w.shape[1]]
    return out


def coarsen_occupancy(
    grid: GridSpec, frames: NDArray[np.integer], cell: float, source: str | Path = "frames"
) -> tuple[GridSpec, NDArray[np.uint8]]:
    """Occupancy of ``frames [T, C]`` on a grid of ``cell`` metres (an integer multiple).

    A coarse cell is occupied when any of its fine cells is: with geometric overlap (DESIGN.md
    §3) that is exactly "a body overlaps the coarse cell". Rows and columns that do not fill a
    whole coarse cell at the top and right are dropped.

    Returns:
        The coarse grid and occupancy ``[T, C']`` as uint8 0/1.
    """
    factor = cell / grid.cell
    k = round(factor)
    if k < 1 or abs(factor - k) > 1e-9:
        raise HeatmapFormatError(
            source, f"cell {grid.cell} m cannot be coarsened to {cell} m (need an integer ratio)"
        )
    ny, nx = grid.ny // k, grid.nx // k
    if ny == 0 or nx == 0:
        raise HeatmapFormatError(
            source, f"grid {grid.nx}x{grid.ny} is smaller than one {cell} m cell"
        )
    f = np.asarray(frames).reshape(-1, grid.ny, grid.nx)[:, : ny * k, : nx * k] > 0
    occ = f.reshape(f.shape[0], ny, k, nx, k).any(axis=(2, 4))
    coarse = GridSpec(grid.x0, grid.y0, grid.cell * k, nx, ny)
    return coarse, occ.reshape(f.shape[0], -1).astype(np.uint8)
