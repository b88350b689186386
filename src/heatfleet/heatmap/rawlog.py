"""STAR's raw heatmap log (STAR D5.8 Figure 5): one text file per frame.

Line ``k+1`` of a frame file describes cell ``k`` as ``<count>[ <object name>…]``, cells from the
bottom-left to the top-right (flat index order), LF line endings, a final newline. The names are
the cell's static objects and, after them, the temporary objects (carts, pallets) standing during
the frame's second. A raw-log *folder* holds one file per frame named ``heatmap_<t>.txt`` (``t``:
whole seconds since the run started, zero-padded to six digits when written) and a ``meta.json``
with the run metadata (grid, ids, duration) and the kinds of the named objects, static and
temporary; STAR's own logs lack ``meta.json``, so readers also take the metadata from the caller.

Reading a folder sorts the names (:func:`read_rawlog`): one listed in the same cells in every
frame is static; one listed in some frames only is a temporary object standing in those seconds.
"""

from __future__ import annotations

import itertools
import json
import re
from collections import Counter
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from heatfleet.errors import HeatmapFormatError
from heatfleet.heatmap.frame import OBJECT_KINDS, SCHEMA_VERSION, CellObjects, Frame, HeatmapMeta
from heatfleet.heatmap.temporary import TEMPORARY_KINDS, TemporaryObject, TemporaryObjects
from heatfleet.io import atomic_dir

FRAME_NAME = re.compile(r"^heatmap_(\d+)\.txt$")
META_FILE = "meta.json"
MAX_COUNT = np.iinfo(np.uint16).max


def frame_file_name(t: int) -> str:
    """File name of the frame at time ``t`` in a raw-log folder."""
    return f"heatmap_{int(t):06d}.txt"


def format_frame(
    counts: NDArray[np.integer],
    objects: CellObjects | None = None,
    temporary: Mapping[int, Sequence[str]] | None = None,
) -> str:
    """Text of one frame: a line ``<count>[ <name>…]`` per cell, flat index order.

    Args:
        counts: counts per cell, ``[ny, nx]`` or flat ``[n_cells]``.
        objects: static objects listed after the count, if any.
        temporary: ``{cell: [name, …]}`` of the temporary objects standing during the frame
            (:meth:`TemporaryObjects.names_by_cell`), listed after the static objects.
    """
    flat = np.asarray(counts).reshape(-1)
    lines = [str(int(v)) for v in flat]
    if objects is not None and objects.n_cells != flat.size:
        raise ValueError(f"objects cover {objects.n_cells} cells, the frame {flat.size}")
    static = {} if objects is None else objects.names_by_cell()
    for names_by_cell in (static, temporary or {}):
        for cell, names in names_by_cell.items():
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
    """Read ``meta.json`` of a raw-log folder: run metadata and ``{name: (kind, type)}`` of its
    static and temporary objects."""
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
        known = (*OBJECT_KINDS, *TEMPORARY_KINDS)
        for name, (kind, _) in kinds.items():
            if kind not in known:
                raise ValueError(f"object {name!r} has kind {kind!r}; expected one of {known}")
    except (json.JSONDecodeError, KeyError, ValueError, TypeError) as exc:
        raise HeatmapFormatError(path, f"bad run metadata: {exc}") from exc
    return meta, kinds


def _frame_files(folder: str | Path, meta: HeatmapMeta) -> list[tuple[int, Path]]:
    """The folder's frame files, each checked to lie at a frame time of the run."""
    files = list_frames(folder)
    for t, p in files:
        if t % meta.period_s or t >= meta.duration_s:
            raise HeatmapFormatError(
                p,
                f"t={t} is not a frame time of a {meta.duration_s} s run "
                f"at {meta.frame_rate_hz} Hz",
            )
    return files


@dataclass
class _Stand:
    """Consecutive frame files, ``first … last`` (indices into the folder's frames), that list
    one object in the same cells."""

    cells: tuple[int, ...]
    first: int
    last: int


def _cells_by_name(names: Mapping[int, Sequence[str]]) -> dict[str, tuple[int, ...]]:
    """``{name: cells}`` (sorted) from a frame's ``{cell: [name, …]}`` (in cell order)."""
    out: dict[str, list[int]] = {}
    for cell, listed in names.items():
        for name in listed:
            cells = out.setdefault(name, [])
            if not cells or cells[-1] != cell:
                cells.append(cell)
    return {name: tuple(cells) for name, cells in out.items()}


