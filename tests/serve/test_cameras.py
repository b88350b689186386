"""Cameras: fields of view, coverage by cell centre, tiles, the cameras file's errors."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from heatfleet.errors import InputError
from heatfleet.grid import GridSpec
from heatfleet.serve.cameras import Camera, coverage, read_cameras, tile_cameras, write_cameras

GRID = GridSpec(0.0, 0.0, 1.0, 10, 6)


def test_a_field_of_view_holds_its_boundary_whichever_way_it_turns() -> None:
    ccw = Camera("a", ((0, 0), (4, 0), (4, 3), (0, 3)))
    cw = Camera("b", ((0, 0), (0, 3), (4, 3), (4, 0)))
    x = np.array([2.0, 4.0, 4.01, 0.0, -0.01])
    y = np.array([1.0, 3.0, 1.0, 0.0, 1.0])
    want = [True, True, False, True, False]
    assert ccw.sees(x, y).tolist() == want and cw.sees(x, y).tolist() == want


def test_coverage_is_by_cell_centre() -> None:
    tri = Camera("t", ((0, 0), (6, 0), (0, 6)))
    cov = coverage(GRID, [tri])[0]
    xs, ys = GRID.cell_centers()
    assert np.array_equal(cov, xs + ys <= 6)


def test_tiles_cover_every_cell_and_overlap_by_the_given_width() -> None:
    cams = tile_cameras(GRID, 2, 1, 2.0)
    cov = coverage(GRID, cams)
    assert [c.name for c in cams] == ["cam_0_0", "cam_1_0"] and cov.any(axis=0).all()
    both = cov.all(axis=0)
    assert np.array_equal(np.flatnonzero(both[0]), [4, 5])  # centres 4.5, 5.5: within 5 +- 1


def test_a_cameras_file_round_trips_and_bad_ones_are_named(tmp_path: Path) -> None:
    cams = tile_cameras(GRID, 2, 2, 0.0)
    write_cameras(tmp_path / "c.yaml", cams)
    assert read_cameras(tmp_path / "c.yaml") == cams
    bad = tmp_path / "bad.yaml"
    bad.write_text("cameras:\n  - name: a\n    fov: [[0, 0], [1, 1]]\n")
    with pytest.raises(InputError, match=r"bad.yaml:cameras\[0\]: fov must be a polygon"):
        read_cameras(bad)
    bad.write_text(
        "cameras:\n  - {name: a, fov: [[0,0],[1,0],[1,1]]}\n"
        "  - {name: a, fov: [[0,0],[1,0],[1,1]]}\n"
    )
    with pytest.raises(InputError, match="repeated: a"):
        read_cameras(bad)
    bad.write_text("cams: []\n")
    with pytest.raises(InputError, match="non-empty list 'cameras'"):
        read_cameras(bad)
