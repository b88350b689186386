"""Parquet heatmaps: schema, lossless round trip, streaming, validation, atomicity, determinism."""

from __future__ import annotations

import hashlib
import json
from dataclasses import replace
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import pytest

from heatfleet.errors import HeatmapFormatError
from heatfleet.heatmap.frame import CellObjects, HeatmapMeta
from heatfleet.heatmap.parquet import (
    HEATMAP_SCHEMA,
    TEMPORARY_FILE,
    TEMPORARY_SCHEMA,
    HeatmapFile,
    HeatmapWriter,
    read_heatmaps,
    read_objects,
    read_temporary,
    write_heatmaps,
    write_objects,
    write_table,
    write_temporary,
)
from heatfleet.heatmap.temporary import TemporaryObject, TemporaryObjects
from tests.conftest import random_run


def test_schema_and_metadata_follow_the_design(tmp_path: Path) -> None:
    meta, frames = random_run()
    path = tmp_path / "heatmaps.parquet"
    write_heatmaps(path, meta, frames)
    pf = pq.ParquetFile(path)
    assert pf.schema_arrow.remove_metadata() == HEATMAP_SCHEMA
    assert pf.metadata.row_group(0).column(0).compression == "ZSTD"
    md = json.loads(pf.schema_arrow.metadata[b"heatfleet"])
    assert set(md) >= {
        "schema_version",
        "grid",
        "run_id",
        "layout_id",
        "n_workers",
        "seed",
        "duration_s",
        "frame_rate_hz",
        "human_radius_m",
    }
    table = pq.read_table(path)
    t = table.column("t").to_numpy()
    c = table.column("cell").to_numpy()
    assert np.all((np.diff(t) > 0) | ((np.diff(t) == 0) & (np.diff(c) > 0)))  # sorted (t, cell)
    assert table.column("count").to_numpy().min() > 0  # zero cells omitted
    assert len(table) == int(np.count_nonzero(frames))


def test_dense_round_trip_is_lossless(tmp_path: Path) -> None:
    meta, frames = random_run(n_frames=50, seed=3)
    write_heatmaps(tmp_path / "h.parquet", meta, frames)
    meta2, dense = read_heatmaps(tmp_path / "h.parquet")
    assert meta2 == meta
    assert dense.dtype == np.uint16 and np.array_equal(dense, frames)


def test_flat_index_matches_the_dense_layout(tmp_path: Path) -> None:
    meta, _ = random_run(n_frames=1)
    frame = np.zeros(meta.grid.shape, dtype=np.uint16)
    frame[2, 3] = 7  # row j=2, column i=3 -> cell 2*nx + 3
    write_heatmaps(tmp_path / "h.parquet", meta, frame[None])
    row = pq.read_table(tmp_path / "h.parquet").to_pylist()
    assert row == [{"t": 0, "cell": 2 * meta.grid.nx + 3, "count": 7}]


def test_streaming_reads_match_dense(tmp_path: Path) -> None:
    meta, frames = random_run(n_frames=40, seed=5)
    path = tmp_path / "h.parquet"
    with HeatmapWriter(path, meta, row_group_rows=17) as w:  # many small row groups
        for t, f in zip(meta.frame_times(), frames, strict=True):
            w.write(int(t), f)
    hf = HeatmapFile(path)
    assert pq.ParquetFile(path).metadata.num_row_groups > 3
    streamed = np.stack([f for _, f in hf.iter_frames()])
    assert np.array_equal(streamed, frames)
    assert np.array_equal(hf.to_dense(10, 25), frames[10:25])
    assert [t for t, _ in hf.iter_frames(10, 13)] == [10, 11, 12]
    t, c, n = hf.read_sparse(5, 6)
    assert set(t.tolist()) <= {5} and np.array_equal(
        np.bincount(c, weights=n, minlength=meta.grid.n_cells), frames[5].reshape(-1)
    )


def test_same_input_gives_identical_bytes(tmp_path: Path) -> None:
    meta, frames = random_run(seed=9)
    digests = []
    for k in range(2):
        write_heatmaps(tmp_path / f"{k}.parquet", meta, frames)
        digests.append(hashlib.sha256((tmp_path / f"{k}.parquet").read_bytes()).hexdigest())
    assert digests[0] == digests[1]


