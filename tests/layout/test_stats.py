"""Layout statistics: aisle widths, rooms and doors, wall fragments, aisle access, tortuosity,
sample fidelity, and the comparison table."""

from __future__ import annotations

import math

import numpy as np
import pytest

from heatfleet.layout.constraints import obstacles
from heatfleet.layout.picture import GATE, STATION_1, WALL
from heatfleet.layout.samples import SAMPLES, sample
from heatfleet.layout.stats import (
    COLUMNS,
    LayoutStats,
    StatsParams,
    aisle_area,
    find_rooms,
    inside_outer_wall,
    ridge_widths,
    sample_fidelity,
    station_access,
    stats_of_objects_xml,
    stats_of_picture,
    stats_table,
    tortuosity,
    wall_fragments,
)
from tests.conftest import EXTERNAL


def ringed(h: int, w: int, gate: tuple[int, int] | None = None) -> np.ndarray:
    """Floor ``[h, w]`` in a one-cell wall ring, with gate cells in the top row's columns
    ``gate[0]..gate[1]-1``."""
    p = np.zeros((h, w), dtype=np.int64)
    p[0, :] = p[-1, :] = p[:, 0] = p[:, -1] = WALL
    if gate is not None:
        p[0, gate[0] : gate[1]] = GATE
    return p


def box(p: np.ndarray, r0: int, c0: int, r1: int, c1: int) -> None:
    """Draw the one-cell wall outline of rows ``r0..r1``, columns ``c0..c1`` (inclusive)."""
    p[r0, c0 : c1 + 1] = p[r1, c0 : c1 + 1] = WALL
    p[r0 : r1 + 1, c0] = p[r0 : r1 + 1, c1] = WALL


@pytest.mark.parametrize("cell_m", [0.5, 1.0])
@pytest.mark.parametrize("width_m", [2.0, 3.0, 4.0])
def test_corridor_width_on_the_medial_axis(width_m: float, cell_m: float) -> None:
    n = round(width_m / cell_m)
    p = np.full((n + 2, round(30 / cell_m)), WALL, dtype=np.int64)
    p[1:-1, 1:-1] = 0
    widths = ridge_widths(~obstacles(p), cell_m)
    assert np.isfinite(widths).sum() > 10
    assert abs(np.nanmedian(widths) - width_m) <= cell_m
    stats = stats_of_picture(p, cell_m)
    assert abs(stats.aisle_width_median_m - width_m) <= cell_m
    assert stats.walkable_share == pytest.approx(np.mean(p == 0))


def test_widths_need_an_obstacle() -> None:
    assert np.isnan(ridge_widths(np.ones((5, 6), dtype=bool), 1.0)).all()


def test_inside_is_the_outer_ring_or_the_whole_picture() -> None:
    p = np.zeros((20, 20), dtype=np.int64)
    p[3:17, 3:17] = ringed(14, 14, gate=(5, 9))
    inside = inside_outer_wall(p)
    expect = np.zeros_like(inside)
    expect[3:17, 3:17] = True
    assert (inside == expect).all()
    p[16, 10] = 0  # a floor gap opens the ring: the outside floor joins the inside floor
    assert inside_outer_wall(p).all()


@pytest.fixture(scope="module")
def rooms_layout() -> np.ndarray:
    """A 40 m hall entered by a top gate: a room with a 2 m door, a closed room, a closed box
    too small for a room, an enclosure with a 4 m opening, a wall stub, and a wall joined to
    the outer wall."""
    p = ringed(40, 40, gate=(18, 23))
    box(p, 5, 3, 14, 14)
    p[14, 8:10] = 0  # room A's door, 2 cells wide
    box(p, 5, 25, 14, 36)  # room B, closed
    box(p, 17, 25, 21, 29)  # a closed box of 3 x 3 m inside
    box(p, 25, 3, 34, 14)
    p[34, 7:11] = 0  # a 4 m opening: no door
    p[25:27, 25:31] = WALL  # a stub
    p[30:39, 20:22] = WALL  # joined to the outer wall
    return p


