"""Rasterise a layout onto a grid: per-cell object labels and the walkable mask."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from heatfleet.grid import GridSpec, box_cells
from heatfleet.heatmap.frame import CellObject, CellObjects
from heatfleet.layout.objects_xml import FactoryLayout, SceneObject


def object_cells(grid: GridSpec, obj: SceneObject) -> NDArray[np.int64]:
    """Flat indices of the cells an object's footprint overlaps (positive area), sorted."""
    return box_cells(grid, obj.pos[0], obj.pos[1], obj.scale[0], obj.scale[1], obj.yaw)


def rasterize_objects(layout: FactoryLayout, grid: GridSpec) -> CellObjects:
    """Every (cell, object) pair where an object's footprint overlaps a cell.

    Within a cell, objects are listed in file order (the order a raw log lists them).
    """
    rows = [
        CellObject(int(cell), o.label, o.kind, o.station_type)
        for o in layout.objects
        for cell in object_cells(grid, o)
    ]
    return CellObjects(grid.n_cells, tuple(rows))


def obstacle_mask(layout: FactoryLayout, grid: GridSpec) -> NDArray[np.bool_]:
    """``[ny, nx]`` True where an obstacle (wall, station, coffee machine) overlaps the cell."""
    mask = np.zeros(grid.n_cells, dtype=bool)
    for o in layout.objects:
        if o.is_obstacle:
            mask[object_cells(grid, o)] = True
    return mask.reshape(grid.shape)


def walkable_mask(layout: FactoryLayout, grid: GridSpec) -> NDArray[np.bool_]:
    """``[ny, nx]`` True where no obstacle overlaps the cell (the gate does not block)."""
    return ~obstacle_mask(layout, grid)
