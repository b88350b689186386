"""STAR's raw log (Figure 5): byte-exact round trip and clear errors."""

from __future__ import annotations

import json
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from heatfleet.errors import HeatmapFormatError
from heatfleet.grid import GridSpec, box_cells, count_disks
from heatfleet.heatmap.frame import CellObjects, HeatmapMeta
from heatfleet.heatmap.rawlog import (
    format_frame,
    frame_file_name,
    list_frames,
    parse_frame,
    read_frame_file,
    read_rawlog,
    write_rawlog,
)
from heatfleet.heatmap.temporary import TemporaryObject, TemporaryObjects
from tests.conftest import DATA, random_run

STAR_FIG5 = DATA / "star_figure5.txt"


def test_star_figure5_reads_as_star_describes() -> None:
    counts, names = read_frame_file(STAR_FIG5, 25)
    assert {k: int(v) for k, v in enumerate(counts) if v} == {10: 1, 11: 1, 15: 1, 16: 2}
    assert names == {k: ["coffee1"] for k in (1, 2, 3, 6, 7, 8)}


def test_star_figure5_writes_back_byte_exactly() -> None:
    counts, names = read_frame_file(STAR_FIG5, 25)
    objects = CellObjects.from_names(25, names, {"coffee1": ("coffee", 0)})
    assert format_frame(counts, objects).encode() == STAR_FIG5.read_bytes()


def test_star_figure5_is_what_the_geometry_gives() -> None:
    """Rebuild Figure 4 from shapes: a coffee machine box and two human disks on 0.8 m cells."""
    g = GridSpec(0.0, 0.0, 0.8, 5, 5)
    coffee = box_cells(g, 2.0, 0.8, 2.0, 1.2, 0.0)  # x 1.0..3.0, y 0.2..1.4: columns 1-3, rows 0-1
    humans = count_disks(g, [0.8, 1.2], [2.3, 2.8], 0.3)
    objects = CellObjects.from_names(25, {int(c): ["coffee1"] for c in coffee})
    assert format_frame(humans, objects).encode() == STAR_FIG5.read_bytes()


@pytest.mark.parametrize(
    ("text", "line", "message"),
    [
        ("0\n" * 24, 25, "expected 25 lines"),
        ("0\n" * 26, 26, "more lines"),
        ("0\n" * 3 + "-1\n" + "0\n" * 21, 4, "non-negative integer, got '-1'"),
        ("0\n" * 3 + "x coffee1\n" + "0\n" * 21, 4, "non-negative integer, got 'x'"),
        ("0\n" * 3 + "1.5\n" + "0\n" * 21, 4, "non-negative integer"),
        ("0\n" * 3 + "\n" + "0\n" * 21, 4, "empty line"),
        ("0\n" * 3 + "70000\n" + "0\n" * 21, 4, "exceeds 65535"),
    ],
)
def test_malformed_lines_name_file_and_line(text: str, line: int, message: str) -> None:
    with pytest.raises(HeatmapFormatError, match=message) as info:
        parse_frame(text, 25, "f.txt")
    assert info.value.where == line
    assert str(info.value).startswith(f"f.txt:{line}: ")


def test_crlf_frames_are_accepted() -> None:
    counts, names = parse_frame(STAR_FIG5.read_text().replace("\n", "\r\n"), 25)
    assert int(counts[16]) == 2 and names[1] == ["coffee1"]


def test_folder_round_trip_with_zero_frames(tmp_path: Path) -> None:
    meta, frames = random_run()
    objects = CellObjects.from_names(
        meta.grid.n_cells,
        {0: ["wall1"], 3: ["WS1A", "wall1"]},
        {"wall1": ("wall", 0), "WS1A": ("station", 1)},
    )
    given = [(int(t), f) for t, f in zip(meta.frame_times(), frames, strict=True) if f.any()]
    n = write_rawlog(tmp_path / "log", meta, given, objects)
    assert n == meta.n_frames  # zero frames are written too
    assert list_frames(tmp_path / "log")[0][1].name == frame_file_name(0) == "heatmap_000000.txt"
    meta2, it = read_rawlog(tmp_path / "log")
    got = list(it)
    assert meta2 == meta
    assert np.array_equal(np.stack([f.counts for f in got]), frames)
    assert got[0].objects is not None and got[0].objects.kinds() == objects.kinds()
    assert got[0].objects.names_by_cell() == {0: ["wall1"], 3: ["WS1A", "wall1"]}