def test_rooms_with_and_without_doors(rooms_layout: np.ndarray) -> None:
    rooms = find_rooms(rooms_layout, 1.0, door_max_m=2.5, min_room_m2=16.0)
    assert (rooms.with_door, rooms.closed) == (1, 1)
    assert rooms.cells[6:14, 4:14].all() and rooms.cells[6:14, 26:36].all()
    assert not rooms.cells[26:34, 4:14].any()
    wider = find_rooms(rooms_layout, 1.0, door_max_m=4.0, min_room_m2=16.0)
    assert wider.closed == 1 and wider.cells[26:34, 4:14].all()  # the 4 m opening is a door
    tiny = find_rooms(rooms_layout, 1.0, door_max_m=2.5, min_room_m2=4.0)
    assert (tiny.with_door, tiny.closed) == (1, 2)


def test_rooms_at_half_metre_cells(rooms_layout: np.ndarray) -> None:
    fine = np.kron(rooms_layout, np.ones((2, 2), dtype=np.int64))
    rooms = find_rooms(fine, 0.5, door_max_m=2.5, min_room_m2=16.0)
    assert (rooms.with_door, rooms.closed) == (1, 1)


def test_wall_fragments_leave_out_the_outer_wall_and_room_walls(
    rooms_layout: np.ndarray,
) -> None:
    p = rooms_layout
    inside = inside_outer_wall(p)
    assert inside.all()
    rooms = find_rooms(p, 1.0, door_max_m=2.5, min_room_m2=16.0)
    count, share = wall_fragments(p, inside, rooms.cells)
    stub, small_box = 12, 16
    open_box = 2 * 10 + 2 * 12 - 4 - 4
    assert count == 3  # the stub, the small box and the open enclosure
    assert share == pytest.approx((stub + small_box + open_box) / np.count_nonzero(p == WALL))
    stats = stats_of_picture(p, 1.0)
    assert (stats.wall_fragments, stats.rooms_with_door, stats.closed_rooms) == (3, 1, 1)


@pytest.fixture(scope="module")
def aisle_layout() -> np.ndarray:
    """Station S1 faces a 3 m aisle between two walls; station S2 stands in a pocket entered
    through a 1 m gap."""
    p = ringed(30, 30, gate=(20, 26))
    p[5:25, 10] = WALL
    p[5:25, 16] = WALL
    p[10:14, 14:16] = STATION_1  # S1, its back against the right wall
    box(p, 5, 19, 14, 28)
    p[5, 24] = 0  # the pocket's 1 m gap
    p[8:12, 22:24] = STATION_1  # S2
    return p


def test_aisle_access(aisle_layout: np.ndarray) -> None:
    access = station_access(aisle_layout, 1.0, 0.3, 6)
    assert len(access) == 2 and all(a is not None for a in access)
    s1, s2 = sorted((a for a in access if a is not None), key=lambda a: a.col)
    assert s1.col == 13  # in the aisle, beside S1's long side
    area = aisle_area(aisle_layout, 1.0, 2.0)
    assert area[s1.row, s1.col] and not area[s2.row, s2.col]
    assert area[6:24, 11:14].all() and not area[6:14, 20:28].any()
    assert not aisle_area(aisle_layout, 1.0, 4.0)[s1.row, s1.col]
    stats = stats_of_picture(aisle_layout, 1.0)
    assert (stats.stations, stats.unreachable_stations) == (2, 0)
    assert stats.aisle_access_share == 0.5
    narrow = stats_of_picture(aisle_layout, 1.0, params=StatsParams(min_aisle_m=4.0))
    assert narrow.aisle_access_share == 0.0


def test_aisle_access_at_half_metre_cells(aisle_layout: np.ndarray) -> None:
    fine = np.kron(aisle_layout, np.ones((2, 2), dtype=np.int64))
    stats = stats_of_picture(fine, 0.5, params=StatsParams(max_station_cells=8))
    assert stats.stations == 2 and stats.aisle_access_share == 0.5


