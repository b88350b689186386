"""Masks of hard places (stations, doors, aisle crossings) and of local density, on layouts
whose answer is known."""

from __future__ import annotations

import json

import numpy as np
import pytest
from numpy.typing import NDArray

from heatfleet.forecast.features import reachable_cells
from heatfleet.forecast.places import (
    DENSITIES,
    PLACES,
    body_cells,
    density_masks,
    place_masks,
)
from heatfleet.heatmap.frame import CellObject, CellObjects
from heatfleet.heatmap.parquet import read_objects
from tests.conftest import REPO

Mask = NDArray[np.bool_]


def _objects(walkable: Mask, **cells: list[tuple[int, int]]) -> CellObjects:
    """Objects of ``kind=[(row, col), …]``, one object per cell, on the walkable mask's grid."""
    nx = walkable.shape[1]
    rows = [
        CellObject(r * nx + c, f"{kind}{i}", kind, 1 if kind == "station" else 0)
        for kind, where in cells.items()
        for i, (r, c) in enumerate(where)
    ]
    return CellObjects(walkable.size, tuple(rows))


def _no_objects(walkable: Mask) -> CellObjects:
    return CellObjects(walkable.size, ())


def _box(mask: Mask, n: int) -> Mask:
    """Cells within ``n`` cells (Chebyshev) of a True cell, by brute force."""
    out = np.zeros_like(mask)
    for r, c in zip(*np.nonzero(mask), strict=True):
        out[max(r - n, 0) : r + n + 1, max(c - n, 0) : c + n + 1] = True
    return out


def _cells(mask: Mask) -> set[tuple[int, int]]:
    return {(int(r), int(c)) for r, c in zip(*np.nonzero(mask), strict=True)}


def _solid(ny: int, nx: int) -> Mask:
    return np.zeros((ny, nx), dtype=bool)


def _hall(ny: int, nx: int) -> Mask:
    """A hall of ``(ny-2) × (nx-2)`` walkable cells inside a one-cell wall ring."""
    w = _solid(ny, nx)
    w[1:-1, 1:-1] = True
    return w


def _plus() -> Mask:
    """Two 2-cell corridors crossing at rows/columns 14–15 of a 30 × 30 block."""
    w = _solid(30, 30)
    w[14:16, 1:-1] = True
    w[1:-1, 14:16] = True
    return w


def test_plus_junction_crossing_is_the_centre() -> None:
    w = _plus()
    crossing = place_masks(w, _no_objects(w), 1.0)["crossing"]
    assert _cells(crossing) == {(14, 14), (14, 15), (15, 14), (15, 15)}


def test_t_junction_counts() -> None:
    w = _solid(30, 30)
    w[14:16, 1:-1] = True  # the corridor
    w[1:14, 14:16] = True  # the stem, from below
    crossing = place_masks(w, _no_objects(w), 1.0)["crossing"]
    assert _cells(crossing) == {(14, 14), (14, 15), (15, 14), (15, 15)}


def _corridor() -> Mask:
    w = _solid(12, 40)
    w[5:7, 1:-1] = True
    return w


def _niche() -> Mask:
    """The corridor with a niche 1 cell wide and 2 deep in its side: no side aisle."""
    w = _corridor()
    w[3:5, 20] = True
    return w


def _bend() -> Mask:
    w = _solid(30, 30)
    w[14:16, 1:16] = True
    w[1:16, 14:16] = True
    return w


@pytest.mark.parametrize(
    "walkable",
    [_hall(12, 30), _hall(40, 40), _corridor(), _niche(), _bend()],
    ids=["hall 10 m", "hall 38 m", "corridor", "niche", "L bend"],
)
def test_halls_corridors_and_bends_have_no_crossing(walkable: Mask) -> None:
    assert not place_masks(walkable, _no_objects(walkable), 1.0)["crossing"].any()