def test_an_object_in_some_frames_of_no_temporary_kind_is_refused(tmp_path: Path) -> None:
    meta, frames = random_run(n_frames=3)
    write_rawlog(
        tmp_path / "log", meta, list(zip(meta.frame_times().tolist(), frames, strict=True))
    )
    _add_name(tmp_path / "log" / frame_file_name(2), 4, "intruder")
    with pytest.raises(HeatmapFormatError) as info:
        read_rawlog(tmp_path / "log")
    assert str(info.value) == (
        f"{tmp_path / 'log' / frame_file_name(2)}:5: object 'intruder' appears in frames t=2..2 "
        "only but is not a known temporary kind (cart, pallet)"
    )


def _add_name(path: Path, cell: int, name: str) -> None:
    lines = path.read_text().splitlines()
    lines[cell] += f" {name}"
    path.write_text("\n".join(lines) + "\n")


def _star_log(folder: Path, names: dict[int, dict[int, list[str]]]) -> HeatmapMeta:
    """A folder without meta.json of the Figure 5 frame at ``t = 0 … len(names)-1``, each frame
    also listing ``names[t]`` (``{cell: [name, …]}``)."""
    folder.mkdir()
    counts, static = read_frame_file(STAR_FIG5, 25)
    for t, extra in names.items():
        cells = {c: [*static.get(c, []), *extra.get(c, [])] for c in static.keys() | extra.keys()}
        objects = CellObjects.from_names(25, cells)
        (folder / frame_file_name(t)).write_text(format_frame(counts, objects))
    return HeatmapMeta(GridSpec(0, 0, 0.8, 5, 5), "star", "toy", duration_s=len(names))


def test_a_star_log_lists_static_and_temporary_objects(tmp_path: Path) -> None:
    """coffee1 in every frame is static; a pallet and a cart listed in some frames stand then;
    the cart vanishes at t=2 and comes back at t=4 as a second object."""
    cart, pallet = {0: ["Cart_7"]}, {20: ["pallet3"], 21: ["pallet3"]}
    given = _star_log(
        tmp_path / "log", {0: cart, 1: {**cart, **pallet}, 2: pallet, 3: {}, 4: cart, 5: cart}
    )
    meta, log = read_rawlog(tmp_path / "log", given)
    assert meta == replace(given, temporary_objects=True) and log.meta == meta
    assert log.objects.names_by_cell() == {c: ["coffee1"] for c in (1, 2, 3, 6, 7, 8)}
    assert log.temporary == TemporaryObjects(
        25,
        (
            TemporaryObject("Cart_7", "cart", 0, 2, (0,)),
            TemporaryObject("pallet3", "pallet", 1, 3, (20, 21)),
            TemporaryObject("Cart_7#2", "cart", 4, 6, (0,)),
        ),
    )
    frames = list(log)
    assert [f.t for f in frames] == [0, 1, 2, 3, 4, 5]
    assert all(f.objects == log.objects for f in frames)
    assert int(frames[3].counts.reshape(-1)[16]) == 2


def test_static_only_logs_have_no_temporary_objects(tmp_path: Path) -> None:
    given = _star_log(tmp_path / "log", {0: {}, 1: {}})
    meta, log = read_rawlog(tmp_path / "log", given)
    assert meta == given and not meta.temporary_objects and len(log.temporary) == 0
    assert len(log.objects.rows) == 6


