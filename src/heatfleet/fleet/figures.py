"""Pictures of the fleet: an animation of the robots among the workers, and the KPI bars."""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.artist import Artist

from heatfleet.fleet.sim import FleetResult
from heatfleet.rl.scenario import PlanningLayout, Point, RunFrames
from heatfleet.viz import (
    draw_heatmap,
    draw_temporary,
    grab,
    save_figure,
    save_gif,
    temporary_handle,
)

MODE_COLOURS = {
    "parked": "tab:gray",
    "to_origin": "tab:blue",
    "loading": "tab:cyan",
    "to_destination": "tab:green",
    "unloading": "lime",
    "to_bay": "magenta",
    "stranded": "black",
}


def render_fleet(
    result: FleetResult,
    layout: PlanningLayout,
    run: RunFrames,
    charger: Point,
    out: str | Path,
    title: str = "",
    fps: float = 6.0,
) -> None:
    """A GIF of ``result``'s snapshots: the workers' heatmap, every robot coloured by what it
    does (legend) with a line to its goal, and the charger."""
    g = layout.grid
    fig, ax = plt.subplots(figsize=(7, 7))
    images = []
    for snap in result.snapshots:
        ax.clear()
        draw_heatmap(ax, run.frames[snap.t].astype(np.float64), g, layout.objects, 2.0, None)
        closure = run.closure(snap.t)
        if closure is not None:
            draw_temporary(ax, closure.cells, g)
        ax.plot([charger[0]], [charger[1]], "P", color="gold", ms=12, mec="k", label="charger")
        for rid, x, y, mode, goal in snap.robots:
            colour = MODE_COLOURS[mode]
            if goal is not None:
                ax.plot([x, goal[0]], [y, goal[1]], ":", color=colour, lw=1)
            ax.plot([x], [y], "o", color=colour, ms=8, mec="k")
            ax.annotate(rid, (x, y), xytext=(4, 4), textcoords="offset points", fontsize=7)
        handles: list[Artist] = [
            plt.Line2D([], [], marker="o", ls="", color=c, mec="k", label=m)
            for m, c in MODE_COLOURS.items()
        ]
        if closure is not None:
            handles.append(temporary_handle())
        ax.legend(handles=handles, fontsize=7, loc="upper right", framealpha=0.8)
        ax.set_xlim(g.x0, g.x1)
        ax.set_ylim(g.y0, g.y1)
        ax.set_title(f"{title}  t = {snap.t - result.start_s} s".strip(), fontsize=9)
        images.append(grab(fig))
    plt.close(fig)
    save_gif(images, out, fps)


def plot_kpis(
    kpis: Mapping[str, Mapping[str, Mapping[str, Any]]],
    labels: Mapping[str, str],
    out: str | Path,
) -> None:
    """Bars per layout and follower: on-time rate per priority, exposure per task and mean
    lateness."""
    layouts = list(kpis)
    followers = list(next(iter(kpis.values())))
    fig, axes = plt.subplots(1, 3, figsize=(14, 4.2))
    width = 0.8 / len(followers)
    x = np.arange(len(layouts))
    for k, name in enumerate(followers):
        pos = x + k * width
        on_time = [kpis[lay][name]["on_time_rate"] for lay in layouts]
        axes[0].bar(pos, on_time, width, label=labels.get(name, name))
        axes[1].bar(pos, [kpis[lay][name]["exposure_per_task"] for lay in layouts], width)
        axes[2].bar(pos, [kpis[lay][name]["mean_lateness_s"] for lay in layouts], width)
        for p, lay in zip(pos, layouts, strict=True):  # per-priority on-time as ticks
            rates = list(kpis[lay][name]["by_priority"].values())
            axes[0].plot([p] * len(rates), rates, "_", color="k", ms=8)
    for ax, label in zip(
        axes,
        ("on-time rate (bars; ticks: per priority)", "exposure per task (worker-s)",
         "mean lateness (s)"),
        strict=True,
    ):  # fmt: skip
        ax.set_xticks(x + 0.4 - width / 2, layouts, fontsize=8)
        ax.set_ylabel(label)
    axes[0].legend(fontsize=7)
    fig.tight_layout()
    save_figure(fig, out)
