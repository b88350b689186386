"""A toy site for the live-loop tests: the RL tests' 30 × 20 hall as a prepared layout folder
with its cost map, average heatmap and a small CNN forecaster (no pipeline data needed)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import torch

from heatfleet.config import HeatfleetConfig, compose, validate
from heatfleet.forecast.models import build_model
from heatfleet.forecast.module import save_checkpoint
from heatfleet.heatmap.average import AverageHeatmap, write_average
from heatfleet.planning.costmap import group_fields
from tests.rl.conftest import open_layout, write_planning_folders

TOKEN = "test-token-123"


def write_site(root: Path, forecaster: bool = True) -> None:
    """``root/data`` and ``root/models`` of the toy hall ``toy``: stations W (type 1) and E
    (type 2), an average occupancy of 0.2 on the middle row, a CNN with q = 3, p = 12."""
    lay = open_layout()
    data = root / "data"
    write_planning_folders(data, lay, [])
    costs, avg = data / "costmaps/toy", data / "average/toy"
    avg.mkdir(parents=True)
    groups = {"station1": [lay.access["E"]], "station2": [lay.access["W"]]}
    (costs / "groups.json").write_text(
        json.dumps(
            {"groups": list(groups), "access": {k: [list(p) for p in v] for k, v in groups.items()}}
        )
    )
    np.save(costs / "fields.npy", group_fields(lay.grid, lay.cost, groups).astype(np.float32))
    occ = np.zeros(lay.grid.shape)
    occ[10, 1:-1] = 0.2
    write_average(avg / "average.parquet", AverageHeatmap(lay.grid, occ, occ, 100, ["r"]))
    if forecaster:
        torch.manual_seed(0)
        spec = {"kind": "cnn", "q": 3, "p": 12, "n_features": 0}
        (root / "models/forecaster").mkdir(parents=True)
        info = {"features": [], "cell_m": 1.0}
        save_checkpoint(root / "models/forecaster/toy_cnn.pt", build_model(spec).eval(), spec, info)


def site_overrides(forecaster: bool = True) -> list[str]:
    """The overrides of ``conf/`` that serve the toy site (two robots, 2 × 1 camera tiles)."""
    return [
        "serve.layout=toy",
        f"serve.forecaster={'toy_cnn' if forecaster else 'null'}",
        "serve.robots=2",
        "serve.cameras.cols=2",
        "serve.cameras.rows=1",
        "fleet.charger=[15.5,3.5]",
    ]


def site_config(*overrides: str, forecaster: bool = True) -> HeatfleetConfig:
    """The configuration serving the toy site, with more ``overrides``."""
    return validate(compose([*site_overrides(forecaster), *overrides]))


def write_walkers(run: Path, seconds: int, n: int = 6, seed: int = 0) -> None:
    """A run folder with ``trajectories.parquet``: ``n`` workers walking east and west along
    rows 4 … 15 of the toy hall, bouncing off its walls."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    rng = np.random.default_rng(seed)
    x0 = rng.uniform(3, 27, n)
    v = rng.choice([-1.0, 1.0], n) * rng.uniform(0.6, 1.2, n)
    rows = 4.5 + 2 * np.arange(n) % 12
    t = np.repeat(np.arange(seconds), n)
    phase = (x0[None] - 1.5 + v[None] * np.arange(seconds)[:, None]) % 50
    x = 1.5 + np.where(phase < 25, phase, 50 - phase)
    run.mkdir(parents=True)
    table = pa.table(
        {
            "t": pa.array(t.astype(np.int32)),
            "worker": pa.array(np.tile(np.arange(n), seconds).astype(np.int32)),
            "x": pa.array(x.ravel().astype(np.float32)),
            "y": pa.array(np.tile(rows, seconds).astype(np.float32)),
            "state": pa.array(np.zeros(t.size, np.int8)),
        }
    )
    pq.write_table(table, run / "trajectories.parquet")
