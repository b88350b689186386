"""Layout constraints (workflow step 2) and station access points.

A generated picture is accepted when it has the configured number of working stations of every
type and of coffee machines, enough free floor, and every station and coffee machine can be
reached from the gate by a worker of the configured radius. Reachability is exact for a disk on
the cell grid: a cell centre is *standable* when the worker's disk there overlaps no obstacle cell
(:func:`heatfleet.grid.disk_cells`), and workers move between 4-adjacent standable centres (the
swept band between two such centres touches no other cell). A station's *access point* is the
reachable standable cell beside it where a worker stands to work: next to the middle of a long
side when possible (the nearest such cell when the worker's radius keeps it off the object).
"""

from __future__ import annotations

import math
from collections import Counter, deque
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from heatfleet.grid import GridSpec, dilate_by_disk
from heatfleet.layout.picture import FLOOR, GATE
from heatfleet.layout.regions import Rect, Regions


@dataclass(frozen=True)
class Constraints:
    """What an accepted layout must satisfy.

    Attributes:
        stations_per_type: ``(min, max)`` working stations of each type 1–8.
        coffee_machines: ``(min, max)`` coffee machines.
        min_free_share: least share of floor among the cells inside the outer wall.
        worker_radius_m: radius of the worker used for reachability.
    """

    stations_per_type: tuple[int, int] = (2, 3)
    coffee_machines: tuple[int, int] = (1, 3)
    min_free_share: float = 0.6
    worker_radius_m: float = 0.3

    def __post_init__(self) -> None:
        for name in ("stations_per_type", "coffee_machines"):
            lo, hi = getattr(self, name)
            if not 0 <= lo <= hi:
                raise ValueError(f"constraints.{name} must be [min, max] with 0 <= min <= max")
        if not 0 <= self.min_free_share <= 1:
            raise ValueError(
                f"constraints.min_free_share must be in [0, 1], got {self.min_free_share}"
            )
        if self.worker_radius_m <= 0:
            raise ValueError(f"constraints.worker_radius_m must be > 0, got {self.worker_radius_m}")


@dataclass(frozen=True)
class Access:
    """Where a worker stands to use a station or coffee machine (picture row, column)."""

    row: int
    col: int


@dataclass
class Check:
    """Outcome of a constraint check: ``reason`` is empty when every constraint holds."""

    reason: str = ""
    detail: str = ""
    access: dict[Rect, Access] = field(default_factory=dict)
    free_share: float = 0.0

    @property
    def ok(self) -> bool:
        """Whether the layout is accepted."""
        return not self.reason


def obstacles(picture: NDArray[np.integer]) -> NDArray[np.bool_]:
    """Cells that block walking: everything but floor and gate."""
    p = np.asarray(picture)
    blocked: NDArray[np.bool_] = (p != FLOOR) & (p != GATE)
    return blocked


def standable(picture: NDArray[np.integer], cell_m: float, radius_m: float) -> NDArray[np.bool_]:
    """``[H, W]`` True where a worker's disk centred on the cell overlaps no obstacle cell.

    Beyond the picture counts as open (STAR's workers come in from a gate outside it;
    generated layouts are closed by their wall ring anyway).
    """
    h, w = picture.shape
    grid = GridSpec(0.0, 0.0, cell_m, w, h)  # picture rows as grid rows: the same geometry
    return ~dilate_by_disk(grid, obstacles(picture), radius_m)


def reachable_from(start: NDArray[np.bool_], free: NDArray[np.bool_]) -> NDArray[np.bool_]:
    """Cells of ``free`` 4-connected to any cell of ``start & free`` (breadth-first)."""
    h, w = free.shape
    seen = np.zeros_like(free)
    queue: deque[tuple[int, int]] = deque()
    for r, c in zip(*np.nonzero(start & free), strict=True):
        seen[r, c] = True
        queue.append((int(r), int(c)))
    while queue:
        r, c = queue.popleft()
        for dr, dc in ((1, 0), (-1, 0), (0, 1), (0, -1)):
            r2, c2 = r + dr, c + dc
            if 0 <= r2 < h and 0 <= c2 < w and free[r2, c2] and not seen[r2, c2]:
                seen[r2, c2] = True
                queue.append((r2, c2))
    return seen