def test_frame_period_of_two_seconds(tmp_path: Path) -> None:
    meta, frames = random_run(n_frames=5)
    meta = HeatmapMeta(meta.grid, "p2", "toy", duration_s=10, frame_rate_hz=0.5)
    write_heatmaps(tmp_path / "h.parquet", meta, frames)
    hf = HeatmapFile(tmp_path / "h.parquet")
    assert [t for t, _ in hf.iter_frames()] == [0, 2, 4, 6, 8]
    with pytest.raises(ValueError, match="whole-second"):
        HeatmapMeta(meta.grid, "p", "toy", duration_s=10, frame_rate_hz=3.0)


def test_writer_refuses_out_of_order_or_foreign_frames(tmp_path: Path) -> None:
    meta, frames = random_run(n_frames=5)
    path = tmp_path / "h.parquet"
    with pytest.raises(ValueError, match="must increase"), HeatmapWriter(path, meta) as w:
        w.write(1, frames[1])
        w.write(0, frames[0])
    assert not path.exists() and list(tmp_path.iterdir()) == []  # nothing half-written
    with (
        pytest.raises(ValueError, match="not one of the run's frame times"),
        HeatmapWriter(path, meta) as w,
    ):
        w.write(5, frames[0])
    with pytest.raises(ValueError, match="cells"), HeatmapWriter(path, meta) as w:
        w.write(0, frames[0].reshape(-1)[:-1])


def test_failed_rewrite_keeps_the_old_file(tmp_path: Path) -> None:
    meta, frames = random_run(n_frames=5)
    path = tmp_path / "h.parquet"
    write_heatmaps(path, meta, frames)
    before = path.read_bytes()
    with pytest.raises(RuntimeError), HeatmapWriter(path, meta) as w:
        w.write(0, frames[0])
        raise RuntimeError("simulated crash")
    assert path.read_bytes() == before


