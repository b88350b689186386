"""Factory layouts: samples, regions, constraints, generation, picture <-> Objects.xml."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import yaml

from heatfleet.errors import LayoutFormatError
from heatfleet.layout.constraints import Constraints, check_layout, find_access, standable
from heatfleet.layout.from_picture import layout_from_regions, picture_grid, rasterize_classes
from heatfleet.layout.generate import GeneratorParams, LayoutGenerationError, LayoutGenerator
from heatfleet.layout.objects_xml import format_objects_xml, parse_objects_xml
from heatfleet.layout.picture import (
    COFFEE,
    FLOOR,
    GATE,
    WALL,
    Palette,
    is_station,
    read_picture,
    station_class,
    write_picture,
)
from heatfleet.layout.regions import Rect, cover_rectangles, extract_regions, split_long
from heatfleet.layout.samples import SAMPLES, parse_sample, sample
from heatfleet.layout.wfc import windows
from tests.conftest import REPO

PALETTE = Palette.from_mapping(
    yaml.safe_load((REPO / "conf/layout/palette/factory.yaml").read_text())
)


@pytest.fixture(scope="module")
def generated() -> list:
    g = LayoutGenerator(sample("hall"), GeneratorParams(), Constraints())
    out, seed = [], 0
    for _ in range(2):
        layout = g.generate(seed)
        seed = layout.seed + 1
        out.append(layout)
    return out


def test_samples_use_the_palette_and_every_station_type() -> None:
    for name in SAMPLES:
        s = sample(name)
        assert set(np.unique(s)) <= set(range(12))
        assert {k for k in range(1, 9) if (s == station_class(k)).any()} >= set(range(1, 8))
        assert (s == WALL).any() and (s == COFFEE).any()


def test_sample_parse_errors_name_row_and_column() -> None:
    with pytest.raises(ValueError, match=r"row 1 column 2: unknown character 'x'"):
        parse_sample("...\n..x\n", "bad")
    with pytest.raises(ValueError, match="row 1 has 2 characters"):
        parse_sample("...\n..\n", "bad")


def test_palette_round_trip_and_foreign_colours(tmp_path: Path) -> None:
    pic = sample("cells")
    write_picture(tmp_path / "s.png", pic, PALETTE)
    assert np.array_equal(read_picture(tmp_path / "s.png", PALETTE), pic)
    rgb = PALETTE.to_rgb(pic)
    rgb[3, 5] = (1, 2, 3)
    from PIL import Image

    Image.fromarray(rgb).save(tmp_path / "bad.png")
    with pytest.raises(LayoutFormatError, match=r"pixel \(5, 3\) has colour #010203"):
        read_picture(tmp_path / "bad.png", PALETTE)
    with pytest.raises(LayoutFormatError, match="missing"):
        Palette.from_mapping({"floor": "#ffffff"})


def test_cover_rectangles_is_exact_and_disjoint() -> None:
    rng = np.random.default_rng(0)
    for _ in range(20):
        mask = rng.random((12, 15)) < 0.5
        rects = cover_rectangles(mask)
        painted = np.zeros(mask.shape, dtype=int)
        for r in rects:
            painted[r.r0 : r.r1, r.c0 : r.c1] += 1
        assert np.array_equal(painted, mask.astype(int))


def test_split_long_cuts_near_equal_pieces() -> None:
    pieces = split_long(Rect(0, 0, 2, 14), 6)
    assert [p.width for p in pieces] == [5, 4, 5] and all(p.height == 2 for p in pieces)
    assert split_long(Rect(0, 0, 4, 2), 6) == [Rect(0, 0, 4, 2)]


def _toy_picture() -> np.ndarray:
    pic = np.full((12, 16), FLOOR)
    pic[0, :] = pic[-1, :] = pic[:, 0] = pic[:, -1] = WALL
    pic[0, 6:9] = GATE
    for k in range(1, 9):  # one 1x2 station of each type, in two rows
        r, c = (3, 2 * k - 1) if k <= 4 else (7, 2 * (k - 4) - 1 + 6)
        pic[r : r + 2, c] = station_class(k)
    pic[10, 14] = COFFEE
    return pic


def test_constraints_accept_and_reject() -> None:
    pic = _toy_picture()
    regions = extract_regions(pic, 6)
    ok = check_layout(
        pic,
        regions,
        Constraints(stations_per_type=(1, 1), coffee_machines=(1, 1), min_free_share=0.5),
        1.0,
    )
    assert ok.ok and len(ok.access) == 9
    for rect, a in ok.access.items():  # access points are free cells beside their object
        assert pic[a.row, a.col] == FLOOR
        assert (rect.r0 - 1 <= a.row <= rect.r1) and (rect.c0 - 1 <= a.col <= rect.c1)
    bad = check_layout(pic, regions, Constraints(stations_per_type=(2, 3)), 1.0)
    assert bad.reason == "stations_per_type" and "type 1 has 1 stations, need 2..3" in bad.detail
    bad = check_layout(pic, regions, Constraints((1, 1), (2, 3), 0.5), 1.0)
    assert bad.reason == "coffee_machines"
    bad = check_layout(pic, regions, Constraints((1, 1), (1, 1), 0.99), 1.0)
    assert bad.reason == "min_free_share"


def test_walled_in_station_is_unreachable() -> None:
    pic = _toy_picture()
    pic[2:6, 0:3] = WALL  # bury station type 1 at (3..4, 1) in a wall block
    pic[3:5, 1] = station_class(1)
    regions = extract_regions(pic, 6)
    check = check_layout(pic, regions, Constraints((1, 1), (1, 1), 0.5), 1.0)
    assert check.reason == "reachability" and "rows 3-4, columns 1-1" in check.detail


def test_reachability_respects_the_worker_radius() -> None:
    pic = np.full((5, 7), WALL)
    pic[2, :] = FLOOR  # a corridor one cell wide
    pic[2, 0] = GATE
    assert standable(pic, 1.0, 0.3)[2].all()  # a 0.6 m worker fits a 1 m corridor
    assert not standable(pic, 1.0, 0.55)[2].any()  # a 1.1 m one does not
    rects = [Rect(1, 6, 2, 7)]
    access, missing = find_access(pic, rects, 1.0, 0.3)
    assert missing is None and (access[rects[0]].row, access[rects[0]].col) == (2, 6)
    _, missing = find_access(pic, rects, 1.0, 0.55)
    assert missing == rects[0]


def test_generated_layouts_meet_every_constraint(generated: list) -> None:
    cons = Constraints()
    for g in generated:
        pic = g.picture
        assert pic.shape == (100, 100)
        ring = np.concatenate([pic[0], pic[-1], pic[:, 0], pic[:, -1]])
        assert set(np.unique(ring)) <= {WALL, GATE} and (pic[0] == GATE).sum() == 10
        again = extract_regions(pic, 6)
        assert check_layout(pic, again, cons, 1.0).ok
        counts = [sum(1 for _, t in again.stations if t == k) for k in range(1, 9)]
        assert all(2 <= c <= 3 for c in counts)
        # the station shapes come from WFC: every 3x3 tile window is a pattern of the sample
        tiles = pic[::2, ::2].copy()
        tiles[0][tiles[0] == GATE] = FLOOR  # the gate is painted over the fixed opening
        tiles = np.where(is_station(tiles), station_class(1), tiles)
        model = LayoutGenerator(sample("hall"), GeneratorParams(), cons).model
        allowed = {tuple(p) for p in model.patterns.patterns}
        inner = windows(tiles, 3, False)
        share = np.mean([tuple(w) in allowed for w in inner])
        assert share > 0.9  # windows touching the fixed ring need not occur in the sample


def test_generation_is_deterministic(generated: list) -> None:
    g = LayoutGenerator(sample("hall"), GeneratorParams(), Constraints())
    again = g.generate(0)
    assert again.seed == generated[0].seed and np.array_equal(again.picture, generated[0].picture)


def test_unsatisfiable_constraints_fail_with_the_reasons() -> None:
    g = LayoutGenerator(
        sample("hall"), GeneratorParams(max_attempts=5), Constraints(coffee_machines=(40, 50))
    )
    with pytest.raises(LayoutGenerationError, match="in 5 attempts from seed 0") as info:
        g.generate(0)
    assert "coffee_machines" in str(info.value) or "station_count" in str(info.value)
    with pytest.raises(ValueError, match="more than the 20×20 floor can hold"):
        LayoutGenerator(
            sample("hall"),
            GeneratorParams(width_cells=20, height_cells=20),
            Constraints(stations_per_type=(5, 6)),
        )
    with pytest.raises(ValueError, match="multiple of tile_cells"):
        GeneratorParams(width_cells=101)


def test_picture_to_objects_round_trip(generated: list) -> None:
    for g in generated:
        grid = picture_grid(100, 100, 1.0)
        layout, named = layout_from_regions(g.regions, grid, "wfc")
        assert np.array_equal(rasterize_classes(layout, grid), g.picture)
        back = parse_objects_xml(format_objects_xml(layout), layout_id="wfc")
        assert back == layout and np.array_equal(rasterize_classes(back, grid), g.picture)
        stations = layout.stations()
        assert len(stations) == len(g.regions.stations)
        assert all(s.scale[0] <= s.scale[1] for s in stations)  # (short, long) as in STAR
        assert {s.name for s in stations} <= set(named)
        assert grid.x0 == -50 and grid.y1 == 50  # centred like the STAR factory


def test_toy_picture_objects_by_hand() -> None:
    pic = _toy_picture()
    grid = picture_grid(*pic.shape, 0.5)
    layout, _ = layout_from_regions(extract_regions(pic, 6), grid, "toy")
    ws1 = next(o for o in layout.objects if o.name == "WS1A")
    # rows 3-4, column 1 of a 12-row picture at 0.5 m: x -3.5..-3.0, y 0.5..1.5
    assert ws1.pos[:2] == (-3.25, 1.0) and ws1.scale[:2] == (0.5, 1.0) and ws1.yaw == 0.0
    gate = layout.by_kind("gate")[0]
    assert gate.pos[:2] == (-0.25, 2.75) and gate.scale[:2] == (1.5, 0.5)
    assert np.array_equal(rasterize_classes(layout, grid), pic)