def test_an_object_whose_cells_change_while_it_stands_is_refused(tmp_path: Path) -> None:
    given = _star_log(tmp_path / "log", {0: {}, 1: {4: ["cart1"]}, 2: {4: ["cart1"], 9: ["cart1"]}})
    with pytest.raises(HeatmapFormatError) as info:
        read_rawlog(tmp_path / "log", given)
    assert str(info.value) == (
        f"{tmp_path / 'log' / frame_file_name(2)}:10: object 'cart1' changes cells while it "
        f"stands (cell 9 differs from {frame_file_name(1)}); an object keeps its cells until it "
        "goes"
    )
    assert "\n" not in str(info.value)


def test_a_static_object_missing_from_a_frame_is_refused(tmp_path: Path) -> None:
    folder = tmp_path / "log"
    meta = _star_log(folder, {0: {}, 1: {}, 2: {}})
    (folder / frame_file_name(1)).write_text(format_frame(read_frame_file(STAR_FIG5, 25)[0]))
    with pytest.raises(HeatmapFormatError, match=r"'coffee1' appears in frames t=0\.\.0, 2\.\.2"):
        read_rawlog(folder, meta)


def test_the_name_of_a_reappearance_must_be_free(tmp_path: Path) -> None:
    given = _star_log(tmp_path / "log", {0: {0: ["cart1"]}, 1: {5: ["cart1#2"]}, 2: {0: ["cart1"]}})
    with pytest.raises(HeatmapFormatError, match="two temporary objects would be named 'cart1#2'"):
        read_rawlog(tmp_path / "log", given)


def test_frames_list_a_pallet_only_in_the_seconds_it_stands(tmp_path: Path) -> None:
    meta, frames = random_run(n_frames=6)
    meta = replace(meta, temporary_objects=True)
    static = CellObjects.from_names(meta.grid.n_cells, {3: ["wall1"]}, {"wall1": ("wall", 0)})
    temporary = TemporaryObjects(
        meta.grid.n_cells,
        (
            TemporaryObject("P9", "pallet", 2, 4, (3, 4)),
            TemporaryObject("trolley", "cart", 3, 5, (4,)),
        ),
    )
    given = list(zip(meta.frame_times().tolist(), frames, strict=True))
    write_rawlog(tmp_path / "log", meta, given, static, temporary=temporary)
    for t in range(6):
        lines = (tmp_path / "log" / frame_file_name(t)).read_text().splitlines()
        assert lines[3].split()[1:] == ["wall1", *(["P9"] if 2 <= t < 4 else [])]
        expected_4 = [n for n, a, b in (("P9", 2, 4), ("trolley", 3, 5)) if a <= t < b]
        assert lines[4].split()[1:] == expected_4
        assert all(len(line.split()) == 1 for k, line in enumerate(lines) if k not in (3, 4))
    listed = json.loads((tmp_path / "log" / "meta.json").read_text())["objects"]
    assert listed == [
        {"name": "P9", "kind": "pallet", "station_type": 0},
        {"name": "trolley", "kind": "cart", "station_type": 0},
        {"name": "wall1", "kind": "wall", "station_type": 0},
    ]
    meta2, log = read_rawlog(tmp_path / "log")  # kinds from meta.json: names say nothing
    assert meta2 == meta and log.temporary == temporary and log.objects == static


def test_star_figure5_is_byte_exact_with_no_temporary_objects(tmp_path: Path) -> None:
    counts, names = read_frame_file(STAR_FIG5, 25)
    objects = CellObjects.from_names(25, names, {"coffee1": ("coffee", 0)})
    assert format_frame(counts, objects, {}).encode() == STAR_FIG5.read_bytes()
    meta = HeatmapMeta(GridSpec(0, 0, 0.8, 5, 5), "fig5", "toy", duration_s=1)
    write_rawlog(tmp_path / "log", meta, [(0, counts)], objects, temporary=TemporaryObjects(25))
    assert (tmp_path / "log" / frame_file_name(0)).read_bytes() == STAR_FIG5.read_bytes()


