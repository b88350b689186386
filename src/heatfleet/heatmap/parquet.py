"""The heatmap dataset format: sparse ``heatmaps.parquet`` per run, ``objects.parquet`` per layout.

``heatmaps.parquet`` has columns ``t:int32`` (seconds since run start), ``cell:int32`` (flat
index ``j*nx + i``) and ``count:uint16``; cells with count 0 are omitted; rows are sorted by
``(t, cell)``; zstd compression. The schema metadata key ``heatfleet`` holds the JSON of
:class:`~heatfleet.heatmap.frame.HeatmapMeta`. A run with unobserved cells (schema version 3,
the live loop's recordings) has a fourth column ``observed:bool``: rows with ``observed`` false
carry count 0 and mark a cell no camera saw that second. See ``docs/heatmap-format.md``.
"""

from __future__ import annotations

import json
from collections.abc import Iterator, Sequence
from dataclasses import replace
from pathlib import Path
from types import TracebackType
from typing import TYPE_CHECKING, Any

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
from numpy.typing import NDArray

from heatfleet.errors import HeatmapFormatError
from heatfleet.heatmap.frame import MASKED_SCHEMA_VERSION, CellObject, CellObjects, HeatmapMeta
from heatfleet.heatmap.temporary import TemporaryObject, TemporaryObjects
from heatfleet.io import atomic_path

if TYPE_CHECKING:
    import pandas as pd


def arrow_array(values: NDArray[np.generic] | Sequence[Any], kind: pa.DataType) -> pa.Array:
    """An Arrow array of ``kind`` over numbers or booleans ``values [N]`` (numpy) or a list of
    strings, built from its buffers: ``pa.array`` imports pandas (half a second at start-up)
    to ask whether its input is a Series."""
    if pa.types.is_string(kind):
        encoded = [str(v).encode() for v in values]
        offsets = np.zeros(len(encoded) + 1, dtype=np.int32)
        np.cumsum([len(e) for e in encoded], out=offsets[1:])
        buffers = [None, pa.py_buffer(offsets), pa.py_buffer(b"".join(encoded))]
        return pa.Array.from_buffers(kind, len(encoded), buffers)
    arr = np.asarray(values)
    if pa.types.is_boolean(kind):
        data = np.packbits(arr.astype(bool), bitorder="little")
    else:
        data = np.ascontiguousarray(arr, dtype=kind.to_pandas_dtype())
    return pa.Array.from_buffers(kind, len(arr), [None, pa.py_buffer(data)])


def arrow_table(columns: dict[str, Any], schema: pa.Schema) -> pa.Table:
    """A table of ``schema`` from its columns by name (sequences, see :func:`arrow_array`)."""
    arrays = [arrow_array(columns[f.name], f.type) for f in schema]
    return pa.Table.from_arrays(arrays, schema=schema)


HEATMAPS_FILE = "heatmaps.parquet"
"""A recorded run's heatmaps, in its run folder."""
OBJECTS_FILE = "objects.parquet"
"""A layout's static objects per cell, in its layout folder and beside its runs."""
TEMPORARY_FILE = "temporary.parquet"
"""A run's temporary objects (carts, pallets) with the seconds they stood, beside its
``heatmaps.parquet`` (schema version 2)."""

# The rest of a layout folder (``data/layouts/<id>/``, written by stage ``sim_configs``), named
# here beside objects.parquet: its readers (the stages, forecast, rl, fleet) all read this module.
OBJECTS_XML_FILE = "objects.xml"
"""A layout's Objects.xml (what the simulator builds its world from)."""
GRID_FILE = "grid.json"
"""A layout's heatmap grid (:meth:`heatfleet.grid.GridSpec.to_dict`)."""
WALKABLE_FILE = "walkable.npy"
"""A layout's walkable mask, ``[ny, nx]`` booleans."""
STATIONS_FILE = "stations.json"
"""A layout's stations and coffee machines with their access points."""
PICTURE_FILE = "picture.png"
"""A layout's rasterised picture."""

