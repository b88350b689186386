"""Average heatmaps over time ranges and over many runs, streaming (STAR §3.2 Figure 11, §5.2).

Two statistics per cell, over every frame of the selected range of every run (zero frames
included): the mean count (expected number of humans overlapping the cell) and the occupancy
probability (share of frames in which the count is > 0). Runs are read batch by batch, so memory
does not grow with the number or length of runs.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pyarrow as pa
from numpy.typing import NDArray

from heatfleet.errors import HeatmapFormatError
from heatfleet.grid import GridSpec
from heatfleet.heatmap.parquet import HeatmapFile, read_table, write_table


@dataclass
class AverageHeatmap:
    """Per-cell averages over ``n_frames`` frames of ``runs``.

    Attributes:
        grid: the grid shared by all runs.
        mean_count: float64 ``[ny, nx]``.
        occupancy: float64 ``[ny, nx]``, in ``[0, 1]``.
        n_frames: number of frames averaged (over all runs).
        runs: run ids, in the order they were added.
    """

    grid: GridSpec
    mean_count: NDArray[np.float64]
    occupancy: NDArray[np.float64]
    n_frames: int
    runs: list[str] = field(default_factory=list)


class HeatmapAverager:
    """Accumulates sums of counts and of occupied frames, one run at a time."""

    def __init__(self) -> None:
        self.grid: GridSpec | None = None
        self._sum_count: NDArray[np.float64] | None = None
        self._sum_occ: NDArray[np.int64] | None = None
        self.n_frames = 0
        self.runs: list[str] = []

    def add(self, path: str | Path, t0: int | None = None, t1: int | None = None) -> None:
        """Add the frames with ``t0 <= t < t1`` of one run (all of them by default)."""
        f = HeatmapFile(path)
        if self.grid is None:
            self.grid = f.meta.grid
            self._sum_count = np.zeros(self.grid.n_cells, dtype=np.float64)
            self._sum_occ = np.zeros(self.grid.n_cells, dtype=np.int64)
        elif f.meta.grid != self.grid:
            raise HeatmapFormatError(
                f.path, f"grid {f.meta.grid} differs from the first run's grid {self.grid}"
            )
        assert self._sum_count is not None and self._sum_occ is not None
        times = f.meta.frame_times()
        lo = 0 if t0 is None else t0
        hi = f.meta.duration_s if t1 is None else t1
        self.n_frames += int(np.count_nonzero((times >= lo) & (times < hi)))
        n = self.grid.n_cells
        for _, cells, counts in f.iter_batches(lo, hi):
            self._sum_count += np.bincount(cells, weights=counts, minlength=n)
            self._sum_occ += np.bincount(cells, minlength=n)
        self.runs.append(f.meta.run_id)

    def result(self) -> AverageHeatmap:
        """The averages so far; raises ``ValueError`` if no frame was added."""
        if self.grid is None or self.n_frames == 0:
            raise ValueError("no frames to average: add at least one run with frames in range")
        assert self._sum_count is not None and self._sum_occ is not None
        return AverageHeatmap(
            grid=self.grid,
            mean_count=(self._sum_count / self.n_frames).reshape(self.grid.shape),
            occupancy=(self._sum_occ / self.n_frames).reshape(self.grid.shape),
            n_frames=self.n_frames,
            runs=list(self.runs),
        )


def average_heatmaps(
    paths: Iterable[str | Path], t0: int | None = None, t1: int | None = None
) -> AverageHeatmap:
    """Average the frames with ``t0 <= t < t1`` of every run in ``paths`` (same grid)."""
    acc = HeatmapAverager()
    for p in paths:
        acc.add(p, t0, t1)
    return acc.result()


def write_average(path: str | Path, avg: AverageHeatmap) -> None:
    """Write an average heatmap as Parquet (columns ``cell, mean_count, occupancy``), atomically."""
    table = pa.table(
        {
            "cell": pa.array(np.arange(avg.grid.n_cells, dtype=np.int32)),
            "mean_count": pa.array(avg.mean_count.reshape(-1)),
            "occupancy": pa.array(avg.occupancy.reshape(-1)),
        }
    )
    write_table(
        path, table, {"grid": avg.grid.to_dict(), "n_frames": avg.n_frames, "runs": avg.runs}
    )


def read_average(path: str | Path) -> AverageHeatmap:
    """Read what :func:`write_average` wrote."""
    table, meta = read_table(path, ["cell", "mean_count", "occupancy"])
    try:
        grid = GridSpec.from_dict(meta["grid"])
        return AverageHeatmap(
            grid=grid,
            mean_count=table.column("mean_count").to_numpy().reshape(grid.shape),
            occupancy=table.column("occupancy").to_numpy().reshape(grid.shape),
            n_frames=int(meta["n_frames"]),
            runs=list(meta["runs"]),
        )
    except (KeyError, TypeError, ValueError) as exc:
        raise HeatmapFormatError(path, f"not an average-heatmap file: {exc}") from exc
