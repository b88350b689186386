"""Recording live frames: rotated segments, atomic, resumed after a restart without a frame
lost or written twice, joined into one run the DAG reads."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from heatfleet.errors import InputError
from heatfleet.grid import GridSpec
from heatfleet.heatmap.parquet import HeatmapFile
from heatfleet.serve.assembly import LiveFrame
from heatfleet.serve.record import FrameRecorder, export_run, segments

GRID = GridSpec(0.0, 0.0, 1.0, 6, 4)


def frame(t: int) -> LiveFrame:
    rng = np.random.default_rng(t)
    counts = rng.integers(0, 3, GRID.shape).astype(np.uint16)
    blind = np.zeros(GRID.shape, bool)
    blind[:, t % 6] = True
    return LiveFrame(t, counts, blind & (counts == 0), np.zeros((0, 2)), ())


def recorder(folder: Path) -> FrameRecorder:
    return FrameRecorder(folder, GRID, "toy", segment_s=10, human_radius_m=0.3)


def test_segments_rotate_at_whole_periods_and_keep_every_frame(tmp_path: Path) -> None:
    rec = recorder(tmp_path)
    written = [rec.add(frame(t)) for t in range(5, 27)]
    assert [p.name for p in written if p] == [
        "heatmaps-0000000005.parquet",
        "heatmaps-0000000010.parquet",
    ]
    rec.flush()
    files = segments(tmp_path)
    assert [p.name for p in files][-1] == "heatmaps-0000000020.parquet"
    f = HeatmapFile(files[1])
    assert f.masked and f.meta.duration_s == 10 and f.meta.source["t0_s"] == 10
    assert np.array_equal(f.to_dense()[3], frame(13).counts)
    assert np.array_equal(f.unobserved()[3], frame(13).unobserved)


def test_a_restart_resumes_after_the_last_second_on_disk(tmp_path: Path) -> None:
    rec = recorder(tmp_path)
    for t in range(0, 14):
        rec.add(frame(t))
    # the process dies here: 10..13 were buffered, never written; a write was cut short
    (tmp_path / ".heatmaps-0000000010.parquet.abc.tmp").write_bytes(b"PAR1 half")
    again = recorder(tmp_path)
    assert again.last_t == 9 and not list(tmp_path.glob(".*.tmp"))
    with pytest.raises(ValueError, match="seconds must increase"):
        again.add(frame(9))
    for t in range(20, 25):
        again.add(frame(t))
    again.flush()
    out = tmp_path / "joined.parquet"
    meta = export_run(tmp_path, out)
    assert meta.duration_s == 25 and meta.layout_id == "toy" and meta.schema_version == 3
    f = HeatmapFile(out)
    dense, blind = f.to_dense(), f.unobserved()
    assert all(np.array_equal(dense[t], frame(t).counts) for t in [*range(10), *range(20, 25)])
    assert blind[10:20].all() and not dense[10:20].any()  # the service was down: unobserved


def test_export_needs_segments(tmp_path: Path) -> None:
    with pytest.raises(InputError, match="no live segments"):
        export_run(tmp_path, tmp_path / "x.parquet")
