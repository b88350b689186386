"""Datasets: whole runs per split, node sets, batches of one layout; evaluation groups."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from heatfleet.config import ForecastPatternConfig
from heatfleet.errors import HeatmapFormatError, InputError
from heatfleet.forecast.data import (
    ForecastDataModule,
    LayoutBatchSampler,
    SplitRule,
    WindowDataset,
    build_layout_sets,
)
from heatfleet.forecast.evaluate import baseline_predictors, evaluate_predictors, train_occupancy
from heatfleet.grid import GridSpec
from heatfleet.heatmap.frame import CellObject, CellObjects, HeatmapMeta
from heatfleet.heatmap.parquet import write_heatmaps, write_objects
from heatfleet.heatmap.runs import RecordedRun, find_runs
from heatfleet.split import Split


def rule_of(test_layouts: tuple[str, ...] = ()) -> SplitRule:
    """Seed 0 trains, 1 validates, 2 is tested."""
    return SplitRule(Split((0,), (1,), (2,), test_layouts))


GRID = GridSpec(0.0, 0.0, 1.0, 6, 4)
PATTERN = ForecastPatternConfig(frames=2, radius=1, prior_bins=4, shrink=2.0, stride=1)


def make_world(tmp: Path, frames_of=None) -> Path:
    """Two layouts (a, b) with runs of seeds 0–2 and 5/10 workers; walls on the bottom row."""
    rng = np.random.default_rng(0)
    for layout in ("a", "b"):
        folder = tmp / "layouts" / layout
        folder.mkdir(parents=True)
        walk = np.ones(GRID.shape, dtype=bool)
        walk[0] = False
        np.save(folder / "walkable.npy", walk)
        rows = tuple(CellObject(c, f"w{c}", "wall") for c in range(6))
        write_objects(folder / "objects.parquet", CellObjects(GRID.n_cells, rows), layout)
        for seed in (0, 1, 2):
            for n in (5, 10):
                frames = (rng.random((30, *GRID.shape)) < 0.2).astype(np.uint16)
                frames[:, 0] = 0
                frames[:, 3, 5] = 0  # never occupied
                if frames_of is not None:
                    frames = frames_of(layout, seed, n)
                meta = HeatmapMeta(GRID, f"n{n}_s{seed}", layout, 30, n_workers=n, seed=seed)
                write_heatmaps(
                    tmp / "sim" / layout / f"n{n}_s{seed}" / "heatmaps.parquet", meta, frames
                )
    return tmp


def test_split_rule() -> None:
    rule = SplitRule(Split((0,), (1,), (2,), ("b",)), workers=(10,))
    run = lambda layout, seed, n: RecordedRun(Path("x"), layout, n, seed)  # noqa: E731
    assert rule.assign(run("a", 0, 10)) == "train"
    assert rule.assign(run("a", 1, 10)) == "val"
    assert rule.assign(run("a", 2, 10)) == "test"
    assert rule.assign(run("b", 2, 10)) == "test"
    assert rule.assign(run("b", 0, 10)) is None  # a held-out layout's preparation run
    assert rule.assign(run("b", 1, 10)) is None
    assert rule.assign(run("a", 0, 5)) is None
    assert rule.assign(run("a", 7, 10)) is None  # a seed with no role


def test_layout_sets_split_whole_runs_and_pick_node_sets(tmp_path: Path) -> None:
    world = make_world(tmp_path)
    runs = find_runs(world / "sim")
    assert len(runs) == 12
    rule = rule_of(("b",))
    sets = build_layout_sets(
        runs, rule, world / "layouts", ["wall"], 3, 4, {"train": 2}, tmp_path / "c"
    )
    a, b = sets
    assert a.seen and not b.seen
    assert sorted(a.windows) == ["test", "train", "val"] and list(b.windows) == ["test"]
    assert {r.seed for r in a.runs["train"]} == {0} and len(b.runs["test"]) == 2
    # a: nodes are the cells occupied in training; b: every cell a body can touch
    assert a.graph.n_nodes == 17 and 23 not in a.graph.cells
    assert b.graph.n_nodes == 24
    assert a.context[:6, 0].tolist() == [1] * 6 and a.context[6:].sum() == 0
    assert len(a.windows["train"]) == 2 * len(range(3, 27, 2))
    assert any((tmp_path / "c").iterdir())  # memory-mapped frame cache
    assert train_occupancy(a)[:6].sum() == 0


def test_layouts_refuse_missing_files_and_mixed_grids(tmp_path: Path) -> None:
    world = make_world(tmp_path)
    runs = find_runs(world / "sim")
    rule = rule_of()
    (world / "layouts" / "b" / "walkable.npy").unlink()
    with pytest.raises(InputError, match="walkable.npy: missing"):
        build_layout_sets(runs, rule, world / "layouts", [], 3, 4, {})
    other = HeatmapMeta(GridSpec(0, 0, 1.0, 3, 3), "odd", "a", 30, n_workers=5, seed=0)
    write_heatmaps(world / "sim" / "a" / "odd" / "heatmaps.parquet", other, np.zeros((30, 3, 3)))
    with pytest.raises(HeatmapFormatError, match="one grid"):
        build_layout_sets(find_runs(world / "sim"), rule, world / "layouts", [], 3, 4, {})


def test_batches_never_mix_layouts_and_cover_each_window_once(tmp_path: Path) -> None:
    world = make_world(tmp_path)
    sets = build_layout_sets(find_runs(world / "sim"), rule_of(), world / "layouts", [], 3, 4, {})
    ds = WindowDataset(sets, "train")
    sampler = LayoutBatchSampler(ds, 7, shuffle=True, seed=3)
    epoch1, epoch2 = list(sampler), list(sampler)
    assert epoch1 != epoch2 and len(epoch1) == len(sampler)
    for batches in (epoch1, epoch2):
        flat = sorted(i for b in batches for i in b)
        assert flat == list(range(len(ds)))
        assert all(len(set(ds.items[b, 0])) == 1 for b in batches)
    again = LayoutBatchSampler(ds, 7, shuffle=True, seed=3)
    assert list(again) == epoch1  # seeded
    batch = ds.collate([ds[i] for i in epoch1[0]])
    assert batch["history"].shape[1:] == (3, 24) and batch["target"].shape[1:] == (4, 24)
    assert set(batch["history"].unique().tolist()) <= {0.0, 1.0}
    with pytest.raises(ValueError, match="mixes layouts"):
        ds.collate([ds[0], ds[len(ds) - 1]])
    dm = ForecastDataModule(sets, batch_size=5)
    assert dm.has("val") and len(dm.train_dataloader()) == len(LayoutBatchSampler(ds, 5, True))


def test_evaluation_groups_and_a_perfect_persistence(tmp_path: Path) -> None:
    still = np.zeros((30, *GRID.shape), dtype=np.uint16)
    still[:, 2, 2] = 1  # one worker standing still: persistence is exact
    world = make_world(tmp_path, frames_of=lambda layout, seed, n: still)
    sets = build_layout_sets(
        find_runs(world / "sim"), rule_of(("b",)), world / "layouts", [], 3, 4, {}
    )
    res = evaluate_predictors(
        baseline_predictors(sets, 4, PATTERN),
        sets,
        lambda ls, n: ["seen" if ls.seen else "held_out", f"{ls.key}/n{n}"],
    )
    assert sorted(res) == ["a/n10", "a/n5", "b/n10", "b/n5", "held_out", "seen"]
    assert res["seen"]["persistence"]["mean_mse"] == 0.0
    assert res["seen"]["layout_average"]["mean_mse"] == 0.0  # the cell is always occupied
    assert "layout_average" not in res["held_out"]  # no training runs: no average
    assert res["seen"]["local_pattern"]["mean_mse"] == 0.0  # one key, always occupied after
    assert "local_pattern" not in res["held_out"]
    assert res["held_out"]["persistence"]["by_threshold"]["0.10"]["mean_recall"] == 1.0


def test_cell_subgroups_measure_only_their_cells(tmp_path: Path) -> None:
    world = make_world(tmp_path)
    sets = build_layout_sets(
        find_runs(world / "sim"), rule_of(("b",)), world / "layouts", [], 3, 4, {}
    )
    seen = []

    def cells_of(ls, group, last):  # type: ignore[no-untyped-def]
        seen.append((ls.key, group, last.shape))
        if group != "seen":
            return {}
        first = np.zeros((last.shape[0], ls.graph.n_nodes), dtype=bool)
        first[:, 0] = True  # the first node cell of every window
        none = np.zeros_like(first)  # a subgroup without a cell has no metrics
        return {"first": first, "busy": last[:, ls.graph.cells], "none": none}

    group_of = lambda ls, n: ["seen" if ls.seen else "held_out"]  # noqa: E731
    res = evaluate_predictors(
        baseline_predictors(sets, 4, PATTERN), sets, group_of, cells_of=cells_of
    )
    assert sorted(res) == ["held_out", "seen", "seen/at_busy", "seen/at_first"]
    assert all(shape[1] == GRID.n_cells for _, _, shape in seen)
    # persistence holds the last frame: on the cells occupied then, its belief is 1 everywhere
    busy = res["seen/at_busy"]["persistence"]["by_threshold"]["0.10"]
    assert busy["mean_precision"] < 1.0 and busy["mean_recall"] == 1.0
    # one cell per window: the MSE there is that of the first node's series alone
    nodes = sets[0].graph.cells
    w = sets[0].windows["test"]
    hist, targ = w.batch(np.arange(len(w)))
    first = (hist[:, -1:, nodes[0]] > 0).astype(float) - (targ[:, :, nodes[0]] > 0)
    assert res["seen/at_first"]["persistence"]["mse"] == pytest.approx((first**2).mean(axis=0))


def test_a_graph_layout_without_training_runs_is_a_config_error(tmp_path: Path) -> None:
    from heatfleet.config import compose, validate
    from heatfleet.errors import ConfigError
    from heatfleet.forecast.train import training_layouts

    f = validate(compose(["profile=tiny"])).forecast
    world = make_world(tmp_path)
    sets = build_layout_sets(find_runs(world / "sim"), rule_of(), world / "layouts", [], 3, 4, {})
    with pytest.raises(
        ConfigError, match=r"forecast.models.stgnn: no training runs on layout 'star_factory'"
    ):
        training_layouts("stgnn", f.models["stgnn"], f, sets)
    assert [ls.key for ls in training_layouts("cnn", f.models["cnn"], f, sets)] == ["a", "b"]
