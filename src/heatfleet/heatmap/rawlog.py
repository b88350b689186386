"""STAR's raw heatmap log (STAR D5.8 Figure 5): one text file per frame.

Line ``k+1`` of a frame file describes cell ``k`` as ``<count>[ <object name>…]``, cells from the
bottom-left to the top-right (flat index order), LF line endings, a final newline. A raw-log
*folder* holds one file per frame named ``heatmap_<t>.txt`` (``t``: whole seconds since the run
started, zero-padded to six digits when written) and a ``meta.json`` with the run metadata (grid,
ids, duration) and the kinds of the named objects; STAR's own logs lack ``meta.json``, so
readers also take the metadata from the caller.
"""

from __future__ import annotations

import itertools
import json
import re
from collections.abc import Iterator, Sequence
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from heatfleet.errors import HeatmapFormatError
from heatfleet.heatmap.frame import CellObjects, Frame, HeatmapMeta
from heatfleet.io import atomic_dir

FRAME_NAME = re.compile(r"^heatmap_(\d+)\.txt$")
META_FILE = "meta.json"
MAX_COUNT = np.iinfo(np.uint16).max


def frame_file_name(t: int) -> str:
    """File name of the frame at time ``t`` in a raw-log folder."""
    return f"heatmap_{int(t):06d}.txt"


def format_frame(counts: NDArray[np.integer], objects: CellObjects | None = None) -> str:
    """Text of one frame: a line ``<count>[ <name>…]`` per cell, flat index order.

    Args:
        counts: counts per cell, ``[ny, nx]`` or flat ``[n_cells]``.
        objects: static objects listed after the count, if any.
    """
    flat = np.asarray(counts).reshape(-1)
    lines = [str(int(v)) for v in flat]
    if objects is not None:
        if objects.n_cells != flat.size:
            raise ValueError(f"objects cover {objects.n_cells} cells, the frame {flat.size}")
        for cell, names in objects.names_by_cell().items():
            lines[cell] = " ".join([lines[cell], *names])
    return "\n".join(lines) + "\n"


def parse_frame(
    text: str, n_cells: int, source: str | Path = "<frame>"
) -> tuple[NDArray[np.uint16], dict[int, list[str]]]:
    """Parse one frame's text.

    Args:
        text: the file's content.
        n_cells: number of cells of the grid (the file must have exactly that many lines).
        source: file name used in error messages.

    Returns:
        ``(counts, names)``: flat uint16 counts ``[n_cells]`` and ``{cell: [object name, …]}``.

    Raises:
        HeatmapFormatError: naming the file and line for a wrong line count, an empty line, a
            count that is not a non-negative integer, or a count above 65535.
    """
    lines = text.split("\n")
    if lines and lines[-1] == "":
        lines.pop()
    if len(lines) > n_cells:
        raise HeatmapFormatError(
            source, f"more lines ({len(lines)}) than the grid has cells ({n_cells})", n_cells + 1
        )
    if len(lines) < n_cells:
        raise HeatmapFormatError(
            source, f"expected {n_cells} lines (one per cell), got {len(lines)}", len(lines) + 1
        )
    _refuse_numbered_lines(lines, source)
    counts = np.zeros(n_cells, dtype=np.uint16)
    names: dict[int, list[str]] = {}
    for k, line in enumerate(lines):
        fields = line.rstrip("\r").split()
        if not fields:
            raise HeatmapFormatError(source, "empty line; expected '<count>[ <object>…]'", k + 1)
        head = fields[0]
        if not head.isdigit():
            raise HeatmapFormatError(
                source, f"count must be a non-negative integer, got {head!r}", k + 1
            )
        value = int(head)
        if value > MAX_COUNT:
            raise HeatmapFormatError(source, f"count {value} exceeds {MAX_COUNT}", k + 1)
        counts[k] = value
        if len(fields) > 1:
            names[k] = fields[1:]
    return counts, names


def _refuse_numbered_lines(lines: Sequence[str], source: str | Path) -> None:
    """Refuse a frame written as STAR's Figure 5 is printed: a line number before each
    count (``1 0``, ``2 0 coffee1``, …), which would otherwise read as counts 1, 2, 3, …"""
    if len(lines) < 2:
        return
    for k, line in enumerate(lines):
        fields = line.split()
        if len(fields) < 2 or fields[0] != str(k + 1) or not fields[1].isdigit():
            return
    raise HeatmapFormatError(
        source,
        f"every line starts with its line number ({lines[0].strip()!r}, "
        f"{lines[1].strip()!r}, …) as STAR's Figure 5 prints it; a frame line is "
        "'<count>[ <object>…]' (drop the numbers: line k+1 is cell k)",
        1,
    )


def read_frame_file(
    path: str | Path, n_cells: int
) -> tuple[NDArray[np.uint16], dict[int, list[str]]]:
    """Read one raw-log frame file; see :func:`parse_frame`."""
    path = Path(path)
    try:
        text = path.read_bytes().decode("utf-8")
    except UnicodeDecodeError as exc:
        raise HeatmapFormatError(path, f"not UTF-8 text: {exc}") from exc
    return parse_frame(text, n_cells, path)


