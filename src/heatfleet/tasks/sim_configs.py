"""Stage ``sim_configs`` (workflow step 4): Objects.xml and per-cell data for every layout.

Each layout, the STAR factory included, gets ``data/layouts/<id>/`` with ``objects.xml`` (the
STAR's schema), ``objects.parquet`` (objects per heatmap cell), ``walkable.npy`` (``[ny, nx]``),
``grid.json``, ``picture.png`` and ``stations.json`` (every station and coffee machine with its
access point: where a worker stands to use it).
"""

from __future__ import annotations

import json
import logging
from pathlib import Path
from typing import Any

import numpy as np
from tqdm import tqdm

from heatfleet.config import HeatfleetConfig
from heatfleet.errors import LayoutFormatError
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
from heatfleet.io import atomic_dir
from heatfleet.layout.access import access_points
from heatfleet.layout.constraints import Constraints, check_layout
from heatfleet.layout.from_picture import (
    cell_centre,
    layout_from_regions,
    picture_grid,
    rasterize_classes,
)
from heatfleet.layout.objects_xml import FactoryLayout, format_objects_xml, read_objects_xml
from heatfleet.layout.picture import Palette, read_picture, write_picture
from heatfleet.layout.raster import rasterize_objects, walkable_mask
from heatfleet.layout.regions import extract_regions
from heatfleet.tasks.layout_setup import constraints, palette
from heatfleet.viz import plot_layout
from heatfleet.workspace import Workspace

logger = logging.getLogger(__name__)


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


def _entry(
    name: str, kind: str, station_type: int, pos: tuple[float, ...], access: tuple[float, float]
) -> dict[str, Any]:
    return {
        "name": name,
        "kind": kind,
        "station_type": station_type,
        "x": round(pos[0], 6),
        "y": round(pos[1], 6),
        "access": [round(access[0], 6), round(access[1], 6)],
    }


def star_factory_config(
    cfg: HeatfleetConfig, ws: Workspace
) -> tuple[FactoryLayout, GridSpec, np.ndarray, list[dict[str, Any]]]:
    """The STAR factory: its layout, grid, rasterised picture and stations with access points."""
    s = cfg.layout.star_factory
    layout = read_objects_xml(ws.external / s.objects_xml, layout_id=s.id)
    b = s.bounds
    grid = layout.heatmap_grid(s.cell_m, (b[0], b[1], b[2], b[3]) if b else None)
    picture, stations = objects_xml_config(layout, grid, cfg.layout.constraints.worker_radius_m)
    return layout, grid, picture, stations


def objects_xml_config(
    layout: FactoryLayout, grid: GridSpec, worker_radius_m: float
) -> tuple[np.ndarray, list[dict[str, Any]]]:
    """An Objects.xml layout's rasterised picture and its stations and coffee machines with
    their access points (where a worker of ``worker_radius_m`` stands to use them)."""
    access = access_points(layout, grid, worker_radius_m)
    stations = [
        _entry(o.label, o.kind, o.station_type, o.pos, access[o.label])
        for o in layout.objects
        if o.kind in ("station", "coffee")
    ]
    return rasterize_classes(layout, grid), stations


def generated_config(
    cfg: HeatfleetConfig, path: Path, pal: Palette, cons: Constraints
) -> tuple[FactoryLayout, GridSpec, np.ndarray, list[dict[str, Any]]]:
    """A generated picture's layout, grid, picture and stations with access points.

    Raises:
        LayoutFormatError: naming the picture when it breaks the constraints or its
            Objects.xml does not rasterise back to it.
    """
    gen = cfg.layout.generator
    pic = read_picture(path, pal)
    regions = extract_regions(pic, gen.max_station_cells)
    check = check_layout(pic, regions, cons, gen.cell_m)
    if not check.ok:
        raise LayoutFormatError(path, f"breaks the constraints: {check.reason}: {check.detail}")
    height, width = pic.shape
    grid = picture_grid(height, width, gen.cell_m)
    layout, named = layout_from_regions(regions, grid, path.stem)
    if not np.array_equal(rasterize_classes(layout, grid), pic):
        raise LayoutFormatError(path, "Objects.xml does not rasterise back to the picture")
    stations = [
        _entry(
            o.label, o.kind, o.station_type, o.pos, cell_centre(grid, check.access[named[o.label]])
        )
        for o in layout.objects
        if o.kind in ("station", "coffee")
    ]
    return layout, grid, pic, stations


def run_sim_configs(cfg: HeatfleetConfig, root: Path) -> dict[str, Any]:
    """Write the simulation config of the STAR factory and of every picture in ``data/pictures``.

    Returns:
        Metrics: layouts written, objects per kind, and whether every generated layout's
        Objects.xml rasterises back to its picture (``round_trip_exact``; one that does not
        raises).
    """
    pal = palette(cfg)
    cons = constraints(cfg)
    ws = Workspace.of(cfg, root)
    pictures = sorted(ws.pictures.glob("*.png"))
    totals = {"wall": 0, "station": 0, "coffee": 0, "gate": 0}
    with atomic_dir(ws.layouts) as out, atomic_dir(ws.figures("sim_configs")) as fig:
        layout, grid, picture, stations = star_factory_config(cfg, ws)
        write_layout_folder(out / layout.layout_id, layout, grid, picture, pal, stations)
        plot_layout(layout, grid, rasterize_objects(layout, grid), fig / f"{layout.layout_id}.png")
        for k, path in enumerate(tqdm(pictures, desc="sim_configs", unit="layout")):
            layout, grid, pic, stations = generated_config(cfg, path, pal, cons)
            write_layout_folder(out / layout.layout_id, layout, grid, pic, pal, stations)
            for o in layout.objects:
                totals[o.kind] += 1
            if k < 2:  # pictures of the objects of the first generated layouts
                plot_layout(
                    layout, grid, rasterize_objects(layout, grid), fig / f"{layout.layout_id}.png"
                )
    logger.info(
        "sim_configs: %d layouts (the STAR factory and %d generated) into %s",
        len(pictures) + 1, len(pictures), ws.layouts,
    )  # fmt: skip
    return {
        "layouts": len(pictures) + 1,
        "generated": len(pictures),
        "round_trip_exact": len(pictures),
        "objects": totals,
    }
