"""WFC simple tiled model: the reference entries, the symmetry system against the tile pictures,
rule expansions by hand, contradictions, step limits, fixed cells and bad tilesets."""

from __future__ import annotations

import shutil
import time
from pathlib import Path

import numpy as np
import pytest
from defusedxml import ElementTree
from PIL import Image

from heatfleet.errors import InputError
from heatfleet.layout.tiled import (
    UNDECIDED_GREY,
    SimpleTiledWFC,
    Tileset,
    allowed_pairs,
    orientation_actions,
    read_tileset,
)
from heatfleet.layout.wfc import WFCContradiction, WFCError

TILESETS = Path(__file__).resolve().parents[2] / "data" / "external" / "wfc-tilesets"
HEURISTIC = {"Entropy": "entropy", "MRV": "mrv", "Scanline": "scanline"}
PIXEL_EXACT = ("Rooms", "Knots")
"""Tilesets whose tiles meet pixel for pixel across every allowed pair."""


def _entries() -> list[tuple[str, dict]]:
    """Every <simpletiled> entry whose tileset is shipped, with the reference's defaults."""
    text = (TILESETS / "simpletiled-entries.xml").read_text()
    root = ElementTree.fromstring(f"<entries>{text}</entries>")
    out = []
    for k, el in enumerate(root.iter("simpletiled")):
        name = el.get("name")
        if not (TILESETS / f"{name}.xml").is_file():
            continue
        size = int(el.get("size", 24))
        entry = {
            "name": name,
            "subset": el.get("subset"),
            "width": int(el.get("width", size)),
            "height": int(el.get("height", size)),
            "periodic": el.get("periodic", "False") == "True",
            "heuristic": HEURISTIC[el.get("heuristic", "Entropy")],
        }
        out.append((f"{k:02d}-{name}-{entry['subset']}-{size}", entry))
    return out


ENTRIES = _entries()


def _subset_tiles(name: str, subset: str | None) -> set[str]:
    """The tile names of a tileset or of one of its subsets, read with ElementTree."""
    root = ElementTree.parse(TILESETS / f"{name}.xml").getroot()
    if subset is None:
        return {t.get("name") for t in root.find("tiles")}
    (el,) = [s for s in root.iter("subset") if s.get("name") == subset]
    return {t.get("name") for t in el}


def _neighbour_pairs(
    tiles: np.ndarray, periodic: bool
) -> tuple[set[tuple[int, int]], set[tuple[int, int]]]:
    """Every (left, right) and (up, down) pair of adjacent cells of ``tiles [H, W]``."""
    if periodic:
        pairs = ((tiles, np.roll(tiles, -1, axis=1)), (tiles, np.roll(tiles, -1, axis=0)))
    else:
        pairs = ((tiles[:, :-1], tiles[:, 1:]), (tiles[:-1], tiles[1:]))
    h, v = (set(zip(a.ravel().tolist(), b.ravel().tolist(), strict=True)) for a, b in pairs)
    return h, v


def _borders_agree(picture: np.ndarray, s: int, periodic: bool) -> bool:
    """Whether every tile's last pixel column (row) equals its right (lower) neighbour's first,
    wrapping when periodic."""
    for axis in (0, 1):
        last = np.take(picture, np.arange(s - 1, picture.shape[axis], s), axis=axis)
        first = np.take(picture, np.arange(0, picture.shape[axis], s), axis=axis)
        if periodic:
            first = np.roll(first, -1, axis=axis)
        else:
            last = np.take(last, np.arange(last.shape[axis] - 1), axis=axis)
            first = np.take(first, np.arange(1, first.shape[axis]), axis=axis)
        if not np.array_equal(last, first):
            return False
    return True


def test_every_shipped_tileset_has_entries(external: Path) -> None:
    assert len(ENTRIES) == 16  # 20 entries, 4 of them for Circles (not shipped)
    assert {e["name"] for _, e in ENTRIES} == {p.stem for p in TILESETS.glob("*.xml")} - {
        "simpletiled-entries"
    }


