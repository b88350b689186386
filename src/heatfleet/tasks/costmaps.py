"""Stage ``costmaps`` (workflow step 9): cost maps and Field D* fields to every station group.

For each layout of ``data/layouts/`` the cost map comes from its average heatmap
(``data/average/<layout>/``, planning runs only: :mod:`heatfleet.split`) when runs exist, else
from its obstacles alone (level 0 everywhere; reported as ``runs: 0``). Outputs per layout in
``data/costmaps/<layout>/``: ``cost.npy`` (``[ny, nx]``, ``inf`` on robot-inflated obstacles),
``levels.npy``, ``fields.npy`` (``[G, ny+1, nx+1]`` float32, one Field D* field per station
group), ``groups.json`` (group names in field order and their access points) and ``runs.json``
(the run ids the cost map was built from, which evaluations check their runs against).
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
from tqdm import tqdm

from heatfleet.config import HeatfleetConfig
from heatfleet.grid import GridSpec
from heatfleet.heatmap.average import read_average
from heatfleet.io import atomic_dir
from heatfleet.planning.costmap import cost_levels, cost_map, group_fields, station_groups
from heatfleet.planning.paths import extract_path
from heatfleet.tasks.average import layout_key
from heatfleet.tasks.layout_setup import layouts_dir
from heatfleet.viz import plot_cost_levels, plot_field


def _start(fields: np.ndarray, grid: GridSpec) -> tuple[float, float]:
    """A start for the example paths: the cell nearest the top-left corner from which every
    field's goal is reachable."""
    ok = np.all(np.isfinite(fields[:, :-1, :-1]) & np.isfinite(fields[:, 1:, 1:]), axis=0)
    jj, ii = np.nonzero(ok)
    k = int(np.argmin(ii + (grid.ny - 1 - jj)))
    return grid.x0 + (ii[k] + 0.5) * grid.cell, grid.y0 + (jj[k] + 0.5) * grid.cell


def run_costmaps(cfg: HeatfleetConfig, root: Path) -> dict[str, Any]:
    """Cost maps and station-group fields for every layout; figures for the first few."""
    c = cfg.costmap
    folders = sorted(p for p in layouts_dir(cfg, root).iterdir() if p.is_dir())
    figures = root / cfg.paths.reports / "costmaps" / "figures"
    metrics: dict[str, Any] = {}
    with atomic_dir(root / cfg.paths.data / "costmaps") as out, atomic_dir(figures) as fig:
        for k, folder in enumerate(tqdm(folders, desc="costmaps", unit="layout")):
            grid = GridSpec.from_dict(json.loads((folder / "grid.json").read_text()))
            walkable = np.load(folder / "walkable.npy")
            avg_path = (
                root / cfg.paths.data / "average" / layout_key(folder.name) / "average.parquet"
            )
            run_ids: list[str] = []
            occupancy = np.zeros(grid.shape)
            if avg_path.is_file():
                avg = read_average(avg_path)
                if avg.grid == grid:
                    occupancy, run_ids = avg.occupancy, sorted(avg.runs)
            runs = len(run_ids)
            cost = cost_map(
                grid, occupancy, ~walkable, c.thresholds, c.level_costs, c.robot_radius_m
            )
            levels = cost_levels(occupancy, c.thresholds)
            groups = station_groups(json.loads((folder / "stations.json").read_text()))
            fields = group_fields(grid, cost, groups)
            dst = out / folder.name
            dst.mkdir()
            np.save(dst / "cost.npy", cost)
            np.save(dst / "levels.npy", levels)
            np.save(dst / "fields.npy", fields.astype(np.float32))
            (dst / "groups.json").write_text(
                json.dumps(
                    {
                        "groups": list(groups),
                        "access": {g: [list(p) for p in pts] for g, pts in groups.items()},
                    },
                    indent=2,
                )
                + "\n"
            )
            (dst / "runs.json").write_text(json.dumps({"runs": run_ids}, indent=2) + "\n")
            reachable = float(np.mean(np.isfinite(fields[:, :-1, :-1]) | ~np.isfinite(cost)[None]))
            metrics[folder.name] = {
                "runs": runs,
                "groups": len(groups),
                "reachable_share": reachable,
                "mean_cost": float(cost[np.isfinite(cost)].mean()),
            }
            if k < c.figures:
                plot_cost_levels(
                    levels,
                    cost,
                    grid,
                    c.thresholds,
                    fig / f"{folder.name}_levels.png",
                    title=f"{folder.name}: cost levels from {runs} run(s)",
                )
                names = list(groups)[:: max(1, len(groups) // 3)][:3]
                start = _start(fields[[list(groups).index(n) for n in names]], grid)
                paths, goals = [], []
                for name in names:
                    g = fields[list(groups).index(name)].astype(np.float64)
                    paths.append(extract_path(g, cost, grid, start, goals=groups[name]).points)
                    goals.extend(groups[name])
                plot_field(
                    fields[0],
                    cost,
                    grid,
                    paths,
                    fig / f"{folder.name}_fields.png",
                    title=f"{folder.name}: field to {next(iter(groups))}, paths to "
                    + ", ".join(names),
                    goals=goals,
                )
    planned = [m["runs"] for m in metrics.values()]
    return {
        "layouts": len(folders),
        "planning_runs_min": min(planned, default=0),
        "layouts_without_runs": sum(n == 0 for n in planned),
        "detail": {"by_layout": metrics},
    }
