"""Stage ``detections``: real pedestrian tracks (ETH/UCY) → 1 Hz heatmap runs + pictures."""

from __future__ import annotations

import logging
from pathlib import Path
from typing import Any

from tqdm import tqdm

from heatfleet.config import HeatfleetConfig
from heatfleet.heatmap.average import average_heatmaps
from heatfleet.heatmap.detections import Detections, detections_to_heatmaps, read_detections
from heatfleet.heatmap.frame import REAL_LAYOUT_PREFIX
from heatfleet.heatmap.parquet import HEATMAPS_FILE, HeatmapFile
from heatfleet.io import atomic_dir
from heatfleet.viz import animate_heatmaps, plot_heatmap
from heatfleet.workspace import Workspace

logger = logging.getLogger(__name__)


def _cut(det: Detections, max_seconds: int | None) -> Detections:
    if max_seconds is None:
        return det
    keep = det.t < det.t.min() + max_seconds
    return Detections(
        det.t[keep],
        det.x[keep],
        det.y[keep],
        None if det.track is None else det.track[keep],
        det.source,
        det.format,
    )


def run_detections(cfg: HeatfleetConfig, root: Path) -> dict[str, Any]:
    """Convert each scene of ``detections.use`` to ``data/heatmaps/real/<scene>/heatmaps.parquet``
    and draw its average occupancy (PNG) and its first ``render_seconds`` (GIF) into
    ``reports/detections/figures/``.

    Returns:
        Per scene: seconds, tracks and mean people in view; under ``detail`` also the grid
        cells, stored rows, mean and peak occupancy.
    """
    metrics: dict[str, Any] = {}
    ws = Workspace.of(cfg, root)
    with atomic_dir(ws.real_heatmaps) as data_tmp, atomic_dir(ws.figures("detections")) as fig_tmp:
        for name in tqdm(cfg.detections.use, desc="detections", unit="scene"):
            metrics[name] = _scene(cfg, ws, name, data_tmp, fig_tmp)
    logger.info("detections: %d scenes into %s", len(metrics), ws.real_heatmaps)
    shown = ("seconds", "tracks", "mean_people")
    return {**{name: {k: m[k] for k in shown} for name, m in metrics.items()}, "detail": metrics}


def _scene(
    cfg: HeatfleetConfig, ws: Workspace, name: str, data_dir: Path, fig_dir: Path
) -> dict[str, Any]:
    """One scene: its heatmap run in ``data_dir`` (the folder that becomes
    ``ws.real_heatmaps``), its pictures in ``fig_dir``, its figures."""
    d = cfg.detections
    scene = d.scenes[name]
    det = _cut(
        read_detections(ws.external / scene.file, scene.format, scene.frame_period_s),
        d.max_seconds,
    )
    run = data_dir / ws.real_scene(name).relative_to(ws.real_heatmaps) / HEATMAPS_FILE
    meta = detections_to_heatmaps(
        det, run, cell=d.cell_m, radius=cfg.heatmap.human_radius_m, max_gap_s=d.max_gap_s,
        run_id=name, layout_id=f"{REAL_LAYOUT_PREFIX}{name}",
    )  # fmt: skip
    avg = average_heatmaps([run])
    plot_heatmap(avg.occupancy, meta.grid, fig_dir / f"{name}_occupancy.png",
                 title=f"{name}: occupancy over {meta.n_frames} s",
                 label="occupancy probability")  # fmt: skip
    f = HeatmapFile(run)
    n_gif = min(d.render_seconds, meta.n_frames)
    animate_heatmaps(f.iter_frames(0, n_gif), meta.grid, fig_dir / f"{name}.gif", fps=4, vmax=3,
                     total=n_gif, title=name)  # fmt: skip
    return {
        "seconds": meta.n_frames,
        "tracks": meta.n_workers,
        "cells": meta.grid.n_cells,
        "rows": f.num_rows,
        "mean_occupancy": float(avg.occupancy.mean()),
        "peak_occupancy": float(avg.occupancy.max()),
        "mean_people": meta.source["n_placed"] / meta.n_frames,
    }