def _split_hall(gap: int) -> Mask:
    """A 10 × 20 hall split by a wall at column 10 with a ``gap``-cell opening at rows 5…"""
    w = _hall(12, 22)
    w[1:-1, 10] = False
    w[5 : 5 + gap, 10] = True
    return w


def test_wall_gap_makes_a_door_around_it() -> None:
    w = _split_hall(1)
    door = place_masks(w, _no_objects(w), 1.0)["door"]
    gap = _solid(*w.shape)
    gap[5, 10] = True
    assert (door == (_box(gap, 2) & reachable_cells(w))).all()


def test_an_opening_wider_than_a_door_is_none() -> None:
    w = _split_hall(3)
    assert not place_masks(w, _no_objects(w), 1.0)["door"].any()


def test_a_dead_end_or_a_closet_is_no_door() -> None:
    w = _hall(14, 20)
    w[:, 13:] = False  # the hall is 12 × 12; beyond its right wall …
    w[3, 13:18] = True  # … a dead-end passage,
    w[8:11, 15:18] = True  # … and a 3 × 3 closet (9 m² < 16 m²) behind a 1-cell gap
    w[9, 13:15] = True
    assert not place_masks(w, _no_objects(w), 1.0)["door"].any()


def test_gate_object_makes_a_door() -> None:
    w = _hall(20, 20)
    door = place_masks(w, _objects(w, gate=[(10, 10)]), 1.0)["door"]
    assert _cells(door) == {(r, c) for r in range(8, 13) for c in range(8, 13)}


def test_open_edge_of_the_grid_is_an_entrance() -> None:
    w = _hall(20, 20)
    w[-1, 8:11] = True  # a 3-cell gap in the top wall, as in the STAR factory
    door = place_masks(w, _no_objects(w), 1.0)["door"]
    assert _cells(door) == {(r, c) for r in (18, 19) for c in range(6, 13)}


def test_station_object_makes_a_station_mask_of_the_radius() -> None:
    w = _hall(20, 20)
    w[10, 10] = False
    station = place_masks(w, _objects(w, station=[(10, 10)]), 1.0)["station"]
    assert _cells(station) == {(r, c) for r in range(8, 13) for c in range(8, 13)}
    coffee = place_masks(w, _objects(w, coffee=[(10, 10)]), 1.0)["station"]
    assert (coffee == station).all()


def _mixed() -> tuple[Mask, CellObjects]:
    """A + junction of 3-cell corridors, a room joined to it by a 1-cell passage, a gate and a
    station, on a 1 m raster."""
    w = _solid(30, 30)
    w[13:16, 1:-1] = True
    w[1:-1, 13:16] = True
    w[2:11, 2:11] = True  # the room
    w[6, 11:13] = True  # its door passage
    return w, _objects(w, gate=[(20, 14)], station=[(20, 16)])


def _finer(walkable: Mask, objects: CellObjects, f: int) -> tuple[Mask, CellObjects]:
    """The same layout with every cell split into ``f × f`` cells."""
    nx = walkable.shape[1]
    rows = [
        CellObject((r * f + a) * nx * f + c * f + b, o.name, o.kind, o.station_type)
        for o in objects.rows
        for r, c in [divmod(o.cell, nx)]
        for a in range(f)
        for b in range(f)
    ]
    return np.kron(walkable, np.ones((f, f), dtype=bool)), CellObjects(
        walkable.size * f * f, tuple(rows)
    )


def test_masks_scale_with_cell_m() -> None:
    w, objects = _mixed()
    coarse = place_masks(w, objects, 1.0)
    fine_w, fine_objects = _finer(w, objects, 2)
    fine = place_masks(fine_w, fine_objects, 0.5)
    for place in PLACES:
        assert coarse[place].any(), place
        upsampled = np.kron(coarse[place], np.ones((2, 2), dtype=bool))
        assert (upsampled & fine_w == fine[place] & fine_w).all(), place
        assert np.count_nonzero(coarse[place] & w) == np.count_nonzero(fine[place] & fine_w) / 4