def _scan_stands(
    files: Sequence[tuple[int, Path]], n_cells: int
) -> tuple[dict[str, list[_Stand]], dict[int, list[str]]]:
    """Read every frame (checking it whole): the stands of every object name and the first
    frame's ``{cell: [name, …]}``.

    Raises:
        HeatmapFormatError: naming the frame file and object whose cells differ from the
            previous frame's while it stands.
    """
    stands: dict[str, list[_Stand]] = {}
    first: dict[int, list[str]] = {}
    for index, (_, path) in enumerate(files):
        _, names = read_frame_file(path, n_cells)
        if index == 0:
            first = names
        for name, cells in _cells_by_name(names).items():
            runs = stands.setdefault(name, [])
            if not runs or runs[-1].last != index - 1:
                runs.append(_Stand(cells, index, index))
                continue
            if cells != runs[-1].cells:
                cell = min(set(cells) ^ set(runs[-1].cells))
                raise HeatmapFormatError(
                    path,
                    f"object {name!r} changes cells while it stands (cell {cell} differs from "
                    f"{files[index - 1][1].name}); an object keeps its cells until it goes",
                    cell + 1,
                )
            runs[-1].last = index
    return stands, first


def _temporary_kind(name: str, kinds: Mapping[str, tuple[str, int]]) -> str | None:
    """A temporary object's kind: its kind in ``meta.json`` when that is a temporary one, else
    the kind its name starts with (``cart…``, ``pallet…``, any case), else None."""
    kind = kinds.get(name, ("unknown", 0))[0]
    if kind in TEMPORARY_KINDS:
        return kind
    return next((k for k in TEMPORARY_KINDS if name.lower().startswith(k)), None)


def _temporary(
    name: str,
    runs: Sequence[_Stand],
    files: Sequence[tuple[int, Path]],
    meta: HeatmapMeta,
    kinds: Mapping[str, tuple[str, int]],
) -> list[TemporaryObject]:
    """The temporary objects of one name, a stand each: ``name``, then ``name#2``, ``name#3`` …
    for the times it reappears; each stands from its first frame's second up to its last
    frame's second plus the frame period (at most the run's end).

    Raises:
        HeatmapFormatError: naming the first frame file listing it when its kind is no
            temporary kind.
    """
    kind = _temporary_kind(name, kinds)
    if kind is None:
        seconds = ", ".join(f"{files[r.first][0]}..{files[r.last][0]}" for r in runs)
        raise HeatmapFormatError(
            files[runs[0].first][1],
            f"object {name!r} appears in frames t={seconds} only but is not a known temporary "
            f"kind ({', '.join(TEMPORARY_KINDS)})",
            runs[0].cells[0] + 1,
        )
    return [
        TemporaryObject(
            name if k == 1 else f"{name}#{k}",
            kind,
            files[r.first][0],
            min(files[r.last][0] + meta.period_s, meta.duration_s),
            r.cells,
        )
        for k, r in enumerate(runs, start=1)
    ]


def _sort_objects(
    files: Sequence[tuple[int, Path]], meta: HeatmapMeta, kinds: Mapping[str, tuple[str, int]]
) -> tuple[CellObjects, TemporaryObjects]:
    """Read the folder's frames once and sort the names they list: static objects (in the same
    cells in every frame, and not of a temporary kind in ``meta.json``) and temporary ones."""
    stands, first = _scan_stands(files, meta.grid.n_cells)
    static = {
        name
        for name, runs in stands.items()
        if len(runs) == 1
        and (runs[0].first, runs[0].last) == (0, len(files) - 1)
        and kinds.get(name, ("unknown", 0))[0] not in TEMPORARY_KINDS
    }
    kept = {c: [n for n in names if n in static] for c, names in first.items()}
    objects = CellObjects.from_names(meta.grid.n_cells, {c: n for c, n in kept.items() if n}, kinds)
    temporary = [
        o
        for name, runs in stands.items()
        if name not in static
        for o in _temporary(name, runs, files, meta, kinds)
    ]
    repeated = [name for name, k in Counter(o.name for o in temporary).items() if k > 1]
    if repeated:
        raise HeatmapFormatError(
            files[0][1].parent,
            f"two temporary objects would be named {repeated[0]!r}: one listed so, one the "
            "reappearance (name#k) of another object; rename one",
        )
    return objects, TemporaryObjects(meta.grid.n_cells, tuple(temporary))


@dataclass(frozen=True)
class RawLog:
    """A raw-log folder whose frames were read once, checked, and their objects sorted into
    static and temporary ones; iterate it for its frames (read again, in time order)."""

    meta: HeatmapMeta
    """The run metadata; ``temporary_objects`` is set when the frames list temporary objects."""
    files: tuple[tuple[int, Path], ...]
    """``(t, path)`` of every frame file, by time."""
    objects: CellObjects
    """The static objects (each listed in the same cells in every frame)."""
    temporary: TemporaryObjects
    """The temporary objects (each listed in some frames only, or of a temporary kind)."""

    def __iter__(self) -> Iterator[Frame]:
        """The frames in time order, each with the static objects."""
        for t, path in self.files:
            counts, _ = read_frame_file(path, self.meta.grid.n_cells)
            yield Frame(t=t, counts=counts.reshape(self.meta.grid.shape), objects=self.objects)


