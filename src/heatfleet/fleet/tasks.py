"""Logistic tasks (STAR §5.1): carry goods from one working station to another, with a priority
and a due time; generated from arrival rates or read from a user's task list.

A task list is a CSV or Parquet table with one row per task and the columns of :data:`COLUMNS`
(``task_id`` text, ``release_s`` and ``due_s`` seconds from the start of the run,
``origin`` and ``destination`` station names of the layout's ``stations.json``, ``priority`` an
integer, 0 the most urgent). Rows are sorted by release time on reading and writing.
"""

from __future__ import annotations

import csv
import json
import math
from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

from heatfleet.config import FleetTasksConfig
from heatfleet.errors import InputError
from heatfleet.heatmap.parquet import STATIONS_FILE
from heatfleet.io import atomic_path

if TYPE_CHECKING:
    import pandas as pd

COLUMNS = ("task_id", "release_s", "origin", "destination", "priority", "due_s")


@dataclass(frozen=True)
class Task:
    """One logistic task: pick up at ``origin`` from ``release_s`` on, deliver at
    ``destination`` by ``due_s``; ``priority`` 0 is the most urgent."""

    task_id: str
    release_s: float
    origin: str
    destination: str
    priority: int
    due_s: float


def working_stations(layout_dir: str | Path) -> dict[str, int]:
    """Working station name → station type, from a layout folder's ``stations.json``.

    Raises:
        InputError: naming the file when it is missing.
    """
    path = Path(layout_dir) / STATIONS_FILE
    if not path.is_file():
        raise InputError(path, "missing: not a layout folder (data/layouts/<id>)")
    return {
        str(s["name"]): int(s["station_type"])
        for s in json.loads(path.read_text())
        if s.get("kind") == "station"
    }


def generate_tasks(
    stations: Mapping[str, int], stream: FleetTasksConfig, duration_s: float, seed: int
) -> list[Task]:
    """Tasks released over ``[0, duration_s)`` by ``stream`` (``fleet.tasks``): Poisson
    arrivals at ``rate_per_h``, a (origin type, destination type) pair drawn uniformly from
    ``pairs`` and a station of each type uniformly, priority ``k`` with the relative frequency
    ``priority_weights[k]``, due ``due_s[k]`` seconds after release.

    Args:
        stations: working station name → station type (one layout's).
        stream: the validated ``fleet.tasks`` config.
        duration_s: length of the run.
        seed: seed of the draws (the same seed gives the same list).

    Raises:
        InputError: when a type pair names a station type the layout does not have.
    """
    by_type: dict[int, list[str]] = {}
    for name, kind in sorted(stations.items()):
        by_type.setdefault(int(kind), []).append(name)
    for a, b in stream.pairs:
        for kind in (a, b):
            if kind not in by_type:
                raise InputError(
                    "fleet.tasks.pairs",
                    f"station type {kind} is not in the layout (types: {sorted(by_type)})",
                )
        if a == b and len(by_type[a]) < 2:
            raise InputError(
                "fleet.tasks.pairs", f"type pair ({a}, {b}) needs two stations of type {a}"
            )
    rng = np.random.default_rng(seed)
    weights = np.asarray(stream.priority_weights, dtype=np.float64)
    weights = weights / weights.sum()
    out: list[Task] = []
    t = 0.0
    while True:
        t += float(rng.exponential(3600.0 / stream.rate_per_h))
        if t >= duration_s:
            return out
        a, b = stream.pairs[int(rng.integers(len(stream.pairs)))]
        origin = by_type[a][int(rng.integers(len(by_type[a])))]
        choices = [s for s in by_type[b] if s != origin]
        destination = choices[int(rng.integers(len(choices)))]
        priority = int(rng.choice(len(weights), p=weights))
        release = round(t, 3)
        out.append(
            Task(
                f"T{len(out):05d}",
                release,
                origin,
                destination,
                priority,
                round(release + stream.due_s[priority], 3),
            )
        )


def check_tasks(tasks: Sequence[Task], stations: Mapping[str, object], source: str | Path) -> None:
    """Refuse tasks that name a station the layout does not have, join a station to itself or
    are due before their release.

    Raises:
        InputError: naming ``source`` and the task.
    """
    for task in tasks:
        for role, name in (("origin", task.origin), ("destination", task.destination)):
            if name not in stations:
                raise InputError(
                    source,
                    f"task {task.task_id!r}: {role} {name!r} is not a working station of the "
                    f"layout (stations: {', '.join(sorted(stations))})",
                )
        if task.origin == task.destination:
            raise InputError(
                source, f"task {task.task_id!r}: origin and destination are both {task.origin!r}"
            )
        if task.due_s < task.release_s:
            raise InputError(
                source,
                f"task {task.task_id!r}: due at {task.due_s} s, before its release at "
                f"{task.release_s} s",
            )


