"""Detections → heatmaps: the camera / video-analytics entry point (STAR §2, T5.3 VCA output).

Input: timestamped world positions of people, optionally with a track id, in one of three
formats:

- ``csv``: a header with columns ``t,x,y`` and optionally ``id`` (``t`` in seconds).
- ``eth-obsmat``: the original ETH/BIWI ``obsmat.txt`` (8 whitespace-separated columns
  ``frame ped pos_x pos_z pos_y v_x v_z v_y``; ground position = columns 3 and 5).
- ``eth-ucy``: the 4-column tab-separated ``frame ped x y`` files of Social GAN / Trajectron++.

For the two ETH/UCY formats the time of a row is ``frame * frame_period`` with ``frame_period``
the seconds per frame number, which the caller must state: the formats do not carry it, and the
files differ (ETH ``obsmat.txt``: 6 frames per 0.4 s; hotel and UCY: 10 frames per 0.4 s;
``biwi_eth.txt``: 10 frames per 0.667 s).

**Resampling rule (to 1 Hz).** The run starts at ``t0 = floor(min t)``; frame ``s`` is the
instant ``t0 + s``. A tracked person (rows with an id) is placed at every whole second between
its first and last detection by linear interpolation between the detections around it, and not
outside them (no extrapolation); a gap longer than ``max_gap_s`` between two detections of one
track is not bridged. Rows without an id cannot be interpolated: they must lie on whole seconds
and each one counts once in its second. Each placed person is a disk of ``radius`` counted in
every cell it overlaps (:func:`heatfleet.grid.count_disks` semantics).
"""

from __future__ import annotations

import csv
import itertools
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Literal

import numpy as np
from numpy.typing import NDArray

from heatfleet.errors import HeatmapFormatError
from heatfleet.grid import GridSpec, disk_cells
from heatfleet.heatmap.frame import REAL_LAYOUT_PREFIX, HeatmapMeta
from heatfleet.heatmap.parquet import HeatmapWriter

DetectionFormat = Literal["csv", "eth-obsmat", "eth-ucy"]
FORMATS: tuple[str, ...] = ("csv", "eth-obsmat", "eth-ucy")


@dataclass(frozen=True)
class Detections:
    """Detections of people: times (s), world positions (m), optional track ids.

    Attributes:
        t, x, y: float64 arrays ``[N]``.
        track: int64 array ``[N]``, or ``None`` when the source has no ids.
        source: the file they came from.
        format: the input format.
    """

    t: NDArray[np.float64]
    x: NDArray[np.float64]
    y: NDArray[np.float64]
    track: NDArray[np.int64] | None
    source: str
    format: str


