"""Layout picture → simulation config (workflow step 4), and back.

Every class region becomes axis-aligned boxes in STAR's Objects.xml schema: walls (unnamed,
long side along x with yaw 0 or 90 like STAR's), working stations ``WS<type><letter>`` with
``scale = (short, long)`` and yaw 0 when the long side runs along y (STAR's convention),
coffee machines ``coffee<k>`` and the gate. The layout is centred on the origin like STAR's
factory. :func:`rasterize_classes` draws a layout back as a class picture; for a picture made
here it gives the picture back exactly.
"""

from __future__ import annotations

import string
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from heatfleet.grid import GridSpec
from heatfleet.layout.constraints import Access
from heatfleet.layout.objects_xml import FactoryLayout, SceneObject, with_labels
from heatfleet.layout.picture import COFFEE, FLOOR, GATE, WALL, station_class
from heatfleet.layout.raster import object_cells
from heatfleet.layout.regions import Rect, Regions


def picture_grid(height: int, width: int, cell_m: float) -> GridSpec:
    """The grid of a ``height × width`` picture, centred on the origin."""
    return GridSpec(-width * cell_m / 2, -height * cell_m / 2, cell_m, width, height)


@dataclass(frozen=True)
class Placed:
    """A rectangle placed in the world: centre and size along x and y (m)."""

    cx: float
    cy: float
    sx: float
    sy: float


def place(rect: Rect, grid: GridSpec) -> Placed:
    """World box of a picture rectangle (picture row 0 is the top row of the grid)."""
    c = grid.cell
    x_lo = grid.x0 + rect.c0 * c
    x_hi = grid.x0 + rect.c1 * c
    y_lo = grid.y0 + (grid.ny - rect.r1) * c
    y_hi = grid.y0 + (grid.ny - rect.r0) * c
    return Placed((x_lo + x_hi) / 2, (y_lo + y_hi) / 2, x_hi - x_lo, y_hi - y_lo)


def _letters(k: int) -> str:
    return string.ascii_uppercase[k] if k < 26 else f"_{k + 1}"


def cell_centre(grid: GridSpec, access: Access) -> tuple[float, float]:
    """World centre of a picture cell."""
    return (
        grid.x0 + (access.col + 0.5) * grid.cell,
        grid.y0 + (grid.ny - access.row - 0.5) * grid.cell,
    )


def layout_from_regions(
    regions: Regions, grid: GridSpec, layout_id: str
) -> tuple[FactoryLayout, dict[str, Rect]]:
    """Objects of a picture's regions, and the rectangle behind every named object."""
    objects: list[SceneObject] = []
    named: dict[str, Rect] = {}
    for rect in regions.walls:
        p = place(rect, grid)
        along_y = p.sy > p.sx
        scale = (p.sy, p.sx, 1.0) if along_y else (p.sx, p.sy, 1.0)
        objects.append(
            SceneObject(
                "Wall", None, (p.cx, p.cy, 0.0), scale, (90.0 if along_y else 0.0, 0.0, 0.0)
            )
        )
    per_type: dict[int, int] = {}
    for rect, k in regions.stations:
        p = place(rect, grid)
        along_y = p.sy >= p.sx
        scale = (p.sx, p.sy, 2.0) if along_y else (p.sy, p.sx, 2.0)
        name = f"WS{k}{_letters(per_type.get(k, 0))}"
        per_type[k] = per_type.get(k, 0) + 1
        objects.append(
            SceneObject(
                f"WorkingStation{k}",
                name,
                (p.cx, p.cy, 0.0),
                scale,
                (0.0 if along_y else 90.0, 0.0, 0.0),
            )
        )
        named[name] = rect
    for i, rect in enumerate(regions.coffees, start=1):
        p = place(rect, grid)
        name = f"coffee{i}"
        objects.append(SceneObject("Coffee Machine", name, (p.cx, p.cy, 0.0), (p.sx, p.sy, 2.0)))
        named[name] = rect
    for rect in regions.gates:
        p = place(rect, grid)
        objects.append(SceneObject("Gate", None, (p.cx, p.cy, 0.0), (p.sx, p.sy, 1.0)))
    return FactoryLayout(with_labels(objects), layout_id), named


PRIORITY = ("gate", "coffee", "station", "wall")
"""Where objects overlap (STAR's walls run through stations), the later kind is drawn."""


def rasterize_classes(layout: FactoryLayout, grid: GridSpec) -> NDArray[np.int64]:
    """Class picture ``[ny, nx]`` (row 0 at the top) of a layout rasterised on ``grid``."""
    flat = np.full(grid.n_cells, FLOOR, dtype=np.int64)
    for kind in PRIORITY:
        for o in layout.by_kind(kind):
            value = {"wall": WALL, "coffee": COFFEE, "gate": GATE}.get(kind)
            flat[object_cells(grid, o)] = station_class(o.station_type) if value is None else value
    return flat.reshape(grid.shape)[::-1].copy()