META_KEY = b"heatfleet"
HEATMAP_SCHEMA = pa.schema([("t", pa.int32()), ("cell", pa.int32()), ("count", pa.uint16())])
MASKED_HEATMAP_SCHEMA = HEATMAP_SCHEMA.append(pa.field("observed", pa.bool_()))
"""Schema version 3: :data:`HEATMAP_SCHEMA` with the ``observed`` column."""
OBJECTS_SCHEMA = pa.schema(
    [
        ("cell", pa.int32()),
        ("object", pa.string()),
        ("kind", pa.string()),
        ("station_type", pa.int8()),
    ]
)
TEMPORARY_SCHEMA = pa.schema(
    [
        ("object", pa.string()),
        ("kind", pa.string()),
        ("t_from", pa.int32()),
        ("t_to", pa.int32()),
        ("cell", pa.int32()),
    ]
)
ROW_GROUP_ROWS = 1 << 20
"""Rows buffered before a row group is flushed (bounded memory while writing)."""


def _schema_with_meta(schema: pa.Schema, meta: dict[str, Any]) -> pa.Schema:
    return schema.with_metadata({META_KEY: json.dumps(meta, sort_keys=True).encode()})


class HeatmapWriter:
    """Streams frames of one run into ``heatmaps.parquet``, atomically.

    Use as a context manager. The file appears at ``path`` only when the block exits without
    error; on error nothing is left behind (an older file at ``path`` is kept).

    Example::

        with HeatmapWriter(path, meta) as w:
            for t, counts in frames:
                w.write(t, counts)  # counts: uint16 [ny, nx]

    With ``masked`` the file marks unobserved cells (``observed`` column, schema version 3,
    set in the metadata written): pass them to :meth:`write` / :meth:`write_sparse`.
    """

    def __init__(
        self,
        path: str | Path,
        meta: HeatmapMeta,
        row_group_rows: int = ROW_GROUP_ROWS,
        masked: bool = False,
    ):
        self.path = Path(path)
        self.meta = replace(meta, schema_version=MASKED_SCHEMA_VERSION) if masked else meta
        self.masked = masked
        self.row_group_rows = row_group_rows
        self._atomic = atomic_path(self.path)
        self._tmp: Path | None = None
        self._writer: pq.ParquetWriter | None = None
        self._buf_t: list[NDArray[np.int32]] = []
        self._buf_c: list[NDArray[np.int32]] = []
        self._buf_n: list[NDArray[np.uint16]] = []
        self._buf_o: list[NDArray[np.bool_]] = []
        self._buffered = 0
        self._last_t = -1
        self.rows_written = 0

    def __enter__(self) -> HeatmapWriter:
        self._tmp = self._atomic.__enter__()
        base = MASKED_HEATMAP_SCHEMA if self.masked else HEATMAP_SCHEMA
        schema = _schema_with_meta(base, self.meta.to_dict())
        self._writer = pq.ParquetWriter(
            self._tmp, schema, compression="zstd", compression_level=3, write_statistics=True
        )
        return self

    def write(
        self,
        t: int,
        counts: NDArray[np.integer],
        unobserved: NDArray[np.bool_] | None = None,
    ) -> None:
        """Add the frame at time ``t`` from dense counts ``[ny, nx]`` (or flat ``[n_cells]``)
        and, in a masked file, the cells no camera saw (same shape; a cell with a count is
        observed whatever the mask says)."""
        flat = np.asarray(counts).reshape(-1)
        if flat.size != self.meta.grid.n_cells:
            raise ValueError(
                f"frame t={t} has {flat.size} cells, the grid has {self.meta.grid.n_cells}"
            )
        cells = np.flatnonzero(flat)
        blind = None
        if unobserved is not None:
            mask = np.asarray(unobserved, dtype=bool).reshape(-1)
            if mask.size != flat.size:
                raise ValueError(f"frame t={t}: the unobserved mask has {mask.size} cells")
            blind = np.flatnonzero(mask & (flat == 0))
        self.write_sparse(t, cells, flat[cells], blind)

    def write_sparse(
        self,
        t: int,
        cells: NDArray[np.integer],
        counts: NDArray[np.integer],
        unobserved: NDArray[np.integer] | None = None,
    ) -> None:
        """Add the frame at time ``t`` from its non-zero cells (strictly increasing) and counts,
        and in a masked file its unobserved cells (strictly increasing, none of ``cells``)."""
        if self._writer is None:
            raise RuntimeError("HeatmapWriter used outside its `with` block")
        t = int(t)
        if t <= self._last_t:
            raise ValueError(f"frame times must increase: t={t} after t={self._last_t}")
        if t % self.meta.period_s or not 0 <= t < self.meta.n_frames * self.meta.period_s:
            raise ValueError(
                f"frame t={t} is not one of the run's frame times 0, {self.meta.period_s}, … < "
                f"{self.meta.duration_s}"
            )
        cells = np.asarray(cells, dtype=np.int64)
        counts = np.asarray(counts)
        if cells.size:
            if np.any(np.diff(cells) <= 0) or cells[0] < 0 or cells[-1] >= self.meta.grid.n_cells:
                raise ValueError(f"frame t={t}: cells must be strictly increasing grid indices")
            if np.any(counts <= 0) or np.any(counts > np.iinfo(np.uint16).max):
                raise ValueError(f"frame t={t}: counts of listed cells must be in 1..65535")
        observed = np.ones(cells.size, dtype=bool)
        if unobserved is not None and len(unobserved):
            cells, counts, observed = self._with_unobserved(t, cells, counts, unobserved)
        self._last_t = t
        self._buf_t.append(np.full(cells.size, t, dtype=np.int32))
        self._buf_c.append(cells.astype(np.int32))
        self._buf_n.append(counts.astype(np.uint16))
        self._buf_o.append(observed)
        self._buffered += cells.size
        if self._buffered >= self.row_group_rows:
            self._flush()

    def _with_unobserved(
        self,
        t: int,
        cells: NDArray[np.integer],
        counts: NDArray[Any],
        unobserved: NDArray[np.integer],
    ) -> tuple[NDArray[np.integer], NDArray[Any], NDArray[np.bool_]]:
        """The frame's rows with its unobserved cells merged in, sorted by cell."""
        if not self.masked:
            raise ValueError(f"frame t={t}: unobserved cells need a masked writer")
        blind = np.asarray(unobserved, dtype=np.int64)
        n = self.meta.grid.n_cells
        if np.any(np.diff(blind) <= 0) or blind[0] < 0 or blind[-1] >= n:
            raise ValueError(f"frame t={t}: unobserved cells must be strictly increasing indices")
        if np.intersect1d(blind, cells).size:
            raise ValueError(f"frame t={t}: a cell with a count cannot be unobserved")
        all_cells = np.concatenate((cells, blind))
        order = np.argsort(all_cells, kind="stable")
        all_counts = np.concatenate((counts, np.zeros(blind.size, counts.dtype)))[order]
        observed = np.r_[np.ones(cells.size, bool), np.zeros(blind.size, bool)][order]
        return all_cells[order], all_counts, observed

    def _flush(self) -> None:
        assert self._writer is not None
        if not self._buf_t:
            return
        buffers: list[list[NDArray[Any]]] = [self._buf_t, self._buf_c, self._buf_n]
        buffers += [self._buf_o] if self.masked else []
        schema = self._writer.schema
        columns = [
            arrow_array(np.concatenate(b), schema.field(k).type) for k, b in enumerate(buffers)
        ]
        table = pa.Table.from_arrays(columns, schema=self._writer.schema)
        self._writer.write_table(table, row_group_size=max(len(table), 1))
        self.rows_written += len(table)
        self._buf_t, self._buf_c, self._buf_n, self._buf_o = [], [], [], []
        self._buffered = 0

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        assert self._writer is not None
        try:
            if exc_type is None:
                self._flush()
            self._writer.close()
        finally:
            self._writer = None
            self._atomic.__exit__(exc_type, exc, tb)