def test_tortuosity_straight_and_around_a_wall() -> None:
    p = ringed(30, 30, gate=(13, 17))
    p[20:24, 14:16] = STATION_1
    (a,) = station_access(p, 1.0, 0.3, 6)
    assert a is not None
    (straight,) = tortuosity(p, 1.0, [a], 0.3)
    assert straight == pytest.approx(1.0, abs=0.03)
    p[10, 3:27] = WALL
    (around,) = tortuosity(p, 1.0, [a], 0.3)
    assert around > 1.1
    stats = stats_of_picture(p, 1.0)
    assert stats.tortuosity_median == stats.tortuosity_max == pytest.approx(around)


def test_tortuosity_without_a_gate_is_nan() -> None:
    p = ringed(12, 12)
    p[5:9, 5:7] = STATION_1
    stats = stats_of_picture(p, 1.0)
    assert stats.unreachable_stations == 1
    assert math.isnan(stats.tortuosity_median) and stats.aisle_access_share == 0.0


@pytest.mark.parametrize("name", list(SAMPLES))
def test_a_sample_is_faithful_to_itself(name: str) -> None:
    s = sample(name)
    for k in (5, 7):
        for symmetry in (1, 8):
            assert sample_fidelity(s, s, k, symmetry) == 1.0
    turned = np.rot90(s)
    assert sample_fidelity(turned, s, 5, 8) == 1.0
    assert sample_fidelity(turned, s, 5, 1) < 1.0
    drawn = np.kron(s, np.ones((2, 2), dtype=np.int64))  # at tile scale, 2-cell tiles
    assert stats_of_picture(drawn, 1.0, sample=s).fidelity == ((5, 1.0), (7, 1.0))


def test_a_random_picture_is_not_faithful() -> None:
    noise = np.random.default_rng(0).integers(0, 12, (30, 30))
    assert sample_fidelity(noise, sample("hall"), 5, 8) < 0.01


def test_fidelity_refuses_bad_arguments() -> None:
    s = sample("hall")
    with pytest.raises(ValueError, match="symmetry"):
        sample_fidelity(s, s, 5, 3)
    with pytest.raises(ValueError, match="does not fit"):
        sample_fidelity(s[:4, :4], s, 5, 8)


def test_star_factory() -> None:
    stats = stats_of_objects_xml(
        EXTERNAL / "layouts/seed_factory_objects.xml", (-50.0, -50.0, 50.0, 50.0), 1.0
    )
    assert stats.area_m2 == 10000.0
    assert (stats.stations, stats.unreachable_stations) == (20, 0)
    assert 0.8 < stats.walkable_share < 0.95
    assert stats.aisle_width_p10_m >= 2.0
    assert 1.0 - 0.03 <= stats.tortuosity_median <= stats.tortuosity_max
    assert stats.fidelity == ()


def test_table_and_dict() -> None:
    s = sample("cells")
    rows = {
        "cells": stats_of_picture(np.kron(s, np.ones((2, 2), dtype=np.int64)), 1.0, sample=s),
        "corridor": stats_of_picture(ringed(8, 30), 1.0),
    }
    d = rows["cells"].as_dict()
    assert set(d) == {*COLUMNS, "fidelity_5", "fidelity_7"}
    table = stats_table(rows).splitlines()
    assert len(table) == 4
    assert "aisle width median (m)" in table[0] and "fidelity 7×7 (share)" in table[0]
    assert table[2].startswith("| cells |") and table[2].endswith("| 1.00 | 1.00 |")
    assert table[3].endswith("| – | – |")


def test_params_are_checked() -> None:
    with pytest.raises(ValueError, match="door_max_m"):
        StatsParams(door_max_m=0.0)
    with pytest.raises(ValueError, match="symmetry"):
        StatsParams(symmetry=3)
    assert isinstance(stats_of_picture(ringed(8, 8), 1.0), LayoutStats)