def test_truncated_file_is_reported(tmp_path: Path) -> None:
    meta, frames = random_run()
    path = tmp_path / "h.parquet"
    write_heatmaps(path, meta, frames)
    data = path.read_bytes()
    path.write_bytes(data[: len(data) // 2])
    with pytest.raises(HeatmapFormatError, match=r"h\.parquet: not a readable Parquet file"):
        HeatmapFile(path)


def test_missing_metadata_is_reported(tmp_path: Path) -> None:
    path = tmp_path / "plain.parquet"
    pq.write_table(
        pa.table(
            {
                "t": pa.array([0], pa.int32()),
                "cell": pa.array([0], pa.int32()),
                "count": pa.array([1], pa.uint16()),
            }
        ),
        path,
    )
    with pytest.raises(HeatmapFormatError, match="lacks the 'heatfleet' key"):
        HeatmapFile(path)


def test_wrong_column_type_and_unsorted_rows_are_reported(tmp_path: Path) -> None:
    meta, _ = random_run()
    md = {b"heatfleet": json.dumps(meta.to_dict()).encode()}
    bad_type = pa.table(
        {
            "t": pa.array([0], pa.int64()),
            "cell": pa.array([0], pa.int32()),
            "count": pa.array([1], pa.uint16()),
        }
    ).replace_schema_metadata(md)
    pq.write_table(bad_type, tmp_path / "a.parquet")
    with pytest.raises(HeatmapFormatError, match="column 't'"):
        HeatmapFile(tmp_path / "a.parquet")
    unsorted = pa.table(
        {
            "t": pa.array([1, 0], pa.int32()),
            "cell": pa.array([0, 0], pa.int32()),
            "count": pa.array([1, 1], pa.uint16()),
        }
    ).replace_schema_metadata(md)
    pq.write_table(unsorted, tmp_path / "b.parquet")
    with pytest.raises(HeatmapFormatError, match="not sorted"):
        HeatmapFile(tmp_path / "b.parquet").to_dense()
    outside = pa.table(
        {
            "t": pa.array([0], pa.int32()),
            "cell": pa.array([10_000], pa.int32()),
            "count": pa.array([1], pa.uint16()),
        }
    ).replace_schema_metadata(md)
    pq.write_table(outside, tmp_path / "c.parquet")
    with pytest.raises(HeatmapFormatError, match="cell index outside"):
        HeatmapFile(tmp_path / "c.parquet").to_dense()


def test_objects_round_trip(tmp_path: Path) -> None:
    objects = CellObjects.from_names(
        12,
        {0: ["wall1"], 5: ["WS3A", "coffee1"]},
        {"wall1": ("wall", 0), "WS3A": ("station", 3), "coffee1": ("coffee", 0)},
    )
    write_objects(tmp_path / "objects.parquet", objects, "toy")
    table = pq.read_table(tmp_path / "objects.parquet")
    assert table.schema.field("station_type").type == pa.int8()
    assert read_objects(tmp_path / "objects.parquet") == objects
    assert objects.mask("station").nonzero()[0].tolist() == [5]


def test_a_run_as_a_dataframe(tmp_path: Path) -> None:
    meta, frames = random_run(n_frames=6, nx=7, ny=5)
    write_heatmaps(tmp_path / "r.parquet", meta, frames)
    df = HeatmapFile(tmp_path / "r.parquet").to_frame(t0=2, t1=5)
    assert list(df.columns) == ["t", "cell", "count", "i", "j", "x", "y"]
    assert df["t"].between(2, 4).all() and len(df) == np.count_nonzero(frames[2:5])
    row = df.iloc[0]
    assert frames[int(row.t), int(row.j), int(row.i)] == row["count"]
    assert row.cell == row.j * 7 + row.i and row.x == meta.grid.x0 + (row.i + 0.5) * meta.grid.cell
    assert df.attrs["meta"]["n_workers"] == meta.n_workers


TEMPORARY = TemporaryObjects(
    35,
    (
        TemporaryObject("pallet1", "pallet", 4, 9, (3, 2, 10)),
        TemporaryObject("cart1", "cart", 0, 2, (7,)),
    ),
)


def test_temporary_objects_round_trip(tmp_path: Path) -> None:
    path = tmp_path / TEMPORARY_FILE
    write_temporary(path, TEMPORARY, "r0")
    table = pq.read_table(path)
    assert table.schema.remove_metadata() == TEMPORARY_SCHEMA
    assert json.loads(table.schema.metadata[b"heatfleet"]) == {
        "schema_version": 2,
        "n_cells": 35,
        "run_id": "r0",
    }
    assert table.to_pydict()["object"] == ["cart1", "pallet1", "pallet1", "pallet1"]
    got = read_temporary(path, 35)
    assert got.objects[1].cells == (2, 3, 10)  # read back sorted
    assert [(o.name, o.kind, o.t_from, o.t_to) for o in got.objects] == [
        ("cart1", "cart", 0, 2),
        ("pallet1", "pallet", 4, 9),
    ]


def _write_schema1_run(path: Path) -> None:
    """A heatmaps.parquet as schema version 1 wrote it: no ``temporary_objects`` key."""
    meta, _ = random_run(n_frames=3)
    md = meta.to_dict()
    del md["temporary_objects"]
    md["schema_version"] = 1
    table = pa.table(
        {
            "t": pa.array([0, 2], pa.int32()),
            "cell": pa.array([4, 1], pa.int32()),
            "count": pa.array([1, 2], pa.uint16()),
        }
    ).replace_schema_metadata({b"heatfleet": json.dumps(md).encode()})
    pq.write_table(table, path)


def test_a_schema1_run_has_no_temporary_objects(tmp_path: Path) -> None:
    path = tmp_path / "heatmaps.parquet"
    _write_schema1_run(path)
    write_temporary(tmp_path / TEMPORARY_FILE, TEMPORARY)  # a stray file is not read
    hf = HeatmapFile(path)
    assert hf.meta.schema_version == 1 and not hf.meta.temporary_objects
    assert hf.temporary() == TemporaryObjects(35)
    assert hf.to_dense()[2].reshape(-1)[1] == 2


def test_a_run_missing_its_temporary_file_is_reported(tmp_path: Path) -> None:
    meta, frames = random_run(n_frames=3)
    path = tmp_path / "heatmaps.parquet"
    write_heatmaps(path, replace(meta, temporary_objects=True), frames)
    with pytest.raises(HeatmapFormatError) as info:
        HeatmapFile(path).temporary()
    assert str(info.value) == (
        f"{tmp_path / TEMPORARY_FILE}: missing: heatmaps.parquet says its run recorded "
        "temporary objects here"
    )
    write_temporary(tmp_path / TEMPORARY_FILE, TemporaryObjects(35))
    assert len(HeatmapFile(path).temporary()) == 0  # recorded, none stood


def _write_temporary_rows(path: Path, rows: list[tuple[str, str, int, int, int]]) -> None:
    names = TEMPORARY_SCHEMA.names
    table = pa.Table.from_pydict(
        {k: [r[i] for r in rows] for i, k in enumerate(names)}, schema=TEMPORARY_SCHEMA
    )
    write_table(path, table, {"schema_version": 2, "n_cells": 35, "run_id": "r"})


@pytest.mark.parametrize(
    ("rows", "message"),
    [
        ([("c", "cart", 0, 2, 1), ("c", "pallet", 0, 2, 2)], "'c': rows disagree"),
        ([("c", "cart", 0, 2, 1), ("c", "cart", 0, 3, 2)], "'c': rows disagree"),
        ([("c", "cart", 0, 2, 1), ("c", "cart", 1, 2, 2)], "'c': rows disagree"),
        ([("c", "crate", 0, 2, 1)], "kind 'crate'"),
        ([("c", "cart", 2, 2, 1)], r"stands \[2, 2\)"),
        ([("c", "cart", 0, 2, 35)], "outside 0..34"),
    ],
)
def test_bad_temporary_rows_are_reported(
    tmp_path: Path, rows: list[tuple[str, str, int, int, int]], message: str
) -> None:
    path = tmp_path / TEMPORARY_FILE
    _write_temporary_rows(path, rows)
    with pytest.raises(HeatmapFormatError, match=message) as info:
        read_temporary(path, 35)
    assert str(info.value).startswith(f"{path}: ")


def test_temporary_objects_on_another_grid_are_reported(tmp_path: Path) -> None:
    meta, frames = random_run(n_frames=3)
    path = tmp_path / "heatmaps.parquet"
    write_heatmaps(path, replace(meta, temporary_objects=True), frames)
    write_temporary(tmp_path / TEMPORARY_FILE, TemporaryObjects(36))
    with pytest.raises(
        HeatmapFormatError, match=r"temporary\.parquet: n_cells 36, the run's grid has 35"
    ):
        HeatmapFile(path).temporary()


def _masked_run(tmp_path: Path) -> tuple[Path, HeatmapMeta, np.ndarray, np.ndarray]:
    meta, frames = random_run(n_frames=20, seed=5)
    rng = np.random.default_rng(1)
    blind = rng.random(frames.shape) < 0.3
    path = tmp_path / "live.parquet"
    with HeatmapWriter(path, meta, masked=True) as w:
        for t, (f, b) in enumerate(zip(frames, blind, strict=True)):
            w.write(t, f, b)
    return path, meta, frames, blind & (frames == 0)


def test_unobserved_cells_round_trip_in_schema_3(tmp_path: Path) -> None:
    path, meta, frames, blind = _masked_run(tmp_path)
    f = HeatmapFile(path)
    assert f.masked and f.meta.schema_version == 3 and f.meta.grid == meta.grid
    assert pq.ParquetFile(path).schema_arrow.names == ["t", "cell", "count", "observed"]
    assert np.array_equal(f.to_dense(), frames)  # unobserved rows add no counts
    assert np.array_equal(f.unobserved(), blind) and blind.any()
    assert np.array_equal(f.unobserved(5, 9), blind[5:9])
    assert len(f.to_frame()) == int(np.count_nonzero(frames))


def test_a_fully_observed_run_stays_schema_2(tmp_path: Path) -> None:
    meta, frames = random_run()
    write_heatmaps(tmp_path / "h.parquet", meta, frames)
    f = HeatmapFile(tmp_path / "h.parquet")
    assert not f.masked and f.meta.schema_version == 2
    assert not f.unobserved().any()


def test_a_counted_cell_cannot_be_unobserved(tmp_path: Path) -> None:
    meta, frames = random_run()
    cell = int(np.flatnonzero(frames[0])[0])
    with pytest.raises(ValueError, match="cannot be unobserved"):
        with HeatmapWriter(tmp_path / "x.parquet", meta, masked=True) as w:
            w.write_sparse(0, np.array([cell]), np.array([1]), np.array([cell]))
    with pytest.raises(ValueError, match="need a masked writer"):
        with HeatmapWriter(tmp_path / "y.parquet", meta) as w:
            w.write(0, frames[0], np.ones(frames[0].shape, bool))
    assert not (tmp_path / "x.parquet").exists() and not (tmp_path / "y.parquet").exists()


def test_a_masked_row_that_is_neither_is_reported(tmp_path: Path) -> None:
    path, _, _, _ = _masked_run(tmp_path)
    table = pq.read_table(path)
    bad = table.set_column(3, "observed", pa.array(np.ones(len(table), bool)))
    pq.write_table(bad, tmp_path / "bad.parquet")
    with pytest.raises(HeatmapFormatError, match="counted .* or unobserved"):
        HeatmapFile(tmp_path / "bad.parquet").to_dense()
