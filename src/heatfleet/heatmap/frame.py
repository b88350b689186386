"""The heatmap data model: run metadata, per-cell static objects and timestamped count frames."""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from heatfleet.grid import GridSpec

SCHEMA_VERSION = 2
"""Version of the heatmap Parquet schema and metadata written for a run whose every cell was
observed (1: no temporary objects; 2: the metadata's ``temporary_objects`` says whether the
run's ``temporary.parquet`` lists them)."""
MASKED_SCHEMA_VERSION = 3
"""Version of a run that marks unobserved cells (the live loop's cameras): its file has the
``observed`` column. A file is written at the lowest version that describes it, so a reader of
version 2 still reads every fully observed run."""

OBJECT_KINDS = ("wall", "station", "coffee", "gate", "unknown")
"""Kinds of static objects a cell can list (``unknown``: a name without a known kind)."""

REAL_LAYOUT_PREFIX = "real:"
"""How a real scene's layout id starts (``real:<scene>``): runs of imported detections, whose
layout is no factory of heatfleet's."""


@dataclass(frozen=True)
class HeatmapMeta:
    """What a heatmap run is: the metadata stored with every ``heatmaps.parquet``.

    Frames lie at ``t = k * period_s`` for ``k = 0 … n_frames-1``, with
    ``period_s = 1 / frame_rate_hz`` a whole number of seconds (1 Hz in simulations).
    """

    grid: GridSpec
    run_id: str
    layout_id: str
    duration_s: int
    n_workers: int = 0
    seed: int = 0
    frame_rate_hz: float = 1.0
    human_radius_m: float = 0.3
    source: Mapping[str, Any] = field(default_factory=dict)
    temporary_objects: bool = False
    """Whether the run recorded temporary objects (carts, pallets): its ``temporary.parquet``
    lists them (perhaps none); without it, none stood."""
    schema_version: int = SCHEMA_VERSION

    def __post_init__(self) -> None:
        if self.duration_s < 0:
            raise ValueError(f"duration_s must be >= 0, got {self.duration_s}")
        if not (self.frame_rate_hz > 0):
            raise ValueError(f"frame_rate_hz must be > 0, got {self.frame_rate_hz}")
        period = 1.0 / self.frame_rate_hz
        if abs(period - round(period)) > 1e-9:
            raise ValueError(
                f"frame_rate_hz must give a whole-second frame period (1, 0.5, 0.25 … Hz), "
                f"got {self.frame_rate_hz}"
            )
        if not (self.human_radius_m > 0):
            raise ValueError(f"human_radius_m must be > 0, got {self.human_radius_m}")

    @property
    def period_s(self) -> int:
        """Seconds between consecutive frames."""
        return round(1.0 / self.frame_rate_hz)

    @property
    def n_frames(self) -> int:
        """Number of frames in the run (zero frames included)."""
        return math.ceil(self.duration_s / self.period_s)

    def frame_times(self) -> NDArray[np.int64]:
        """Timestamps of all frames, shape ``[n_frames]``."""
        return np.arange(self.n_frames, dtype=np.int64) * self.period_s

    def to_dict(self) -> dict[str, Any]:
        """JSON-friendly form (the Parquet ``heatfleet`` metadata)."""
        return {
            "schema_version": self.schema_version,
            "grid": self.grid.to_dict(),
            "run_id": self.run_id,
            "layout_id": self.layout_id,
            "n_workers": self.n_workers,
            "seed": self.seed,
            "duration_s": self.duration_s,
            "frame_rate_hz": self.frame_rate_hz,
            "human_radius_m": self.human_radius_m,
            "source": dict(self.source),
            "temporary_objects": self.temporary_objects,
        }

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> HeatmapMeta:
        """Inverse of :meth:`to_dict`; raises ``KeyError``/``ValueError`` on a bad mapping."""
        required = ("grid", "run_id", "layout_id", "duration_s")
        missing = [k for k in required if k not in data]
        if missing:
            raise KeyError(f"metadata lacks {', '.join(missing)}")
        version = int(data.get("schema_version", SCHEMA_VERSION))
        if version > MASKED_SCHEMA_VERSION:
            raise ValueError(
                f"schema_version {version} is newer than this heatfleet reads "
                f"({MASKED_SCHEMA_VERSION})"
            )
        return cls(
            grid=GridSpec.from_dict(data["grid"]),
            run_id=str(data["run_id"]),
            layout_id=str(data["layout_id"]),
            duration_s=int(data["duration_s"]),
            n_workers=int(data.get("n_workers", 0)),
            seed=int(data.get("seed", 0)),
            frame_rate_hz=float(data.get("frame_rate_hz", 1.0)),
            human_radius_m=float(data.get("human_radius_m", 0.3)),
            source=dict(data.get("source", {})),
            temporary_objects=_temporary_flag(data, version),
            schema_version=version,
        )


