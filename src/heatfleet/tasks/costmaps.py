"""Stage ``costmaps`` (workflow step 9): cost maps and Field D* fields to every station group.

For each layout of ``data/layouts/`` the cost map comes from its average heatmap
(``data/average/<layout>/``, planning runs only: :mod:`heatfleet.split`) when runs exist, else
from its obstacles alone (level 0 everywhere; reported as ``runs: 0``), written to its cost-map
folder ``data/costmaps/<layout>/`` (:mod:`heatfleet.planning.layout_cost`).
"""

from __future__ import annotations

import json
import logging
from pathlib import Path
from typing import Any

import numpy as np
from tqdm import tqdm

from heatfleet.config import HeatfleetConfig
from heatfleet.grid import GridSpec
from heatfleet.heatmap.average import read_average
from heatfleet.heatmap.parquet import GRID_FILE
from heatfleet.io import atomic_dir
from heatfleet.planning.layout_cost import LayoutCost, price_occupancy, write_layout_cost
from heatfleet.planning.paths import extract_path
from heatfleet.tasks.average import layout_key
from heatfleet.viz import plot_cost_levels, plot_field
from heatfleet.workspace import Workspace

logger = logging.getLogger(__name__)


def _start(fields: np.ndarray, grid: GridSpec) -> tuple[float, float]:
    """A start for the example paths: the cell nearest the top-left corner from which every
    field's goal is reachable."""
    ok = np.all(np.isfinite(fields[:, :-1, :-1]) & np.isfinite(fields[:, 1:, 1:]), axis=0)
    jj, ii = np.nonzero(ok)
    k = int(np.argmin(ii + (grid.ny - 1 - jj)))
    return grid.x0 + (ii[k] + 0.5) * grid.cell, grid.y0 + (jj[k] + 0.5) * grid.cell


def price_layout(cfg: HeatfleetConfig, ws: Workspace, folder: Path) -> LayoutCost:
    """The cost map of ``data/layouts/<folder>`` from its average heatmap (obstacle-only when it
    has none) and the Field D* field to each station group."""
    grid = GridSpec.from_dict(json.loads((folder / GRID_FILE).read_text()))
    avg_path = ws.average_of(layout_key(folder.name))
    avg = read_average(avg_path) if avg_path.is_file() else None
    rule = cfg.costmap
    if avg is None or avg.grid != grid:
        return price_occupancy(folder, np.zeros(grid.shape), [], rule)
    return price_occupancy(folder, avg.occupancy, sorted(avg.runs), rule)


def draw_layout_cost(lc: LayoutCost, thresholds: list[float], fig: Path) -> None:
    """The cost levels (like STAR Fig. 26) and a field with paths to three groups (Fig. 27)."""
    plot_cost_levels(
        lc.levels,
        lc.cost,
        lc.grid,
        thresholds,
        fig / f"{lc.name}_levels.png",
        title=f"{lc.name}: cost levels from {len(lc.run_ids)} run(s)",
    )
    order = list(lc.groups)
    names = order[:: max(1, len(order) // 3)][:3]
    start = _start(lc.fields[[order.index(n) for n in names]], lc.grid)
    paths, goals = [], []
    for name in names:
        g = lc.fields[order.index(name)].astype(np.float64)
        paths.append(extract_path(g, lc.cost, lc.grid, start, goals=lc.groups[name]).points)
        goals.extend(lc.groups[name])
    plot_field(
        lc.fields[0],
        lc.cost,
        lc.grid,
        paths,
        fig / f"{lc.name}_fields.png",
        title=f"{lc.name}: field to {order[0]}, paths to " + ", ".join(names),
        goals=goals,
    )


def run_costmaps(cfg: HeatfleetConfig, root: Path) -> dict[str, Any]:
    """Cost maps and station-group fields for every layout; figures for the first few."""
    ws = Workspace.of(cfg, root)
    folders = sorted(p for p in ws.layouts.iterdir() if p.is_dir())
    metrics: dict[str, Any] = {}
    with atomic_dir(ws.costmaps) as out, atomic_dir(ws.figures("costmaps")) as fig:
        for k, folder in enumerate(tqdm(folders, desc="costmaps", unit="layout")):
            lc = price_layout(cfg, ws, folder)
            metrics[folder.name] = write_layout_cost(lc, out / folder.name)
            if k < cfg.costmap.figures:
                draw_layout_cost(lc, cfg.costmap.thresholds, fig)
    planned = [m["runs"] for m in metrics.values()]
    logger.info(
        "costmaps: %d layouts priced (%d without runs)",
        len(folders), sum(n == 0 for n in planned),
    )  # fmt: skip
    return {
        "layouts": len(folders),
        "planning_runs_min": min(planned, default=0),
        "layouts_without_runs": sum(n == 0 for n in planned),
        "detail": {"by_layout": metrics},
    }