def tasks_frame(tasks: Sequence[Task]) -> pd.DataFrame:
    """A task list as a DataFrame (the file columns, sorted by release)."""
    import pandas as pd

    rows = [asdict(t) for t in sorted(tasks, key=lambda t: (t.release_s, t.task_id))]
    return pd.DataFrame(rows, columns=list(COLUMNS))


def tasks_from_frame(df: pd.DataFrame, source: str = "<DataFrame>") -> list[Task]:
    """A task list from a DataFrame with the file columns, checked as a file is (the row index
    names a bad row), sorted by release.

    Raises:
        InputError: naming ``source`` and the row, as :func:`read_tasks`.
    """
    missing = [c for c in COLUMNS if c not in df.columns]
    if missing:
        raise InputError(source, f"missing column(s) {missing}; a task list has {list(COLUMNS)}")
    rows = [
        (f"row {k}", r) for k, r in zip(df.index, df[list(COLUMNS)].to_dict("records"), strict=True)
    ]
    return _checked(Path(source), rows)


def write_tasks(path: str | Path, tasks: Sequence[Task]) -> None:
    """Write a task list as CSV or Parquet (by extension), atomically, sorted by release."""
    path = Path(path)
    rows = [asdict(t) for t in sorted(tasks, key=lambda t: (t.release_s, t.task_id))]
    with atomic_path(path, suffix=path.suffix) as tmp:
        if path.suffix == ".parquet":
            table = pa.table({c: [r[c] for r in rows] for c in COLUMNS}, schema=_SCHEMA)
            pq.write_table(table, tmp, compression="zstd")
        elif path.suffix == ".csv":
            with open(tmp, "w", newline="") as fh:
                w = csv.DictWriter(fh, fieldnames=COLUMNS, lineterminator="\n")
                w.writeheader()
                w.writerows(rows)
        else:
            raise InputError(path, "a task list is a .csv or .parquet file")


_SCHEMA = pa.schema(
    [("task_id", pa.string()), ("release_s", pa.float64()), ("origin", pa.string()),
     ("destination", pa.string()), ("priority", pa.int64()), ("due_s", pa.float64())]
)  # fmt: skip


def read_tasks(path: str | Path) -> list[Task]:
    """Read a task list (CSV or Parquet), sorted by release.

    Raises:
        InputError: naming the file and the row (CSV: its line) of a missing column, an empty
            or non-numeric value, a duplicate id or a negative time.
    """
    path = Path(path)
    if not path.is_file():
        raise InputError(path, "no such task list")
    if path.suffix == ".parquet":
        table = pq.read_table(path)
        missing = [c for c in COLUMNS if c not in table.column_names]
        if missing:
            raise InputError(path, f"missing column(s) {missing}; a task list has {list(COLUMNS)}")
        records = table.select(list(COLUMNS)).to_pylist()
        rows: list[tuple[int | str, Mapping[str, object]]] = [
            (f"row {k}", r) for k, r in enumerate(records)
        ]
    elif path.suffix == ".csv":
        with open(path, newline="") as fh:
            reader = csv.DictReader(fh)
            missing = [c for c in COLUMNS if c not in (reader.fieldnames or [])]
            if missing:
                raise InputError(
                    path, f"missing column(s) {missing}; a task list has {list(COLUMNS)}", 1
                )
            rows = [(k + 2, r) for k, r in enumerate(reader)]
    else:
        raise InputError(path, "a task list is a .csv or .parquet file")
    return _checked(path, rows)


def _checked(path: Path, rows: Sequence[tuple[int | str, Mapping[str, object]]]) -> list[Task]:
    """Tasks from ``(where, row)`` pairs: each checked, ids unique, sorted by release."""
    tasks, seen = [], set()
    for where, r in rows:
        task = _task(path, where, r)
        if task.task_id in seen:
            raise InputError(path, f"task id {task.task_id!r} appears twice", where)
        seen.add(task.task_id)
        tasks.append(task)
    return sorted(tasks, key=lambda t: (t.release_s, t.task_id))


def _task(path: Path, where: int | str, r: Mapping[str, object]) -> Task:
    values: dict[str, Any] = {}
    for col in COLUMNS:
        v = r.get(col)
        if v is None or str(v).strip() == "":
            raise InputError(path, f"{col} is empty", where)
        values[col] = str(v).strip() if col in ("task_id", "origin", "destination") else v
    for col, kind in (("release_s", float), ("due_s", float), ("priority", int)):
        try:
            number = kind(values[col])
        except (TypeError, ValueError):
            raise InputError(path, f"{col} must be a number, got {values[col]!r}", where) from None
        if not math.isfinite(number) or number < 0:
            raise InputError(
                path, f"{col} must be a finite number >= 0, got {values[col]!r}", where
            )
        values[col] = number
    return Task(**values)
