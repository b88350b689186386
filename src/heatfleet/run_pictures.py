"""Pictures of a recorded run's heatmaps (``heatmaps.parquet``, real or simulated) over its
layout's objects: a frame, an average over a time range, a GIF (``heatfleet heatmap render``)."""

from __future__ import annotations

from pathlib import Path
from typing import Literal

from heatfleet.errors import InputError
from heatfleet.heatmap.average import average_heatmaps
from heatfleet.heatmap.convert import run_objects
from heatfleet.heatmap.parquet import HeatmapFile
from heatfleet.viz import animate_heatmaps, plot_heatmap, temporary_overlay


def animate_run(
    run: str | Path,
    out: str | Path,
    t0: int | None = None,
    t1: int | None = None,
    fps: float = 5.0,
) -> int:
    """A GIF of a run's heatmaps (its ``heatmaps.parquet``) from ``t0`` (default: the start) to
    ``t1`` (exclusive; default: the end) over its layout's objects and the temporary objects
    standing each second; returns the frames drawn."""
    f = HeatmapFile(run)
    lo = 0 if t0 is None else t0
    hi = f.meta.duration_s if t1 is None else t1
    frames = f.iter_frames(lo, hi)
    total = len(range(lo, hi, f.meta.period_s))
    objects = run_objects(run)
    temporary = f.temporary()
    timeline = temporary.timeline(f.meta.n_frames) if len(temporary) else None
    return animate_heatmaps(
        frames,
        f.meta.grid,
        out,
        objects,
        fps=fps,
        total=total,
        title=f.meta.run_id,
        overlay=temporary_overlay(timeline, f.meta.grid),
    )


def plot_run(
    run: str | Path,
    out: str | Path,
    t: int | None = None,
    span: tuple[int | None, int | None] = (None, None),
    statistic: Literal["occupancy", "mean-count"] = "occupancy",
) -> None:
    """A picture of a run's heatmaps over its layout's objects: the frame at second ``t``, or
    else the ``statistic`` (occupancy probability or mean count) averaged over the seconds
    ``span`` (start, exclusive end; None: the run's).

    Raises:
        InputError: naming the run when ``t`` is none of its frame times.
    """
    f = HeatmapFile(run)
    objects = run_objects(run)
    if t is not None:
        if t % f.meta.period_s or not 0 <= t < f.meta.duration_s:
            raise InputError(
                run, f"{t} is not a frame time of the run (0..{f.meta.duration_s - 1})"
            )
        counts = f.to_dense(t, t + 1)[0]
        plot_heatmap(counts, f.meta.grid, out, objects, title=f"{f.meta.run_id}  t = {t} s")
        return
    avg = average_heatmaps([run], *span)
    occupancy = statistic == "occupancy"
    plot_heatmap(
        avg.occupancy if occupancy else avg.mean_count,
        f.meta.grid,
        out,
        objects,
        title=f"{f.meta.run_id}: average of {avg.n_frames} frames",
        label="occupancy probability" if occupancy else "mean humans per cell",
    )