def read_rawlog(folder: str | Path, meta: HeatmapMeta | None = None) -> tuple[HeatmapMeta, RawLog]:
    """Open a raw-log folder: its metadata and the :class:`RawLog` that iterates its frames.

    Every frame is read and checked here, before any is returned, to sort the names they list:
    a name listed in the same cells in every frame is a static object (unless ``meta.json``
    gives it a temporary kind); any other is a temporary object standing from the first second
    of the frames listing it up to their last plus the frame period. A name that vanishes and
    reappears becomes one temporary object per stand: ``name``, ``name#2``, …

    Args:
        folder: the folder of ``heatmap_<t>.txt`` files.
        meta: run metadata to use instead of the folder's ``meta.json`` (STAR's logs have
            none); object kinds are then unknown, and a temporary object's kind comes from
            how its name starts (``cart…``, ``pallet…``).

    Raises:
        HeatmapFormatError: naming the file for a malformed frame, a frame time outside the
            run, an object whose cells change while it stands, or one listed in some frames
            only that is no cart or pallet.
    """
    kinds: dict[str, tuple[str, int]] = {}
    if meta is None:
        meta, kinds = read_meta(folder)
    files = _frame_files(folder, meta)
    objects, temporary = _sort_objects(files, meta, kinds)
    if len(temporary) and not meta.temporary_objects:
        meta = replace(meta, temporary_objects=True, schema_version=SCHEMA_VERSION)
    return meta, RawLog(meta, tuple(files), objects, temporary)


def _meta_json(meta: HeatmapMeta, objects: CellObjects | None, temporary: TemporaryObjects) -> str:
    """Text of a raw-log folder's ``meta.json``: the run metadata and every object's kind."""
    kinds = {} if objects is None else objects.kinds()
    clash = sorted(kinds.keys() & temporary.kinds().keys())
    if clash:
        raise ValueError(f"temporary object {clash[0]!r} has the name of a static object")
    kinds.update({name: (kind, 0) for name, kind in temporary.kinds().items()})
    data = meta.to_dict()
    if objects is not None or len(temporary):
        data["objects"] = [
            {"name": name, "kind": kind, "station_type": st}
            for name, (kind, st) in sorted(kinds.items())
        ]
    return json.dumps(data, indent=2, sort_keys=True) + "\n"


def _frames_to_write(
    meta: HeatmapMeta,
    frames: Iterator[tuple[int, NDArray[np.integer]]],
    include_zero_frames: bool,
) -> Iterator[tuple[int, NDArray[np.integer]]]:
    """``frames`` with the frame times they skip filled in by zero frames, when
    ``include_zero_frames`` (then every frame must be a frame time of the run, in order)."""
    nxt = next(frames, None)
    zero = np.zeros(meta.grid.n_cells, dtype=np.uint16)
    times = [int(t) for t in meta.frame_times()] if include_zero_frames else []
    for t in times:
        if nxt is not None and int(nxt[0]) == t:
            yield t, nxt[1]
            nxt = next(frames, None)
        else:
            yield t, zero
    while nxt is not None:
        if include_zero_frames:
            raise ValueError(f"frame t={nxt[0]} is not a frame time of the run, or out of order")
        yield int(nxt[0]), nxt[1]
        nxt = next(frames, None)


def write_rawlog(
    folder: str | Path,
    meta: HeatmapMeta,
    frames: Sequence[tuple[int, NDArray[np.integer]]] | Iterator[tuple[int, NDArray[np.integer]]],
    objects: CellObjects | None = None,
    include_zero_frames: bool = True,
    temporary: TemporaryObjects | None = None,
) -> int:
    """Write a raw-log folder (frames + ``meta.json``) atomically; returns the files written.

    Args:
        folder: destination folder (replaced whole).
        meta: run metadata for ``meta.json``.
        frames: ``(t, counts [ny, nx])`` in time order; frame times missing from it are written
            as all-zero frames when ``include_zero_frames`` (STAR logs every second).
        objects: static objects listed on every frame's lines.
        temporary: temporary objects, listed after the static ones on the lines of the frames
            at the seconds they stand; their kinds go to ``meta.json`` with the static ones'.
    """
    temporary = TemporaryObjects(meta.grid.n_cells) if temporary is None else temporary
    if temporary.n_cells != meta.grid.n_cells:
        raise ValueError(
            f"temporary objects cover {temporary.n_cells} cells, the grid {meta.grid.n_cells}"
        )
    n = 0
    with atomic_dir(folder) as tmp:
        (tmp / META_FILE).write_text(_meta_json(meta, objects, temporary))
        for t, counts in _frames_to_write(meta, iter(frames), include_zero_frames):
            text = format_frame(counts, objects, temporary.names_by_cell(t))
            (tmp / frame_file_name(t)).write_bytes(text.encode())
            n += 1
    return n
