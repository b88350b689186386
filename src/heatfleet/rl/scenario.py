"""What an RL episode is played on: a layout, a recorded heatmap run of it, a start and a goal.

A :class:`PlanningLayout` is the robot's rasterised view of ``data/layouts/<id>/`` and
``data/costmaps/<id>/`` (the layout as Objects.xml describes it is a
:class:`heatfleet.layout.objects_xml.FactoryLayout`): the robot-inflated obstacles (cells where
``cost.npy`` is ``inf``), the average-heatmap cost map (baseline (b)), the working stations'
access points (starts and goals) and, cached per goal, its Field D* distance fields: over the
cost map (the field the robot follows by default, ``rl.env.guidance``) and obstacle-only
(distances, episode lengths, baseline (a)). A :class:`RunFrames` is one recorded run loaded
into memory (workers replayed, they never react to the robot); a run with no workers is all
zeros. A run's temporary objects (carts, pallets) close cells while they stand: its
:meth:`RunFrames.closure` of a second, with which :meth:`PlanningLayout.field` plans around them
(those fields cached too, at most :data:`CLOSED_FIELDS` of them).
"""

from __future__ import annotations

import functools
import hashlib
import json
import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from heatfleet.errors import HeatmapFormatError, InputError
from heatfleet.forecast.windows import dense_frames
from heatfleet.grid import GridSpec
from heatfleet.heatmap.frame import CellObjects
from heatfleet.heatmap.parquet import (
    GRID_FILE,
    OBJECTS_FILE,
    STATIONS_FILE,
    HeatmapFile,
    read_objects,
)
from heatfleet.heatmap.runs import RecordedRun
from heatfleet.heatmap.temporary import Timeline
from heatfleet.lattice import sample
from heatfleet.planning.fields import distance_field
from heatfleet.planning.goals import point_goal
from heatfleet.rl.motion import close_pinches
from heatfleet.workspace import run_name

Point = tuple[float, float]

CLOSED_FIELDS = 256
"""Distance fields around temporary objects a layout keeps (the oldest go first)."""


@dataclass(frozen=True)
class Closure:
    """The cells temporary objects close at one second.

    Attributes:
        key: what closes them: the standing objects' names, then the cells let open (names
            repeat across runs: :attr:`digest`, not the key, identifies the cells).
        cells: ``[ny, nx]`` True where a temporary object stands.
    """

    key: tuple[str, ...]
    cells: NDArray[np.bool_]

    @functools.cached_property
    def digest(self) -> str:
        """A digest of the closed cells: equal for equal cells, whatever stands there."""
        packed = np.packbits(np.ascontiguousarray(self.cells, dtype=bool))
        shape = ",".join(str(n) for n in self.cells.shape).encode()
        return hashlib.blake2b(shape + packed.tobytes(), digest_size=16).hexdigest()

    def opened(self, grid: GridSpec, points: Sequence[Point]) -> Closure:
        """This closure with the cells of ``points`` open (a robot standing in one, a goal)."""
        cells, key = self.cells, self.key
        for x, y in points:
            i, j = grid.cell_at(x, y)
            if grid.contains(i, j) and cells[j, i]:
                cells = cells.copy()
                cells[j, i] = False
                key = (*key, f"open:{i},{j}")
        return self if cells is self.cells else Closure(key, cells)


