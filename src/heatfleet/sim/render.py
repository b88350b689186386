"""Pictures of a simulation run: workers over the layout (GIF, like STAR Figure 8) and the
average heatmap (PNG, like Figure 11). Both GIFs show the temporary objects (carts, pallets) of
the seconds they stood in: their cells on the heatmap grid, filled dark."""

from __future__ import annotations

from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np
import pyarrow.parquet as pq
from matplotlib.axes import Axes
from matplotlib.colors import to_rgba
from matplotlib.figure import Figure
from matplotlib.patches import Polygon

from heatfleet.grid import GridSpec
from heatfleet.heatmap.average import average_heatmaps
from heatfleet.heatmap.parquet import HeatmapFile
from heatfleet.heatmap.temporary import Timeline
from heatfleet.layout.objects_xml import FactoryLayout, read_objects_xml
from heatfleet.sim.simulation import STATES
from heatfleet.viz import (
    KIND_COLOURS,
    _station_colour,
    animate_heatmaps,
    draw_temporary,
    grab,
    plot_heatmap,
    save_gif,
    temporary_handle,
    temporary_overlay,
    temporary_rgba,
)

STATE_COLOURS = {
    "walking": "#1f77b4",
    "queuing": "#d62728",
    "working": "#2ca02c",
    "outside": "#999999",
}


def _draw_layout(ax: Axes, layout: FactoryLayout) -> None:
    for o in layout.objects:
        colour = _station_colour(o.station_type) if o.kind == "station" else KIND_COLOURS[o.kind]
        ax.add_patch(
            Polygon(o.corners(), closed=True, facecolor=colour, edgecolor=colour, alpha=0.6)
        )


def workers_axes(layout: FactoryLayout) -> tuple[Figure, Axes]:
    """A workers' GIF frame: the layout in world coordinates, 2 m around its objects (the
    pixels of a world point are those of every frame of :func:`animate_workers`)."""
    pts = np.concatenate([o.corners() for o in layout.objects])
    fig, ax = plt.subplots(figsize=(6.4, 6.4))
    _draw_layout(ax, layout)
    ax.set_xlim(pts[:, 0].min() - 2, pts[:, 0].max() + 2)
    ax.set_ylim(pts[:, 1].min() - 2, pts[:, 1].max() + 2)
    ax.set_aspect("equal")
    return fig, ax


def animate_workers(
    traj_file: Path,
    layout: FactoryLayout,
    out: Path,
    seconds: int,
    fps: float = 8.0,
    temporary: tuple[Timeline, GridSpec] | None = None,
) -> int:
    """GIF of the first ``seconds`` of a trajectories file (``t, x, y, state`` rows); workers
    coloured by state, and the ``temporary`` objects (their timeline and the heatmap grid their
    cells lie on) standing each second; returns the number of frames."""
    table = pq.read_table(traj_file, filters=[("t", "<", seconds)])
    t = table.column("t").to_numpy()
    x, y = table.column("x").to_numpy(), table.column("y").to_numpy()
    state = table.column("state").to_numpy()
    fig, ax = workers_axes(layout)
    cover = (
        draw_temporary(ax, np.zeros(temporary[1].n_cells, bool), temporary[1])
        if temporary
        else None
    )
    dots = ax.scatter([], [], s=9, zorder=3)
    for name, colour in STATE_COLOURS.items():
        if name != "outside":
            ax.scatter([], [], s=9, color=colour, label=name)
    extra = [temporary_handle()] if temporary is not None else []
    ax.legend(handles=[*ax.get_legend_handles_labels()[0], *extra], loc="lower left", fontsize=7)
    title = ax.set_title("")
    images = []
    palette = np.array([to_rgba(STATE_COLOURS[s]) for s in STATES])
    for second in range(int(t.max()) + 1 if t.size else 0):
        m = t == second
        dots.set_offsets(np.c_[x[m], y[m]])
        dots.set_facecolor(palette[state[m]])
        if temporary is not None and cover is not None:
            cover.set_data(temporary_rgba(temporary[0].mask_at(second), temporary[1]))
        title.set_text(f"{layout.layout_id}: {int(m.sum())} workers, t = {second} s")
        images.append(grab(fig))
    plt.close(fig)
    if not images:
        raise ValueError(f"{traj_file}: no frames in the first {seconds} s")
    save_gif(images, out, fps)
    return len(images)


def render_run(run_dir: Path, objects_xml: Path, out_dir: Path, seconds: int = 120) -> list[Path]:
    """The run's GIF (workers if trajectories were recorded, else heatmaps; with the temporary
    objects the run recorded) and average PNG."""
    layout = read_objects_xml(objects_xml, layout_id=run_dir.parent.name)
    written = []
    gif = out_dir / f"{layout.layout_id}_{run_dir.name}.gif"
    f = HeatmapFile(run_dir / "heatmaps.parquet")
    objects = f.temporary()
    timeline = objects.timeline(f.meta.n_frames) if len(objects) else None
    if (run_dir / "trajectories.parquet").is_file():
        temporary = None if timeline is None else (timeline, f.meta.grid)
        animate_workers(run_dir / "trajectories.parquet", layout, gif, seconds, temporary=temporary)
    else:
        n = min(seconds, f.meta.n_frames)
        overlay = temporary_overlay(timeline, f.meta.grid)
        frames = f.iter_frames(0, n)
        animate_heatmaps(frames, f.meta.grid, gif, total=n, title=layout.layout_id, overlay=overlay)
    written.append(gif)
    avg = average_heatmaps([run_dir / "heatmaps.parquet"])
    png = out_dir / f"{layout.layout_id}_{run_dir.name}_average.png"
    plot_heatmap(
        avg.occupancy,
        avg.grid,
        png,
        label="occupancy probability",
        title=f"{layout.layout_id} {run_dir.name}: average over {avg.n_frames} s",
    )
    written.append(png)
    return written