def list_frames(folder: str | Path) -> list[tuple[int, Path]]:
    """``(t, path)`` of every frame file in a raw-log folder, by time."""
    folder = Path(folder)
    if not folder.is_dir():
        raise HeatmapFormatError(folder, "raw-log folder does not exist")
    found, strays = [], []
    for p in folder.iterdir():
        m = FRAME_NAME.match(p.name)
        if m:
            found.append((int(m.group(1)), p))
        elif p.name != META_FILE:
            strays.append(p.name)
    if strays:
        shown = ", ".join(sorted(strays)[:5]) + (", …" if len(strays) > 5 else "")
        raise HeatmapFormatError(
            folder,
            f"{len(strays)} file(s) that are not frames heatmap_<t>.txt (or {META_FILE}): {shown}",
        )
    if not found:
        raise HeatmapFormatError(folder, "no frame files heatmap_<t>.txt")
    found.sort()
    for (t_a, a), (t_b, b) in itertools.pairwise(found):
        if t_a == t_b:
            raise HeatmapFormatError(folder, f"two frame files for t={t_a}: {a.name}, {b.name}")
    return found


def read_meta(folder: str | Path) -> tuple[HeatmapMeta, dict[str, tuple[str, int]]]:
    """Read ``meta.json`` of a raw-log folder: run metadata and ``{name: (kind, type)}``."""
    path = Path(folder) / META_FILE
    if not path.is_file():
        raise HeatmapFormatError(
            path, "missing; a raw-log folder needs meta.json with the grid (or pass the grid)"
        )
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
        meta = HeatmapMeta.from_dict(data)
        kinds = {
            str(o["name"]): (str(o.get("kind", "unknown")), int(o.get("station_type", 0)))
            for o in data.get("objects", [])
        }
    except (json.JSONDecodeError, KeyError, ValueError, TypeError) as exc:
        raise HeatmapFormatError(path, f"bad run metadata: {exc}") from exc
    return meta, kinds


def read_rawlog(
    folder: str | Path, meta: HeatmapMeta | None = None
) -> tuple[HeatmapMeta, Iterator[Frame]]:
    """Open a raw-log folder: its metadata and a lazy iterator over its frames in time order.

    Args:
        folder: the folder of ``heatmap_<t>.txt`` files.
        meta: run metadata to use instead of the folder's ``meta.json`` (STAR's logs have
            none); object kinds are then unknown.

    The iterator checks that every frame lists the same static objects (heatfleet keeps them
    once per layout) and that frame times are run frame times.
    """
    kinds: dict[str, tuple[str, int]] = {}
    if meta is None:
        meta, kinds = read_meta(folder)
    frames = list_frames(folder)
    for t, p in frames:
        if t % meta.period_s or t >= meta.duration_s:
            raise HeatmapFormatError(
                p,
                f"t={t} is not a frame time of a {meta.duration_s} s run "
                f"at {meta.frame_rate_hz} Hz",
            )

    def generate() -> Iterator[Frame]:
        reference: dict[int, list[str]] | None = None
        objects: CellObjects | None = None
        for t, p in frames:
            counts, names = read_frame_file(p, meta.grid.n_cells)
            if reference is None:
                reference = names
                objects = CellObjects.from_names(meta.grid.n_cells, names, kinds)
            elif names != reference:
                cell = min(
                    k for k in names.keys() | reference.keys() if names.get(k) != reference.get(k)
                )
                raise HeatmapFormatError(
                    p,
                    f"objects of cell {cell} differ from the first frame's; static objects must "
                    "be the same in every frame",
                    cell + 1,
                )
            yield Frame(t=t, counts=counts.reshape(meta.grid.shape), objects=objects)

    return meta, generate()


def write_rawlog(
    folder: str | Path,
    meta: HeatmapMeta,
    frames: Sequence[tuple[int, NDArray[np.integer]]] | Iterator[tuple[int, NDArray[np.integer]]],
    objects: CellObjects | None = None,
    include_zero_frames: bool = True,
) -> int:
    """Write a raw-log folder (frames + ``meta.json``) atomically; returns the files written.

    Args:
        folder: destination folder (replaced whole).
        meta: run metadata for ``meta.json``.
        frames: ``(t, counts [ny, nx])`` in time order; frame times missing from it are written
            as all-zero frames when ``include_zero_frames`` (STAR logs every second).
        objects: static objects listed on every frame's lines.
    """
    n = 0
    with atomic_dir(folder) as tmp:
        data = meta.to_dict()
        if objects is not None:
            data["objects"] = [
                {"name": name, "kind": kind, "station_type": st}
                for name, (kind, st) in sorted(objects.kinds().items())
            ]
        (tmp / META_FILE).write_text(json.dumps(data, indent=2, sort_keys=True) + "\n")
        given = iter(frames)
        nxt = next(given, None)
        zero = np.zeros(meta.grid.n_cells, dtype=np.uint16)
        times = [int(t) for t in meta.frame_times()] if include_zero_frames else []
        for t in times:
            if nxt is not None and int(nxt[0]) == t:
                counts = nxt[1]
                nxt = next(given, None)
            else:
                counts = zero
            (tmp / frame_file_name(t)).write_bytes(format_frame(counts, objects).encode())
            n += 1
        while nxt is not None:
            if include_zero_frames:
                raise ValueError(
                    f"frame t={nxt[0]} is not a frame time of the run, or out of order"
                )
            (tmp / frame_file_name(int(nxt[0]))).write_bytes(format_frame(nxt[1], objects).encode())
            n += 1
            nxt = next(given, None)
    return n