@pytest.mark.parametrize(("label", "entry"), ENTRIES, ids=[label for label, _ in ENTRIES])
def test_reference_entry_conformance(external: Path, label: str, entry: dict) -> None:
    params = dict(entry)
    name, subset = params.pop("name"), params.pop("subset")
    tileset = read_tileset(TILESETS / f"{name}.xml", subset)
    assert set(tileset.tiles) == _subset_tiles(name, subset)
    model = SimpleTiledWFC(tileset, **params)
    horizontal, vertical = (set(p) for p in allowed_pairs(tileset))
    for seed in (0, 7, 21):
        result = model.run(seed=seed, max_attempts=30)
        assert result.complete and result.tiles.shape == (params["height"], params["width"])
        assert result.tiles.min() >= 0
        h, v = _neighbour_pairs(result.tiles, params["periodic"])
        assert h <= horizontal, f"{label}: a left-right pair is not allowed"
        assert v <= vertical, f"{label}: an up-down pair is not allowed"
        names = {n.split()[0] for row in model.tile_names(result) for n in row if n}
        assert names <= _subset_tiles(name, subset)
        picture = model.render(result)
        s = tileset.tile_size
        assert picture.shape == (params["height"] * s, params["width"] * s, 3)
        if name in PIXEL_EXACT:
            assert _borders_agree(picture, s, params["periodic"]), f"{label}: borders differ"


@pytest.mark.parametrize(
    ("name", "odd"),
    [("Rooms", ()), ("Knots", ()), ("Circuit", ("skew", "dskew")), ("FloorPlan", ("door",))],
)
def test_allowed_pairs_meet_pixel_for_pixel(external: Path, name: str, odd: tuple) -> None:
    """Every allowed pair's touching edges agree; ``odd``: tiles drawn a pixel off (the
    reference's art), whose pairs are left out."""
    tileset = read_tileset(TILESETS / f"{name}.xml")
    pics = tileset.pictures

    def kept(t: int) -> bool:
        return tileset.names[t].split()[0] not in odd

    h, v = allowed_pairs(tileset)
    assert len(h) == len(v) > 0
    for left, right in h:
        if kept(left) and kept(right):
            assert np.array_equal(pics[left][:, -1], pics[right][:, 0]), (left, right)
    for up, down in v:
        if kept(up) and kept(down):
            assert np.array_equal(pics[up][-1], pics[down][0]), (up, down)


@pytest.mark.parametrize("name", ["Rooms", "Knots", "Circuit", "Castle"])
def test_actions_match_the_picture_transforms(external: Path, name: str) -> None:
    """Orientation ``action[t, s]`` is picture ``t`` turned ``s % 4`` quarters counter-clockwise,
    then mirrored left-right when ``s >= 4`` (these sets' art has its classes' symmetries)."""
    tileset = read_tileset(TILESETS / f"{name}.xml")
    for t in range(tileset.count):
        for s in range(8):
            want = np.rot90(tileset.pictures[t], s % 4)
            want = want[:, ::-1] if s >= 4 else want
            assert np.array_equal(tileset.pictures[tileset.action[t, s]], want), (t, s)


def test_orientation_counts_and_class_tables() -> None:
    counts = {k: len(orientation_actions(k)) for k in ("X", "L", "T", "I", "\\", "F")}
    assert counts == {"X": 1, "L": 4, "T": 4, "I": 2, "\\": 2, "F": 8}
    assert orientation_actions("L")[1] == [1, 2, 3, 0, 0, 3, 2, 1]
    assert orientation_actions("T")[1] == [1, 2, 3, 0, 3, 2, 1, 0]
    assert orientation_actions("F")[5] == [5, 4, 7, 6, 1, 0, 3, 2]
    assert orientation_actions("\\") == [[0, 1, 0, 1, 1, 0, 1, 0], [1, 0, 1, 0, 0, 1, 0, 1]]
    knots = read_tileset(TILESETS / "Knots.xml")
    assert knots.count == 4 + 2 + 1 + 2 + 4 and knots.first == (0, 4, 6, 7, 9)
    assert knots.names[5] == "cross 1" and knots.index("cross 1") == 5 and knots.index("t") == 9
    assert knots.weights.tolist() == [1.0] * 13
    circuit = read_tileset(TILESETS / "Circuit.xml")
    assert circuit.weights[circuit.index("component")] == 20.0
    assert circuit.weights[circuit.first[circuit.tiles.index("t")] + 3] == 0.1


def _write_set(tmp_path: Path, xml: str, pictures: dict[str, Path]) -> Path:
    """A tileset ``Set.xml`` with ``Set/<name>.png`` copied from ``pictures``."""
    (tmp_path / "Set").mkdir(exist_ok=True)
    for name, src in pictures.items():
        shutil.copy(src, tmp_path / "Set" / f"{name}.png")
    path = tmp_path / "Set.xml"
    path.write_text(xml)
    return path


