"""Loading layouts and runs for the path follower, and the stage's split: bad input is refused
before any training, naming the file or key."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from heatfleet.config import compose, validate
from heatfleet.errors import ConfigError, HeatmapFormatError, InputError
from heatfleet.grid import GridSpec
from heatfleet.heatmap.frame import HeatmapMeta
from heatfleet.heatmap.parquet import write_heatmaps
from heatfleet.heatmap.runs import RecordedRun
from heatfleet.rl.scenario import load_layout, load_run
from heatfleet.tasks.rl import split_runs
from tests.rl.conftest import open_layout

GRID = GridSpec(0.0, 0.0, 1.0, 30, 20)


def _write_layout(root: Path, key: str, access: tuple[float, float] = (2.5, 10.5)) -> None:
    lay = open_layout(key=key)
    (root / "layouts" / key).mkdir(parents=True)
    (root / "costmaps" / key).mkdir(parents=True)
    (root / "layouts" / key / "grid.json").write_text(json.dumps(GRID.to_dict()))
    stations = [
        {"name": "W", "kind": "station", "station_type": 1, "access": list(access)},
        {"name": "E", "kind": "station", "station_type": 2, "access": [27.5, 10.5]},
        {"name": "coffee1", "kind": "coffee", "station_type": 0, "access": [5.5, 5.5]},
    ]
    (root / "layouts" / key / "stations.json").write_text(json.dumps(stations))
    np.save(root / "costmaps" / key / "cost.npy", lay.cost)
    (root / "costmaps" / key / "runs.json").write_text(json.dumps({"runs": []}))


def _run(path: Path, layout_id: str, grid: GridSpec = GRID) -> RecordedRun:
    meta = HeatmapMeta(grid=grid, run_id="r", layout_id=layout_id, duration_s=50, n_workers=3)
    write_heatmaps(path, meta, np.zeros((50, grid.ny, grid.nx), dtype=np.uint16))
    return RecordedRun(path, layout_id, 3, 0)


def test_a_layout_loads_with_its_working_stations_only(tmp_path: Path) -> None:
    _write_layout(tmp_path, "toy")
    lay = load_layout(tmp_path / "layouts", tmp_path / "costmaps", "toy")
    assert set(lay.access) == {"W", "E"}  # the coffee machine is no start or goal
    assert lay.distance(lay.access["W"], lay.access["E"]) == pytest.approx(25.0, abs=0.25)


def test_bad_layout_files_are_named(tmp_path: Path) -> None:
    with pytest.raises(InputError, match="grid.json: missing"):
        load_layout(tmp_path / "layouts", tmp_path / "costmaps", "toy")
    _write_layout(tmp_path, "walled", access=(0.5, 10.5))  # on the border wall
    with pytest.raises(InputError, match=r"stations.json:\[0\]: station 'W'.*obstacle"):
        load_layout(tmp_path / "layouts", tmp_path / "costmaps", "walled")


def test_a_run_of_another_layout_or_grid_is_refused(tmp_path: Path) -> None:
    _write_layout(tmp_path, "toy")
    lay = load_layout(tmp_path / "layouts", tmp_path / "costmaps", "toy")
    assert load_run(_run(tmp_path / "a.parquet", "toy"), lay).frames.shape == (50, 20, 30)
    with pytest.raises(HeatmapFormatError, match="records layout 'other', expected 'toy'"):
        load_run(_run(tmp_path / "b.parquet", "other"), lay)
    with pytest.raises(HeatmapFormatError, match="is not the grid of layout 'toy'"):
        load_run(_run(tmp_path / "c.parquet", "toy", GridSpec(0.0, 0.0, 0.5, 60, 40)), lay)


def _info(layout: str, n: int, seed: int) -> RecordedRun:
    return RecordedRun(Path(f"{layout}/n{n}_s{seed}"), layout, n, seed)


def test_split_keeps_held_out_runs_and_layouts_out_of_training() -> None:
    cfg = validate(compose())
    layouts = {"star_factory": None, "wfc_000": None, "wfc_006": None, "wfc_007": None}
    infos = [_info(k, n, s) for k in layouts for n in (50, 100) for s in (0, 1, 2)]
    sets = split_runs(infos, cfg.split.rule(), cfg.rl, layouts)  # type: ignore[arg-type]
    assert {(i.layout_id, i.seed) for i in sets.train} == {
        (k, 0) for k in ("star_factory", "wfc_000")
    }
    assert {(i.layout_id, i.seed) for i in sets.val} == {
        (k, 1) for k in ("star_factory", "wfc_000")
    }
    assert {i.seed for i in sets.groups["held_out_runs/n100"]} == {2}
    held = sets.groups["held_out_layouts/n100"]
    assert {(i.layout_id, i.seed) for i in held} == {("wfc_006", 2), ("wfc_007", 2)}


def test_split_refuses_a_stage_without_runs_and_unknown_test_layouts() -> None:
    cfg = validate(compose())
    split = cfg.split.rule()
    layouts = {"star_factory": None, "wfc_006": None, "wfc_007": None}
    infos = [_info(k, 100, s) for k in layouts for s in (0, 1, 2)]
    with pytest.raises(ConfigError, match="rl.curriculum.workers: no training run with 50"):
        split_runs(infos, split, cfg.rl, layouts)  # type: ignore[arg-type]
    no_val = [i for i in infos if i.seed != 1] + [_info("star_factory", 50, 0)]
    with pytest.raises(ConfigError, match="no validation run with 50"):
        split_runs(no_val, split, cfg.rl, layouts)  # type: ignore[arg-type]
    with pytest.raises(ConfigError, match="split.test_layouts names"):
        split_runs(infos, split, cfg.rl, {"star_factory": None})  # type: ignore[arg-type]
