"""Recorders: what the simulation core calls to log (the core itself writes no files).

:class:`Recorder` is the interface; :class:`HeatmapRecorder` streams 1 Hz heatmaps to the
Parquet format, :class:`TrajectoryRecorder` and :class:`UsageRecorder` collect trajectories and
the equipment-usage log (STAR's station log) and write them as Parquet when closed.
"""

from __future__ import annotations

from pathlib import Path
from typing import Protocol

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
from numpy.typing import NDArray

from heatfleet.grid import GridSpec, disk_cells
from heatfleet.heatmap.frame import HeatmapMeta
from heatfleet.heatmap.parquet import HeatmapWriter, arrow_table
from heatfleet.io import atomic_path

USAGE_SCHEMA = pa.schema(
    [
        ("worker", pa.int32()),
        ("station", pa.string()),
        ("arrive", pa.float32()),
        ("start", pa.float32()),
        ("end", pa.float32()),
    ]
)
"""``usage.parquet``: one row per station visit (seconds)."""


class Recorder(Protocol):
    """What the simulation calls. Positions ``[N, 2]``, states ``[N]`` (codes of
    :data:`heatfleet.sim.simulation.STATES`), ``active`` ``[N]``."""

    failed: bool
    """Set when the run failed: :meth:`close` then finishes no file."""

    def frame(
        self, t: int, pos: NDArray[np.float64], active: NDArray[np.bool_], states: NDArray[np.int8]
    ) -> None:
        """Called once per recorded second."""

    def visit(self, worker: int, station: str, arrive: float, start: float, end: float) -> None:
        """Called when a worker leaves a station or coffee machine."""

    def close(self) -> None:
        """Called once at the end of the run (successful or not: check ``failed``)."""


class HeatmapRecorder:
    """1 Hz heatmaps by exact disk overlap, streamed to ``heatmaps.parquet``."""

    def __init__(self, path: str | Path, meta: HeatmapMeta, radius: float):
        self.meta = meta
        self.radius = radius
        self._writer = HeatmapWriter(path, meta)
        self._writer.__enter__()
        self.failed = False

    def frame(
        self, t: int, pos: NDArray[np.float64], active: NDArray[np.bool_], states: NDArray[np.int8]
    ) -> None:
        """Count the active workers' disks on the heatmap grid."""
        p = pos[active]
        grid: GridSpec = self.meta.grid
        _, cells = disk_cells(grid, p[:, 0], p[:, 1], self.radius)
        if cells.size:
            uniq, counts = np.unique(cells, return_counts=True)
        else:
            uniq = counts = np.zeros(0, dtype=np.int64)
        self._writer.write_sparse(t, uniq, counts)

    def visit(self, worker: int, station: str, arrive: float, start: float, end: float) -> None:
        """Heatmaps log no visits."""

    def close(self) -> None:
        """Finish the file (or discard it when the run failed)."""
        exc = RuntimeError("simulation failed") if self.failed else None
        self._writer.__exit__(type(exc) if exc else None, exc, None)


class TrajectoryRecorder:
    """Per-second positions: ``t:int32, worker:int32, x:float32, y:float32, state:int8``."""

    def __init__(self, path: str | Path):
        self.path = Path(path)
        self._rows: list[tuple[NDArray[np.generic], ...]] = []
        self.failed = False

    def frame(
        self, t: int, pos: NDArray[np.float64], active: NDArray[np.bool_], states: NDArray[np.int8]
    ) -> None:
        """Keep the active workers' positions."""
        ids = np.flatnonzero(active)
        self._rows.append(
            (
                np.full(ids.size, t, np.int32),
                ids.astype(np.int32),
                pos[ids, 0].astype(np.float32),
                pos[ids, 1].astype(np.float32),
                states[ids],
            )
        )

    def visit(self, worker: int, station: str, arrive: float, start: float, end: float) -> None:
        """Trajectories log no visits."""

    def close(self) -> None:
        """Write the Parquet file atomically."""
        if self.failed:
            return
        cols = (
            [
                np.concatenate(c) if self._rows else np.zeros(0)
                for c in zip(*self._rows, strict=True)
            ]
            if self._rows
            else [
                np.zeros(0, np.int32),
                np.zeros(0, np.int32),
                np.zeros(0, np.float32),
                np.zeros(0, np.float32),
                np.zeros(0, np.int8),
            ]
        )
        table = pa.table(dict(zip(["t", "worker", "x", "y", "state"], cols, strict=True)))
        with atomic_path(self.path) as tmp:
            pq.write_table(table, tmp, compression="zstd")


class UsageRecorder:
    """The equipment-usage log: ``worker, station, arrive, start, end`` (seconds)."""

    def __init__(self, path: str | Path | None = None):
        self.path = None if path is None else Path(path)
        self.rows: list[tuple[int, str, float, float, float]] = []
        self.failed = False

    def frame(
        self, t: int, pos: NDArray[np.float64], active: NDArray[np.bool_], states: NDArray[np.int8]
    ) -> None:
        """Usage logs no frames."""

    def visit(self, worker: int, station: str, arrive: float, start: float, end: float) -> None:
        """Keep one visit."""
        self.rows.append((worker, station, arrive, start, end))

    def close(self) -> None:
        """Write the Parquet file atomically when a path was given."""
        if self.failed or self.path is None:
            return
        w, s, a, b, e = (
            (list(c) for c in zip(*self.rows, strict=True)) if self.rows else ([], [], [], [], [])
        )
        table = arrow_table(
            {"worker": w, "station": s, "arrive": a, "start": b, "end": e}, USAGE_SCHEMA
        )
        with atomic_path(self.path) as tmp:
            pq.write_table(table, tmp, compression="zstd")


class Recorders:
    """Several recorders behind one."""

    def __init__(self, *recorders: Recorder):
        self.recorders = recorders
        self.failed = False

    def frame(
        self, t: int, pos: NDArray[np.float64], active: NDArray[np.bool_], states: NDArray[np.int8]
    ) -> None:
        """Pass on."""
        for r in self.recorders:
            r.frame(t, pos, active, states)

    def visit(self, worker: int, station: str, arrive: float, start: float, end: float) -> None:
        """Pass on."""
        for r in self.recorders:
            r.visit(worker, station, arrive, start, end)

    def fail(self) -> None:
        """Mark every recorder failed (no file is finished)."""
        self.failed = True
        for r in self.recorders:
            r.failed = True

    def close(self) -> None:
        """Close every recorder."""
        for r in self.recorders:
            r.close()