def _number(source: Path, line: int, name: str, text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise HeatmapFormatError(source, f"{name} is not a number: {text!r}", line) from None
    if not math.isfinite(value):
        raise HeatmapFormatError(source, f"{name} is {text!r}; expected a finite number", line)
    return value


def _track_id(source: Path, line: int, text: str) -> int:
    value = _number(source, line, "id", text)
    if value != int(value):
        raise HeatmapFormatError(source, f"id must be a whole number, got {text!r}", line)
    return int(value)


def _read_csv(path: Path) -> Detections:
    with path.open(newline="", encoding="utf-8") as fh:
        reader = csv.reader(fh)
        header = next(reader, None)
        if header is None:
            raise HeatmapFormatError(path, "empty file; expected a header 't,x,y[,id]'", 1)
        cols = [h.strip().lower() for h in header]
        missing = [c for c in ("t", "x", "y") if c not in cols]
        if missing:
            raise HeatmapFormatError(
                path, f"header lacks column(s) {', '.join(missing)}; expected 't,x,y[,id]'", 1
            )
        it, ix, iy = cols.index("t"), cols.index("x"), cols.index("y")
        iid = cols.index("id") if "id" in cols else None
        t, x, y, ids = [], [], [], []
        for row in reader:
            line = reader.line_num
            if not any(cell.strip() for cell in row):
                continue
            if len(row) != len(cols):
                raise HeatmapFormatError(
                    path, f"expected {len(cols)} fields like the header, got {len(row)}", line
                )
            t.append(_number(path, line, "t", row[it]))
            x.append(_number(path, line, "x", row[ix]))
            y.append(_number(path, line, "y", row[iy]))
            if iid is not None:
                ids.append(_track_id(path, line, row[iid]))
    track = np.asarray(ids, dtype=np.int64) if iid is not None else None
    return Detections(np.asarray(t), np.asarray(x), np.asarray(y), track, str(path), "csv")


def _read_columns(
    path: Path, n_cols: int, cols: tuple[int, int, int, int], frame_period: float, fmt: str
) -> Detections:
    frame, ped, x, y = [], [], [], []
    with path.open(encoding="utf-8") as fh:
        for line_no, line in enumerate(fh, start=1):
            fields = line.split()
            if not fields:
                continue
            if len(fields) != n_cols:
                raise HeatmapFormatError(
                    path, f"expected {n_cols} columns for format {fmt}, got {len(fields)}", line_no
                )
            frame.append(_number(path, line_no, "frame", fields[cols[0]]))
            ped.append(_track_id(path, line_no, fields[cols[1]]))
            x.append(_number(path, line_no, "x", fields[cols[2]]))
            y.append(_number(path, line_no, "y", fields[cols[3]]))
    t = np.asarray(frame, dtype=np.float64) * frame_period
    return Detections(
        t, np.asarray(x), np.asarray(y), np.asarray(ped, dtype=np.int64), str(path), fmt
    )


def read_detections(
    path: str | Path, fmt: DetectionFormat, frame_period: float | None = None
) -> Detections:
    """Read a detections file.

    Args:
        path: the file.
        fmt: ``csv``, ``eth-obsmat`` or ``eth-ucy``.
        frame_period: seconds per frame number; required for ``eth-obsmat`` and ``eth-ucy``.

    Raises:
        HeatmapFormatError: with file and line for a missing header column, a wrong number of
            fields, a non-numeric or NaN field, or no detections at all.
    """
    path = Path(path)
    if not path.is_file():
        raise HeatmapFormatError(path, "no such detections file")
    if fmt not in FORMATS:
        raise HeatmapFormatError(path, f"unknown format {fmt!r}; expected one of {FORMATS}")
    if fmt == "csv":
        det = _read_csv(path)
    else:
        if frame_period is None or not frame_period > 0:
            raise HeatmapFormatError(
                path,
                f"format {fmt} needs a frame period > 0 (seconds per frame number; ETH obsmat: "
                "0.4/6, hotel and UCY: 0.04, biwi_eth.txt: 0.4/6), got "
                f"{frame_period}",
            )
        if fmt == "eth-obsmat":
            det = _read_columns(path, 8, (0, 1, 2, 4), frame_period, fmt)
        else:
            det = _read_columns(path, 4, (0, 1, 2, 3), frame_period, fmt)
    if det.t.size == 0:
        raise HeatmapFormatError(path, "no detections in file")
    return det


def resample_to_seconds(
    det: Detections, max_gap_s: float = 2.0
) -> tuple[int, NDArray[np.int64], NDArray[np.float64], NDArray[np.float64]]:
    """Positions of people at whole seconds, by the module's resampling rule.

    Returns:
        ``(t0, s, x, y)``: the run's start second ``t0`` and, per placed person, the frame
        index ``s`` (``t0 + s`` seconds) and position; arrays ``[M]`` sorted by ``s``.
    """
    t0 = math.floor(float(det.t.min()) + 1e-9)
    out_s, out_x, out_y = [], [], []
    if det.track is None:
        whole = np.round(det.t)
        off = np.abs(det.t - whole) > 1e-6
        if off.any():
            k = int(np.argmax(off))
            raise HeatmapFormatError(
                det.source,
                f"detection {k + 1} at t={det.t[k]} is not on a whole second; without track ids "
                "detections cannot be interpolated (add an 'id' column)",
            )
        out_s.append(whole.astype(np.int64) - t0)
        out_x.append(det.x)
        out_y.append(det.y)
    else:
        order = np.lexsort((det.t, det.track))
        tr, tt, xx, yy = det.track[order], det.t[order], det.x[order], det.y[order]
        starts = np.flatnonzero(np.r_[True, tr[1:] != tr[:-1]])
        ends = np.r_[starts[1:], tr.size]
        for a, b in zip(starts, ends, strict=True):
            ts, xs, ys = tt[a:b], xx[a:b], yy[a:b]
            if np.any(np.diff(ts) <= 0):
                raise HeatmapFormatError(
                    det.source, f"track {tr[a]} has two detections at the same time"
                )
            secs = np.arange(math.ceil(ts[0] - 1e-9), math.floor(ts[-1] + 1e-9) + 1)
            if secs.size == 0:
                continue
            # Drop seconds that fall inside a gap longer than max_gap_s.
            nxt = np.searchsorted(ts, secs - 1e-9, side="left")
            prv = np.clip(nxt - 1, 0, ts.size - 1)
            nxt = np.clip(nxt, 0, ts.size - 1)
            exact = np.abs(ts[nxt] - secs) <= 1e-9
            bridged = (ts[nxt] - ts[prv]) <= max_gap_s + 1e-9
            keep = exact | bridged
            secs = secs[keep]
            out_s.append(secs.astype(np.int64) - t0)
            out_x.append(np.interp(secs, ts, xs))
            out_y.append(np.interp(secs, ts, ys))
    s = np.concatenate(out_s) if out_s else np.zeros(0, dtype=np.int64)
    x = np.concatenate(out_x) if out_x else np.zeros(0)
    y = np.concatenate(out_y) if out_y else np.zeros(0)
    order = np.argsort(s, kind="stable")
    return t0, s[order], x[order], y[order]


def fit_grid(det: Detections, cell: float, radius: float) -> GridSpec:
    """The smallest ``cell``-aligned grid covering every detection's disk."""
    return GridSpec.covering(
        float(det.x.min()) - radius,
        float(det.y.min()) - radius,
        float(det.x.max()) + radius,
        float(det.y.max()) + radius,
        cell,
    )


def detections_to_heatmaps(
    det: Detections,
    out: str | Path,
    cell: float = 1.0,
    radius: float = 0.3,
    grid: GridSpec | None = None,
    max_gap_s: float = 2.0,
    run_id: str | None = None,
    layout_id: str | None = None,
) -> HeatmapMeta:
    """Turn detections into a 1 Hz heatmap run written to ``out`` (``heatmaps.parquet``).

    Args:
        det: the detections.
        out: destination Parquet file (written atomically).
        cell: cell size in metres when the grid is fitted.
        radius: body radius of a person (m).
        grid: the grid to use; fitted to the detections when ``None``.
        max_gap_s: longest gap between two detections of a track that is interpolated.
        run_id, layout_id: ids for the metadata (default: the file's stem, ``real:<folder>``).

    Returns:
        The run metadata written.
    """
    grid = grid or fit_grid(det, cell, radius)
    t0, s, x, y = resample_to_seconds(det, max_gap_s)
    duration = int(s.max()) + 1 if s.size else 1
    n = grid.n_cells
    person, cells = disk_cells(grid, x, y, radius)
    keys = s[person] * n + cells
    uniq, counts = np.unique(keys, return_counts=True)
    src = Path(det.source)
    meta = HeatmapMeta(
        grid=grid,
        run_id=run_id or src.stem,
        layout_id=layout_id or f"{REAL_LAYOUT_PREFIX}{src.parent.name}",
        duration_s=duration,
        n_workers=int(np.unique(det.track).size) if det.track is not None else 0,
        seed=0,
        frame_rate_hz=1.0,
        human_radius_m=radius,
        source={
            "format": det.format,
            "file": src.name,
            "t0_s": t0,
            "n_detections": int(det.t.size),
            "n_placed": int(s.size),
            "n_placed_outside_grid": int(s.size - np.unique(person).size),
            "max_gap_s": max_gap_s,
        },
    )
    frame_of = uniq // n
    bounds: NDArray[np.intp] | list[int] = (
        np.flatnonzero(np.r_[True, frame_of[1:] != frame_of[:-1], True]) if uniq.size else []
    )
    with HeatmapWriter(out, meta) as w:
        for a, b in itertools.pairwise(bounds):
            w.write_sparse(int(frame_of[a]), uniq[a:b] % n, counts[a:b])
    return meta
