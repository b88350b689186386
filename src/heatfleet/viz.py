"""Figures and animations: layouts, single heatmap frames, averages, GIFs of runs."""

from __future__ import annotations

from collections.abc import Callable, Iterable
from pathlib import Path

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.colors import ListedColormap
from matplotlib.image import AxesImage
from matplotlib.patches import Patch, Polygon
from numpy.typing import NDArray
from PIL import Image
from tqdm import tqdm

from heatfleet.grid import GridSpec
from heatfleet.heatmap.frame import CellObjects
from heatfleet.heatmap.temporary import Timeline
from heatfleet.io import atomic_path
from heatfleet.layout.objects_xml import FactoryLayout

KIND_COLOURS = {"wall": "#4d4d4d", "coffee": "#8c510a", "gate": "#1b9e77"}
STATION_CMAP = plt.get_cmap("viridis")


def _station_colour(station_type: int) -> tuple[float, float, float, float]:
    return STATION_CMAP((station_type - 1) / 7.0)


def _background(objects: CellObjects, grid: GridSpec) -> NDArray[np.float64]:
    """An RGBA image ``[ny, nx, 4]`` of cells that list static objects, for underlays."""
    img = np.zeros((grid.n_cells, 4))
    for r in objects.rows:
        if r.kind == "station":
            img[r.cell] = _station_colour(r.station_type)
        elif r.kind in KIND_COLOURS:
            img[r.cell] = matplotlib.colors.to_rgba(KIND_COLOURS[r.kind])
    return img.reshape(*grid.shape, 4)


def save_figure(fig: plt.Figure, out: str | Path) -> None:
    """Save a figure (format from the suffix) atomically and close it."""
    out = Path(out)
    with atomic_path(out, suffix=out.suffix) as tmp:
        fig.savefig(tmp, dpi=110, bbox_inches="tight", format=out.suffix.lstrip(".") or "png")
    plt.close(fig)


def plot_layout(
    layout: FactoryLayout,
    grid: GridSpec,
    objects: CellObjects,
    out: str | Path,
    title: str | None = None,
) -> None:
    """Picture of a layout: rasterised cells coloured by object kind under the exact footprints."""
    fig, ax = plt.subplots(figsize=(8, 8))
    ax.imshow(np.ones((*grid.shape, 3)), extent=grid.extent, origin="lower")
    ax.imshow(_background(objects, grid), extent=grid.extent, origin="lower", alpha=0.55)
    for o in layout.objects:
        colour: str | tuple[float, float, float, float]
        if o.kind == "station":
            colour = _station_colour(o.station_type)
        else:
            colour = KIND_COLOURS[o.kind]
        ax.add_patch(Polygon(o.corners(), closed=True, fill=False, edgecolor=colour, lw=1.2))
        if o.kind in ("station", "coffee", "gate"):
            cx, cy = o.pos[0], o.pos[1]
            ax.annotate(o.label, (cx, cy), fontsize=6, ha="center", va="center")
    pad = 2 * grid.cell
    xs = [c[0] for o in layout.objects for c in o.corners()] + [grid.x0, grid.x1]
    ys = [c[1] for o in layout.objects for c in o.corners()] + [grid.y0, grid.y1]
    ax.set_xlim(min(xs) - pad, max(xs) + pad)
    ax.set_ylim(min(ys) - pad, max(ys) + pad)
    ax.plot(
        [grid.x0, grid.x1, grid.x1, grid.x0, grid.x0],
        [grid.y0, grid.y0, grid.y1, grid.y1, grid.y0],
        ls=":",
        color="tab:red",
        lw=0.8,
        label=f"heatmap grid {grid.nx}×{grid.ny} @ {grid.cell:g} m",
    )
    handles = [
        plt.Line2D([], [], color=KIND_COLOURS["wall"], lw=4, label="wall"),
        plt.Line2D([], [], color=KIND_COLOURS["coffee"], lw=4, label="coffee machine"),
        plt.Line2D([], [], color=KIND_COLOURS["gate"], lw=4, label="gate"),
        *[
            plt.Line2D([], [], color=_station_colour(k), lw=4, label=f"station type {k}")
            for k in sorted({o.station_type for o in layout.stations()})
        ],
    ]
    ax.legend(handles=[*handles, ax.lines[-1]], loc="upper left", fontsize=7, bbox_to_anchor=(1, 1))
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_title(title or f"layout {layout.layout_id}")
    save_figure(fig, out)


def plot_heatmap(
    values: NDArray[np.floating] | NDArray[np.integer],
    grid: GridSpec,
    out: str | Path,
    objects: CellObjects | None = None,
    title: str = "",
    label: str = "humans per cell",
    vmax: float | None = None,
) -> None:
    """Picture of one frame or an average ``[ny, nx]`` over the static objects."""
    fig, ax = plt.subplots(figsize=(7, 6))
    draw_heatmap(ax, np.asarray(values, dtype=np.float64), grid, objects, vmax, label)
    ax.set_title(title)
    save_figure(fig, out)