@dataclass
class PlanningLayout:
    """One layout as the robot plans and drives on it, cell by cell.

    Attributes:
        key: layout id.
        grid: its grid.
        blocked: ``[ny, nx]`` cells the robot may not enter: obstacles inflated by its radius
            and diagonal pinches closed (:func:`heatfleet.rl.motion.close_pinches`).
        cost: ``[ny, nx]`` the average-heatmap cost map (``inf`` where blocked).
        access: working stations' access points by station name.
        objects: static objects (for pictures).
        planning_runs: ids of the runs the cost map was built from (``runs.json``).
    """

    key: str
    grid: GridSpec
    blocked: NDArray[np.bool_]
    cost: NDArray[np.float64]
    access: dict[str, Point]
    objects: CellObjects | None = None
    planning_runs: frozenset[str] = frozenset()
    _fields: dict[tuple[str, Point], NDArray[np.float64]] = field(default_factory=dict, repr=False)
    _closed: dict[tuple[str, Point, str], NDArray[np.float64]] = field(
        default_factory=dict, repr=False
    )

    def field(
        self, goal: Point, kind: str = "obstacles", closure: Closure | None = None
    ) -> NDArray[np.float64]:
        """A Field D* distance field to ``goal``, ``[ny+1, nx+1]``, cached: ``obstacles``
        (metres, every free cell costs 1) or ``costmap`` (on :attr:`cost`), around the cells
        ``closure`` closes (the goal's own cell kept open; cached by the cells, since two runs
        may name different placements alike)."""
        if closure is None:
            key = (kind, goal)
            if key not in self._fields:
                self._fields[key] = self._field(goal, kind, None)
            return self._fields[key]
        closure = closure.opened(self.grid, [goal])
        ckey = (kind, goal, closure.digest)
        if ckey not in self._closed:
            if len(self._closed) >= CLOSED_FIELDS:
                del self._closed[next(iter(self._closed))]
            self._closed[ckey] = self._field(goal, kind, closure)
        return self._closed[ckey]

    def static_cost(self, kind: str) -> NDArray[np.float64]:
        """``[ny, nx]`` the cost a field of ``kind`` is solved on: ``obstacles`` 1 per free
        cell (``inf`` where blocked), ``costmap`` :attr:`cost`."""
        if kind == "obstacles":
            return np.where(self.blocked, np.inf, 1.0)
        if kind == "costmap":
            return self.cost
        raise ValueError(f"unknown field kind {kind!r} (obstacles | costmap)")

    def _field(self, goal: Point, kind: str, closure: Closure | None) -> NDArray[np.float64]:
        cost = self.static_cost(kind)
        if closure is not None:
            cost = np.where(closure.cells, np.inf, cost)
        return distance_field(cost, point_goal(self.grid, cost, *goal))

    def blocked_with(self, closure: Closure | None) -> NDArray[np.bool_]:
        """``[ny, nx]`` the cells the robot may not enter: :attr:`blocked` and those
        ``closure`` closes."""
        return self.blocked if closure is None else self.blocked | closure.cells

    def distance(self, start: Point, goal: Point) -> float:
        """Obstacle-only path length (m) from ``start`` to ``goal``; ``inf`` if unreachable."""
        return float(sample(self.field(goal), self.grid, np.array(start[0]), np.array(start[1])))


def load_layout(layouts_dir: Path, costmaps_dir: Path, key: str) -> PlanningLayout:
    """Read a layout and its cost map.

    Raises:
        InputError: naming the file when a layout or cost map file is missing or a station's
            access point lies on a blocked cell.
    """
    folder, cfolder = layouts_dir / key, costmaps_dir / key
    needed = (folder / GRID_FILE, folder / STATIONS_FILE, cfolder / "cost.npy")
    for path in (*needed, cfolder / "runs.json"):
        if not path.is_file():
            raise InputError(path, f"missing (layout {key!r}: run `dvc repro costmaps` first)")
    grid = GridSpec.from_dict(json.loads((folder / GRID_FILE).read_text()))
    cost = np.load(cfolder / "cost.npy").astype(np.float64)
    if cost.shape != grid.shape:
        raise InputError(cfolder / "cost.npy", f"shape {cost.shape}, the grid is {grid.shape}")
    stations = json.loads((folder / STATIONS_FILE).read_text())
    keep = np.zeros(grid.shape, dtype=bool)
    for st in stations:
        if st.get("access") is not None:
            i, j = grid.cell_of(*st["access"])
            if grid.contains(i, j):
                keep[int(j), int(i)] = True
    blocked = close_pinches(~np.isfinite(cost), keep)
    cost = np.where(blocked, np.inf, cost)
    access: dict[str, Point] = {}
    for k, st in enumerate(stations):
        if st.get("kind") != "station" or st.get("access") is None:
            continue
        x, y = float(st["access"][0]), float(st["access"][1])
        i, j = grid.cell_of(x, y)
        if not grid.contains(i, j) or blocked[int(j), int(i)]:
            raise InputError(
                folder / STATIONS_FILE,
                f"station {st['name']!r}: access point ({x}, {y}) is on an obstacle or outside "
                "the grid, the robot cannot start or stop there",
                f"[{k}]",
            )
        access[str(st["name"])] = (x, y)
    if len(access) < 2:
        raise InputError(folder / STATIONS_FILE, "fewer than two working stations to drive")
    objects_file = folder / OBJECTS_FILE
    objects = read_objects(objects_file) if objects_file.is_file() else None
    planning = frozenset(json.loads((cfolder / "runs.json").read_text())["runs"])
    return PlanningLayout(key, grid, blocked, cost, access, objects, planning)


def check_unplanned(infos: Sequence[RecordedRun], layouts: dict[str, PlanningLayout]) -> None:
    """Refuse to evaluate on a run that built its layout's cost map (:mod:`heatfleet.split`).

    Raises:
        InputError: naming the run and the layout whose ``runs.json`` lists it.
    """
    for info in infos:
        run_id = HeatmapFile(info.path).meta.run_id
        layout = layouts[info.layout_id]
        if run_id in layout.planning_runs:
            raise InputError(
                info.path,
                f"run {run_id!r} is evaluated but built the cost map of layout {layout.key!r} "
                "(its runs.json): an evaluated run must never feed planning (see `split`)",
            )


