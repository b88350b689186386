"""Detections -> heatmaps, on synthetic tracks and on the real ETH/UCY files in data/external."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from heatfleet.errors import HeatmapFormatError
from heatfleet.grid import GridSpec, count_disks
from heatfleet.heatmap.detections import (
    Detections,
    detections_to_heatmaps,
    fit_grid,
    read_detections,
    resample_to_seconds,
)
from heatfleet.heatmap.parquet import HeatmapFile

TRAJ = Path(__file__).resolve().parents[2] / "data" / "external" / "trajectories"


def _csv(tmp_path: Path, text: str) -> Path:
    p = tmp_path / "det.csv"
    p.write_text(text)
    return p


def test_tracks_are_interpolated_to_whole_seconds() -> None:
    det = Detections(
        t=np.array([0.4, 0.8, 1.2, 2.6]),
        x=np.array([0.0, 1.0, 2.0, 5.5]),
        y=np.zeros(4),
        track=np.array([7, 7, 7, 7]),
        source="mem",
        format="csv",
    )
    t0, s, x, _y = resample_to_seconds(det, max_gap_s=2.0)
    assert t0 == 0
    assert s.tolist() == [1, 2]  # t=0 lies before the first detection: no extrapolation
    np.testing.assert_allclose(x, [1.5, 4.0])  # 1 s: between 0.8 and 1.2; 2 s: 2 + 0.8 * 2.5


def test_long_gaps_are_not_bridged() -> None:
    det = Detections(
        np.array([0.0, 1.0, 5.0]),
        np.array([0.0, 1.0, 5.0]),
        np.zeros(3),
        np.array([1, 1, 1]),
        "mem",
        "csv",
    )
    _, s, x, _ = resample_to_seconds(det, max_gap_s=2.0)
    assert s.tolist() == [0, 1, 5]
    np.testing.assert_allclose(x, [0.0, 1.0, 5.0])


def test_csv_round_trip_counts_match_the_geometry(tmp_path: Path) -> None:
    path = _csv(tmp_path, "t,x,y,id\n10.0,1.0,1.0,1\n11.0,2.0,1.0,1\n10.0,1.2,1.0,2\n12.0,3,3,3\n")
    det = read_detections(path, "csv")
    grid = GridSpec(0, 0, 1, 5, 5)
    meta = detections_to_heatmaps(det, tmp_path / "h.parquet", grid=grid, radius=0.3)
    assert meta.duration_s == 3 and meta.source["t0_s"] == 10 and meta.n_workers == 3
    dense = HeatmapFile(tmp_path / "h.parquet").to_dense()
    np.testing.assert_array_equal(dense[0], count_disks(grid, [1.0, 1.2], [1.0, 1.0], 0.3))
    np.testing.assert_array_equal(dense[1], count_disks(grid, [2.0], [1.0], 0.3))
    np.testing.assert_array_equal(dense[2], count_disks(grid, [3.0], [3.0], 0.3))


def test_csv_without_ids_needs_whole_seconds(tmp_path: Path) -> None:
    det = read_detections(_csv(tmp_path, "t,x,y\n0,1,1\n1,2,2\n"), "csv")
    assert det.track is None
    _, s, _, _ = resample_to_seconds(det)
    assert s.tolist() == [0, 1]
    det = read_detections(_csv(tmp_path, "t,x,y\n0.4,1,1\n"), "csv")
    with pytest.raises(HeatmapFormatError, match="not on a whole second"):
        resample_to_seconds(det)


@pytest.mark.parametrize(
    ("text", "line", "message"),
    [
        ("t,x\n0,1\n", 1, "lacks column"),
        ("t,x,y\n0,1,nan\n", 2, "'nan'; expected a finite number"),
        ("t,x,y\n0,1,1\n1,abc,2\n", 3, "x is not a number: 'abc'"),
        ("t,x,y\n0,1\n", 2, "expected 3 fields"),
        ("t,x,y,id\n0,1,1,1.5\n", 2, "id must be a whole number"),
    ],
)
def test_bad_csv_rows_are_named(tmp_path: Path, text: str, line: int, message: str) -> None:
    with pytest.raises(HeatmapFormatError, match=message) as info:
        read_detections(_csv(tmp_path, text), "csv")
    assert info.value.where == line


def test_eth_formats_need_a_frame_period(tmp_path: Path) -> None:
    p = tmp_path / "x.txt"
    p.write_text("0\t1\t1.0\t2.0\n")
    with pytest.raises(HeatmapFormatError, match="needs a frame period"):
        read_detections(p, "eth-ucy")
    p.write_text("0\t1\t1.0\n")
    with pytest.raises(HeatmapFormatError, match="expected 4 columns") as info:
        read_detections(p, "eth-ucy", 0.04)
    assert info.value.where == 1


def test_failed_conversion_leaves_no_file(tmp_path: Path) -> None:
    det = Detections(np.array([0.5]), np.array([1.0]), np.array([1.0]), None, "m", "csv")
    with pytest.raises(HeatmapFormatError):
        detections_to_heatmaps(det, tmp_path / "h.parquet")
    assert not (tmp_path / "h.parquet").exists()


def test_fit_grid_covers_every_disk() -> None:
    det = Detections(np.zeros(2), np.array([-0.1, 3.3]), np.array([0.2, 1.9]), None, "m", "csv")
    g = fit_grid(det, 0.5, 0.3)
    assert g.x0 <= -0.4 and g.x1 >= 3.6 and g.y0 <= -0.1 and g.y1 >= 2.2
    assert g.x0 % 0.5 == 0 and g.y0 % 0.5 == 0


# --- the real files (frame periods from data/external/trajectories/SOURCES.md) -------------


def _median_speed(det: Detections) -> float:
    order = np.lexsort((det.t, det.track))
    tr, t, x, y = det.track[order], det.t[order], det.x[order], det.y[order]
    same = tr[1:] == tr[:-1]
    v = np.hypot(np.diff(x), np.diff(y))[same] / np.diff(t)[same]
    return float(np.median(v))


@pytest.mark.parametrize(
    ("rel", "fmt", "period", "speed", "tracks"),
    [
        ("eth/obsmat.txt", "eth-obsmat", 0.4 / 6, 1.47, 360),
        ("hotel/obsmat.txt", "eth-obsmat", 0.04, 1.27, 390),
        ("eth/biwi_eth.txt", "eth-ucy", 0.667 / 10, 1.47, 360),
        ("zara1/crowds_zara01.txt", "eth-ucy", 0.04, 1.15, 148),
        ("univ/students003.txt", "eth-ucy", 0.04, 0.72, 434),
    ],
)
def test_real_tracks_have_plausible_walking_speeds(
    external: Path, rel: str, fmt: str, period: float, speed: float, tracks: int
) -> None:
    """With the right frame period the median speed is SOURCES.md's (within 0.05 m/s)."""
    det = read_detections(TRAJ / rel, fmt, period)  # type: ignore[arg-type]
    assert np.unique(det.track).size == tracks
    assert _median_speed(det) == pytest.approx(speed, abs=0.05)


