"""Where forecasting is hard: masks of the cells near stations, near doors and at aisle
crossings (:func:`place_masks`), and of cells by local worker density (:func:`density_masks`).

Masks are on the heatmap grid, ``[ny, nx]`` with row 0 at the bottom, or flat ``[B, C]`` in the
grid's flat order. Distances are in metres and become whole cells, ``floor(d / cell_m)``; a
cell *within d* of a set lies within Chebyshev distance ``d`` of it, edge to edge (the set
dilated by a square of ``floor(d / cell_m)`` cells). With distances in whole metres, a layout
drawn on a 1 m raster gives the same covered metres at 1, 0.5 and 0.25 m cells.

Conventions follow :mod:`heatfleet.layout.stats`, on the walkable mask instead of a class
picture (its operations are symmetric, so grid rows serve as picture rows): the *square opening
of k cells* is the union of every k × k square of walkable cells; it closes every opening
narrower than k cells and keeps the others. An opening of at most ``d`` metres is closed by
``k = floor(d / cell_m) + 1`` cells. Squares, free runs and 4-connected regions stop at the
grid's edge.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray
from scipy import ndimage

from heatfleet.forecast.features import reachable_cells
from heatfleet.heatmap.frame import CellObjects, HeatmapMeta
from heatfleet.layout.picture import FLOOR, WALL
from heatfleet.layout.stats import DEFAULT_PARAMS, gate_squares, square_cover

PLACES = ("station", "door", "crossing")
"""Keys of :func:`place_masks`."""

DENSITIES = ("quiet", "near_one", "crowded")
"""Keys of :func:`density_masks`."""

STATION_NEAR_M = 2.0
"""A cell is near a station within this distance (m) of a working station or coffee machine:
the worker at work (within 1 m, at the access point) and those queuing or passing by."""

DOOR_NEAR_M = 2.0
"""A cell is near a door within this distance (m) of an entrance or a door passage: the
workers about to pass it, slowed or bunched by the opening."""

DOOR_MAX_M = DEFAULT_PARAMS.door_max_m
"""Widest opening (m) that counts as a door, as :func:`heatfleet.layout.stats.find_rooms`
counts rooms (2.5 m)."""

ROOM_MIN_M2 = DEFAULT_PARAMS.min_room_m2
"""Least area (m²) of a region a door leads into, as for rooms in
:mod:`heatfleet.layout.stats` (16 m²): a smaller pocket behind a gap is no room."""

AISLE_MAX_M = 12.0
"""Widest aisle (m): floor that lies in a walkable square wider than this is open floor, never
a crossing. The STAR factory's bays between its wall rows are 12 m wide."""

ARM_M = 2.0
"""How far (m) a crossing's arm runs at least beyond the widest walkable square around the cell.
The runs across a corridor stay within its width; this margin keeps niches in its side (up to
``ARM_M`` deep) from counting as side aisles."""

DENSITY_RADIUS_M = 2.0
"""Half side (m) of the square box whose occupied cells measure the local density."""


def _cells(metres: float, cell_m: float) -> int:
    """Whole cells within ``metres`` (``floor(metres / cell_m)``, robust to rounding)."""
    return math.floor(metres / cell_m + 1e-9)


def _box_counts(mask: NDArray[np.bool_], n: int) -> NDArray[np.int64]:
    """``[..., ny, nx]``: True cells of ``mask [..., ny, nx]`` within ``n`` cells (Chebyshev) of
    each cell, the cell included; beyond the grid counts as False."""
    pad = [(0, 0)] * (mask.ndim - 2) + [(n + 1, n), (n + 1, n)]
    s = np.pad(mask, pad).astype(np.int64).cumsum(-2).cumsum(-1)
    k = 2 * n + 1
    counts: NDArray[np.int64] = (
        s[..., k:, k:] - s[..., :-k, k:] - s[..., k:, :-k] + s[..., :-k, :-k]
    )
    return counts


def _near(mask: NDArray[np.bool_], metres: float, cell_m: float) -> NDArray[np.bool_]:
    """``[ny, nx]``: cells within ``metres`` of a True cell of ``mask``."""
    near: NDArray[np.bool_] = _box_counts(mask, _cells(metres, cell_m)) > 0
    return near


def _picture(walkable: NDArray[np.bool_]) -> NDArray[np.int64]:
    """Class picture ``[ny, nx]`` of the walkable mask (floor, and wall for every obstacle), in
    grid rows."""
    return np.where(walkable, FLOOR, WALL).astype(np.int64)


