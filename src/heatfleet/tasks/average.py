"""Stage ``average`` (workflow step 8): per-layout average heatmaps over the planning runs.

Only simulated runs that :meth:`heatfleet.split.Split.planning_input` admits are averaged:
training runs of training layouts and the preparation runs of held-out layouts. Runs any
evaluation or model selection replays (test and validation seeds, the fleet's recordings, the
real scenes) never reach an average heatmap, so no cost map knows the future of a replayed run.
"""

from __future__ import annotations

import logging
from collections import defaultdict
from pathlib import Path
from typing import Any

from tqdm import tqdm

from heatfleet.config import HeatfleetConfig
from heatfleet.heatmap.average import HeatmapAverager, write_average
from heatfleet.heatmap.runs import find_runs
from heatfleet.io import atomic_dir
from heatfleet.viz import plot_heatmap
from heatfleet.workspace import Workspace

logger = logging.getLogger(__name__)


def layout_key(layout_id: str) -> str:
    """Folder name of a layout id (``real:zara1`` → ``real_zara1``)."""
    return layout_id.replace(":", "_").replace("/", "_")


def run_average(cfg: HeatfleetConfig, root: Path) -> dict[str, Any]:
    """Average the planning runs under ``data/heatmaps/sim/`` by layout (run metadata
    ``layout_id``) into ``data/average/<layout>/average.parquet``, streaming; draw each to
    ``reports/average/``.

    Returns:
        Metrics per layout: runs, frames, mean and peak occupancy probability.
    """
    split = cfg.split.rule()
    ws = Workspace.of(cfg, root)
    found = find_runs(ws.sim_heatmaps)
    split.check_layouts({r.layout_id for r in found}, "layouts of the simulated runs")
    runs = [r for r in found if split.planning_input(r)]
    by_layout: dict[str, list[Path]] = defaultdict(list)
    for run in runs:
        by_layout[run.layout_id].append(run.path)
    metrics: dict[str, Any] = {}
    with atomic_dir(ws.average) as out, atomic_dir(ws.figures("average")) as fig:
        for layout_id, paths in tqdm(sorted(by_layout.items()), desc="average", unit="layout"):
            acc = HeatmapAverager()
            for p in paths:
                acc.add(p)
            avg = acc.result()
            key = layout_key(layout_id)
            write_average(out / ws.average_of(key).relative_to(ws.average), avg)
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
    logger.info(
        "average: %d planning runs of %d layouts averaged (%d runs left out)",
        len(runs), len(by_layout), len(found) - len(runs),
    )  # fmt: skip
    return {
        "layouts": len(by_layout),
        "runs": len(runs),
        "runs_left_out": len(found) - len(runs),
        "detail": {"by_layout": metrics},
    }
