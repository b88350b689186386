"""Layout statistics: does a layout have a factory's structure (aisles, rows, rooms with doors),
or is it an open hall strewn with wall stubs? For comparing generated layouts with the STAR
factory and the WFC samples side by side (:func:`stats_table`).

Conventions, on a class picture ``[H, W]`` (row 0 at the top) of ``cell_m`` metres a cell:

- *walkable*: floor and gate cells (not :func:`~heatfleet.layout.constraints.obstacles`); beyond
  the picture counts as open, as in the constraints module.
- *entrances*: :func:`~heatfleet.layout.constraints.entrances` (gate cells, and floor on the
  picture's border: the STAR factory's gap in its top wall, a sample's open edges).
- *inside*: the cells enclosed by the outermost ring of wall and gate cells, the ring included;
  the whole picture when that ring is open (no floor a worker reaches from an entrance lies
  inside it).
- *clearance*: from a cell centre to the nearest edge of an obstacle cell, taken as the
  Euclidean centre-to-centre distance minus half a cell (exact across axis-aligned walls).
- *square opening of k cells*: the union of every k × k square of walkable cells, squares one
  cell apart (any of 8 directions) connected. It keeps every opening at least k cells wide and
  closes narrower ones, exactly for axis-aligned walls at any cell size (a disk sampled at cell
  centres is one cell off for openings an even number of cells wide). Doors and aisles use it:
  its squares' centres are the cells of Chebyshev clearance at least k/2 cells, their union
  the dilation of those centres by k/2 cells.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, fields
from pathlib import Path

import numpy as np
from numpy.typing import NDArray
from scipy import ndimage

from heatfleet.grid import GridSpec
from heatfleet.layout.access import access_points
from heatfleet.layout.constraints import (
    Access,
    entrances,
    find_access,
    obstacles,
    reachable_from,
)
from heatfleet.layout.from_picture import rasterize_classes
from heatfleet.layout.generate import wfc_sample
from heatfleet.layout.objects_xml import read_objects_xml
from heatfleet.layout.picture import FLOOR, GATE, WALL
from heatfleet.layout.regions import extract_regions
from heatfleet.layout.wfc import symmetries, windows
from heatfleet.planning.costmap import obstacle_cost
from heatfleet.planning.fields import PlanningError, distance_field
from heatfleet.planning.goals import cells_goal
from heatfleet.planning.paths import free_value

EIGHT = np.ones((3, 3), dtype=bool)
"""8-connectivity structure for :func:`scipy.ndimage.label`."""


@dataclass(frozen=True)
class StatsParams:
    """How the statistics are measured.

    Attributes:
        door_max_m: widest opening (m) that counts as a door: a room is a walkable region that
            reaches the gate's region only through openings no wider.
        min_room_m2: least floor area (m²) of a room.
        min_aisle_m: least width (m) of an aisle for station access.
        worker_radius_m: worker radius (m) for access points and tortuosity paths.
        max_station_cells: longest station (cells) when stations come from a picture.
        tile_cells: cells per WFC tile side, for sample fidelity.
        symmetry: WFC symmetry (1, 2, 4, 8) of the sample's windows, for sample fidelity.
        fidelity_k: window sizes (tiles) of the sample fidelity.
    """

    door_max_m: float = 2.5
    min_room_m2: float = 16.0
    min_aisle_m: float = 2.0
    worker_radius_m: float = 0.3
    max_station_cells: int = 6
    tile_cells: int = 2
    symmetry: int = 8
    fidelity_k: tuple[int, ...] = (5, 7)

    def __post_init__(self) -> None:
        for name in ("door_max_m", "min_aisle_m", "worker_radius_m"):
            if getattr(self, name) <= 0:
                raise ValueError(f"stats.{name} must be > 0, got {getattr(self, name)}")
        if self.min_room_m2 < 0:
            raise ValueError(f"stats.min_room_m2 must be >= 0, got {self.min_room_m2}")
        if self.max_station_cells <= 0 or self.tile_cells <= 0:
            raise ValueError("stats.max_station_cells and stats.tile_cells must be > 0")
        if self.symmetry not in (1, 2, 4, 8):
            raise ValueError(f"stats.symmetry must be 1, 2, 4 or 8, got {self.symmetry}")
        if any(k < 1 for k in self.fidelity_k):
            raise ValueError(f"stats.fidelity_k must be >= 1, got {self.fidelity_k}")


DEFAULT_PARAMS = StatsParams()


@dataclass(frozen=True)
class LayoutStats:
    """Structure statistics of one layout (NaN where undefined, e.g. no station).

    Attributes:
        area_m2: area inside the outer wall (m²).
        walkable_share: floor and gate cells over the cells inside the outer wall.
        aisle_width_median_m, aisle_width_p10_m: median and 10th percentile of the aisle width
            (m) on the medial axis (:func:`ridge_widths`).
        wall_fragments: wall pieces (8-connected) neither joined to the outer wall nor bounding
            a room.
        fragment_wall_share: their share of the wall cells.
        rooms_with_door: rooms (:func:`find_rooms`) a worker can walk into from the gate.
        closed_rooms: rooms with no way in.
        stations: working stations.
        unreachable_stations: of them, those no worker can reach from the gate.
        aisle_access_share: share of the stations whose access point lies on an aisle at least
            ``min_aisle_m`` wide that connects to the gate (:func:`aisle_area`).
        tortuosity_median, tortuosity_max: path length over straight-line distance from the
            gate to the reachable stations' access points (:func:`tortuosity`).
        fidelity: ``(k, share)``: the share of the layout's k × k tile windows found in its
            sample (:func:`sample_fidelity`); empty without a sample.
    """

    area_m2: float
    walkable_share: float
    aisle_width_median_m: float
    aisle_width_p10_m: float
    wall_fragments: int
    fragment_wall_share: float
    rooms_with_door: int
    closed_rooms: int
    stations: int
    unreachable_stations: int
    aisle_access_share: float
    tortuosity_median: float
    tortuosity_max: float
    fidelity: tuple[tuple[int, float], ...] = ()

    def as_dict(self) -> dict[str, float | int]:
        """Flat mapping of every statistic; the fidelities as ``fidelity_<k>``."""
        out: dict[str, float | int] = {
            f.name: getattr(self, f.name) for f in fields(self) if f.name != "fidelity"
        }
        out.update({f"fidelity_{k}": v for k, v in self.fidelity})
        return out


def inside_outer_wall(picture: NDArray[np.integer]) -> NDArray[np.bool_]:
    """``[H, W]`` True inside the outermost closed ring of wall and gate cells (ring included).

    Cells 4-connected to beyond the picture through cells that are neither wall nor gate lie
    outside. The ring is closed when some floor cell a worker reaches from an entrance lies
    inside it; otherwise (the STAR factory's floor gap, a sample without a ring) the whole
    picture counts as inside.
    """
    p = np.asarray(picture)
    barrier = (p == WALL) | (p == GATE)
    labels, _ = ndimage.label(np.pad(~barrier, 1, constant_values=True))
    outside = (labels == labels[0, 0])[1:-1, 1:-1]
    walkable = ~obstacles(p)
    if not (reachable_from(entrances(p), walkable) & ~outside & ~barrier).any():
        return np.ones_like(outside)
    inside: NDArray[np.bool_] = ~outside
    return inside


def ridge_widths(walkable: NDArray[np.bool_], cell_m: float) -> NDArray[np.float64]:
    """Aisle width ``[H, W]`` (m) on the medial axis of the walkable cells, NaN elsewhere.

    Let ``d`` be the distance transform (cells, from a cell centre to the nearest obstacle
    cell centre). A walkable cell lies on a ridge of ``d`` when, along its row or its column,
    both neighbours are smaller (width ``2 d - 1`` cells: twice the clearance), or it and one
    neighbour tie as a two-cell plateau with smaller values beyond (width ``2 d`` cells: the
    axis runs between the two cells, an aisle an even number of cells across). Longer plateaus
    (along an aisle, the branches into concave corners) are no ridge, nor is a cell along an
    axis that leaves the picture within two cells. Where both a row and a column make a ridge,
    the wider counts.
    """
    walk = np.asarray(walkable, dtype=bool)
    width = np.full(walk.shape, np.nan)
    if walk.all():
        return width
    d = np.pad(ndimage.distance_transform_edt(walk), 2, constant_values=np.inf)
    h, w = walk.shape

    def at(dr: int, dc: int) -> NDArray[np.float64]:
        shifted: NDArray[np.float64] = d[2 + dr : 2 + dr + h, 2 + dc : 2 + dc + w]
        return shifted

    c = at(0, 0)
    for dr, dc in ((1, 0), (0, 1)):
        a, b = at(-dr, -dc), at(dr, dc)
        peak = (a < c) & (b < c)
        plateau = ((a < c) & (b == c) & (at(2 * dr, 2 * dc) < c)) | (
            (b < c) & (a == c) & (at(-2 * dr, -2 * dc) < c)
        )
        here = np.where(peak, 2 * c - 1, np.where(plateau, 2 * c, np.nan))
        width = np.fmax(width, here)
    width[~walk] = np.nan
    out: NDArray[np.float64] = width * cell_m
    return out


def _box_sums(mask: NDArray[np.bool_], k: int) -> NDArray[np.int64]:
    """Count of True cells in every k × k window, ``[H-k+1, W-k+1]`` (top-left corner)."""
    s = np.zeros((mask.shape[0] + 1, mask.shape[1] + 1), dtype=np.int64)
    s[1:, 1:] = np.cumsum(np.cumsum(mask, axis=0), axis=1)
    sums: NDArray[np.int64] = s[k:, k:] - s[:-k, k:] - s[k:, :-k] + s[:-k, :-k]
    return sums


def square_cover(squares: NDArray[np.bool_], k: int) -> NDArray[np.bool_]:
    """``[H, W]``: the union of the k × k squares whose top-left corners ``squares`` marks
    (``[H-k+1, W-k+1]``)."""
    sh, sw = squares.shape
    padded = np.zeros((sh + 2 * (k - 1), sw + 2 * (k - 1)), dtype=bool)
    padded[k - 1 : k - 1 + sh, k - 1 : k - 1 + sw] = squares
    covered: NDArray[np.bool_] = _box_sums(padded, k) > 0
    return covered


def gate_squares(
    picture: NDArray[np.integer], k: int
) -> tuple[NDArray[np.int32], NDArray[np.bool_]]:
    """The square opening of ``k`` cells (module docstring) as square components.

    Returns:
        ``(labels, gate)``, both by the squares' top-left corners ``[H-k+1, W-k+1]``: the
        component of every k × k walkable square (0: the square holds an obstacle), and True
        on the gate's region, the components with a square that holds an entrance cell.
    """
    p = np.asarray(picture)
    h, w = p.shape
    if k > min(h, w):
        empty = np.zeros((max(h - k + 1, 0), max(w - k + 1, 0)), dtype=np.int32)
        return empty, empty.astype(bool)
    fits = _box_sums(obstacles(p), k) == 0
    labels, _ = ndimage.label(fits, structure=EIGHT)
    at_gate = np.unique(labels[fits & (_box_sums(entrances(p), k) > 0)])
    return labels.astype(np.int32), np.isin(labels, at_gate) & fits


@dataclass(frozen=True)
class Rooms:
    """Rooms of a layout: how many have a door, how many none, and their cells ``[H, W]``."""

    with_door: int
    closed: int
    cells: NDArray[np.bool_]


def find_rooms(
    picture: NDArray[np.integer], cell_m: float, door_max_m: float, min_room_m2: float
) -> Rooms:
    """Rooms: walkable regions of at least ``min_room_m2`` cut off from the gate's region by
    closing every opening no wider than ``door_max_m``.

    Openings are closed by the square opening of ``floor(door_max_m / cell_m) + 1`` cells; each
    other component of it with enough area (the union of its squares) is a room. A room has a
    door when, in the picture itself, a point walker can reach it from an entrance.
    """
    p = np.asarray(picture)
    k = math.floor(door_max_m / cell_m + 1e-9) + 1
    labels, gate = gate_squares(p, k)
    reach = reachable_from(entrances(p), ~obstacles(p))
    cells = np.zeros(p.shape, dtype=bool)
    with_door = closed = 0
    for i in np.setdiff1d(np.unique(labels), [0, *np.unique(labels[gate])]):
        room = square_cover(labels == i, k)
        if np.count_nonzero(room) * cell_m**2 < min_room_m2:
            continue
        cells |= room
        if (room & reach).any():
            with_door += 1
        else:
            closed += 1
    return Rooms(with_door, closed, cells)


def wall_fragments(
    picture: NDArray[np.integer], inside: NDArray[np.bool_], room_cells: NDArray[np.bool_]
) -> tuple[int, float]:
    """Wall pieces (8-connected wall cells) that neither touch the outer wall nor bound a room.

    A piece touches the outer wall when it reaches the picture's border or borders (8-adjacent)
    a cell outside the outer wall; it bounds a room when it borders a room cell.

    Returns:
        ``(count, share)``: how many pieces, and their share of the wall cells inside.
    """
    wall = np.asarray(picture) == WALL
    labels, n = ndimage.label(wall, structure=EIGHT)
    edge = np.zeros_like(wall)
    edge[0, :] = edge[-1, :] = edge[:, 0] = edge[:, -1] = True
    keep = edge | ndimage.binary_dilation(~inside, EIGHT)
    keep |= ndimage.binary_dilation(room_cells, EIGHT)
    kept = np.unique(labels[wall & keep])
    fragment = wall & ~np.isin(labels, kept)
    count = n - kept.size
    total = np.count_nonzero(wall & inside)
    return count, (np.count_nonzero(fragment) / total if total else 0.0)


def aisle_area(
    picture: NDArray[np.integer], cell_m: float, min_aisle_m: float
) -> NDArray[np.bool_]:
    """``[H, W]`` True on the aisles at least ``min_aisle_m`` wide that connect to the gate.

    The aisle network is the gate's component of the square opening of
    ``ceil(min_aisle_m / cell_m)`` cells (the centres of Chebyshev clearance at least
    ``min_aisle_m / 2``); its area is the union of its squares (the network dilated by
    ``min_aisle_m / 2``).
    """
    k = math.ceil(min_aisle_m / cell_m - 1e-9)
    _, gate = gate_squares(picture, k)
    if gate.size == 0:
        return np.zeros(np.shape(picture), dtype=bool)
    return square_cover(gate, k)


def station_access(
    picture: NDArray[np.integer], cell_m: float, radius_m: float, max_station_cells: int
) -> list[Access | None]:
    """Access point of every working station of a picture (None: no worker reaches it), as
    :func:`~heatfleet.layout.constraints.find_access` finds them."""
    rects = [r for r, _ in extract_regions(picture, max_station_cells).stations]
    todo = list(rects)
    access, missing = find_access(picture, todo, cell_m, radius_m)
    while missing is not None:
        todo.remove(missing)
        access, missing = find_access(picture, todo, cell_m, radius_m)
    return [access.get(r) for r in rects]


def tortuosity(
    picture: NDArray[np.integer], cell_m: float, access: Sequence[Access], radius_m: float
) -> NDArray[np.float64]:
    """Path length over straight-line distance from the gate to every access point ``[S]``.

    The gate is the set of entrance cells. Path lengths come from a Field D* distance field to
    the entrance cells (node values 0 on their corners) on unit costs, the cells whose centre a
    worker's disk of ``radius_m`` cannot stand on blocked (as in the constraints module), read
    at the access point's centre. The straight line runs from that centre to the nearest point
    of the (unblocked) entrance cells. NaN where it is 0 (the access point lies on the gate)
    or no entrance cell is free.
    """
    p = np.asarray(picture)
    h, w = p.shape
    grid = GridSpec(0.0, 0.0, cell_m, w, h)  # picture rows as grid rows: the same distances
    cost = obstacle_cost(grid, obstacles(p), radius_m)
    gate = entrances(p) & np.isfinite(cost)
    out = np.full(len(access), np.nan)
    if not access or not gate.any():
        return out
    try:
        field = distance_field(cost, cells_goal(grid, cost, np.flatnonzero(gate)), cell_m)
    except PlanningError:
        return out
    gr, gc = np.nonzero(gate)
    for s, a in enumerate(access):
        dx = np.maximum(np.abs(gc - a.col) - 0.5, 0.0)  # cell centre to the gate cells' squares
        dy = np.maximum(np.abs(gr - a.row) - 0.5, 0.0)
        straight = float(np.hypot(dx, dy).min()) * cell_m
        path = free_value(field, cost, grid, (a.col + 0.5) * cell_m, (a.row + 0.5) * cell_m)
        if straight > 0 and math.isfinite(path):
            out[s] = path / straight
    return out


def wfc_tiles(picture: NDArray[np.integer], tile_cells: int) -> NDArray[np.int64]:
    """A picture as WFC sees it at tile scale ``[ceil(H/t), ceil(W/t)]``: the top-left cell of
    every tile, station types merged (:func:`~heatfleet.layout.generate.wfc_sample`), the gate
    as the floor WFC drew there."""
    tiles = wfc_sample(np.asarray(picture)[::tile_cells, ::tile_cells])
    return np.where(tiles == GATE, FLOOR, tiles)


def sample_fidelity(
    tiles: NDArray[np.integer], sample: NDArray[np.integer], k: int, symmetry: int
) -> float:
    """Share of the k × k windows of ``tiles`` ``[h, w]`` (not wrapping) that occur in the
    sample ``[sh, sw]`` (wrapping, as WFC reads its periodic samples), or in one of the first
    ``symmetry`` dihedral variants of its windows in WFC's order (1, 2, 4 or 8).

    Raises:
        ValueError: when ``symmetry`` is not 1, 2, 4 or 8, or ``tiles`` is smaller than k.
    """
    if symmetry not in (1, 2, 4, 8):
        raise ValueError(f"symmetry must be 1, 2, 4 or 8, got {symmetry}")
    t = np.asarray(tiles, dtype=np.int64)
    if k < 1 or k > min(t.shape):
        raise ValueError(f"k={k} does not fit the {t.shape[0]}×{t.shape[1]} tiles")
    known = {
        np.ascontiguousarray(v).tobytes()
        for win in windows(np.asarray(sample, dtype=np.int64), k, periodic=True)
        for v in symmetries(win.reshape(k, k))[:symmetry]
    }
    found = [row.tobytes() in known for row in windows(t, k, periodic=False)]
    return float(np.mean(found))


def _fidelity(
    picture: NDArray[np.integer], sample: NDArray[np.integer], params: StatsParams
) -> tuple[tuple[int, float], ...]:
    """``(k, fidelity)`` for every window size that fits the picture's tiles."""
    tiles = wfc_tiles(picture, params.tile_cells)
    s = wfc_sample(sample)
    return tuple(
        (k, sample_fidelity(tiles, s, k, params.symmetry))
        for k in params.fidelity_k
        if k <= min(tiles.shape)
    )


def _nan_stat(values: NDArray[np.float64], q: float) -> float:
    """The q-th percentile of the finite values, NaN when there are none."""
    finite = values[np.isfinite(values)]
    return float(np.percentile(finite, q)) if finite.size else math.nan


def _stats(
    picture: NDArray[np.integer],
    cell_m: float,
    access: Sequence[Access | None],
    sample: NDArray[np.integer] | None,
    params: StatsParams,
) -> LayoutStats:
    """Every statistic of a picture whose stations have the access points ``access``."""
    p = np.asarray(picture)
    inside = inside_outer_wall(p)
    walkable = ~obstacles(p)
    widths = ridge_widths(walkable, cell_m)[inside]
    rooms = find_rooms(p, cell_m, params.door_max_m, params.min_room_m2)
    fragments, fragment_share = wall_fragments(p, inside, rooms.cells)
    reached = [a for a in access if a is not None]
    aisles = aisle_area(p, cell_m, params.min_aisle_m)
    on_aisle = sum(bool(aisles[a.row, a.col]) for a in reached)
    tort = tortuosity(p, cell_m, reached, params.worker_radius_m)
    return LayoutStats(
        area_m2=float(np.count_nonzero(inside)) * cell_m**2,
        walkable_share=float(np.count_nonzero(walkable & inside) / np.count_nonzero(inside)),
        aisle_width_median_m=_nan_stat(widths, 50),
        aisle_width_p10_m=_nan_stat(widths, 10),
        wall_fragments=fragments,
        fragment_wall_share=fragment_share,
        rooms_with_door=rooms.with_door,
        closed_rooms=rooms.closed,
        stations=len(access),
        unreachable_stations=len(access) - len(reached),
        aisle_access_share=on_aisle / len(access) if access else math.nan,
        tortuosity_median=_nan_stat(tort, 50),
        tortuosity_max=_nan_stat(tort, 100),
        fidelity=() if sample is None else _fidelity(p, sample, params),
    )


def stats_of_picture(
    picture: NDArray[np.integer],
    cell_m: float,
    sample: NDArray[np.integer] | None = None,
    params: StatsParams = DEFAULT_PARAMS,
) -> LayoutStats:
    """Statistics of a class picture ``[H, W]`` at ``cell_m`` metres a cell.

    Stations are the picture's station rectangles (cut at ``params.max_station_cells``), with
    access points as the constraints module finds them. ``sample``: the WFC sample ``[sh, sw]``
    at tile scale (classes, e.g. :func:`heatfleet.layout.samples.sample`) for the fidelity.
    """
    p = np.asarray(picture)
    access = station_access(p, cell_m, params.worker_radius_m, params.max_station_cells)
    return _stats(p, cell_m, access, sample, params)


def stats_of_objects_xml(
    path: str | Path,
    bounds: tuple[float, float, float, float] | None = None,
    cell_m: float = 1.0,
    sample: NDArray[np.integer] | None = None,
    params: StatsParams = DEFAULT_PARAMS,
) -> LayoutStats:
    """Statistics of an Objects.xml layout rasterised at ``cell_m`` over ``bounds``
    (``(xmin, ymin, xmax, ymax)``; by default the walls' extent, see
    :meth:`~heatfleet.layout.objects_xml.FactoryLayout.heatmap_grid`).

    Stations are the layout's working-station objects, with the access points of
    :func:`~heatfleet.layout.access.access_points`.

    Raises:
        LayoutFormatError: naming a station or coffee machine no worker can reach.
    """
    layout = read_objects_xml(path)
    grid = layout.heatmap_grid(cell_m, bounds)
    points = access_points(layout, grid, params.worker_radius_m)
    access: list[Access | None] = []
    for o in layout.stations():
        i, j = grid.cell_at(*points[o.label])
        access.append(Access(grid.ny - 1 - j, i))  # picture row 0 is the grid's top row
    return _stats(rasterize_classes(layout, grid), cell_m, access, sample, params)


COLUMNS: dict[str, str] = {
    "area_m2": "area (m²)",
    "walkable_share": "walkable share",
    "aisle_width_median_m": "aisle width median (m)",
    "aisle_width_p10_m": "aisle width p10 (m)",
    "wall_fragments": "wall fragments",
    "fragment_wall_share": "fragment share of wall",
    "rooms_with_door": "rooms with door",
    "closed_rooms": "closed rooms",
    "stations": "stations",
    "unreachable_stations": "unreachable stations",
    "aisle_access_share": "stations on aisle (share)",
    "tortuosity_median": "tortuosity median (path/straight)",
    "tortuosity_max": "tortuosity max (path/straight)",
}
"""Table header of every statistic but the fidelities (``fidelity k×k (share)``)."""


def _cell(value: float | int | None) -> str:
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return "–"
    return str(value) if isinstance(value, int) else f"{value:.2f}"


def stats_table(rows: Mapping[str, LayoutStats]) -> str:
    """A Markdown table of layouts' statistics, one row per layout (by name), units in the
    header; the fidelity columns of every window size any row has ("–" where missing)."""
    ks = sorted({k for s in rows.values() for k, _ in s.fidelity})
    keys = [*COLUMNS, *(f"fidelity_{k}" for k in ks)]
    header = ["layout", *COLUMNS.values(), *(f"fidelity {k}×{k} (share)" for k in ks)]
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    for name, s in rows.items():
        d = s.as_dict()
        lines.append("| " + " | ".join([name, *(_cell(d.get(k)) for k in keys)]) + " |")
    return "\n".join(lines) + "\n"
