"""A layout's cost map as files: priced from an average occupancy, written to its cost-map
folder ``data/costmaps/<layout>/``: ``cost.npy`` (``[ny, nx]``, ``inf`` on robot-inflated
obstacles), ``levels.npy``, ``fields.npy`` (``[G, ny+1, nx+1]`` float32, one Field D* field per
station group), ``groups.json`` (group names in field order and their access points) and
``runs.json`` (the run ids the cost map was built from, which evaluations check their runs
against)."""

from __future__ import annotations

import json
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Protocol

import numpy as np
from numpy.typing import NDArray

from heatfleet.grid import GridSpec
from heatfleet.heatmap.parquet import GRID_FILE, STATIONS_FILE, WALKABLE_FILE
from heatfleet.planning.costmap import cost_levels, cost_map, group_fields, station_groups


class CostRule(Protocol):
    """How occupancy is priced (the ``costmap`` config is one): level thresholds, their costs,
    the robot radius obstacles grow by."""

    @property
    def thresholds(self) -> Sequence[float]: ...
    @property
    def level_costs(self) -> Sequence[float]: ...
    @property
    def robot_radius_m(self) -> float: ...


@dataclass(frozen=True)
class LayoutCost:
    """One layout's cost map and what it was built from."""

    name: str
    grid: GridSpec
    cost: NDArray[np.float64]
    levels: NDArray[np.integer]
    groups: dict[str, list[tuple[float, float]]]
    fields: NDArray[np.floating]
    run_ids: list[str]


def price_occupancy(
    folder: Path, occupancy: NDArray[np.floating], run_ids: list[str], rule: CostRule
) -> LayoutCost:
    """The cost map of the layout folder ``folder`` from an average ``occupancy [ny, nx]`` (of
    the runs ``run_ids``) and the Field D* field to each station group."""
    grid = GridSpec.from_dict(json.loads((folder / GRID_FILE).read_text()))
    walkable = np.load(folder / WALKABLE_FILE)
    cost = cost_map(
        grid, occupancy, ~walkable, rule.thresholds, rule.level_costs, rule.robot_radius_m
    )
    groups = station_groups(json.loads((folder / STATIONS_FILE).read_text()))
    return LayoutCost(
        folder.name,
        grid,
        cost,
        cost_levels(occupancy, rule.thresholds),
        groups,
        group_fields(grid, cost, groups),
        run_ids,
    )


def write_layout_cost(lc: LayoutCost, dst: Path) -> dict[str, Any]:
    """Write one layout's files into ``dst`` (see the module docstring); its metrics."""
    dst.mkdir()
    np.save(dst / "cost.npy", lc.cost)
    np.save(dst / "levels.npy", lc.levels)
    np.save(dst / "fields.npy", lc.fields.astype(np.float32))
    access = {g: [list(p) for p in pts] for g, pts in lc.groups.items()}
    (dst / "groups.json").write_text(
        json.dumps({"groups": list(lc.groups), "access": access}, indent=2) + "\n"
    )
    (dst / "runs.json").write_text(json.dumps({"runs": lc.run_ids}, indent=2) + "\n")
    finite = np.isfinite(lc.cost)
    return {
        "runs": len(lc.run_ids),
        "groups": len(lc.groups),
        "reachable_share": float(np.mean(np.isfinite(lc.fields[:, :-1, :-1]) | ~finite[None])),
        "mean_cost": float(lc.cost[finite].mean()),
    }