def _one_rule(tmp_path: Path, tiles: str, left: str, right: str, pictures: dict) -> Tileset:
    xml = f'<set><tiles>{tiles}</tiles><neighbors><neighbor left="{left}" right="{right}"/>'
    return read_tileset(_write_set(tmp_path, xml + "</neighbors></set>", pictures))


def test_rooms_rule_corner_1_left_of_corner(tmp_path: Path) -> None:
    rooms = TILESETS / "Rooms"
    tileset = _one_rule(
        tmp_path,
        '<tile name="corner" symmetry="L"/>',
        "corner 1",
        "corner",
        {"corner": rooms / "corner.png"},
    )
    h, v = allowed_pairs(tileset)
    # identity (1, 0); up-down mirror baa: corner 1 -> 2, corner 0 -> 3, so (2, 3);
    # left-right mirror b swaps the sides: (b corner 0, b corner 1) = (1, 0); half turn aa:
    # (aa corner 0, aa corner 1) = (2, 3). A quarter turn a puts a corner 1 = 2 below
    # a corner 0 = 1: (1, 2); its mirrors give (0, 3) twice
    assert h == [(1, 0), (2, 3)]
    assert v == [(0, 3), (1, 2)]


def test_rooms_rule_door_3_left_of_empty(tmp_path: Path) -> None:
    rooms = TILESETS / "Rooms"
    tileset = _one_rule(
        tmp_path,
        '<tile name="door" symmetry="T"/><tile name="empty" symmetry="X"/>',
        "door 3",
        "empty",
        {"door": rooms / "door.png", "empty": rooms / "empty.png"},
    )
    assert tileset.names == ("door 0", "door 1", "door 2", "door 3", "empty 0")
    h, v = allowed_pairs(tileset)
    assert h == [(3, 4), (4, 1)]
    assert v == [(2, 4), (4, 0)]  # door 2 above empty, empty above door 0


def test_same_seed_same_tiling() -> None:
    tileset = read_tileset(TILESETS / "Knots.xml", "Standard")
    model = SimpleTiledWFC(tileset, 16, 16, periodic=True)
    a, b, c = model.run(seed=3), model.run(seed=3), model.run(seed=4)
    assert np.array_equal(a.tiles, b.tiles) and not np.array_equal(a.tiles, c.tiles)
    again = SimpleTiledWFC(read_tileset(TILESETS / "Knots.xml", "Standard"), 16, 16, True)
    assert np.array_equal(again.run(seed=3).tiles, a.tiles)


def test_subset_keeps_its_tiles_and_their_rules() -> None:
    full = read_tileset(TILESETS / "Knots.xml")
    fabric = read_tileset(TILESETS / "Knots.xml", "Fabric")
    assert fabric.tiles == ("cross", "line") and fabric.names[2] == "line 0"
    keep = [full.names.index(n) for n in fabric.names]
    assert np.array_equal(fabric.horizontal, full.horizontal[np.ix_(keep, keep)])
    assert np.array_equal(fabric.vertical, full.vertical[np.ix_(keep, keep)])
    assert np.array_equal(fabric.pictures, full.pictures[keep])


def _xml_tiles(*tiles: str, rules: str = "") -> str:
    body = "".join(f'<tile name="{t}" symmetry="X"/>' for t in tiles)
    return f"<set><tiles>{body}</tiles><neighbors>{rules}</neighbors></set>"


def test_alternating_tiles_checker_even_and_contradict_odd(tmp_path: Path) -> None:
    knots = TILESETS / "Knots"
    path = _write_set(
        tmp_path,
        _xml_tiles("a", "b", rules='<neighbor left="a" right="b"/><neighbor left="b" right="a"/>'),
        {"a": knots / "empty.png", "b": knots / "cross.png"},
    )
    tileset = read_tileset(path)
    even = SimpleTiledWFC(tileset, 4, 4, periodic=True).run(seed=0)
    checker = (np.add.outer(np.arange(4), np.arange(4)) + even.tiles[0, 0]) % 2
    assert even.complete and np.array_equal(even.tiles, checker)
    start = time.perf_counter()
    with pytest.raises(WFCContradiction, match="failed 4 attempt") as info:
        SimpleTiledWFC(tileset, 5, 5, periodic=True).run(seed=10, max_attempts=4)
    assert [s for s, _, _ in info.value.where] == [10, 11, 12, 13]
    assert time.perf_counter() - start < 5