def _edge_openings(walkable: NDArray[np.bool_]) -> NDArray[np.bool_]:
    """``[ny + 2, nx + 2]``, on the grid padded by one cell: the cells just beyond the walkable
    cells of the grid's border, the open edge where workers come in (the STAR factory's gap in
    its top wall; its gate object stands outside the heatmap area)."""
    out = np.zeros((walkable.shape[0] + 2, walkable.shape[1] + 2), dtype=bool)
    out[0, 1:-1] = walkable[0]
    out[-1, 1:-1] = walkable[-1]
    out[1:-1, 0] = walkable[:, 0]
    out[1:-1, -1] = walkable[:, -1]
    return out


def _opening(picture: NDArray[np.int64], k: int) -> NDArray[np.bool_]:
    """``[ny, nx]``: the square opening of ``k`` cells (cells of some k × k walkable square)."""
    if k > min(picture.shape):
        return np.zeros(picture.shape, dtype=bool)
    labels, _ = gate_squares(picture, k)
    return square_cover(labels > 0, k)


def _door_passages(picture: NDArray[np.int64], cell_m: float) -> NDArray[np.bool_]:
    """``[ny, nx]``: the door passages, narrow floor between two regions.

    Regions are the 4-connected components of at least :data:`ROOM_MIN_M2` of the square
    opening that closes openings up to :data:`DOOR_MAX_M`; narrow floor is the walkable rest. A
    4-connected piece of narrow floor is a door passage when it borders (4-adjacent) two or more
    regions: a gap through a wall, or a narrow corridor between two rooms.
    """
    wide = _opening(picture, _cells(DOOR_MAX_M, cell_m) + 1)
    regions, n = ndimage.label(wide)
    small = np.bincount(regions.ravel(), minlength=n + 1) * cell_m**2 < ROOM_MIN_M2
    small[0] = True
    regions[small[regions]] = 0
    narrow, _ = ndimage.label((picture != WALL) & ~wide)
    h, w = picture.shape
    padded = np.pad(regions, 1)
    pairs = np.concatenate(
        [
            np.stack([narrow, padded[1 + dr : 1 + dr + h, 1 + dc : 1 + dc + w]], axis=-1)
            for dr, dc in ((1, 0), (-1, 0), (0, 1), (0, -1))
        ]
    ).reshape(-1, 2)
    pairs = np.unique(pairs[(pairs > 0).all(axis=1)], axis=0)
    pieces, borders = np.unique(pairs[:, 0], return_counts=True)
    passages: NDArray[np.bool_] = np.isin(narrow, pieces[borders >= 2])
    return passages


def _free_runs(walkable: NDArray[np.bool_]) -> NDArray[np.int64]:
    """``[4, ny, nx]``: walkable cells in a row beyond each walkable cell towards +x, +y, -x and
    -y, up to the first obstacle or the grid's edge (meaningless on obstacles)."""
    runs = []
    for turn in range(4):
        w = np.rot90(walkable, turn)
        cols = np.arange(w.shape[1])
        stop = np.where(w, w.shape[1], cols)  # first obstacle column at or after each column
        stop = np.minimum.accumulate(stop[:, ::-1], axis=1)[:, ::-1]
        runs.append(np.rot90(stop - cols - 1, -turn))
    return np.stack(runs).astype(np.int64)


def _widest_square(picture: NDArray[np.int64], k_max: int) -> NDArray[np.int64]:
    """``[ny, nx]``: side (cells) of the largest walkable square holding each cell, capped at
    ``k_max``; 0 on obstacles."""
    side = np.zeros(picture.shape, dtype=np.int64)
    for k in range(1, k_max + 1):
        cover = _opening(picture, k)
        if not cover.any():
            break
        side[cover] = k
    return side


def _crossings(picture: NDArray[np.int64], cell_m: float) -> NDArray[np.bool_]:
    """``[ny, nx]``: aisle crossings, where three or four aisles meet.

    Let ``s`` be the side of the largest walkable square holding a walkable cell. The cell is a
    crossing when ``s`` is at most :data:`AISLE_MAX_M` (it is no open floor) and its free runs
    reach at least ``s +`` :data:`ARM_M` in three or more of the four axis directions. Across a
    corridor or a hall the runs stay within ``s``, so a straight corridor, an L bend or a hall
    has none (a hall wider than :data:`AISLE_MAX_M` is open floor anyway). Where two corridors
    cross, the square where they overlap is the crossing; at a T junction, the corridor's stretch
    in front of the stem.
    """
    walkable = picture != WALL
    k_open = _cells(AISLE_MAX_M, cell_m) + 1
    side = _widest_square(picture, k_open)
    runs = _free_runs(walkable)
    arms = (runs * cell_m >= side * cell_m + ARM_M - 1e-9).sum(axis=0)
    crossing: NDArray[np.bool_] = walkable & (side < k_open) & (arms >= 3)
    return crossing


