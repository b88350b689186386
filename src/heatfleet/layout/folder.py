"""A layout folder (``data/layouts/<id>/``): what the simulator, the RL, the fleet and the live
service read of one layout: ``objects.xml`` (the STAR's schema), ``objects.parquet`` (objects
per heatmap cell), ``walkable.npy`` (``[ny, nx]``), ``grid.json``, ``picture.png`` and
``stations.json`` (every station and coffee machine with its access point: where a worker
stands to use it)."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np

from heatfleet.grid import GridSpec
from heatfleet.heatmap.parquet import (
    GRID_FILE,
    OBJECTS_FILE,
    OBJECTS_XML_FILE,
    PICTURE_FILE,
    STATIONS_FILE,
    WALKABLE_FILE,
    write_objects,
)
from heatfleet.layout.access import access_points
from heatfleet.layout.from_picture import rasterize_classes
from heatfleet.layout.objects_xml import FactoryLayout, format_objects_xml
from heatfleet.layout.picture import Palette, write_picture
from heatfleet.layout.raster import rasterize_objects, walkable_mask


def write_layout_folder(
    out: Path,
    layout: FactoryLayout,
    grid: GridSpec,
    picture: np.ndarray,
    pal: Palette,
    stations: list[dict[str, Any]],
) -> None:
    """Write a layout folder (the files of the module docstring) into ``out``."""
    out.mkdir(parents=True, exist_ok=True)
    (out / OBJECTS_XML_FILE).write_text(format_objects_xml(layout), encoding="utf-8")
    write_objects(out / OBJECTS_FILE, rasterize_objects(layout, grid), layout.layout_id)
    np.save(out / WALKABLE_FILE, walkable_mask(layout, grid))
    (out / GRID_FILE).write_text(json.dumps(grid.to_dict(), indent=2, sort_keys=True) + "\n")
    write_picture(out / PICTURE_FILE, picture, pal)
    (out / STATIONS_FILE).write_text(json.dumps(stations, indent=2) + "\n")


def station_entry(
    name: str, kind: str, station_type: int, pos: tuple[float, ...], access: tuple[float, float]
) -> dict[str, Any]:
    """One ``stations.json`` entry: name, kind, type, position and access point (6 decimals)."""
    return {
        "name": name,
        "kind": kind,
        "station_type": station_type,
        "x": round(pos[0], 6),
        "y": round(pos[1], 6),
        "access": [round(access[0], 6), round(access[1], 6)],
    }


def objects_xml_config(
    layout: FactoryLayout, grid: GridSpec, worker_radius_m: float
) -> tuple[np.ndarray, list[dict[str, Any]]]:
    """An Objects.xml layout's rasterised picture and its stations and coffee machines with
    their access points (where a worker of ``worker_radius_m`` stands to use them)."""
    access = access_points(layout, grid, worker_radius_m)
    stations = [
        station_entry(o.label, o.kind, o.station_type, o.pos, access[o.label])
        for o in layout.objects
        if o.kind in ("station", "coffee")
    ]
    return rasterize_classes(layout, grid), stations
