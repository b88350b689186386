"""The factory tileset (pictures, symmetry classes, rules) and the tiled layouts made of it."""

from __future__ import annotations

import itertools
from pathlib import Path

import numpy as np
import pytest

from heatfleet.layout.constraints import Constraints
from heatfleet.layout.factory_tiles import (
    ALL,
    CLASSES,
    TILES,
    TOUCH,
    may_touch,
    write_tileset,
)
from heatfleet.layout.generate_tiled import (
    BOTTOM,
    LEFT,
    RIGHT,
    TOP,
    TiledLayoutGenerator,
    TiledParams,
    assign_types,
    tile_characters,
)
from heatfleet.layout.picture import STATION_1, WALL, is_station
from heatfleet.layout.regions import Rect, extract_regions
from heatfleet.layout.stats import find_rooms, stats_of_picture
from heatfleet.layout.tiled import SimpleTiledWFC, read_tileset

CONSTRAINTS = Constraints(stations_per_type=(2, 3), coffee_machines=(1, 4), min_free_share=0.5)


@pytest.fixture(scope="module")
def xml(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return write_tileset(tmp_path_factory.mktemp("tiles"))


def test_touch_is_symmetric_and_keeps_rooms_closed() -> None:
    assert all((b, a) in TOUCH for a, b in TOUCH)
    assert (".", "r") not in TOUCH and ("#", "r") not in TOUCH  # hall floor, room walls
    assert ("b", ".") not in TOUCH and ("B", "B") not in TOUCH  # a bay's wall ends in its tile


def test_the_written_tileset_reads_back_with_the_rules_of_its_pictures(xml: Path) -> None:
    """Every orientation's picture (read back through the XML and PNGs) and every allowed pair
    follow from the cell characters: the declared symmetry classes agree with the pictures."""
    ts = read_tileset(xml)
    chars = tile_characters(ts)
    assert ts.count == sum({"X": 1, "I": 2, "L": 4, "T": 4, "F": 8}[t.symmetry] for t in TILES)
    for t in range(ts.count):
        for s, image in enumerate(ts.action[t]):
            turned = np.rot90(chars[t], s % 4)
            assert (chars[image] == (turned[:, ::-1] if s >= 4 else turned)).all(), (t, s)
    for left in range(ts.count):
        for right in range(ts.count):
            assert ts.horizontal[left, right] == may_touch(chars[left], chars[right])
            assert ts.vertical[left, right] == may_touch(
                np.rot90(chars[left]), np.rot90(chars[right])
            )  # turned a quarter counter-clockwise, the upper one sits left of the lower one


@pytest.mark.parametrize("subset", ALL)
def test_subsets_hold_only_their_tiles(xml: Path, subset: str) -> None:
    ts = read_tileset(xml, subset)
    assert set(ts.tiles) == {t.name for t in TILES if subset in t.subsets}


def test_tile_characters_refuse_a_colour_of_no_character(xml: Path, tmp_path: Path) -> None:
    from PIL import Image

    ts = read_tileset(xml)
    folder = tmp_path / "factory"
    folder.mkdir()
    for name in ts.tiles:
        Image.open(xml.parent / "factory" / f"{name}.png").save(folder / f"{name}.png")
    pic = np.array(Image.open(folder / "floor.png"))
    pic[2, 3] = (1, 2, 3)
    Image.fromarray(pic).save(folder / "floor.png")
    (tmp_path / "factory.xml").write_text(xml.read_text())
    with pytest.raises(ValueError, match=r"factory\.xml: tile 'floor 0' pixel \(2, 3\)"):
        tile_characters(read_tileset(tmp_path / "factory.xml"))


def test_fixed_cells_put_the_outer_wall_outwards_and_the_gate_on_top(xml: Path) -> None:
    gen = TiledLayoutGenerator(
        read_tileset(xml, "hall"), TiledParams(tiles_x=8, tiles_y=6), CONSTRAINTS
    )
    mask = gen.allowed(gate_at=3)
    assert mask.any(axis=2).all()
    for y, x in itertools.product(range(6), range(8)):
        allowed = np.flatnonzero(mask[y, x])
        on = {TOP: y == 0, BOTTOM: y == 5, LEFT: x == 0, RIGHT: x == 7}
        assert {gen.sides[t] for t in allowed} == {frozenset(s for s, b in on.items() if b)}
        gate = gen.gates[allowed]
        assert gate.all() if (y, x) == (0, 3) else not gate.any(), (y, x)
    assert (np.flatnonzero(mask[1, 3]) == [gen.floor]).all()  # the main aisle below the gate
    assert (np.flatnonzero(mask[3, 1:7].any(axis=0)) == [gen.floor]).all()  # across the middle


def test_touching_stations_never_share_a_type() -> None:
    stations = [Rect(0, 6 * i, 2, 6 * i + 6) for i in range(9)] + [Rect(2, 0, 4, 6)]
    picture = np.zeros((6, 54), dtype=np.int64)
    typed = assign_types(picture, stations, np.random.default_rng(0))
    types = [int(typed[r.r0, r.c0]) - STATION_1 + 1 for r in stations]
    assert all(a != b for a, b in itertools.pairwise(types[:9]))
    assert types[9] != types[0]
    assert sorted(r for r, _ in extract_regions(typed, 6).stations) == sorted(stations)
    assert max(np.bincount(types)) - min(np.bincount(types)[1:]) <= 1  # shares as even as can be


@pytest.mark.parametrize("subset", ALL)
def test_generated_layouts_meet_the_structure_targets(xml: Path, subset: str) -> None:
    """A small factory of each subset: accepted, closed by its wall, stations 2 x 6 cells, no
    room without a door, every station on a 2 m aisle to the gate, no free-standing wall."""
    gen = TiledLayoutGenerator(
        read_tileset(xml, subset), TiledParams(max_attempts=400), CONSTRAINTS
    )
    out = gen.generate(0)
    p = out.picture
    assert p.shape == (96, 96)
    ring = np.concatenate([p[0], p[-1], p[:, 0], p[:, -1]])
    assert np.isin(ring, [WALL, CLASSES["g"]]).all()
    assert {(r.height, r.width) for r, _ in out.regions.stations} <= {(2, 6), (6, 2)}
    stats = stats_of_picture(p, 1.0)
    assert stats.closed_rooms == 0 and stats.aisle_access_share == 1.0
    assert stats.fragment_wall_share < 0.05
    if subset == "cells":
        assert find_rooms(p, 1.0, 2.5, 16.0).with_door >= 2
    assert is_station(p).sum() == 12 * len(out.regions.stations)


def test_the_same_seed_gives_the_same_layout(xml: Path) -> None:
    gen = TiledLayoutGenerator(read_tileset(xml, "bays"), TiledParams(), CONSTRAINTS)
    a, b = gen.generate(5), gen.generate(5)
    assert (a.picture == b.picture).all() and a.seed == b.seed


def test_a_tiled_model_on_the_factory_set_respects_every_rule(xml: Path) -> None:
    ts = read_tileset(xml)
    out = SimpleTiledWFC(ts, 12, 12).run(seed=1, max_attempts=20)
    t = out.tiles
    assert (t >= 0).all()
    assert ts.horizontal[t[:, :-1], t[:, 1:]].all() and ts.vertical[t[:-1], t[1:]].all()
