"""Conversions between the raw-log folder and the Parquet run format (lossless both ways, to the
frame period for the seconds of temporary objects)."""

from __future__ import annotations

from pathlib import Path

from heatfleet.grid import GridSpec
from heatfleet.heatmap.frame import CellObjects, HeatmapMeta
from heatfleet.heatmap.parquet import (
    OBJECTS_FILE,
    TEMPORARY_FILE,
    HeatmapFile,
    HeatmapWriter,
    read_objects,
    write_objects,
    write_temporary,
)
from heatfleet.heatmap.rawlog import list_frames, read_rawlog, write_rawlog


def objects_path_for(run_path: str | Path) -> Path:
    """Where a run's per-layout ``objects.parquet`` lies: beside its ``heatmaps.parquet``."""
    return Path(run_path).with_name(OBJECTS_FILE)


def run_objects(run_path: str | Path) -> CellObjects | None:
    """The static objects of a run's layout (its ``objects.parquet``; None when there is none)."""
    path = objects_path_for(run_path)
    return read_objects(path) if path.is_file() else None


def rawlog_meta(src: str | Path, grid: GridSpec, duration_s: int | None = None) -> HeatmapMeta:
    """Metadata for a raw-log folder without ``meta.json`` (STAR's own logs) on ``grid``:
    the folder's name as run id, layout ``unknown``, ``duration_s`` long (default: up to its
    last frame)."""
    frames = list_frames(src)
    last = frames[-1][0] if frames else 0
    return HeatmapMeta(grid, Path(src).name, "unknown", duration_s=duration_s or last + 1)


def rawlog_to_parquet(
    src: str | Path, dst: str | Path, meta: HeatmapMeta | None = None
) -> HeatmapMeta:
    """Convert a raw-log folder to ``dst`` (Parquet) plus ``objects.parquet`` beside it and, when
    the run has temporary objects, ``temporary.parquet``.

    Args:
        src: raw-log folder (with ``meta.json`` unless ``meta`` is given).
        dst: destination ``.parquet`` file.
        meta: run metadata for folders without ``meta.json`` (STAR's own logs).

    Returns:
        The run metadata (``temporary_objects`` set when the frames list temporary objects).
        Nothing is written if any frame is malformed: every frame is read and checked first
        (:func:`~heatfleet.heatmap.rawlog.read_rawlog`), and ``dst`` appears after
        ``temporary.parquet``.
    """
    meta, log = read_rawlog(src, meta)
    with HeatmapWriter(dst, meta) as w:
        for frame in log:
            w.write(frame.t, frame.counts)
        if meta.temporary_objects:
            write_temporary(Path(dst).with_name(TEMPORARY_FILE), log.temporary, meta.run_id)
    if log.objects.rows:
        write_objects(objects_path_for(dst), log.objects, meta.layout_id)
    return meta


def parquet_to_rawlog(src: str | Path, dst: str | Path, objects: CellObjects | None = None) -> int:
    """Convert a Parquet run to a raw-log folder (every frame time, zero frames included).

    Static object labels come from ``objects`` or, by default, the ``objects.parquet`` beside
    ``src``; the run's temporary objects (its ``temporary.parquet``) are listed on the frames of
    the seconds they stand. Returns the number of frame files written.
    """
    f = HeatmapFile(src)
    return write_rawlog(
        dst,
        f.meta,
        f.iter_frames(),
        run_objects(src) if objects is None else objects,
        temporary=f.temporary(),
    )