def test_writing_refuses_a_temporary_object_named_as_a_static_one(tmp_path: Path) -> None:
    meta, frames = random_run(n_frames=2)
    static = CellObjects.from_names(meta.grid.n_cells, {0: ["x"]})
    temporary = TemporaryObjects(meta.grid.n_cells, (TemporaryObject("x", "cart", 0, 1, (1,)),))
    with pytest.raises(ValueError, match="temporary object 'x' has the name of a static object"):
        write_rawlog(tmp_path / "log", meta, [(0, frames[0])], static, temporary=temporary)
    with pytest.raises(ValueError, match="temporary objects cover 4 cells"):
        write_rawlog(tmp_path / "log", meta, [(0, frames[0])], temporary=TemporaryObjects(4))
    assert not (tmp_path / "log").exists()


def test_meta_json_with_an_unknown_kind_is_refused(tmp_path: Path) -> None:
    meta, frames = random_run(n_frames=1)
    write_rawlog(tmp_path / "log", meta, [(0, frames[0])])
    path = tmp_path / "log" / "meta.json"
    data = json.loads(path.read_text())
    data["objects"] = [{"name": "f1", "kind": "forklift"}]
    path.write_text(json.dumps(data))
    with pytest.raises(
        HeatmapFormatError, match="bad run metadata: object 'f1' has kind 'forklift'"
    ):
        read_rawlog(tmp_path / "log")


def test_rawlog_without_meta_needs_the_grid(tmp_path: Path) -> None:
    folder = tmp_path / "seedlog"
    folder.mkdir()
    (folder / "heatmap_000000.txt").write_bytes(STAR_FIG5.read_bytes())
    with pytest.raises(HeatmapFormatError, match="meta.json"):
        read_rawlog(folder)
    meta = HeatmapMeta(GridSpec(0, 0, 0.8, 5, 5), "fig5", "toy", duration_s=1)
    _, it = read_rawlog(folder, meta)
    (frame,) = list(it)
    assert int(frame.counts.reshape(-1)[16]) == 2


def test_frame_time_outside_the_run_is_refused(tmp_path: Path) -> None:
    folder = tmp_path / "log"
    folder.mkdir()
    (folder / "heatmap_000005.txt").write_bytes(STAR_FIG5.read_bytes())
    meta = HeatmapMeta(GridSpec(0, 0, 0.8, 5, 5), "x", "toy", duration_s=3)
    with pytest.raises(HeatmapFormatError, match="t=5 is not a frame time"):
        read_rawlog(folder, meta)


def test_failed_write_leaves_no_folder(tmp_path: Path) -> None:
    meta, frames = random_run(n_frames=3)
    bad = [(0, frames[0]), (7, frames[1])]  # t=7 is outside the 3 s run
    with pytest.raises(ValueError, match="t=7"):
        write_rawlog(tmp_path / "log", meta, bad)
    assert not (tmp_path / "log").exists()
    assert list(tmp_path.iterdir()) == []


def test_a_folder_of_other_files_is_refused_naming_them(tmp_path: Path) -> None:
    folder = tmp_path / "log"
    folder.mkdir()
    with pytest.raises(HeatmapFormatError, match="no frame files heatmap_<t>.txt"):
        list_frames(folder)
    (folder / "frame_1.txt").write_bytes(STAR_FIG5.read_bytes())
    (folder / "notes.md").write_text("x")
    with pytest.raises(HeatmapFormatError, match=r"2 file\(s\) that are not frames.*frame_1.txt"):
        list_frames(folder)


def test_a_frame_printed_with_line_numbers_is_refused() -> None:
    printed = "".join(
        f"{k + 1} {line}\n" for k, line in enumerate(STAR_FIG5.read_text().splitlines())
    )
    assert printed.startswith("1 0\n2 0 coffee1\n")  # STAR's Figure 5 as printed
    with pytest.raises(HeatmapFormatError, match=r":1: every line starts with its line number"):
        parse_frame(printed, 25, "fig5.txt")
    # counts that merely grow are no line numbers when an object name sits where a count would
    parse_frame("1 coffee1\n2\n", 2)
