"""The live frames to Parquet: rotated segment files, each written atomically.

A recording folder holds ``heatmaps-<t0>.parquet`` files (``t0`` the first second, ten digits):
masked heatmap runs (schema version 3, unobserved cells marked) of at most ``segment_s``
frames, their frame times relative to ``t0`` (metadata ``source.t0_s``). A segment is written
when its last second has closed (or when the service stops), through a temporary file renamed
into place: a crash while writing leaves every earlier segment whole and no partial file under
a segment's name; a restarted service resumes after the last second on disk, so no frame is
written twice. :func:`export_run` joins the segments into one run the DAG can read.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from heatfleet.errors import InputError
from heatfleet.grid import GridSpec
from heatfleet.heatmap.frame import HeatmapMeta
from heatfleet.heatmap.parquet import HeatmapFile, HeatmapWriter
from heatfleet.serve.assembly import LiveFrame

SEGMENT_GLOB = "heatmaps-*.parquet"


def segment_name(t0: int) -> str:
    """The file name of the segment starting at second ``t0``."""
    return f"heatmaps-{t0:010d}.parquet"


def segments(folder: Path) -> list[Path]:
    """The recording's segment files in time order."""
    return sorted(folder.glob(SEGMENT_GLOB))


def _segment_span(path: Path) -> tuple[int, int]:
    """``(t0, t1)``: the absolute seconds a segment covers, ``[t0, t1)``."""
    meta = HeatmapFile(path).meta
    t0 = int(meta.source.get("t0_s", -1))
    if t0 < 0 or path.name != segment_name(t0):
        raise InputError(path, f"not a live segment (its metadata says t0_s={t0})")
    return t0, t0 + meta.duration_s


class FrameRecorder:
    """Writes live frames into segments of a recording folder (see the module docstring).

    Args:
        folder: the recording folder (created if missing).
        grid: the frames' grid.
        layout_id: the layout served.
        segment_s: seconds per segment.
        human_radius_m: the body radius frames were counted with.
    """

    def __init__(
        self,
        folder: str | Path,
        grid: GridSpec,
        layout_id: str,
        segment_s: int,
        human_radius_m: float,
    ) -> None:
        self.folder = Path(folder)
        self.folder.mkdir(parents=True, exist_ok=True)
        for stale in self.folder.glob(".heatmaps-*.tmp"):  # a write cut short by a crash
            stale.unlink()
        self.grid, self.layout_id = grid, layout_id
        self.segment_s, self.radius = segment_s, human_radius_m
        done = segments(self.folder)
        self.last_t: int | None = _segment_span(done[-1])[1] - 1 if done else None
        """The last second on disk (None: nothing recorded yet)."""
        self.written = len(done)
        self._frames: list[LiveFrame] = []

    def add(self, frame: LiveFrame) -> Path | None:
        """Buffer ``frame`` (seconds must follow the last one); write the segment it completes.

        Returns:
            The segment written, if any.

        Raises:
            ValueError: a second at or before the last one recorded or buffered.
        """
        last = self._frames[-1].t if self._frames else self.last_t
        if last is not None and frame.t <= last:
            raise ValueError(f"frame {frame.t} after {last}: seconds must increase")
        if self._frames and frame.t // self.segment_s != self._frames[0].t // self.segment_s:
            self.flush()
        self._frames.append(frame)
        if (frame.t + 1) % self.segment_s == 0:
            return self.flush()
        return None

    def flush(self) -> Path | None:
        """Write the buffered frames as one segment (nothing when none are buffered)."""
        if not self._frames:
            return None
        t0, t1 = self._frames[0].t, self._frames[-1].t + 1
        meta = HeatmapMeta(
            grid=self.grid,
            run_id=f"live-{t0}",
            layout_id=self.layout_id,
            duration_s=t1 - t0,
            human_radius_m=self.radius,
            source={"format": "live", "t0_s": t0},
        )
        path = self.folder / segment_name(t0)
        with HeatmapWriter(path, meta, masked=True) as w:
            for f in self._frames:
                w.write(f.t - t0, f.counts, f.unobserved)
        self.last_t, self._frames = t1 - 1, []
        self.written += 1
        return path


def export_run(folder: str | Path, out: str | Path, run_id: str | None = None) -> HeatmapMeta:
    """Join a recording's segments into one masked run at ``out`` (frame 0 the first
    segment's first second; seconds between segments, when the service was down, are wholly
    unobserved).

    Raises:
        InputError: naming the folder when it holds no segment, or a segment that overlaps
            the one before or lies on another grid.
    """
    folder = Path(folder)
    files = segments(folder)
    if not files:
        raise InputError(folder, f"no live segments ({SEGMENT_GLOB}) to export")
    spans = [_segment_span(p) for p in files]
    first = HeatmapFile(files[0]).meta
    for p, (a, _), (_, b) in zip(files[1:], spans[1:], spans[:-1], strict=True):
        if a < b:
            raise InputError(p, f"overlaps the segment before (starts at {a}, that one ends {b})")
        if HeatmapFile(p).meta.grid != first.grid:
            raise InputError(p, "lies on another grid than the first segment")
    t0, t1 = spans[0][0], spans[-1][1]
    meta = HeatmapMeta(
        grid=first.grid,
        run_id=run_id or f"live-{t0}-{t1}",
        layout_id=first.layout_id,
        duration_s=t1 - t0,
        human_radius_m=first.human_radius_m,
        source={"format": "live", "t0_s": t0, "segments": len(files)},
    )
    blind_all: NDArray[np.bool_] = np.ones(first.grid.shape, dtype=bool)
    with HeatmapWriter(out, meta, masked=True) as w:
        t = t0
        for p, (a, b) in zip(files, spans, strict=True):
            for gap in range(t, a):
                w.write(gap - t0, np.zeros(first.grid.shape, np.uint16), blind_all)
            f = HeatmapFile(p)
            blind = f.unobserved()
            for (k, counts), mask in zip(f.iter_frames(), blind, strict=True):
                w.write(a + k - t0, counts, mask)
            t = b
    return w.meta
