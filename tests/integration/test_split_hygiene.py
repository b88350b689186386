"""No evaluated run reaches a planning input: the average and costmaps stages, run on a tiny
world, give byte-identical cost maps whatever the evaluated (and validation) runs hold, and
every RL evaluation group and the fleet's recordings are refused if a cost map lists them."""

from __future__ import annotations

import hashlib
import json
from pathlib import Path

import numpy as np
import pytest

from heatfleet.config import HeatfleetConfig, compose_under, validate
from heatfleet.errors import InputError
from heatfleet.grid import GridSpec
from heatfleet.heatmap.frame import HeatmapMeta
from heatfleet.heatmap.parquet import write_heatmaps
from heatfleet.heatmap.runs import RecordedRun, find_runs
from heatfleet.rl.scenario import check_unplanned, load_layout
from heatfleet.split import Split
from heatfleet.tasks.average import run_average
from heatfleet.tasks.costmaps import run_costmaps
from heatfleet.tasks.rl import load_layouts, split_runs
from heatfleet.workspace import Workspace

ROOT = Path(__file__).resolve().parents[2]
GRID = GridSpec(0.0, 0.0, 1.0, 16, 10)
LAYOUTS = ("train_a", "held_b")
SEEDS = (0, 1, 2, 3)
WORKERS = (0, 4)


def write_layout(folder: Path) -> None:
    """A walled hall with two working stations (types 1 and 2)."""
    folder.mkdir(parents=True)
    walk = np.ones(GRID.shape, dtype=bool)
    walk[[0, -1], :] = walk[:, [0, -1]] = False
    np.save(folder / "walkable.npy", walk)
    (folder / "grid.json").write_text(json.dumps(GRID.to_dict()))
    stations = [
        {"name": "WS1A", "kind": "station", "station_type": 1, "access": [2.5, 5.5]},
        {"name": "WS2A", "kind": "station", "station_type": 2, "access": [13.5, 5.5]},
    ]
    (folder / "stations.json").write_text(json.dumps(stations))


def write_runs(data: Path, split: Split, crowded: set[str]) -> None:
    """Runs of every layout, seed and worker count; runs whose role is ``crowded`` fill the
    hall with workers, the others keep them in one corner."""
    for layout in LAYOUTS:
        for seed in SEEDS:
            for n in WORKERS:
                frames = np.zeros((20, *GRID.shape), dtype=np.uint16)
                if n:
                    frames[:, 1:3, 1:3] = 1
                if n and split.role(RecordedRun(Path(), layout, n, seed)) in crowded:
                    frames[:, 1:-1, 1:-1] = 3
                name = f"n{n:03d}_s{seed:02d}"
                meta = HeatmapMeta(GRID, name, layout, 20, n_workers=n, seed=seed)
                write_heatmaps(data / "heatmaps" / "sim" / layout / name / "heatmaps.parquet",
                               meta, frames)  # fmt: skip


def digest(folder: Path) -> dict[str, str]:
    return {
        str(p.relative_to(folder)): hashlib.sha256(p.read_bytes()).hexdigest()
        for p in sorted(folder.rglob("*"))
        if p.is_file()
    }


def build(tmp: Path, crowded: set[str]) -> tuple[HeatfleetConfig, Path]:
    params = compose_under(
        ["profile=tiny", f"split.test_layouts=[{LAYOUTS[1]}]", "rl.curriculum.workers=[0,4]",
         "rl.evaluate.workers=[4]"],
        ROOT,
        tmp,
    )  # fmt: skip
    cfg = validate(params)
    data = tmp / "data"
    for layout in LAYOUTS:
        write_layout(data / "layouts" / layout)
    write_runs(data, cfg.split.rule(), crowded)
    run_average(cfg, tmp)
    run_costmaps(cfg, tmp)
    return cfg, data


@pytest.fixture(scope="module")
def worlds(tmp_path_factory: pytest.TempPathFactory) -> dict[str, tuple[HeatfleetConfig, Path]]:
    """The same world four times: quiet, with its test and validation runs crowded, with its
    training runs crowded and with its preparation runs crowded."""
    cases = {"quiet": set(), "evaluated": {"test", "val"}, "trained": {"train"}, "prep": {"prep"}}
    return {name: build(tmp_path_factory.mktemp(name), roles) for name, roles in cases.items()}


def test_evaluated_runs_never_change_an_average_or_a_cost_map(worlds) -> None:
    quiet, evaluated, trained, prep = (worlds[k][1] for k in ("quiet", "evaluated", "trained",
                                                               "prep"))  # fmt: skip
    for out in ("average", "costmaps"):
        assert digest(quiet / out) == digest(evaluated / out)
    # the check can fail: crowding the planning runs does change the cost maps, of the training
    # layout and of the held-out one respectively
    changed = lambda other: {  # noqa: E731
        k.split("/")[0]
        for k, v in digest(other / "costmaps").items()
        if digest(quiet / "costmaps").get(k) != v
    }
    assert changed(trained) == {"train_a"} and changed(prep) == {"held_b"}


def test_cost_maps_list_exactly_the_planning_runs(worlds) -> None:
    _, data = worlds["quiet"]
    listed = {
        k: json.loads((data / "costmaps" / k / "runs.json").read_text())["runs"] for k in LAYOUTS
    }
    # the training layout plans from its training seed; the held-out layout from every seed
    # no evaluation replays (preparation runs of the training and validation seeds)
    assert listed["train_a"] == ["n000_s00", "n004_s00"]
    assert listed["held_b"] == ["n000_s00", "n000_s01", "n004_s00", "n004_s01"]


def test_no_rl_evaluation_group_replays_a_planning_run(worlds) -> None:
    cfg, data = worlds["evaluated"]
    layouts = load_layouts(Workspace.of(cfg, data.parent))
    infos = find_runs(data / "heatmaps" / "sim")
    sets = split_runs(infos, cfg.split.rule(), cfg.rl, layouts)
    assert sorted(sets.groups) == ["held_out_layouts/n004", "held_out_runs/n004"]
    for group, runs in sets.groups.items():
        for info in runs:
            assert info.seed in cfg.split.test_seeds, group
            assert info.path.parent.name not in layouts[info.layout_id].planning_runs, group
    check_unplanned([i for g in sets.groups.values() for i in g], layouts)
    assert {i.seed for i in sets.train} == {0} and {i.seed for i in sets.val} == {1}
    assert all(i.layout_id == "train_a" for i in sets.train + sets.val)


def test_an_evaluation_on_a_planning_run_is_refused(worlds) -> None:
    _, data = worlds["quiet"]
    layout = load_layout(data / "layouts", data / "costmaps", "train_a")
    planned = [i for i in find_runs(data / "heatmaps" / "sim" / "train_a") if i.seed == 0]
    with pytest.raises(InputError, match="built the cost map of layout 'train_a'"):
        check_unplanned(planned, {"train_a": layout})
