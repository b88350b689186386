"""Raw log <-> Parquet <-> dense: lossless both ways, objects included."""

from __future__ import annotations

import hashlib
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from heatfleet.errors import HeatmapFormatError
from heatfleet.grid import GridSpec
from heatfleet.heatmap.convert import objects_path_for, parquet_to_rawlog, rawlog_to_parquet
from heatfleet.heatmap.frame import SCHEMA_VERSION, CellObjects, HeatmapMeta
from heatfleet.heatmap.parquet import (
    TEMPORARY_FILE,
    HeatmapFile,
    read_heatmaps,
    read_objects,
    write_heatmaps,
    write_objects,
    write_temporary,
)
from heatfleet.heatmap.rawlog import frame_file_name
from heatfleet.heatmap.temporary import TemporaryObject, TemporaryObjects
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


TOY_KINDS = {"wall1": ("wall", 0), "WS2A": ("station", 2)}
TEMPORARY = TemporaryObjects(
    35,
    (
        TemporaryObject("cart1", "cart", 0, 20, (5, 6)),
        TemporaryObject("P4", "pallet", 3, 8, (2, 9, 10, 16)),
        TemporaryObject("trolley", "cart", 6, 7, (2,)),
        TemporaryObject("pallet2", "pallet", 19, 20, (34,)),
    ),
)


def _run_with_temporary_objects(root: Path) -> tuple[Path, HeatmapMeta, np.ndarray]:
    """A 20 s run with static objects and temporary ones: a cart standing the whole run, a
    pallet and a cart whose names do not say their kind, and one left in the last second."""
    meta, frames = random_run(n_frames=20, seed=11)
    meta = replace(meta, temporary_objects=True)
    n = meta.grid.n_cells
    run = root / "heatmaps.parquet"
    write_heatmaps(run, meta, frames)
    write_objects(
        objects_path_for(run),
        CellObjects.from_names(n, {1: ["wall1"], 2: ["wall1", "WS2A"]}, TOY_KINDS),
        meta.layout_id,
    )
    write_temporary(run.with_name(TEMPORARY_FILE), TEMPORARY, meta.run_id)
    return run, meta, frames


def test_temporary_objects_survive_parquet_raw_parquet(tmp_path: Path) -> None:
    run, meta, frames = _run_with_temporary_objects(tmp_path / "a")
    assert parquet_to_rawlog(run, tmp_path / "raw1") == 20
    lines = {
        t: (tmp_path / "raw1" / frame_file_name(t)).read_text().splitlines() for t in range(20)
    }
    for t, frame in enumerate(frames):  # P4 stands [3, 8) in cell 9, beside no static object
        assert lines[t][9] == f"{frame.reshape(-1)[9]}" + (" P4" if 3 <= t < 8 else "")
    back = tmp_path / "b" / "heatmaps.parquet"
    assert rawlog_to_parquet(tmp_path / "raw1", back) == meta
    hf = HeatmapFile(back)
    assert hf.meta == meta and np.array_equal(hf.to_dense(), frames)
    assert hf.temporary() == TEMPORARY
    assert read_objects(objects_path_for(back)) == read_objects(objects_path_for(run))
    assert back.read_bytes() == run.read_bytes()
    assert back.with_name(TEMPORARY_FILE).read_bytes() == run.with_name(TEMPORARY_FILE).read_bytes()
    parquet_to_rawlog(back, tmp_path / "raw2")
    assert _tree_digest(tmp_path / "raw1") == _tree_digest(tmp_path / "raw2")


def test_a_static_log_converts_without_temporary_objects(tmp_path: Path) -> None:
    meta, frames = random_run(n_frames=5, seed=2)
    run = tmp_path / "a" / "heatmaps.parquet"
    write_heatmaps(run, meta, frames)
    parquet_to_rawlog(run, tmp_path / "raw")
    back = tmp_path / "b" / "heatmaps.parquet"
    got = rawlog_to_parquet(tmp_path / "raw", back)
    assert not got.temporary_objects and got.schema_version == SCHEMA_VERSION
    assert sorted(p.name for p in back.parent.iterdir()) == ["heatmaps.parquet"]
    assert len(HeatmapFile(back).temporary()) == 0


def test_a_star_log_with_carts_gets_temporary_parquet(tmp_path: Path) -> None:
    """A log without meta.json, on a schema-1 caller's metadata: a cart listed in frames 1–2
    makes it a schema-2 run with temporary objects."""
    folder = tmp_path / "star"
    folder.mkdir()
    for t in range(4):
        lines = ["0"] * 25
        lines[7] = "3 coffee1"
        if t in (1, 2):
            lines[12] += " cart_a"
        (folder / frame_file_name(t)).write_text("\n".join(lines) + "\n")
    grid = GridSpec(0, 0, 0.8, 5, 5)
    old = HeatmapMeta(grid, "star", "unknown", duration_s=4, schema_version=1)
    dst = tmp_path / "run" / "heatmaps.parquet"
    got = rawlog_to_parquet(folder, dst, old)
    assert got == replace(old, temporary_objects=True, schema_version=SCHEMA_VERSION)
    assert HeatmapFile(dst).temporary() == TemporaryObjects(
        25, (TemporaryObject("cart_a", "cart", 1, 3, (12,)),)
    )
    assert read_objects(objects_path_for(dst)).names_by_cell() == {7: ["coffee1"]}


def test_a_bad_log_writes_nothing(tmp_path: Path) -> None:
    run, _, _ = _run_with_temporary_objects(tmp_path / "a")
    parquet_to_rawlog(run, tmp_path / "raw")
    last = tmp_path / "raw" / frame_file_name(19)
    last.write_text(last.read_text().replace(" pallet2", " pallet2 mystery"))
    dst = tmp_path / "b" / "heatmaps.parquet"
    with pytest.raises(HeatmapFormatError, match="'mystery' appears in frames t=19..19 only"):
        rawlog_to_parquet(tmp_path / "raw", dst)
    assert not dst.parent.exists() or list(dst.parent.iterdir()) == []
