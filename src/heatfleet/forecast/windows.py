"""Windows of heatmap runs for forecasting: q past frames → p future frames.

Frames are kept as dense uint8 arrays ``[T, C]`` (counts clipped at 255), one per run, saved as
``.npy`` so datasets larger than memory are opened memory-mapped. Splits go by whole run
(:class:`heatfleet.forecast.data.SplitRule`; overlapping windows of one run would leak).
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from heatfleet.errors import HeatmapFormatError
from heatfleet.grid import GridSpec
from heatfleet.heatmap.parquet import HeatmapFile


def dense_frames(
    run: str | Path, cache: str | Path | None = None
) -> tuple[GridSpec, NDArray[np.uint8]]:
    """A run's frames ``[T, C]`` as uint8 (memory-mapped from ``cache`` when given, written there
    on first use)."""
    f = HeatmapFile(run)
    if cache is not None and Path(cache).is_file():
        return f.meta.grid, np.load(cache, mmap_mode="r")
    frames = np.minimum(f.to_dense().reshape(f.meta.n_frames, -1), 255).astype(np.uint8)
    if cache is not None:
        from heatfleet.io import atomic_path

        with atomic_path(cache, suffix=".npy") as tmp, open(tmp, "wb") as fh:
            np.save(fh, frames)
        return f.meta.grid, np.load(cache, mmap_mode="r")
    return f.meta.grid, frames


def _cache_name(path: str | Path) -> str:
    """A file name unique to a run's resolved path."""
    return hashlib.sha1(str(Path(path).resolve()).encode()).hexdigest()[:16]


@dataclass
class Windows:
    """All (run, start) windows of a set of runs on one grid.

    Attributes:
        grid: the shared grid.
        runs: frames ``[T_r, C]`` per run.
        q, p: history and horizon lengths.
        index: ``[W, 2]`` rows ``(run, t)``: history ``t-q..t-1``, targets ``t..t+p-1``.
    """

    grid: GridSpec
    runs: list[NDArray[np.uint8]]
    q: int
    p: int
    index: NDArray[np.int64]

    @classmethod
    def from_runs(
        cls,
        paths: list[str | Path],
        q: int = 5,
        p: int = 40,
        stride: int = 1,
        cache_dir: str | Path | None = None,
    ) -> Windows:
        """Windows over ``paths``; every run must share the first run's grid.

        With ``cache_dir``, each run's dense frames are saved there once (named by its path) and
        memory-mapped, so a dataset larger than memory stays on disk.

        Raises:
            HeatmapFormatError: naming the run with another grid, or one too short for q + p.
        """
        grid = None
        runs = []
        for path in paths:
            cache = None if cache_dir is None else Path(cache_dir) / f"{_cache_name(path)}.npy"
            g, frames = dense_frames(path, cache)
            if grid is None:
                grid = g
            elif g != grid:
                raise HeatmapFormatError(
                    path,
                    f"grid {g} differs from the first run's {grid}; one dataset needs one grid",
                )
            if frames.shape[0] < q + p:
                raise HeatmapFormatError(
                    path, f"{frames.shape[0]} frames are too few for q + p = {q + p}"
                )
            runs.append(frames)
        if grid is None:
            raise ValueError("no runs given")
        return cls.from_arrays(grid, runs, q, p, stride)

    @classmethod
    def from_arrays(
        cls, grid: GridSpec, runs: list[NDArray[np.uint8]], q: int = 5, p: int = 40, stride: int = 1
    ) -> Windows:
        """Windows over frames ``[T_r, C]`` already in memory (or memory-mapped)."""
        if q < 1 or p < 1 or stride < 1:
            raise ValueError(f"q, p and stride must be >= 1, got {q}, {p}, {stride}")
        index = []
        for r, frames in enumerate(runs):
            if frames.shape != (frames.shape[0], grid.n_cells) or frames.shape[0] < q + p:
                raise ValueError(
                    f"run {r}: frames {frames.shape} must be [T >= {q + p}, {grid.n_cells}]"
                )
            starts = np.arange(q, frames.shape[0] - p + 1, stride)
            index.append(np.c_[np.full(starts.size, r), starts])
        if not runs:
            raise ValueError("no runs given")
        return cls(grid, runs, q, p, np.concatenate(index).astype(np.int64))

    def __len__(self) -> int:
        return int(self.index.shape[0])

    def batch(self, rows: NDArray[np.integer]) -> tuple[NDArray[np.uint8], NDArray[np.uint8]]:
        """History ``[B, q, C]`` and targets ``[B, p, C]`` of window rows."""
        hist = np.stack([self.runs[r][t - self.q : t] for r, t in self.index[rows]])
        targ = np.stack([self.runs[r][t : t + self.p] for r, t in self.index[rows]])
        return hist, targ

    def never_occupied(self) -> NDArray[np.bool_]:
        """``[C]`` True for cells that no run ever occupied (STAR omits these nodes)."""
        seen = np.zeros(self.grid.n_cells, dtype=bool)
        for frames in self.runs:
            seen |= np.asarray(frames).max(axis=0) > 0
        return ~seen
