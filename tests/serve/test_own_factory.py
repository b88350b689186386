"""Your own factory without the DAG: `heatfleet layout prepare` and `heatfleet costmap build`
give the folders a live service starts from; `heatfleet serve` refuses to start without its
token, naming the variable."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
from typer.testing import CliRunner

from heatfleet.cli import app
from heatfleet.config import compose, validate
from heatfleet.grid import GridSpec
from heatfleet.heatmap.frame import HeatmapMeta
from heatfleet.heatmap.parquet import write_heatmaps
from heatfleet.serve.service import LiveService

runner = CliRunner()
SEED_XML = Path(__file__).parents[2] / "data/external/layouts/seed_factory_objects.xml"


def test_prepare_price_and_serve_the_seed_factory(tmp_path: Path) -> None:
    folder = tmp_path / "data/layouts/mine"
    res = runner.invoke(app, ["layout", "prepare", str(SEED_XML), "--out", str(folder)])
    assert res.exit_code == 0, res.output
    assert "working stations" in res.output
    grid = GridSpec.from_dict(json.loads((folder / "grid.json").read_text()))
    stations = json.loads((folder / "stations.json").read_text())
    assert sum(s["kind"] == "station" for s in stations) >= 8
    rng = np.random.default_rng(0)
    frames = (rng.random((20, *grid.shape)) < 0.02).astype(np.uint16)
    run = tmp_path / "runs/r0/heatmaps.parquet"
    run.parent.mkdir(parents=True)
    write_heatmaps(run, HeatmapMeta(grid, "r0", "mine", duration_s=20), frames)
    data = tmp_path / "data"
    res = runner.invoke(
        app, ["costmap", "build", str(run), "--layout", str(folder), "--data", str(data)]
    )
    assert res.exit_code == 0, res.output
    assert (data / "costmaps/mine/cost.npy").is_file() and (
        data / "average/mine/average.parquet"
    ).is_file()
    cfg = validate(compose(["serve.layout=mine", "serve.forecaster=null", "serve.robots=3"]))
    svc = LiveService(cfg, tmp_path)
    assert svc.site.layout.grid == grid and len(svc.fleet.robots) == 3
    assert len(svc.site.groups) >= 8 and svc.site.prior.shape == grid.shape


def test_costmap_build_refuses_a_run_on_another_grid(tmp_path: Path) -> None:
    folder = tmp_path / "layouts/mine"
    assert (
        runner.invoke(app, ["layout", "prepare", str(SEED_XML), "--out", str(folder)]).exit_code
        == 0
    )
    other = GridSpec(0, 0, 1.0, 5, 5)
    run = tmp_path / "other.parquet"
    write_heatmaps(run, HeatmapMeta(other, "x", "x", duration_s=2), np.zeros((2, 5, 5), np.uint16))
    res = runner.invoke(app, ["costmap", "build", str(run), "--layout", str(folder)])
    assert res.exit_code == 2 and "other.parquet: lies on another grid" in res.output


def test_serve_needs_its_token(monkeypatch) -> None:
    monkeypatch.delenv("HEATFLEET_TOKEN", raising=False)
    res = runner.invoke(app, ["serve", "serve.layout=nowhere"])
    assert res.exit_code == 2 and "HEATFLEET_TOKEN is not set" in res.output