@dataclass(frozen=True)
class RunFrames:
    """A recorded heatmap run in memory (:func:`load_run` of a
    :class:`~heatfleet.heatmap.runs.RecordedRun`): frames ``[T, ny, nx]`` of worker counts
    (uint8), one per second, and which temporary objects stand when (None: none ever)."""

    name: str
    layout_id: str
    n_workers: int
    seed: int
    frames: NDArray[np.uint8]
    temporary: Timeline | None = None
    _closures: dict[int, Closure] = field(default_factory=dict, repr=False, compare=False)

    def closure(self, t: int) -> Closure | None:
        """The cells temporary objects close during second ``t`` (None when none stands)."""
        if self.temporary is None:
            return None
        state = int(self.temporary.state[t]) if 0 <= t < self.temporary.state.size else 0
        if state == 0:
            return None
        if state not in self._closures:
            cells = self.temporary.masks[state].reshape(self.frames.shape[1:])
            self._closures[state] = Closure(self.temporary.keys[state], cells)
        return self._closures[state]


def load_run(info: RecordedRun, layout: PlanningLayout, cache: Path | None = None) -> RunFrames:
    """Read a run of ``layout`` (memory-mapped from ``cache`` when given).

    Raises:
        HeatmapFormatError: naming the run when it records another layout or grid, or its
            temporary objects cannot be read.
    """
    if info.layout_id != layout.key:
        raise HeatmapFormatError(
            info.path, f"records layout {info.layout_id!r}, expected {layout.key!r}"
        )
    grid, frames = dense_frames(info.path, cache)
    if grid != layout.grid:
        raise HeatmapFormatError(
            info.path, f"its grid {grid} is not the grid of layout {layout.key!r}, {layout.grid}"
        )
    name = f"{info.layout_id}/{run_name(info.n_workers, info.seed)}"
    frames = frames.reshape(-1, *grid.shape)
    temporary = HeatmapFile(info.path).temporary()
    timeline = temporary.timeline(frames.shape[0]) if len(temporary) else None
    return RunFrames(name, info.layout_id, info.n_workers, info.seed, frames, timeline)


def empty_run(layout: PlanningLayout, n_frames: int) -> RunFrames:
    """A run with no workers (the curriculum's first stage)."""
    frames = np.zeros((n_frames, *layout.grid.shape), dtype=np.uint8)
    return RunFrames(f"{layout.key}/n000", layout.key, 0, 0, frames)


@dataclass(frozen=True)
class Episode:
    """One episode: a run (index into the pool), its first second, a start and a goal station."""

    run: int
    t0: int
    start: str
    goal: str


def station_pairs(
    layout: PlanningLayout, min_m: float, max_m: float | None
) -> list[tuple[str, str]]:
    """Ordered (start, goal) station pairs whose obstacle-only path is ``min_m``..``max_m``
    metres.

    Raises:
        InputError: naming the station whose access point no other station can reach.
    """
    names = sorted(layout.access)
    dist = {
        (s, g): layout.distance(layout.access[s], layout.access[g])
        for g in names
        for s in names
        if s != g
    }
    for n in names:
        if not any(math.isfinite(d) for (s, _), d in dist.items() if s == n):
            raise InputError(
                f"layout {layout.key}", f"station {n!r}: no other station is reachable from it"
            )
    return [
        (s, g)
        for (s, g), d in dist.items()
        if math.isfinite(d) and d >= min_m and (max_m is None or d <= max_m)
    ]


def sample_episodes(
    rng: np.random.Generator,
    runs: Sequence[RunFrames],
    pairs: dict[str, list[tuple[str, str]]],
    n: int,
    length_s: int,
    pool: Sequence[int] | None = None,
    t_min: int = 0,
) -> list[Episode]:
    """``n`` episodes over the runs ``pool`` (indices into ``runs``, default all; round robin),
    random station pairs and first seconds ``t0 >= t_min`` that leave ``length_s`` seconds.

    Raises:
        InputError: naming the run when it is shorter than ``t_min + length_s``.
    """
    pool = list(range(len(runs))) if pool is None else list(pool)
    out = []
    for k in range(n):
        idx = pool[k % len(pool)]
        run = runs[idx]
        spare = run.frames.shape[0] - length_s - t_min
        if spare < 1:
            raise InputError(
                run.name,
                f"{run.frames.shape[0]} s recorded, an episode needs {t_min + length_s} s "
                "(shorten rl.env.max_episode_s or record longer runs)",
            )
        s, g = pairs[run.layout_id][int(rng.integers(len(pairs[run.layout_id])))]
        out.append(Episode(idx, t_min + int(rng.integers(spare)), s, g))
    return out
