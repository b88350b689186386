"""Conversions between the raw-log folder and the Parquet run format (lossless both ways)."""

from __future__ import annotations

from pathlib import Path

from heatfleet.heatmap.frame import CellObjects, RunMeta
from heatfleet.heatmap.parquet import HeatmapFile, HeatmapWriter, read_objects, write_objects
from heatfleet.heatmap.rawlog import read_rawlog, write_rawlog

OBJECTS_FILE = "objects.parquet"


def objects_path_for(run_path: str | Path) -> Path:
    """Where a run's per-layout ``objects.parquet`` lies: beside its ``heatmaps.parquet``."""
    return Path(run_path).with_name(OBJECTS_FILE)


def rawlog_to_parquet(src: str | Path, dst: str | Path, meta: RunMeta | None = None) -> RunMeta:
    """Convert a raw-log folder to ``dst`` (Parquet) plus ``objects.parquet`` beside it.

    Args:
        src: raw-log folder (with ``meta.json`` unless ``meta`` is given).
        dst: destination ``.parquet`` file.
        meta: run metadata for folders without ``meta.json`` (the seed's own logs).

    Returns:
        The run metadata. Nothing is written if any frame is malformed.
    """
    meta, frames = read_rawlog(src, meta)
    objects: CellObjects | None = None
    with HeatmapWriter(dst, meta) as w:
        for frame in frames:
            objects = frame.objects
            w.write(frame.t, frame.counts)
    if objects is not None and objects.rows:
        write_objects(objects_path_for(dst), objects, meta.layout_id)
    return meta


def parquet_to_rawlog(src: str | Path, dst: str | Path, objects: CellObjects | None = None) -> int:
    """Convert a Parquet run to a raw-log folder (every frame time, zero frames included).

    Object labels come from ``objects`` or, by default, the ``objects.parquet`` beside ``src``.
    Returns the number of frame files written.
    """
    f = HeatmapFile(src)
    if objects is None and objects_path_for(src).is_file():
        objects = read_objects(objects_path_for(src))
    return write_rawlog(dst, f.meta, f.iter_frames(), objects)
