"""Objects.xml: the STAR file with its quirks, round trip, and bad input."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from heatfleet.errors import LayoutFormatError
from heatfleet.grid import GridSpec
from heatfleet.layout.objects_xml import (
    format_objects_xml,
    parse_objects_xml,
    read_objects_xml,
    write_objects_xml,
)
from heatfleet.layout.raster import obstacle_mask, rasterize_objects, walkable_mask

STAR_XML = Path(__file__).resolve().parents[2] / "data/external/layouts/seed_factory_objects.xml"
STAR_BOUNDS = (-50.0, -50.0, 50.0, 50.0)


def _doc(body: str) -> str:
    return f"<SmartObjects>\n{body}\n</SmartObjects>\n"


@pytest.fixture(scope="module")
def star(external: Path):  # type: ignore[no-untyped-def]
    return read_objects_xml(STAR_XML)


def test_star_factory_has_what_star_describes(star) -> None:  # type: ignore[no-untyped-def]
    kinds = [o.kind for o in star.objects]
    assert len(star.objects) == 38
    assert kinds.count("wall") == 14 and kinds.count("coffee") == 3 and kinds.count("gate") == 1
    per_type = [len(star.stations(k)) for k in range(1, 9)]
    assert per_type == [2, 3, 2, 3, 3, 2, 2, 3]  # "between 2 or 3 working stations of each type"
    coffee3 = next(o for o in star.objects if o.name == "coffee3")
    assert coffee3.pos == (49.15, 1.79, 0.0)  # "-0.00" read as 0.0
    assert coffee3.scale == (0.5, 1.5, 2.0)  # the "meters" suffix
    assert [o.label for o in star.objects[:4]] == ["wall1", "wall2", "wall3", "wall4"]
    assert star.objects[-1].label == "gate1" and not star.objects[-1].is_obstacle
    assert star.objects[4].line == 6  # line numbers are kept for messages


def test_star_grid_is_the_100m_square(star) -> None:  # type: ignore[no-untyped-def]
    assert star.heatmap_grid(1.0, STAR_BOUNDS) == GridSpec(-50, -50, 1.0, 100, 100)
    assert star.heatmap_grid(0.5, STAR_BOUNDS).n_cells == 40_000
    # without bounds the fit follows the walls' centre lines: the inner wall at (11.31, 43.20)
    # reaches y = 50.34, one row above the outer wall
    assert star.heatmap_grid(1.0) == GridSpec(-50, -50, 1.0, 100, 101)


def test_star_rasterisation(star) -> None:  # type: ignore[no-untyped-def]
    grid = star.heatmap_grid(1.0, STAR_BOUNDS)
    objects = rasterize_objects(star, grid)
    by_cell = objects.names_by_cell()
    # the bottom wall (y from -50.5 to -49.5) overlaps row 0 in all 100 columns
    assert all("wall1" in by_cell[grid.flat(i, 0)] for i in range(100))
    # WS1A: 2 x 6 box at (-2.17, 35.59): x -3.17..-1.17, y 32.59..38.59 -> 3 columns x 7 rows
    ws1a = [c for c, names in by_cell.items() if "WS1A" in names]
    i, j = grid.unflat(np.array(ws1a))
    assert sorted(set(i.tolist())) == [46, 47, 48] and sorted(set(j.tolist())) == list(
        range(82, 89)
    )
    # the gate stands outside the heatmap square (y = 55.29): it lists no cell
    assert not any("gate1" in names for names in by_cell.values())
    walk = walkable_mask(star, grid)
    assert walk.shape == (100, 100) and not walk[0].any() and walk[50, 50]
    assert np.array_equal(walk, ~obstacle_mask(star, grid))
    # the 10 m gap in the top wall (x -50..-40) is open in the row under it except the side wall
    assert walk[99, 1:9].all() and not walk[99, 12:20].any()


def test_round_trip(star, tmp_path: Path) -> None:  # type: ignore[no-untyped-def]
    write_objects_xml(tmp_path / "o.xml", star)
    back = read_objects_xml(tmp_path / "o.xml", layout_id=star.layout_id)
    assert back == star
    assert format_objects_xml(back) == (tmp_path / "o.xml").read_text()


def test_names_and_escaping_round_trip() -> None:
    text = _doc(
        '<Object model="WorkingStation3" name="A&amp;B" pos="(1.234567,2,3)" '
        'scale="(1,2,3)" yprDegree="(30.5,0,0)" />'
    )
    layout = parse_objects_xml(text)
    assert layout.objects[0].name == "A&B" and layout.objects[0].pos[0] == 1.234567
    assert parse_objects_xml(format_objects_xml(layout)) == layout


@pytest.mark.parametrize(
    ("body", "line", "message"),
    [
        ('<Object model="Robot" pos="(0,0,0)" scale="(1,1,1)" />', 2, "unknown model 'Robot'"),
        ('<Object model="Wall" pos="(0,0)" scale="(1,1,1)" />', 2, "pos must be '\\(a,b,c\\)'"),
        ('<Object model="Wall" pos="(0,x,0)" scale="(1,1,1)" />', 2, "pos must be"),
        ('<Object model="Wall" scale="(1,1,1)" />', 2, "lacks the 'pos' attribute"),
        ('<Object pos="(0,0,0)" scale="(1,1,1)" />', 2, "lacks the 'model' attribute"),
        ('<Object model="Wall" pos="(0,0,0)" scale="(0,1,1)" />', 2, "scale x and y must be > 0"),
        ("\n<Thing />", 3, "unexpected element <Thing>"),
        (
            '<Object model="Wall" name="a" pos="(0,0,0)" scale="(1,1,1)" />\n'
            '<Object model="Wall" name="a" pos="(0,0,0)" scale="(1,1,1)" />',
            3,
            "used twice",
        ),
        ('<Object model="Wall" name="a b" pos="(0,0,0)" scale="(1,1,1)" />', 2, "no spaces"),
        ('<Object model="Wall" pos="(0,0,0)" scale="(1,1,1)"', 3, "malformed XML"),
    ],
)
def test_bad_objects_name_the_line(body: str, line: int, message: str) -> None:
    with pytest.raises(LayoutFormatError, match=message) as info:
        parse_objects_xml(_doc(body), "bad.xml")
    assert info.value.where == line
    assert str(info.value).startswith(f"bad.xml:{line}: ")


def test_entity_expansion_is_refused() -> None:
    bomb = (
        '<?xml version="1.0"?>\n<!DOCTYPE x [<!ENTITY a "aaaaaaaaaa">'
        '<!ENTITY b "&a;&a;&a;&a;&a;&a;&a;&a;">]>\n'
        '<SmartObjects><Object model="Wall" name="&b;" pos="(0,0,0)" scale="(1,1,1)"/>'
        "</SmartObjects>"
    )
    with pytest.raises(LayoutFormatError, match="forbidden XML construct"):
        parse_objects_xml(bomb, "bomb.xml")
    external = (
        '<?xml version="1.0"?>\n<!DOCTYPE x [<!ENTITY e SYSTEM "file:///etc/passwd">]>\n'
        '<SmartObjects><Object model="Wall" name="&e;" pos="(0,0,0)" scale="(1,1,1)"/>'
        "</SmartObjects>"
    )
    with pytest.raises(LayoutFormatError, match="forbidden XML construct"):
        parse_objects_xml(external, "ext.xml")


def test_wrong_root_and_missing_file(tmp_path: Path) -> None:
    with pytest.raises(LayoutFormatError, match="root element must be <SmartObjects>"):
        parse_objects_xml("<Objects/>")
    with pytest.raises(LayoutFormatError, match="no such Objects.xml"):
        read_objects_xml(tmp_path / "missing.xml")


def test_unnamed_labels_skip_given_names() -> None:
    text = _doc(
        '<Object model="Wall" name="wall1" pos="(0,0,0)" scale="(1,1,1)" />\n'
        '<Object model="Wall" pos="(5,0,0)" scale="(1,1,1)" />'
    )
    assert [o.label for o in parse_objects_xml(text).objects] == ["wall1", "wall2"]