def test_masks_stay_within_reachable_cells() -> None:
    rng = np.random.default_rng(3)
    w = rng.random((40, 40)) < 0.8
    cells = [divmod(int(k), 40) for k in rng.choice(w.size, 9, replace=False)]
    objects = _objects(w, station=cells[:3], coffee=cells[3:6], gate=cells[6:])
    masks = place_masks(w, objects, 1.0)
    assert set(masks) == set(PLACES)
    touch = reachable_cells(w)
    for place, mask in masks.items():
        assert mask.shape == w.shape and mask.dtype == bool
        assert not (mask & ~touch).any(), place


def test_objects_must_fit_the_grid() -> None:
    w = _hall(5, 5)
    with pytest.raises(ValueError, match="objects list 9 cells"):
        place_masks(w, CellObjects(9, ()), 1.0)


def _density_brute(frame: Mask, n: int) -> NDArray[np.int64]:
    ny, nx = frame.shape
    out = np.zeros(frame.shape, dtype=np.int64)
    for r in range(ny):
        for c in range(nx):
            out[r, c] = frame[max(r - n, 0) : r + n + 1, max(c - n, 0) : c + n + 1].sum()
    return out


def test_body_cells() -> None:
    assert body_cells(0.3, 1.0) == 4
    assert body_cells(0.3, 0.5) == 9
    assert body_cells(0.5, 0.5) == 9  # a 1 m disk spans up to 3 cells of 0.5 m per axis


@pytest.mark.parametrize(("cell_m", "n"), [(1.0, 2), (0.5, 4)])
def test_density_bins_match_a_brute_force_count(cell_m: float, n: int) -> None:
    rng = np.random.default_rng(0)
    shape = (15, 17)
    sparse_to_dense = np.array([[0.01], [0.1], [0.4]])  # so that every bin occurs
    occupied = rng.random((3, shape[0] * shape[1])) < sparse_to_dense
    counts = occupied * rng.integers(1, 3, occupied.shape)
    masks = density_masks(counts.astype(np.uint8), shape, cell_m, human_radius_m=0.3)
    assert list(masks) == list(DENSITIES)
    one = body_cells(0.3, cell_m)
    for b in range(3):
        density = _density_brute(counts[b].reshape(shape) > 0, n).ravel()
        assert (masks["quiet"][b] == (density == 0)).all()
        assert (masks["near_one"][b] == ((density >= 1) & (density <= one))).all()
        assert (masks["crowded"][b] == (density > one)).all()
    stacked = np.stack([masks[k] for k in DENSITIES])
    assert (stacked.sum(axis=0) == 1).all()
    assert all(m.any() for m in masks.values())


def test_density_rejects_a_frame_of_another_grid() -> None:
    with pytest.raises(ValueError, match=r"last_frame must be \[B, 12\]"):
        density_masks(np.zeros((2, 10), dtype=np.uint8), (3, 4), 1.0)


def test_star_factory_masks_cover_plausible_shares() -> None:
    folder = REPO / "data" / "layouts" / "star_factory"
    if not (folder / "walkable.npy").is_file():
        pytest.skip("data/layouts/star_factory is not built (stage sim_configs)")
    w = np.load(folder / "walkable.npy")
    cell_m = json.loads((folder / "grid.json").read_text())["cell"]
    masks = place_masks(w, read_objects(folder / "objects.parquet"), cell_m)
    touch = np.count_nonzero(reachable_cells(w))
    shares = {k: np.count_nonzero(m) / touch for k, m in masks.items()}
    print(
        "star_factory shares of reachable cells:",
        {k: round(float(v), 4) for k, v in shares.items()},
    )
    assert 0.05 < shares["station"] < 0.3
    assert 0.0 < shares["door"] < 0.05
    assert 0.0 < shares["crossing"] < 0.1
