"""Stage ``sim_configs`` (workflow step 4): Objects.xml and per-cell data for every layout.

Each layout, the STAR factory included, gets its layout folder ``data/layouts/<id>/``
(:mod:`heatfleet.layout.folder`).
"""

from __future__ import annotations

import logging
from pathlib import Path
from typing import Any

import numpy as np
from tqdm import tqdm

from heatfleet.config import HeatfleetConfig
from heatfleet.errors import LayoutFormatError
from heatfleet.grid import GridSpec
from heatfleet.io import atomic_dir
from heatfleet.layout.constraints import Constraints, check_layout
from heatfleet.layout.folder import objects_xml_config, station_entry, write_layout_folder
from heatfleet.layout.from_picture import (
    cell_centre,
    layout_from_regions,
    picture_grid,
    rasterize_classes,
)
from heatfleet.layout.objects_xml import FactoryLayout, read_objects_xml
from heatfleet.layout.picture import Palette, read_picture
from heatfleet.layout.raster import rasterize_objects
from heatfleet.layout.regions import extract_regions
from heatfleet.tasks.layout_setup import constraints, palette
from heatfleet.viz import plot_layout
from heatfleet.workspace import Workspace

logger = logging.getLogger(__name__)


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
        station_entry(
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
