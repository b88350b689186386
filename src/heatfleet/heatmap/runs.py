"""Recorded runs on disk: a run folder's ``heatmaps.parquet`` and what its metadata says."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from heatfleet.heatmap.parquet import HEATMAPS_FILE, HeatmapFile


@dataclass(frozen=True)
class RecordedRun:
    """One recorded run on disk: where its ``heatmaps.parquet`` is and what it recorded (its
    frames, in memory: :class:`heatfleet.rl.scenario.RunFrames`)."""

    path: Path
    layout_id: str
    n_workers: int
    seed: int

    @classmethod
    def read(cls, path: str | Path) -> RecordedRun:
        """The run at ``path`` (a ``heatmaps.parquet``), from its metadata."""
        meta = HeatmapFile(path).meta
        return cls(Path(path), meta.layout_id, meta.n_workers, meta.seed)


def find_runs(folder: str | Path) -> list[RecordedRun]:
    """Every ``heatmaps.parquet`` under ``folder`` (sorted by path), with its run metadata."""
    return [RecordedRun.read(path) for path in sorted(Path(folder).rglob(HEATMAPS_FILE))]
