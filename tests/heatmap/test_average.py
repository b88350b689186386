"""Averaging: equals the dense mean, over time ranges and runs, streaming."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from heatfleet.errors import HeatmapFormatError
from heatfleet.grid import GridSpec
from heatfleet.heatmap.average import (
    HeatmapAverager,
    average_heatmaps,
    read_average,
    write_average,
)
from heatfleet.heatmap.frame import HeatmapMeta
from heatfleet.heatmap.parquet import HeatmapWriter, write_heatmaps
from tests.conftest import random_run


def test_average_equals_dense_mean_over_runs_and_range(tmp_path: Path) -> None:
    paths, dense = [], []
    for seed, n in ((1, 30), (2, 45)):
        meta, frames = random_run(n_frames=n, seed=seed)
        write_heatmaps(tmp_path / f"{seed}.parquet", meta, frames)
        paths.append(tmp_path / f"{seed}.parquet")
        dense.append(frames[10:25])
    avg = average_heatmaps(paths, 10, 25)
    stacked = np.concatenate(dense).astype(np.float64)
    assert avg.n_frames == 30 and avg.runs == ["r1", "r2"]
    np.testing.assert_allclose(avg.mean_count, stacked.mean(axis=0))
    np.testing.assert_allclose(avg.occupancy, (stacked > 0).mean(axis=0))


def test_zero_frames_count_in_the_average(tmp_path: Path) -> None:
    meta = HeatmapMeta(GridSpec(0, 0, 1, 2, 1), "z", "toy", duration_s=4)
    with HeatmapWriter(tmp_path / "z.parquet", meta) as w:
        w.write(1, np.array([[2, 0]]))  # three of four frames are empty
    avg = average_heatmaps([tmp_path / "z.parquet"])
    assert avg.mean_count.tolist() == [[0.5, 0.0]]
    assert avg.occupancy.tolist() == [[0.25, 0.0]]


def test_average_streams_in_batches(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    meta, frames = random_run(n_frames=60, seed=4)
    with HeatmapWriter(tmp_path / "s.parquet", meta, row_group_rows=10) as w:
        for t, f in zip(meta.frame_times(), frames, strict=True):
            w.write(int(t), f)
    from heatfleet.heatmap import parquet as pqmod

    seen = []
    original = pqmod.HeatmapFile.iter_batches

    def spy(self, t0=None, t1=None, batch_rows=1 << 20):  # type: ignore[no-untyped-def]
        for batch in original(self, t0, t1, batch_rows=16):
            seen.append(batch[0].size)
            yield batch

    monkeypatch.setattr(pqmod.HeatmapFile, "iter_batches", spy)
    avg = average_heatmaps([tmp_path / "s.parquet"])
    assert len(seen) > 5 and max(seen) <= 16
    np.testing.assert_allclose(avg.mean_count, frames.mean(axis=0))


def test_grids_must_match(tmp_path: Path) -> None:
    meta, frames = random_run()
    write_heatmaps(tmp_path / "a.parquet", meta, frames)
    other = HeatmapMeta(GridSpec(0, 0, 1, 3, 3), "b", "toy", duration_s=2)
    write_heatmaps(tmp_path / "b.parquet", other, np.zeros((2, 3, 3), np.uint16))
    with pytest.raises(HeatmapFormatError, match="differs from the first run's grid"):
        average_heatmaps([tmp_path / "a.parquet", tmp_path / "b.parquet"])
    with pytest.raises(ValueError, match="no frames"):
        HeatmapAverager().result()


def test_average_file_round_trip(tmp_path: Path) -> None:
    meta, frames = random_run()
    write_heatmaps(tmp_path / "a.parquet", meta, frames)
    avg = average_heatmaps([tmp_path / "a.parquet"])
    write_average(tmp_path / "avg.parquet", avg)
    back = read_average(tmp_path / "avg.parquet")
    assert back.grid == avg.grid and back.n_frames == avg.n_frames and back.runs == avg.runs
    np.testing.assert_array_equal(back.occupancy, avg.occupancy)