def access_point(rect: Rect, ok: NDArray[np.bool_], margin: int = 1) -> Access | None:
    """The reachable standable cell beside ``rect`` (at most ``margin`` cells away): beside a
    long side if any, then the nearest ring, then nearest the side's middle."""
    h, w = ok.shape
    mid_r = (rect.r0 + rect.r1 - 1) / 2
    mid_c = (rect.c0 + rect.c1 - 1) / 2
    best: tuple[int, int, float, int, int] | None = None  # (rank, ring, to middle, r, c)
    for r in range(max(rect.r0 - margin, 0), min(rect.r1 + margin, h)):
        for c in range(max(rect.c0 - margin, 0), min(rect.c1 + margin, w)):
            if not ok[r, c]:
                continue
            dr = max(rect.r0 - r, r - rect.r1 + 1, 0)
            dc = max(rect.c0 - c, c - rect.c1 + 1, 0)
            if dr == dc == 0:  # inside
                continue
            beside_long = (dc and rect.height >= rect.width) or (dr and rect.width > rect.height)
            rank = 2 if (dr and dc) else (0 if beside_long else 1)  # off a corner comes last
            key = (rank, max(dr, dc), abs(r - mid_r) + abs(c - mid_c), r, c)
            if best is None or key < best:
                best = key
    return None if best is None else Access(best[3], best[4])


def check_layout(
    picture: NDArray[np.integer], regions: Regions, constraints: Constraints, cell_m: float
) -> Check:
    """Check a typed layout picture against the constraints; find the access points."""
    lo, hi = constraints.stations_per_type
    per_type = Counter(t for _, t in regions.stations)
    for k in range(1, 9):
        if not lo <= per_type[k] <= hi:
            return Check(
                "stations_per_type", f"type {k} has {per_type[k]} stations, need {lo}..{hi}"
            )
    clo, chi = constraints.coffee_machines
    if not clo <= len(regions.coffees) <= chi:
        return Check(
            "coffee_machines", f"{len(regions.coffees)} coffee machines, need {clo}..{chi}"
        )
    interior = np.asarray(picture)[1:-1, 1:-1]
    free_share = float(np.mean(interior == FLOOR))
    if free_share < constraints.min_free_share:
        return Check(
            "min_free_share", f"free floor {free_share:.2f} < {constraints.min_free_share}"
        )
    if not regions.gates:
        return Check("gate", "no gate in the picture")
    rects = [r for r, _ in regions.stations] + regions.coffees
    access, missing = find_access(picture, rects, cell_m, constraints.worker_radius_m)
    if missing is not None:
        return Check(
            "reachability",
            f"object at rows {missing.r0}-{missing.r1 - 1}, columns "
            f"{missing.c0}-{missing.c1 - 1} cannot be reached from the gate",
        )
    return Check(access=access, free_share=free_share)


def entrances(picture: NDArray[np.integer]) -> NDArray[np.bool_]:
    """Where workers enter: gate cells, and floor cells on the picture's border (the STAR
    factory's 10 m gap in its top wall; its gate object stands outside the heatmap area)."""
    p = np.asarray(picture)
    start = p == GATE
    border = np.zeros_like(start)
    border[0, :] = border[-1, :] = border[:, 0] = border[:, -1] = True
    entry: NDArray[np.bool_] = start | (border & (p == FLOOR))
    return entry


def find_access(
    picture: NDArray[np.integer], rects: list[Rect], cell_m: float, radius_m: float
) -> tuple[dict[Rect, Access], Rect | None]:
    """Access points of ``rects`` for a worker entering at :func:`entrances`.

    Returns:
        ``(access, missing)``: the access point of every rectangle, or the first rectangle that
        no worker can reach (then ``access`` is incomplete).
    """
    ok = standable(picture, cell_m, radius_m)
    reach = reachable_from(entrances(picture), ok)
    margin = math.ceil(radius_m / cell_m + 0.5)  # nearest ring whose centres clear the radius
    access: dict[Rect, Access] = {}
    for rect in rects:
        a = access_point(rect, reach, margin)
        if a is None:
            return access, rect
        access[rect] = a
    return access, None
