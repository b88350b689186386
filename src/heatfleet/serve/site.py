"""The factory a service runs for: its layout, cost-map prior, forecaster, cameras and robots,
read once at start-up from the configured folders."""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from heatfleet.config import HeatfleetConfig
from heatfleet.errors import InputError
from heatfleet.fleet.depot import auto_charger, bays
from heatfleet.forecast.predict import Forecaster
from heatfleet.heatmap.average import read_average
from heatfleet.rl.scenario import PlanningLayout, Point, load_layout
from heatfleet.serve.cameras import Camera, read_cameras, tile_cameras
from heatfleet.workspace import Workspace


@dataclass
class Site:
    """Everything a live loop reads but never changes.

    Attributes:
        layout: the layout as the robots plan on it (its cost map is the prior).
        prior: ``[ny, nx]`` average occupancy of the planning runs (the belief of an
            unobserved cell).
        groups: station groups' access points, in the cost map's field order.
        forecaster: the trained forecaster on the layout's grid (None: none configured).
        cameras: the cameras.
        charger: the charger's position; bays: the robots' parking places beside it.
    """

    layout: PlanningLayout
    prior: NDArray[np.float64]
    groups: dict[str, list[Point]]
    forecaster: Forecaster | None
    cameras: list[Camera]
    charger: Point
    bays: list[Point]


def load_site(cfg: HeatfleetConfig, root: Path) -> Site:
    """The site of ``cfg.serve`` with the data and models under ``root``.

    Raises:
        InputError: naming the missing or malformed file (a layout not prepared, no cost map,
            no average heatmap, a forecaster checkpoint that does not fit the grid).
    """
    s = cfg.serve
    ws = Workspace.of(cfg, root)
    layout = load_layout(ws.layouts, ws.costmaps, s.layout)
    prior = _prior(ws.average_of(s.layout), layout)
    groups_file = ws.costmaps / s.layout / "groups.json"
    try:
        g = json.loads(groups_file.read_text())
        groups = {k: [(float(a), float(b)) for a, b in g["access"][k]] for k in g["groups"]}
    except (OSError, ValueError, KeyError, TypeError) as exc:
        raise InputError(groups_file, f"not a readable station-group file: {exc}") from None
    forecaster = None
    if s.forecaster is not None:
        ckpt = ws.forecaster_models / f"{s.forecaster}.pt"
        if not ckpt.is_file():
            raise InputError(ckpt, "missing (serve.forecaster: run `dvc repro forecaster`)")
        forecaster = Forecaster(ckpt, layout.grid, layout.objects)
    c = s.cameras
    cameras = (
        read_cameras(root / c.file)
        if c.file
        else tile_cameras(layout.grid, c.cols, c.rows, c.overlap_m)
    )
    charger = (
        auto_charger(layout)
        if cfg.fleet.charger == "auto"
        else (float(cfg.fleet.charger[0]), float(cfg.fleet.charger[1]))
    )
    return Site(
        layout, prior, groups, forecaster, cameras, charger, bays(layout, charger, s.robots)
    )


def _prior(path: Path, layout: PlanningLayout) -> NDArray[np.float64]:
    if not path.is_file():
        raise InputError(path, f"missing (the average heatmap of layout {layout.key!r})")
    avg = read_average(path)
    if avg.grid != layout.grid:
        raise InputError(path, f"lies on grid {avg.grid}, the layout's is {layout.grid}")
    return np.asarray(avg.occupancy, dtype=np.float64)
