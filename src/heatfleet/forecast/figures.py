"""STAR's forecasting figures for our models: Figure 22 (edge-weight histogram), 23
(balanced accuracy over the horizon), 24 (predicted heatmaps) and 25 (occupancy grids), and
the MSE over the horizon of every model against the baselines."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import matplotlib.pyplot as plt
import numpy as np
from numpy.typing import NDArray

from heatfleet.grid import GridSpec
from heatfleet.heatmap.frame import CellObjects
from heatfleet.io import atomic_path
from heatfleet.viz import draw_heatmap, save_figure

SNAPSHOT_SECONDS = (1, 10, 20, 40)
"""The horizons STAR's Figures 24 and 25 show."""


def plot_edge_weights(weights: NDArray[np.floating], out: str | Path, title: str) -> None:
    """Histogram of learned (ReLU'd) edge weights, with the initial 1/8 marked (Figure 22)."""
    w = np.asarray(weights, dtype=float)
    fig, ax = plt.subplots(figsize=(6, 4))
    ax.hist(w, bins=60, color="tab:blue")
    ax.axvline(1 / 8, color="k", ls="--", label="initial 1/8")
    ax.set_xlabel("edge weight (after ReLU)")
    ax.set_ylabel("edges")
    ax.set_title(f"{title}\nmean {w.mean():.3f}, sd {w.std():.3f}, max {w.max():.3f}")
    ax.legend()
    save_figure(fig, out)


def plot_over_horizon(
    series: Mapping[str, Sequence[float]],
    out: str | Path,
    ylabel: str,
    title: str,
    dashed: Sequence[str] = (),
) -> None:
    """One line per named series against the horizon in seconds (Figure 23 and MSE plots)."""
    fig, ax = plt.subplots(figsize=(7, 4.5))
    for name, values in series.items():
        t = np.arange(1, len(values) + 1)
        ax.plot(t, values, ls="--" if name in dashed else "-", label=name)
    ax.set_xlabel("seconds ahead")
    ax.set_ylabel(ylabel)
    ax.set_title(title)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    save_figure(fig, out)


def _snapshots(p: int) -> list[int]:
    return [s for s in SNAPSHOT_SECONDS if s <= p]


def plot_predicted_heatmaps(
    beliefs: NDArray[np.floating],
    truth: NDArray[np.floating],
    grid: GridSpec,
    objects: CellObjects | None,
    out: str | Path,
    title: str,
) -> None:
    """Beliefs ``[P, C]`` (top) and the true occupancy (bottom) at the snapshot seconds
    (Figure 24)."""
    secs = _snapshots(beliefs.shape[0])
    fig, axes = plt.subplots(
        2, len(secs), figsize=(4 * len(secs), 7.5), squeeze=False, layout="constrained"
    )
    for k, s in enumerate(secs):
        draw_heatmap(axes[0, k], beliefs[s - 1].reshape(grid.shape), grid, objects, 1.0, None)
        axes[0, k].set_title(f"belief, t+{s} s")
        draw_heatmap(axes[1, k], truth[s - 1].reshape(grid.shape), grid, objects, 1.0, None)
        axes[1, k].set_title(f"occupied, t+{s} s")
    fig.suptitle(title)
    save_figure(fig, out)


def plot_occupancy_grids(
    beliefs: NDArray[np.floating],
    grid: GridSpec,
    objects: CellObjects | None,
    thresholds: Sequence[float],
    out: str | Path,
    title: str,
) -> None:
    """Cells predicted occupied (belief > threshold) per threshold and second (Figure 25)."""
    secs = _snapshots(beliefs.shape[0])
    fig, axes = plt.subplots(
        len(thresholds),
        len(secs),
        figsize=(3.6 * len(secs), 3.6 * len(thresholds)),
        squeeze=False,
        layout="constrained",
    )
    for r, th in enumerate(thresholds):
        for k, s in enumerate(secs):
            occ = (beliefs[s - 1] > th).astype(float).reshape(grid.shape)
            draw_heatmap(axes[r, k], occ, grid, objects, 1.0, None)
            axes[r, k].set_title(f"> {th:.2f}, t+{s} s", fontsize=9)
    fig.suptitle(title)
    save_figure(fig, out)


def horizon_series(
    results: Mapping[str, Mapping[str, Any]], metric: str, threshold: str | None = None
) -> dict[str, list[float]]:
    """``{predictor: values over the horizon}`` of one metric (at one threshold)."""
    if threshold is None:
        return {name: list(m[metric]) for name, m in results.items()}
    return {name: list(m["by_threshold"][threshold][metric]) for name, m in results.items()}


def save_forecast(
    out: str | Path,
    beliefs: NDArray[np.float32],
    truth: NDArray[np.floating],
    grid: GridSpec,
    objects: CellObjects | None,
    title: str,
) -> Path:
    """Write a forecast's beliefs ``[P, ny, nx]`` to ``out`` (``.npy``) and, beside it as a
    ``.png``, them over the occupancy ``truth`` ``[P, ny, nx]`` that happened
    (:func:`plot_predicted_heatmaps`); returns the PNG's path."""
    out = Path(out)
    with atomic_path(out, suffix=".npy") as tmp, open(tmp, "wb") as fh:
        np.save(fh, beliefs)
    p = beliefs.shape[0]
    png = out.with_suffix(".png")
    plot_predicted_heatmaps(beliefs.reshape(p, -1), truth.reshape(p, -1), grid, objects, png, title)
    return png


def plot_reliability(
    curves: Mapping[str, Mapping[str, Sequence[float]]], out: str | Path, title: str
) -> None:
    """Reliability diagram: the observed frequency against the mean belief of each belief bin,
    one line per horizon, over the dashed diagonal of perfect calibration, and below it the
    cells per bin (log scale).

    Args:
        curves: ``{seconds ahead: {"mean_belief": [K], "frequency": [K], "count": [K]}}``, as
            :func:`heatfleet.forecast.calibration.kept_curves` keeps them.
        out: the PNG to write.
        title: the figure's title.
    """
    fig, (top, bottom) = plt.subplots(
        2, 1, figsize=(6, 7), sharex=True, height_ratios=(3, 1), layout="constrained"
    )
    top.plot([0, 1], [0, 1], color="k", ls="--", lw=1, label="calibrated")
    for s, c in curves.items():
        (line,) = top.plot(c["mean_belief"], c["frequency"], marker="o", ms=3, label=f"t+{s} s")
        bottom.plot(c["mean_belief"], c["count"], marker="o", ms=3, color=line.get_color())
    top.set(xlim=(-0.02, 1.02), ylim=(-0.02, 1.02), ylabel="observed frequency", title=title)
    top.grid(alpha=0.3)
    top.legend(fontsize=8)
    bottom.set(yscale="log", xlabel="mean belief", ylabel="cells")
    bottom.grid(alpha=0.3)
    save_figure(fig, out)
