"""Stage ``seed_layout``: import the seed's Objects.xml, rasterise it, draw it."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from heatfleet.config import HeatfleetConfig
from heatfleet.heatmap.parquet import write_objects
from heatfleet.io import atomic_dir, write_json_atomic
from heatfleet.layout.objects_xml import format_objects_xml, read_objects_xml
from heatfleet.layout.raster import rasterize_objects, walkable_mask
from heatfleet.viz import plot_layout


def layout_dir(cfg: HeatfleetConfig, root: Path) -> Path:
    """``data/layouts/<layout id>/``: objects.xml, objects.parquet, walkable.npy, grid.json."""
    return root / cfg.paths.data / "layouts" / cfg.layout.id


def run_seed_layout(cfg: HeatfleetConfig, root: Path) -> dict[str, Any]:
    """Read ``layout.objects_xml`` (in ``paths.shared``), write its normalised Objects.xml, the
    per-cell objects (``objects.parquet``) and walkable mask at ``layout.cell_m``, and a picture
    to ``reports/seed_layout/layout.png``.

    Returns:
        Metrics: object counts by kind, grid size, walkable share.
    """
    src = root / cfg.paths.shared / cfg.layout.objects_xml
    layout = read_objects_xml(src, layout_id=cfg.layout.id)
    bounds = tuple(cfg.layout.bounds) if cfg.layout.bounds else None
    grid = layout.heatmap_grid(cfg.layout.cell_m, bounds)  # type: ignore[arg-type]
    objects = rasterize_objects(layout, grid)
    walkable = walkable_mask(layout, grid)
    with atomic_dir(layout_dir(cfg, root)) as out:
        (out / "objects.xml").write_text(format_objects_xml(layout), encoding="utf-8")
        write_objects(out / "objects.parquet", objects, layout.layout_id)
        np.save(out / "walkable.npy", walkable)
        write_json_atomic(out / "grid.json", grid.to_dict())
    png = root / cfg.paths.reports / "seed_layout" / "layout.png"
    plot_layout(layout, grid, objects, png, title=f"{layout.layout_id}: {src.name}")
    kinds = [o.kind for o in layout.objects]
    return {
        "objects": {k: kinds.count(k) for k in ("wall", "station", "coffee", "gate")},
        "station_types": len({o.station_type for o in layout.stations()}),
        "grid": {"nx": grid.nx, "ny": grid.ny, "cell_m": grid.cell},
        "walkable_share": float(walkable.mean()),
        "labelled_cells": len(objects.names_by_cell()),
    }