def _temporary_flag(data: Mapping[str, Any], version: int) -> bool:
    """The metadata's ``temporary_objects`` (schema 2 on; False before)."""
    flag = data.get("temporary_objects", False) if version >= 2 else False
    if not isinstance(flag, bool):
        raise ValueError(f"temporary_objects must be true or false, got {flag!r}")
    return flag


@dataclass(frozen=True)
class CellObject:
    """One static object listed in one cell (a row of ``objects.parquet``)."""

    cell: int
    name: str
    kind: str = "unknown"
    station_type: int = 0
    """Working-station type 1–8; 0 for anything that is not a station."""


@dataclass(frozen=True)
class CellObjects:
    """The static objects of a layout, listed per cell, in listing order within each cell."""

    n_cells: int
    rows: tuple[CellObject, ...]

    def __post_init__(self) -> None:
        for r in self.rows:
            if r.kind not in OBJECT_KINDS:
                raise ValueError(f"object {r.name!r} has kind {r.kind!r}; expected {OBJECT_KINDS}")
            if not 0 <= r.cell < self.n_cells:
                raise ValueError(
                    f"object {r.name!r} lists cell {r.cell} outside 0..{self.n_cells - 1}"
                )
        object.__setattr__(self, "rows", tuple(sorted(self.rows, key=lambda r: r.cell)))

    @classmethod
    def from_names(
        cls,
        n_cells: int,
        names_by_cell: Mapping[int, Iterable[str]],
        kinds: Mapping[str, tuple[str, int]] | None = None,
    ) -> CellObjects:
        """Build from ``{cell: [name, …]}``; ``kinds`` maps a name to ``(kind, station_type)``."""
        kinds = kinds or {}
        rows = [
            CellObject(cell, name, *kinds.get(name, ("unknown", 0)))
            for cell in sorted(names_by_cell)
            for name in names_by_cell[cell]
        ]
        return cls(n_cells, tuple(rows))

    def names_by_cell(self) -> dict[int, list[str]]:
        """``{cell: [name, …]}`` for the cells that list at least one object."""
        out: dict[int, list[str]] = {}
        for r in self.rows:
            out.setdefault(r.cell, []).append(r.name)
        return out

    def kinds(self) -> dict[str, tuple[str, int]]:
        """``{name: (kind, station_type)}`` of every object."""
        return {r.name: (r.kind, r.station_type) for r in self.rows}

    def mask(self, kind: str) -> NDArray[np.bool_]:
        """Flat boolean mask ``[n_cells]`` of the cells listing an object of ``kind``."""
        m = np.zeros(self.n_cells, dtype=bool)
        m[[r.cell for r in self.rows if r.kind == kind]] = True
        return m


@dataclass
class Frame:
    """One heatmap: how many humans overlap each cell at time ``t``.

    Attributes:
        t: seconds since the run started.
        counts: uint16 array ``[ny, nx]``, row 0 at the bottom.
        objects: the static objects per cell (shared by all frames of a layout), if known.
    """

    t: int
    counts: NDArray[np.uint16]
    objects: CellObjects | None = None