def write_heatmaps(path: str | Path, meta: HeatmapMeta, frames: NDArray[np.integer]) -> None:
    """Write a whole run from dense frames ``[n_frames, ny, nx]`` (one per frame time)."""
    frames = np.asarray(frames)
    expected = (meta.n_frames, *meta.grid.shape)
    if frames.shape != expected:
        raise ValueError(f"frames have shape {frames.shape}, the metadata implies {expected}")
    with HeatmapWriter(path, meta) as w:
        for t, frame in zip(meta.frame_times(), frames, strict=True):
            w.write(int(t), frame)


class HeatmapFile:
    """A validated, lazily read ``heatmaps.parquet``.

    Opening checks the schema and metadata; reading checks order and ranges batch by batch, so
    a corrupt or hand-edited file fails with its path instead of giving wrong frames.
    """

    def __init__(self, path: str | Path):
        self.path = Path(path)
        if not self.path.is_file():
            raise HeatmapFormatError(self.path, "no such heatmap file")
        try:
            self._pf = pq.ParquetFile(self.path)
        except (pa.ArrowException, OSError) as exc:
            raise HeatmapFormatError(
                self.path, f"not a readable Parquet file (truncated or corrupt?): {exc}"
            ) from exc
        schema = self._pf.schema_arrow
        raw = (schema.metadata or {}).get(META_KEY)
        if raw is None:
            raise HeatmapFormatError(
                self.path, "Parquet schema metadata lacks the 'heatfleet' key (run metadata)"
            )
        try:
            self.meta = HeatmapMeta.from_dict(json.loads(raw))
        except (json.JSONDecodeError, KeyError, ValueError, TypeError) as exc:
            raise HeatmapFormatError(self.path, f"bad 'heatfleet' metadata: {exc}") from exc
        self.masked = self.meta.schema_version >= MASKED_SCHEMA_VERSION
        """Whether the file marks unobserved cells (the ``observed`` column)."""
        want = MASKED_HEATMAP_SCHEMA if self.masked else HEATMAP_SCHEMA
        for name, typ in zip(want.names, want.types, strict=True):
            idx = schema.get_field_index(name)
            if idx < 0 or schema.field(idx).type != typ:
                raise HeatmapFormatError(
                    self.path, f"column {name!r} must exist with type {typ}; schema is {schema}"
                )

    @property
    def num_rows(self) -> int:
        """Number of stored (non-zero) cell entries."""
        return int(self._pf.metadata.num_rows)

    def temporary(self) -> TemporaryObjects:
        """The run's temporary objects, from the ``temporary.parquet`` beside the file (none
        when the metadata says the run recorded none, as every schema-1 file).

        Raises:
            HeatmapFormatError: naming the missing file when the metadata says the run recorded
                temporary objects, or naming ``temporary.parquet`` when it is not readable or
                lies on another grid.
        """
        side = self.path.with_name(TEMPORARY_FILE)
        if not self.meta.temporary_objects:
            return TemporaryObjects(self.meta.grid.n_cells)
        if not side.is_file():
            raise HeatmapFormatError(
                side, f"missing: {self.path.name} says its run recorded temporary objects here"
            )
        return read_temporary(side, self.meta.grid.n_cells)

    def to_frame(self, t0: int | None = None, t1: int | None = None) -> pd.DataFrame:
        """The stored rows with ``t0 <= t < t1`` as a DataFrame, validated like every read.

        Columns: ``t`` (s), ``cell`` (flat index), ``count``, and the cell's column ``i``, row
        ``j`` and centre ``x``, ``y`` (metres). Zero cells are absent, as in the file; the run
        metadata is in ``df.attrs["meta"]`` (:class:`HeatmapMeta` as a dict).
        """
        import pandas as pd

        parts = list(self.iter_batches(t0, t1))
        t, c, n = (
            (np.concatenate([p[k] for p in parts]) for k in range(3))
            if parts
            else (np.zeros(0, np.int64), np.zeros(0, np.int64), np.zeros(0, np.uint16))
        )
        g = self.meta.grid
        i, j = c % g.nx, c // g.nx
        df = pd.DataFrame(
            {
                "t": t.astype(np.int32),
                "cell": c.astype(np.int32),
                "count": n.astype(np.uint16),
                "i": i.astype(np.int32),
                "j": j.astype(np.int32),
                "x": g.x0 + (i + 0.5) * g.cell,
                "y": g.y0 + (j + 0.5) * g.cell,
            }
        )
        df.attrs["meta"] = self.meta.to_dict()
        return df

    def iter_batches(
        self, t0: int | None = None, t1: int | None = None, batch_rows: int = 1 << 20
    ) -> Iterator[tuple[NDArray[np.int64], NDArray[np.int64], NDArray[np.uint16]]]:
        """Stream sparse rows with ``t0 <= t < t1`` as ``(t, cell, count)`` arrays (the
        counted cells: a masked file's unobserved rows are left out, see :meth:`unobserved`).

        Memory stays bounded by ``batch_rows``; row groups wholly outside the range are skipped.
        """
        for t, c, n, seen in self._iter_rows(t0, t1, batch_rows):
            if not seen.all():
                t, c, n = t[seen], c[seen], n[seen]
            if t.size:
                yield t, c, n

    def unobserved(self, t0: int | None = None, t1: int | None = None) -> NDArray[np.bool_]:
        """``[T, ny, nx]`` the cells no camera saw, for the frame times in ``[t0, t1)`` (all
        False in a file without the ``observed`` column)."""
        times = self.meta.frame_times()
        lo = 0 if t0 is None else int(t0)
        hi = self.meta.duration_s if t1 is None else int(t1)
        sel = times[(times >= lo) & (times < hi)]
        dense = np.zeros((sel.size, self.meta.grid.n_cells), dtype=bool)
        if sel.size and self.masked:
            k0 = int(sel[0]) // self.meta.period_s
            for t, c, _, seen in self._iter_rows(lo, hi):
                dense[t[~seen] // self.meta.period_s - k0, c[~seen]] = True
        return dense.reshape(sel.size, *self.meta.grid.shape)

    def _iter_rows(
        self, t0: int | None = None, t1: int | None = None, batch_rows: int = 1 << 20
    ) -> Iterator[tuple[NDArray[np.int64], NDArray[np.int64], NDArray[np.uint16], NDArray[Any]]]:
        """Every stored row with ``t0 <= t < t1`` as ``(t, cell, count, observed)``, checked."""
        lo = 0 if t0 is None else int(t0)
        hi = self.meta.duration_s if t1 is None else int(t1)
        md = self._pf.metadata
        t_col = self._pf.schema_arrow.get_field_index("t")
        groups = []
        for g in range(md.num_row_groups):
            stats = md.row_group(g).column(t_col).statistics
            if stats is not None and stats.has_min_max and (stats.max < lo or stats.min >= hi):
                continue
            groups.append(g)
        if not groups:
            return
        last_t, last_c = -1, -1
        n_cells = self.meta.grid.n_cells
        columns = ["t", "cell", "count", *(["observed"] if self.masked else [])]
        try:
            for batch in self._pf.iter_batches(
                batch_size=batch_rows, row_groups=groups, columns=columns
            ):
                t = batch.column(0).to_numpy().astype(np.int64)
                c = batch.column(1).to_numpy().astype(np.int64)
                n = batch.column(2).to_numpy()
                if t.size == 0:
                    continue
                seen = self._observed(batch, n)
                self._check_batch(t, c, n, last_t, last_c, n_cells)
                last_t, last_c = int(t[-1]), int(c[-1])
                keep = (t >= lo) & (t < hi)
                if not keep.all():
                    t, c, n, seen = t[keep], c[keep], n[keep], seen[keep]
                if t.size:
                    yield t, c, n, seen
        except pa.ArrowException as exc:
            raise HeatmapFormatError(self.path, f"cannot read rows: {exc}") from exc

    def _check_batch(
        self,
        t: NDArray[np.int64],
        c: NDArray[np.int64],
        n: NDArray[np.uint16],
        last_t: int,
        last_c: int,
        n_cells: int,
    ) -> None:
        tt = np.concatenate(([last_t], t))
        cc = np.concatenate(([last_c], c))
        dt = np.diff(tt)
        bad = (dt < 0) | ((dt == 0) & (np.diff(cc) <= 0))
        if bad.any():
            k = int(np.argmax(bad))
            raise HeatmapFormatError(
                self.path, f"rows not sorted by (t, cell) near t={t[k]}, cell={c[k]}"
            )
        if c.min() < 0 or c.max() >= n_cells:
            raise HeatmapFormatError(self.path, f"cell index outside 0..{n_cells - 1}")
        if t.min() < 0 or t.max() >= self.meta.duration_s or np.any(t % self.meta.period_s):
            raise HeatmapFormatError(
                self.path,
                f"frame time outside the run's frames (duration {self.meta.duration_s} s)",
            )

    def _observed(self, batch: pa.RecordBatch, n: NDArray[np.uint16]) -> NDArray[np.bool_]:
        """A batch's ``observed`` flags (all True without the column), checked: in a masked
        file exactly the rows of count 0 are unobserved ones."""
        if not self.masked:
            if np.any(n == 0):
                raise HeatmapFormatError(self.path, "zero counts must be omitted, found count 0")
            return np.ones(n.size, dtype=bool)
        col = batch.column(3)
        if col.null_count:
            raise HeatmapFormatError(self.path, "column 'observed' has nulls")
        seen: NDArray[np.bool_] = col.to_numpy(zero_copy_only=False).astype(bool)
        if np.any((n == 0) == seen):
            raise HeatmapFormatError(
                self.path, "a row must be counted (count > 0, observed) or unobserved (count 0)"
            )
        return seen

    def read_sparse(
        self, t0: int | None = None, t1: int | None = None
    ) -> tuple[NDArray[np.int64], NDArray[np.int64], NDArray[np.uint16]]:
        """All sparse rows with ``t0 <= t < t1`` as ``(t, cell, count)``."""
        parts = list(self.iter_batches(t0, t1))
        if not parts:
            z = np.zeros(0, dtype=np.int64)
            return z, z.copy(), np.zeros(0, dtype=np.uint16)
        t, cell, count = (np.concatenate(p) for p in zip(*parts, strict=True))
        return t, cell, count

    def to_dense(self, t0: int | None = None, t1: int | None = None) -> NDArray[np.uint16]:
        """Dense frames ``[T, ny, nx]`` for the frame times in ``[t0, t1)`` (all by default)."""
        times = self.meta.frame_times()
        lo = 0 if t0 is None else int(t0)
        hi = self.meta.duration_s if t1 is None else int(t1)
        sel = times[(times >= lo) & (times < hi)]
        dense = np.zeros((sel.size, self.meta.grid.n_cells), dtype=np.uint16)
        if sel.size:
            k0 = int(sel[0]) // self.meta.period_s
            for t, c, n in self.iter_batches(lo, hi):
                dense[t // self.meta.period_s - k0, c] = n
        return dense.reshape(sel.size, *self.meta.grid.shape)

    def iter_frames(
        self, t0: int | None = None, t1: int | None = None
    ) -> Iterator[tuple[int, NDArray[np.uint16]]]:
        """Stream dense frames ``(t, counts [ny, nx])`` in time order, zero frames included."""
        times = self.meta.frame_times()
        lo = 0 if t0 is None else int(t0)
        hi = self.meta.duration_s if t1 is None else int(t1)
        batches = self.iter_batches(lo, hi)
        buf_t = np.zeros(0, dtype=np.int64)
        buf_c = buf_t.copy()
        buf_n = np.zeros(0, dtype=np.uint16)
        exhausted = False
        for t in times[(times >= lo) & (times < hi)]:
            t = int(t)
            while not exhausted and (buf_t.size == 0 or buf_t[-1] <= t):
                nxt = next(batches, None)
                if nxt is None:
                    exhausted = True
                    break
                buf_t = np.concatenate((buf_t, nxt[0]))
                buf_c = np.concatenate((buf_c, nxt[1]))
                buf_n = np.concatenate((buf_n, nxt[2]))
            end = int(np.searchsorted(buf_t, t, side="right"))
            start = int(np.searchsorted(buf_t, t, side="left"))
            frame = np.zeros(self.meta.grid.n_cells, dtype=np.uint16)
            frame[buf_c[start:end]] = buf_n[start:end]
            buf_t, buf_c, buf_n = buf_t[end:], buf_c[end:], buf_n[end:]
            yield t, frame.reshape(self.meta.grid.shape)


def read_heatmaps(path: str | Path) -> tuple[HeatmapMeta, NDArray[np.uint16]]:
    """Read a whole run: its metadata and dense frames ``[n_frames, ny, nx]``."""
    f = HeatmapFile(path)
    return f.meta, f.to_dense()


def write_table(path: str | Path, table: pa.Table, meta: dict[str, Any]) -> None:
    """Write a small table with ``heatfleet`` JSON metadata as zstd Parquet, atomically."""
    table = table.replace_schema_metadata({META_KEY: json.dumps(meta, sort_keys=True).encode()})
    with atomic_path(path) as tmp:
        pq.write_table(table, tmp, compression="zstd")


def read_table(path: str | Path, columns: list[str]) -> tuple[pa.Table, dict[str, Any]]:
    """Read a table written by :func:`write_table`: the table and its ``heatfleet`` metadata.

    Raises:
        HeatmapFormatError: naming the file when it is unreadable, lacks the metadata or one of
            ``columns``.
    """
    path = Path(path)
    try:
        table = pq.read_table(path)
    except (pa.ArrowException, OSError) as exc:
        raise HeatmapFormatError(path, f"not a readable Parquet file: {exc}") from exc
    raw = (table.schema.metadata or {}).get(META_KEY)
    if raw is None:
        raise HeatmapFormatError(path, "Parquet schema metadata lacks the 'heatfleet' key")
    missing = [c for c in columns if c not in table.column_names]
    if missing:
        raise HeatmapFormatError(path, f"missing column(s) {', '.join(missing)}")
    try:
        meta = json.loads(raw)
    except json.JSONDecodeError as exc:
        raise HeatmapFormatError(path, f"bad 'heatfleet' metadata: {exc}") from exc
    return table, meta


def write_objects(path: str | Path, objects: CellObjects, layout_id: str = "") -> None:
    """Write a layout's per-cell objects to ``objects.parquet`` (sorted by cell), atomically."""
    table = arrow_table(
        {
            "cell": [r.cell for r in objects.rows],
            "object": [r.name for r in objects.rows],
            "kind": [r.kind for r in objects.rows],
            "station_type": [r.station_type for r in objects.rows],
        },
        OBJECTS_SCHEMA,
    )
    meta = {"schema_version": 1, "n_cells": objects.n_cells, "layout_id": layout_id}
    write_table(path, table, meta)


def read_objects(path: str | Path) -> CellObjects:
    """Read ``objects.parquet`` back into :class:`CellObjects`."""
    table, meta = read_table(path, OBJECTS_SCHEMA.names)
    cols = table.to_pydict()
    try:
        rows = tuple(
            CellObject(int(c), str(o), str(k), int(s))
            for c, o, k, s in zip(
                cols["cell"], cols["object"], cols["kind"], cols["station_type"], strict=True
            )
        )
        return CellObjects(int(meta["n_cells"]), rows)
    except (KeyError, ValueError, TypeError) as exc:
        raise HeatmapFormatError(path, str(exc)) from exc


def write_temporary(path: str | Path, objects: TemporaryObjects, run_id: str = "") -> None:
    """Write a run's temporary objects to ``temporary.parquet``, one row per object and cell
    (sorted by appearance, name, cell), atomically."""
    rows = [(o, c) for o in objects.objects for c in o.cells]
    table = arrow_table(
        {
            "object": [o.name for o, _ in rows],
            "kind": [o.kind for o, _ in rows],
            "t_from": [o.t_from for o, _ in rows],
            "t_to": [o.t_to for o, _ in rows],
            "cell": [c for _, c in rows],
        },
        TEMPORARY_SCHEMA,
    )
    meta = {"schema_version": 2, "n_cells": objects.n_cells, "run_id": run_id}
    write_table(path, table, meta)


def read_temporary(path: str | Path, n_cells: int | None = None) -> TemporaryObjects:
    """Read ``temporary.parquet`` back into :class:`TemporaryObjects` (``n_cells``: the run's
    grid, checked against the file's).

    Raises:
        HeatmapFormatError: naming the file when it is unreadable, an object's rows disagree
            on its kind or seconds, or a value is out of range.
    """
    table, meta = read_table(path, TEMPORARY_SCHEMA.names)
    if "n_cells" not in meta:
        raise HeatmapFormatError(path, "its 'heatfleet' metadata lacks n_cells (the grid's cells)")
    try:
        cells_total = int(meta["n_cells"])
        if n_cells is not None and cells_total != n_cells:
            raise ValueError(f"n_cells {cells_total}, the run's grid has {n_cells}")
        cols = table.to_pydict()
        spans: dict[str, tuple[str, int, int]] = {}
        cells: dict[str, list[int]] = {}
        for name, kind, a, b, c in zip(
            cols["object"], cols["kind"], cols["t_from"], cols["t_to"], cols["cell"], strict=True
        ):
            span = (str(kind), int(a), int(b))
            if spans.setdefault(str(name), span) != span:
                raise ValueError(f"object {name!r}: rows disagree on its kind or seconds")
            cells.setdefault(str(name), []).append(int(c))
        objects = tuple(
            TemporaryObject(n, k, a, b, tuple(sorted(set(cells[n]))))
            for n, (k, a, b) in spans.items()
        )
        return TemporaryObjects(cells_total, objects)
    except (KeyError, ValueError, TypeError) as exc:
        raise HeatmapFormatError(path, str(exc)) from exc