def test_tile_without_neighbours_contradicts(tmp_path: Path) -> None:
    path = _write_set(tmp_path, _xml_tiles("a"), {"a": TILESETS / "Knots" / "empty.png"})
    model = SimpleTiledWFC(read_tileset(path), 3, 3)
    with pytest.raises(WFCContradiction, match="failed 2 attempt"):
        model.run(max_attempts=2)
    lone = SimpleTiledWFC(read_tileset(path), 1, 1).run()  # no neighbour needed
    assert lone.complete and lone.tiles.tolist() == [[0]]


def test_border_needs_no_neighbour_but_a_wrap_does(tmp_path: Path) -> None:
    """``h 0`` has only left-right neighbours, ``h 1`` only up-down ones."""
    xml = '<set><tiles><tile name="h" symmetry="I"/></tiles>'
    xml += '<neighbors><neighbor left="h" right="h"/></neighbors></set>'
    tileset = read_tileset(_write_set(tmp_path, xml, {"h": TILESETS / "Knots" / "line.png"}))
    assert allowed_pairs(tileset) == ([(0, 0)], [(1, 1)])
    for seed in range(5):
        row = SimpleTiledWFC(tileset, 6, 1).run(seed=seed)
        assert row.complete and row.tiles.tolist() == [[0] * 6]
        column = SimpleTiledWFC(tileset, 1, 6).run(seed=seed)
        assert column.tiles.ravel().tolist() == [1] * 6
    with pytest.raises(WFCContradiction):
        SimpleTiledWFC(tileset, 6, 1, periodic=True).run(max_attempts=2)


def test_step_limit_leaves_cells_undecided() -> None:
    tileset = read_tileset(TILESETS / "Knots.xml", "Standard")
    model = SimpleTiledWFC(tileset, 12, 12)
    result = model.run(seed=1, limit=3)
    assert not result.complete and result.steps == 3 and result.attempts == 1
    undecided = result.tiles == -1
    assert undecided.any() and (~undecided).any() and result.tiles.min() == -1
    s = tileset.tile_size
    picture = model.render(result)
    y, x = np.argwhere(undecided)[0]
    assert (picture[y * s : (y + 1) * s, x * s : (x + 1) * s] == UNDECIDED_GREY).all()
    names = model.tile_names(result)
    assert names[y][x] is None and all(
        (names[j][i] is None) == undecided[j, i] for j in range(12) for i in range(12)
    )
    assert model.run(seed=1, limit=-1).complete


def test_fixed_cells_are_kept() -> None:
    tileset = read_tileset(TILESETS / "Rooms.xml")
    model = SimpleTiledWFC(tileset, 14, 10)
    fixed = np.ones((10, 14, tileset.count), dtype=bool)
    wall, corner = tileset.index("wall"), tileset.index("corner 1")
    fixed[0, :] = False
    fixed[0, :, wall] = True
    fixed[5, 7] = False
    fixed[5, 7, corner] = True
    result = model.run(seed=2, max_attempts=30, fixed=fixed)
    assert result.complete and (result.tiles[0] == wall).all() and result.tiles[5, 7] == corner
    h, v = (set(p) for p in allowed_pairs(tileset))
    got_h, got_v = _neighbour_pairs(result.tiles, False)
    assert got_h <= h and got_v <= v


def test_bad_model_parameters_are_refused() -> None:
    tileset = read_tileset(TILESETS / "Knots.xml", "Standard")
    with pytest.raises(WFCError, match="width"):
        SimpleTiledWFC(tileset, 0, 4)
    with pytest.raises(WFCError, match="heuristic"):
        SimpleTiledWFC(tileset, 4, 4, heuristic="best")  # type: ignore[arg-type]
    model = SimpleTiledWFC(tileset, 4, 3)
    with pytest.raises(WFCError, match="max_attempts"):
        model.run(max_attempts=0)
    with pytest.raises(WFCError, match="boolean mask of shape"):
        model.run(fixed=np.full((3, 4), -1))
    nothing = np.ones((3, 4, tileset.count), dtype=bool)
    nothing[2, 1] = False
    with pytest.raises(WFCError, match=r"no orientation at cell \(1, 2\)"):
        model.run(fixed=nothing)
    with pytest.raises(WFCError, match="no orientation 'knot'"):
        tileset.index("knot")


