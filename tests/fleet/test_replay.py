"""A fleet simulation through a recorded run file: files written, planning runs refused."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from heatfleet.config import compose, validate
from heatfleet.errors import InputError
from heatfleet.fleet.replay import Driver, replay_recording
from heatfleet.fleet.tasks import Task, write_tasks
from heatfleet.heatmap.frame import HeatmapMeta
from heatfleet.heatmap.parquet import write_heatmaps
from heatfleet.workspace import Workspace
from tests.rl.conftest import open_layout, write_planning_folders


def _data(root: Path, planned: list[str]) -> Path:
    """A data folder with the toy hall's layout and cost map, and a 400 s run without workers."""
    lay = open_layout()
    write_planning_folders(root, lay, planned)
    run = root / "heatmaps" / lay.key / "n000_s02" / "heatmaps.parquet"
    run.parent.mkdir(parents=True)
    meta = HeatmapMeta(lay.grid, "n000_s02", lay.key, duration_s=400, seed=2)
    write_heatmaps(run, meta, np.zeros((400, *lay.grid.shape), dtype=np.uint8))
    return run


def test_replay_writes_the_kpis_and_every_task(tmp_path: Path) -> None:
    run = _data(tmp_path / "data", [])
    tasks = tmp_path / "tasks.csv"
    write_tasks(tasks, [Task("T0", 5.0, "W", "E", 0, 300.0)])
    cfg = validate(compose(["fleet.robots.count=1"]))
    out = tmp_path / "out"
    ws = Workspace.from_data(tmp_path / "data", tmp_path)
    kpis = replay_recording(run, out, cfg, Driver("shortest", cfg.rl, ws), tasks)
    assert list(kpis) == ["toy"] and list(kpis["toy"]) == ["shortest"]
    assert kpis["toy"]["shortest"]["completed"] == 1
    assert json.loads((out / "kpis.json").read_text())["completed"] == 1
    assert [t["task_id"] for t in json.loads((out / "tasks.json").read_text())] == ["T0"]
    assert not (out / "fleet.gif").exists()


def test_replay_refuses_a_run_that_built_the_cost_map(tmp_path: Path) -> None:
    run = _data(tmp_path / "data", ["n000_s02"])
    cfg = validate(compose())
    with pytest.raises(InputError, match="built the cost map of layout 'toy'"):
        ws = Workspace.from_data(tmp_path / "data", tmp_path)
        replay_recording(run, tmp_path / "out", cfg, Driver("shortest", cfg.rl, ws))
    assert not (tmp_path / "out").exists()