def place_masks(
    walkable: NDArray[np.bool_], objects: CellObjects, cell_m: float
) -> dict[str, NDArray[np.bool_]]:
    """Cells near stations, near doors and at aisle crossings.

    Args:
        walkable: ``[ny, nx]`` True where no obstacle overlaps the cell (``walkable.npy``).
        objects: the layout's static objects per cell, ``n_cells = ny * nx``.
        cell_m: cell side (m).

    Returns:
        ``{place: [ny, nx] bool}`` for every place of :data:`PLACES`, each restricted to the
        cells a worker can touch (:func:`~heatfleet.forecast.features.reachable_cells`):

        - ``station``: within :data:`STATION_NEAR_M` of a cell listing a working station or a
          coffee machine.
        - ``door``: within :data:`DOOR_NEAR_M` of an entrance (a cell listing a gate object,
          or the grid's edge beside a walkable border cell) or of a door passage, a walkable
          passage at most :data:`DOOR_MAX_M` wide between two regions of at least
          :data:`ROOM_MIN_M2` (a gap through a wall, or a narrow corridor between rooms).
        - ``crossing``: walkable cells where aisles meet (three or four arms; see the module's
          constants :data:`AISLE_MAX_M` and :data:`ARM_M`).

    Raises:
        ValueError: when ``objects`` does not list the grid's cells.
    """
    walk = np.asarray(walkable, dtype=bool)
    if objects.n_cells != walk.size:
        raise ValueError(f"objects list {objects.n_cells} cells, the grid has {walk.size}")
    touch = reachable_cells(walk)
    picture = _picture(walk)
    stations = (objects.mask("station") | objects.mask("coffee")).reshape(walk.shape)
    gates = objects.mask("gate").reshape(walk.shape)
    doors = np.pad(gates | _door_passages(picture, cell_m), 1) | _edge_openings(walk)
    return {
        "station": _near(stations, STATION_NEAR_M, cell_m) & touch,
        "door": _near(doors, DOOR_NEAR_M, cell_m)[1:-1, 1:-1] & touch,
        "crossing": _crossings(picture, cell_m) & touch,
    }


def body_cells(human_radius_m: float, cell_m: float) -> int:
    """Cells one worker's disk of radius ``r`` can overlap at most: ``(ceil(2 r / cell_m) + 1)²``,
    the cells its bounding square can overlap (exact at 1 m cells and r = 0.3 m: 4)."""
    per_axis = math.ceil(2 * human_radius_m / cell_m - 1e-9) + 1
    return per_axis * per_axis


def density_masks(
    last_frame: NDArray[np.generic],
    shape: tuple[int, int],
    cell_m: float,
    human_radius_m: float = HeatmapMeta.human_radius_m,
) -> dict[str, NDArray[np.bool_]]:
    """Cells of every window by the occupied cells around them in its last history frame.

    The density of a cell is the number of occupied cells within :data:`DENSITY_RADIUS_M`
    (a square box, the cell included).

    Args:
        last_frame: ``[B, C]`` occupancy (or counts; ``> 0`` is occupied), ``C = ny * nx`` in the
            grid's flat order.
        shape: the grid's ``(ny, nx)``.
        cell_m: cell side (m).
        human_radius_m: the run's body radius (m).

    Returns:
        ``{bin: [B, C] bool}`` for every bin of :data:`DENSITIES`: ``quiet`` (no occupied cell
        near), ``near_one`` (1 to :func:`body_cells` occupied cells, what one worker can fill)
        and ``crowded`` (more, so at least two workers are near).
    """
    occ = np.asarray(last_frame) > 0
    if occ.ndim != 2 or occ.shape[1] != shape[0] * shape[1]:
        raise ValueError(f"last_frame must be [B, {shape[0] * shape[1]}], got {occ.shape}")
    grid = occ.reshape(occ.shape[0], *shape)
    density = _box_counts(grid, _cells(DENSITY_RADIUS_M, cell_m)).reshape(occ.shape)
    one = body_cells(human_radius_m, cell_m)
    return {
        "quiet": density == 0,
        "near_one": (density >= 1) & (density <= one),
        "crowded": density > one,
    }