def test_unique_tileset_reads_one_picture_per_orientation(tmp_path: Path) -> None:
    knots = read_tileset(TILESETS / "Knots.xml")
    (tmp_path / "Set").mkdir()
    corner = knots.first[0]
    for k in range(4):  # draw them as the turned ones, but mirrored up-down to tell apart
        pic = knots.pictures[corner + k][::-1]
        Image.fromarray(np.ascontiguousarray(pic)).save(tmp_path / "Set" / f"corner {k}.png")
    path = tmp_path / "Set.xml"
    path.write_text(
        '<set unique="True" size="10"><tiles><tile name="corner" symmetry="L"/></tiles></set>'
    )
    tileset = read_tileset(path)
    assert np.array_equal(tileset.pictures, knots.pictures[corner : corner + 4, ::-1])


OK_TILE = '<tile name="a" symmetry="X"/>'


@pytest.mark.parametrize(
    ("xml", "line", "match"),
    [
        ("<set><tiles>\n" + OK_TILE + "\n</tiles", 3, "malformed XML"),
        (
            "<set>\n<tiles>" + OK_TILE + "</tiles>\n<neighbours/></set>",
            3,
            "unexpected <neighbours>",
        ),
        ('<set><tiles>\n<tile name="a" symmetry="Y"/></tiles></set>', 2, "symmetry must be"),
        ("<set><tiles>\n<tile symmetry='X'/></tiles></set>", 2, "needs a name"),
        ("<set><tiles>" + OK_TILE + "\n" + OK_TILE + "</tiles></set>", 2, "listed twice"),
        ('<set><tiles>\n<tile name="a" weight="0"/></tiles></set>', 2, "positive number"),
        ('<set><tiles>\n<tile name="a" weight="-2"/></tiles></set>', 2, "positive number"),
        ('<set><tiles>\n<tile name="a" weight="heavy"/></tiles></set>', 2, "positive number"),
        ('<set><tiles>\n<tile name="a" weight="nan"/></tiles></set>', 2, "positive number"),
        ('<set><tiles>\n<tile name="z"/></tiles></set>', 2, "missing tile picture"),
        ("<set>\n<tiles></tiles></set>", 1, "no <tiles>"),
        ('<set unique="yes"><tiles>' + OK_TILE + "</tiles></set>", 1, "unique must be"),
        ('<set size="7"><tiles>\n' + OK_TILE + "</tiles></set>", 2, "10 pixels wide"),
        ("<set><tiles>" + OK_TILE + '\n<tile name="small"/></tiles></set>', 2, "3 pixels wide"),
        (
            "<set><tiles>" + OK_TILE + "</tiles>\n<neighbors>\n"
            '<neighbor left="a" right="b"/></neighbors></set>',
            3,
            "unknown tile 'b'",
        ),
        (
            "<set><tiles>" + OK_TILE + '</tiles><neighbors>\n<neighbor left="a 1" right="a"/>'
            "</neighbors></set>",
            2,
            r"orientation '1' of 'a' \(class X\) must be 0..0",
        ),
        (
            '<set><tiles><tile name="a" symmetry="I"/></tiles><neighbors>\n\n'
            '<neighbor left="a" right="a two"/></neighbors></set>',
            3,
            "orientation 'two'",
        ),
        (
            "<set><tiles>"
            + OK_TILE
            + "</tiles><neighbors>\n<neighbor left='a'/></neighbors></set>",
            2,
            "right must be",
        ),
        (
            "<set><tiles>" + OK_TILE + '</tiles>\n<subsets><subset name="s">\n<tile name="q"/>'
            "</subset></subsets></set>",
            3,
            "subset 's' names unknown tile 'q'",
        ),
        (
            "<set><tiles>" + OK_TILE + '</tiles>\n<subsets>\n<subset name="s"/></subsets></set>',
            3,
            "subset 's' has no tiles",
        ),
        (
            "<set><tiles>" + OK_TILE + '</tiles>\n<subsets><subset name="t"><tile name="a"/>'
            "</subset></subsets></set>",
            2,
            "no subset 's'",
        ),
    ],
)
def test_bad_tilesets_name_the_file_and_line(
    tmp_path: Path, xml: str, line: int, match: str
) -> None:
    knots = TILESETS / "Knots"
    path = _write_set(
        tmp_path, xml, {"a": knots / "empty.png", "small": TILESETS / "Rooms" / "t.png"}
    )
    subset = "s" if "subset" in xml else None
    with pytest.raises(InputError, match=match) as info:
        read_tileset(path, subset)
    assert str(info.value).startswith(f"{path}:{line}: ")


def test_missing_tileset_file(tmp_path: Path) -> None:
    with pytest.raises(InputError, match="no such tileset file"):
        read_tileset(tmp_path / "None.xml")
