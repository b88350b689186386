"""Stage ``average`` (workflow step 8): per-layout average heatmaps over all recorded runs."""

from __future__ import annotations

from collections import defaultdict
from pathlib import Path
from typing import Any

from tqdm import tqdm

from heatfleet.config import HeatfleetConfig
from heatfleet.heatmap.average import HeatmapAverager, write_average
from heatfleet.heatmap.parquet import HeatmapFile
from heatfleet.io import atomic_dir
from heatfleet.viz import plot_heatmap


def layout_key(layout_id: str) -> str:
    """Folder name of a layout id (``real:zara1`` → ``real_zara1``)."""
    return layout_id.replace(":", "_").replace("/", "_")


def run_average(cfg: HeatfleetConfig, root: Path) -> dict[str, Any]:
    """Average every run under ``data/heatmaps/`` by layout (run metadata ``layout_id``) into
    ``data/average/<layout>/average.parquet``, streaming; draw each to ``reports/average/``.

    Returns:
        Metrics per layout: runs, frames, mean and peak occupancy probability.
    """
    runs = sorted((root / cfg.paths.data / "heatmaps").rglob("heatmaps.parquet"))
    by_layout: dict[str, list[Path]] = defaultdict(list)
    for path in runs:
        by_layout[HeatmapFile(path).meta.layout_id].append(path)
    metrics: dict[str, Any] = {}
    figures = root / cfg.paths.reports / "average" / "figures"
    with atomic_dir(root / cfg.paths.data / "average") as out, atomic_dir(figures) as fig:
        for layout_id, paths in tqdm(sorted(by_layout.items()), desc="average", unit="layout"):
            acc = HeatmapAverager()
            for p in paths:
                acc.add(p)
            avg = acc.result()
            key = layout_key(layout_id)
            write_average(out / key / "average.parquet", avg)
            plot_heatmap(
                avg.occupancy,
                avg.grid,
                fig / f"{key}.png",
                label="occupancy probability",
                title=f"{layout_id}: average of {len(paths)} run(s), {avg.n_frames} frames",
            )
            metrics[key] = {
                "runs": len(paths),
                "frames": avg.n_frames,
                "mean_occupancy": float(avg.occupancy.mean()),
                "peak_occupancy": float(avg.occupancy.max()),
            }
    return {"layouts": len(by_layout), "runs": len(runs), "by_layout": metrics}