def draw_heatmap(
    ax: plt.Axes,
    values: NDArray[np.float64],
    grid: GridSpec,
    objects: CellObjects | None,
    vmax: float | None,
    label: str | None,
) -> None:
    if objects is not None:
        ax.imshow(_background(objects, grid), extent=grid.extent, origin="lower")
    cmap = ListedColormap(plt.get_cmap("YlOrRd")(np.linspace(0.15, 1, 256))).with_extremes(
        bad=(0, 0, 0, 0)
    )
    masked = np.ma.masked_where(values <= 0, values)
    top = vmax if vmax is not None else max(float(values.max()), 1e-9)
    im = ax.imshow(masked, extent=grid.extent, origin="lower", cmap=cmap, vmin=0, vmax=top)
    if label is not None:
        plt.colorbar(im, ax=ax, label=label, shrink=0.8)
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_aspect("equal")


TEMPORARY_COLOUR = (0.08, 0.08, 0.08, 1.0)
"""How temporary objects (carts, pallets) are drawn: opaque, darker than the walls."""
TEMPORARY_LABEL = "cart / pallet (temporary)"
"""Their legend entry."""
HEATMAP_FIGSIZE = (6.0, 5.4)
"""Inches of a heatmap GIF's frames (:func:`animate_heatmaps`)."""


def temporary_rgba(cells: NDArray[np.bool_], grid: GridSpec) -> NDArray[np.float64]:
    """RGBA ``[ny, nx, 4]``: the ``cells`` (``[ny, nx]`` or flat) temporary objects stand on
    in :data:`TEMPORARY_COLOUR`, every other cell transparent."""
    rgba = np.zeros((*grid.shape, 4))
    rgba[np.asarray(cells, dtype=bool).reshape(grid.shape)] = TEMPORARY_COLOUR
    return rgba


def draw_temporary(ax: plt.Axes, cells: NDArray[np.bool_], grid: GridSpec) -> AxesImage:
    """Draw the cells temporary objects stand on (:func:`temporary_rgba`) above the layout and
    the heatmap (``zorder`` 2), below markers drawn later; the axes' limits stay."""
    return ax.imshow(
        temporary_rgba(cells, grid),
        extent=grid.extent,
        origin="lower",
        interpolation="nearest",
        zorder=2,
    )


def temporary_handle() -> Patch:
    """The legend entry of temporary objects."""
    return Patch(facecolor=TEMPORARY_COLOUR, edgecolor=TEMPORARY_COLOUR, label=TEMPORARY_LABEL)


def temporary_overlay(
    timeline: Timeline | None, grid: GridSpec
) -> Callable[[plt.Axes, int], None] | None:
    """An :func:`animate_heatmaps` overlay drawing the temporary objects standing each second
    (:func:`draw_temporary`, with the legend entry); None without a ``timeline``."""
    if timeline is None:
        return None

    def draw(ax: plt.Axes, t: int) -> None:
        cells = timeline.mask_at(t)
        if cells.any():
            draw_temporary(ax, cells, grid)
            ax.legend(handles=[temporary_handle()], loc="lower left", fontsize=7)

    return draw


def grab(fig: plt.Figure) -> Image.Image:
    """The figure's current canvas as a 64-colour GIF frame."""
    assert isinstance(fig.canvas, FigureCanvasAgg)  # the backend is Agg
    fig.canvas.draw()
    rgba = np.asarray(fig.canvas.buffer_rgba())
    return Image.fromarray(rgba[..., :3]).quantize(colors=64, dither=Image.Dither.NONE)


def save_gif(images: list[Image.Image], out: str | Path, fps: float) -> None:
    """Write frames as a looping GIF, atomically."""
    with atomic_path(out, suffix=".gif") as tmp:
        images[0].save(
            tmp,
            format="GIF",
            save_all=True,
            append_images=images[1:],
            duration=int(1000 / fps),
            loop=0,
        )


def animate_heatmaps(
    frames: Iterable[tuple[int, NDArray[np.integer]]],
    grid: GridSpec,
    out: str | Path,
    objects: CellObjects | None = None,
    fps: float = 5.0,
    vmax: float = 3.0,
    total: int | None = None,
    title: str = "",
    overlay: Callable[[plt.Axes, int], None] | None = None,
) -> int:
    """Write a GIF of ``(t, counts [ny, nx])`` frames (``overlay(ax, t)`` drawn over each);
    returns the number of frames drawn."""
    images: list[Image.Image] = []
    fig, ax = plt.subplots(figsize=HEATMAP_FIGSIZE)
    for t, counts in tqdm(frames, total=total, desc="render", unit="frame", leave=False):
        ax.clear()
        draw_heatmap(ax, np.asarray(counts, dtype=np.float64), grid, objects, vmax, None)
        if overlay is not None:
            overlay(ax, t)
        ax.set_title(f"{title}  t = {t} s".strip())
        images.append(grab(fig))
    plt.close(fig)
    if not images:
        raise ValueError("no frames to animate")
    save_gif(images, out, fps)
    return len(images)