def test_real_eth_heatmap_matches_obsmat_and_biwi(external: Path, tmp_path: Path) -> None:
    """obsmat (6 frames = 0.4 s) and biwi_eth.txt (10 frames = 0.667 s) are the same people:
    on one grid their per-second heatmaps mostly agree."""
    a = read_detections(TRAJ / "eth/obsmat.txt", "eth-obsmat", 0.4 / 6)
    b = read_detections(TRAJ / "eth/biwi_eth.txt", "eth-ucy", 0.4 / 6)
    grid = fit_grid(a, 1.0, 0.3)
    ma = detections_to_heatmaps(a, tmp_path / "a.parquet", grid=grid)
    mb = detections_to_heatmaps(b, tmp_path / "b.parquet", grid=grid)
    assert ma.source["t0_s"] == mb.source["t0_s"] == 52  # frame 780 * 0.4/6 s
    da = HeatmapFile(tmp_path / "a.parquet").to_dense()
    db = HeatmapFile(tmp_path / "b.parquet").to_dense()
    n = min(len(da), len(db))
    occ_a, occ_b = da[:n] > 0, db[:n] > 0
    iou = (occ_a & occ_b).sum() / (occ_a | occ_b).sum()
    assert iou > 0.8
    assert ma.n_workers == 360 and da.sum() > 0


def test_real_ucy_run_has_the_right_length(external: Path, tmp_path: Path) -> None:
    det = read_detections(TRAJ / "zara1/crowds_zara01.txt", "eth-ucy", 0.04)
    meta = detections_to_heatmaps(det, tmp_path / "z.parquet", cell=0.5)
    assert meta.duration_s == 361  # frames 0..9010 at 25 fps = 360.4 s
    hf = HeatmapFile(tmp_path / "z.parquet")
    people = hf.to_dense()
    assert people.shape == (361, meta.grid.ny, meta.grid.nx)
    assert 3 < meta.source["n_placed"] / meta.duration_s < 10  # a few people in view at a time
