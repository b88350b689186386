"""Raw log <-> Parquet <-> dense: lossless both ways, objects included."""

from __future__ import annotations

import hashlib
from pathlib import Path

import numpy as np

from heatfleet.heatmap.convert import objects_path_for, parquet_to_rawlog, rawlog_to_parquet
from heatfleet.heatmap.frame import CellObjects
from heatfleet.heatmap.parquet import read_heatmaps, read_objects, write_heatmaps, write_objects
from tests.conftest import random_run


def _tree_digest(folder: Path) -> dict[str, str]:
    return {p.name: hashlib.sha256(p.read_bytes()).hexdigest() for p in sorted(folder.iterdir())}


def test_raw_parquet_raw_is_byte_identical(tmp_path: Path) -> None:
    meta, frames = random_run(n_frames=20, seed=7)
    objects = CellObjects.from_names(
        meta.grid.n_cells,
        {1: ["wall1"], 2: ["wall1", "WS2A"]},
        {"wall1": ("wall", 0), "WS2A": ("station", 2)},
    )
    run = tmp_path / "a" / "heatmaps.parquet"
    write_heatmaps(run, meta, frames)
    write_objects(objects_path_for(run), objects, meta.layout_id)
    assert parquet_to_rawlog(run, tmp_path / "raw1") == 20
    meta2 = rawlog_to_parquet(tmp_path / "raw1", tmp_path / "b" / "heatmaps.parquet")
    assert meta2 == meta
    _back_meta, back = read_heatmaps(tmp_path / "b" / "heatmaps.parquet")
    assert np.array_equal(back, frames)
    assert read_objects(tmp_path / "b" / "objects.parquet") == objects
    parquet_to_rawlog(tmp_path / "b" / "heatmaps.parquet", tmp_path / "raw2")
    assert _tree_digest(tmp_path / "raw1") == _tree_digest(tmp_path / "raw2")
    assert (tmp_path / "b" / "heatmaps.parquet").read_bytes() == run.read_bytes()


def test_a_seed_log_gets_metadata_on_a_given_grid(tmp_path: Path) -> None:
    from heatfleet.grid import GridSpec
    from heatfleet.heatmap.convert import rawlog_meta, run_objects

    meta, frames = random_run(n_frames=12, seed=3)
    run = tmp_path / "r" / "heatmaps.parquet"
    write_heatmaps(run, meta, frames)
    assert run_objects(run) is None
    parquet_to_rawlog(run, tmp_path / "raw")
    grid = GridSpec(0.0, 0.0, 0.8, meta.grid.nx, meta.grid.ny)
    got = rawlog_meta(tmp_path / "raw", grid)
    assert (got.grid, got.run_id, got.layout_id, got.duration_s) == (grid, "raw", "unknown", 12)
    assert rawlog_meta(tmp_path / "raw", grid, duration_s=20).duration_s == 20