def same_canvas(
    pictures: list[tuple[str, NDArray[np.uint8]]], fill: int = 235
) -> list[tuple[str, NDArray[np.uint8]]]:
    """The RGB pictures ``[H, W, 3]`` centred on canvases of the largest size (``fill`` grey
    around them), so that a gallery draws them at one scale."""
    h = max(p.shape[0] for _, p in pictures)
    w = max(p.shape[1] for _, p in pictures)
    out = []
    for title, p in pictures:
        canvas = np.full((h, w, 3), fill, dtype=np.uint8)
        y, x = (h - p.shape[0]) // 2, (w - p.shape[1]) // 2
        canvas[y : y + p.shape[0], x : x + p.shape[1]] = p
        out.append((title, canvas))
    return out


def plot_pictures(
    pictures: list[tuple[str, NDArray[np.uint8]]], out: str | Path, columns: int = 4
) -> None:
    """A gallery of RGB pictures ``[H, W, 3]`` with titles, ``columns`` per row."""
    if not pictures:
        raise ValueError("no pictures to draw")
    rows = -(-len(pictures) // columns)
    fig, axes = plt.subplots(rows, columns, figsize=(3.2 * columns, 3.4 * rows), squeeze=False)
    for ax in axes.ravel():
        ax.axis("off")
    for ax, (title, rgb) in zip(axes.ravel(), pictures, strict=False):
        ax.imshow(rgb, interpolation="nearest")
        ax.set_title(title, fontsize=8)
    fig.tight_layout()
    save_figure(fig, out)


LEVEL_COLOURS = ["#ffffff", "#1a9850", "#fee08b", "#fc8d59", "#d73027", "#7f0000", "#40004b"]


def plot_cost_levels(
    levels: NDArray[np.integer],
    cost: NDArray[np.float64],
    grid: GridSpec,
    thresholds: list[float],
    out: str | Path,
    title: str = "",
) -> None:
    """Cost levels of a cost map like STAR's Figure 26 (the hotter, the more to avoid)."""
    n = len(thresholds) + 1
    img = np.asarray(levels, dtype=float)
    img = np.where(np.isfinite(cost), img, n)  # obstacles last
    cmap = ListedColormap([*LEVEL_COLOURS[:n], "#3c3c3c"])
    fig, ax = plt.subplots(figsize=(7, 6.4))
    ax.imshow(
        img,
        extent=grid.extent,
        origin="lower",
        cmap=cmap,
        vmin=-0.5,
        vmax=n + 0.5,
        interpolation="nearest",
    )
    labels = (
        [f"< {thresholds[0]:g}"]
        + [
            f"{a:g} – {b:g}"
            for a, b in zip(thresholds, [*thresholds[1:], None], strict=True)
            if b is not None
        ]
        + [f">= {thresholds[-1]:g}"]
    )
    handles = [
        plt.Line2D([], [], color=LEVEL_COLOURS[k], lw=6, label=f"level {k}: {labels[k]}")
        for k in range(n)
    ]
    handles.append(plt.Line2D([], [], color="#3c3c3c", lw=6, label="obstacle (robot-inflated)"))
    ax.legend(
        handles=handles,
        loc="upper left",
        bbox_to_anchor=(1, 1),
        fontsize=7,
        title="occupancy probability",
        title_fontsize=7,
    )
    ax.set_title(title)
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    save_figure(fig, out)


def plot_field(
    field: NDArray[np.float64],
    cost: NDArray[np.float64],
    grid: GridSpec,
    paths: list[NDArray[np.float64]],
    out: str | Path,
    title: str = "",
    goals: list[tuple[float, float]] | None = None,
) -> None:
    """A distance field with contour lines and paths, like STAR's Figure 27."""
    fig, ax = plt.subplots(figsize=(7, 6.4))
    f = np.ma.masked_invalid(np.where(np.isfinite(field), field, np.nan))
    ext = (grid.x0, grid.x1, grid.y0, grid.y1)
    im = ax.imshow(f, extent=ext, origin="lower", cmap="viridis_r", interpolation="bilinear")
    xs = grid.x0 + np.arange(grid.nx + 1) * grid.cell
    ys = grid.y0 + np.arange(grid.ny + 1) * grid.cell
    if np.isfinite(field).sum() > 4:
        ax.contour(xs, ys, f, levels=15, colors="white", linewidths=0.4)
    ax.imshow(
        np.where(np.isfinite(cost), np.nan, 1.0),
        extent=grid.extent,
        origin="lower",
        cmap=ListedColormap(["#3c3c3c"]),
        interpolation="nearest",
    )
    expensive = np.where(np.isfinite(cost) & (cost > cost[np.isfinite(cost)].min()), cost, np.nan)
    if np.isfinite(expensive).any():
        ax.imshow(
            expensive,
            extent=grid.extent,
            origin="lower",
            cmap="Reds",
            alpha=0.35,
            interpolation="nearest",
        )
    for p in paths:
        ax.plot(p[:, 0], p[:, 1], color="tab:orange", lw=1.6)
        ax.plot(*p[0], "o", color="tab:orange", ms=4)
    for gx, gy in goals or []:
        ax.plot(gx, gy, "*", color="tab:red", ms=10)
    plt.colorbar(im, ax=ax, label="cost to the goal (cost·m)", shrink=0.8)
    ax.set_title(title)
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    save_figure(fig, out)
