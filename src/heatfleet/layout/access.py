"""Access points of any layout's stations and coffee machines (where a worker stands)."""

from __future__ import annotations

from heatfleet.errors import InputError, LayoutFormatError
from heatfleet.grid import GridSpec
from heatfleet.layout.constraints import find_access
from heatfleet.layout.from_picture import cell_centre, rasterize_classes
from heatfleet.layout.objects_xml import FactoryLayout
from heatfleet.layout.raster import object_cells
from heatfleet.layout.regions import Rect


def access_points(
    layout: FactoryLayout, grid: GridSpec, radius_m: float
) -> dict[str, tuple[float, float]]:
    """``{label: (x, y)}`` for every station and coffee machine of a layout on ``grid``.

    Objects need not be cell-aligned (STAR's are not): each is taken as the bounding
    rectangle of the cells it overlaps on the layout's class picture.

    Raises:
        LayoutFormatError: naming the first object no worker of ``radius_m`` can reach.
    """
    picture = rasterize_classes(layout, grid)
    targets = [o for o in layout.objects if o.kind in ("station", "coffee")]
    rects = []
    for o in targets:
        i, j = grid.unflat(object_cells(grid, o))
        if i.size == 0:
            raise LayoutFormatError(
                layout.layout_id, f"{o.label} lies outside the grid {grid.extent}"
            )
        rows = grid.ny - 1 - j
        rects.append(Rect(int(rows.min()), int(i.min()), int(rows.max()) + 1, int(i.max()) + 1))
    access, missing = find_access(picture, rects, grid.cell, radius_m)
    if missing is not None:
        name = targets[rects.index(missing)].label
        raise LayoutFormatError(
            layout.layout_id, f"{name} cannot be reached by a worker from the entrance"
        )
    return {o.label: cell_centre(grid, access[r]) for o, r in zip(targets, rects, strict=True)}


def goal_points(
    spec: str, layout: FactoryLayout, access: dict[str, tuple[float, float]]
) -> list[tuple[float, float]]:
    """The points of a goal: a station or coffee machine by label, a group (``station1`` …
    ``station8``, ``coffee``: the access points of all of them) or ``x,y`` in metres.

    Raises:
        InputError: when ``spec`` is none of these (the message lists the stations).
    """
    if spec in access:
        return [access[spec]]
    group = [
        access[o.label]
        for o in layout.objects
        if o.label in access
        and (f"station{o.station_type}" == spec or (spec == "coffee" and o.kind == "coffee"))
    ]
    if group:
        return group
    parts = spec.split(",")
    try:
        if len(parts) == 2:
            return [(float(parts[0]), float(parts[1]))]
    except ValueError:
        pass
    raise InputError(
        "goal",
        f"{spec!r} is no station, group (station1..8, coffee) or x,y; "
        f"stations: {', '.join(sorted(access))}",
    )
