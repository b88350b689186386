"""Benchmark: heatmap storage for a synthetic 2-hour, 100-worker run of the STAR factory.

The run has STAR's shape: 100×100 cells at 1 m, 1 Hz, 7200 frames, 100 workers as 0.3 m
disks walking at 1.2 m/s between random walkable cells (straight lines; this is storage load,
not behaviour). It measures, as the median of several repetitions:

- Parquet (heatfleet's format): file size, write time, full dense read, streaming average;
- STAR's raw log (one text file per frame, the peer format): total size of all 7200 frames
  (formatted in memory) and the time to write 600 frames to disk, extrapolated;
- the dense uint16 array as a reference size.

Writes ``reports/benchmarks/heatmap_io.json``. Run: ``python benchmarks/heatmap_io.py``.
"""

from __future__ import annotations

import argparse
import json
import shutil
import tempfile
from pathlib import Path

import numpy as np
from _common import machine, median_time
from tqdm import tqdm

from heatfleet.grid import count_disks
from heatfleet.heatmap.average import average_heatmaps
from heatfleet.heatmap.frame import HeatmapMeta
from heatfleet.heatmap.parquet import HeatmapFile, HeatmapWriter
from heatfleet.heatmap.rawlog import format_frame, frame_file_name
from heatfleet.io import write_json_atomic
from heatfleet.layout.objects_xml import read_objects_xml
from heatfleet.layout.raster import rasterize_objects, walkable_mask

ROOT = Path(__file__).resolve().parents[1]
STAR_XML = ROOT / "data" / "external" / "layouts" / "seed_factory_objects.xml"


def synthetic_run(
    n_frames: int, n_workers: int, seed: int = 0
) -> tuple[HeatmapMeta, np.ndarray, object]:
    """Dense frames ``[n_frames, 100, 100]`` of workers walking in the STAR factory."""
    layout = read_objects_xml(STAR_XML)
    grid = layout.heatmap_grid(1.0, (-50.0, -50.0, 50.0, 50.0))
    objects = rasterize_objects(layout, grid)
    free = np.flatnonzero(walkable_mask(layout, grid).reshape(-1))
    rng = np.random.default_rng(seed)

    def waypoint(n: int) -> np.ndarray:
        i, j = grid.unflat(rng.choice(free, n))
        return np.stack([grid.x0 + (i + 0.5) * grid.cell, grid.y0 + (j + 0.5) * grid.cell], 1)

    pos = waypoint(n_workers)
    goal = waypoint(n_workers)
    frames = np.zeros((n_frames, *grid.shape), dtype=np.uint16)
    for t in tqdm(range(n_frames), desc="simulate", unit="frame", leave=False):
        frames[t] = count_disks(grid, pos[:, 0], pos[:, 1], 0.3)
        step = goal - pos
        dist = np.linalg.norm(step, axis=1)
        arrived = dist < 1.2
        pos = np.where(arrived[:, None], goal, pos + step / np.maximum(dist, 1e-9)[:, None] * 1.2)
        if arrived.any():
            goal[arrived] = waypoint(int(arrived.sum()))
    meta = HeatmapMeta(
        grid, "bench", "star_factory", duration_s=n_frames, n_workers=n_workers, seed=seed
    )
    return meta, frames, objects


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--frames", type=int, default=7200)
    ap.add_argument("--workers", type=int, default=100)
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--raw-frames", type=int, default=600, help="frames written to disk as raw log")
    ap.add_argument("--out", type=Path, default=ROOT / "reports" / "benchmarks" / "heatmap_io.json")
    args = ap.parse_args()

    meta, frames, objects = synthetic_run(args.frames, args.workers)
    tmp = Path(tempfile.mkdtemp(prefix="heatfleet-bench-"))
    path = tmp / "heatmaps.parquet"

    def write() -> None:
        with HeatmapWriter(path, meta) as w:
            for t in range(meta.n_frames):
                w.write(t, frames[t])

    write_s = median_time(args.repeats, write)
    read_s = median_time(args.repeats, lambda: HeatmapFile(path).to_dense())
    average_s = median_time(args.repeats, average_heatmaps, [path])
    assert np.array_equal(HeatmapFile(path).to_dense(), frames)

    raw_bytes = 0
    for t in tqdm(range(meta.n_frames), desc="raw size", unit="frame", leave=False):
        raw_bytes += len(format_frame(frames[t], objects).encode())
    raw_dir = tmp / "raw"

    def write_raw() -> None:
        shutil.rmtree(raw_dir, ignore_errors=True)
        raw_dir.mkdir()
        for t in range(args.raw_frames):
            (raw_dir / frame_file_name(t)).write_bytes(format_frame(frames[t], objects).encode())

    raw_write_s = (
        median_time(max(1, args.repeats // 2), write_raw) * meta.n_frames / args.raw_frames
    )
    result = {
        "benchmark": "heatmap_io",
        "machine": machine(),
        "run": {
            "frames": meta.n_frames,
            "cells": meta.grid.n_cells,
            "workers": args.workers,
            "nonzero_rows": int(np.count_nonzero(frames)),
            "mean_nonzero_cells_per_frame": float(np.count_nonzero(frames) / meta.n_frames),
        },
        "repeats": args.repeats,
        "parquet": {
            "bytes": path.stat().st_size,
            "write_s": write_s,
            "read_dense_s": read_s,
            "streaming_average_s": average_s,
        },
        "raw_log": {
            "bytes": raw_bytes,
            "write_s_extrapolated": raw_write_s,
            "write_measured_frames": args.raw_frames,
        },
        "dense_uint16_bytes": int(frames.nbytes),
        "ratio_raw_to_parquet": raw_bytes / path.stat().st_size,
    }
    shutil.rmtree(tmp, ignore_errors=True)
    write_json_atomic(args.out, result)
    print(json.dumps(result, indent=2))


if __name__ == "__main__":
    main()
