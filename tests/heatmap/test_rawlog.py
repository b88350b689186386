"""STAR's raw log (Figure 5): byte-exact round trip and clear errors."""

from __future__ import annotations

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


def test_rawlog_rejects_changing_objects(tmp_path: Path) -> None:
    meta, frames = random_run(n_frames=3)
    write_rawlog(
        tmp_path / "log", meta, list(zip(meta.frame_times().tolist(), frames, strict=True))
    )
    p = tmp_path / "log" / frame_file_name(2)
    lines = p.read_text().splitlines()
    lines[4] += " intruder"
    p.write_text("\n".join(lines) + "\n")
    _, it = read_rawlog(tmp_path / "log")
    with pytest.raises(HeatmapFormatError, match="objects of cell 4 differ"):
        list(it)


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
