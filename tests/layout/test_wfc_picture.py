"""WFC on any sample picture into a PNG, and goals on a layout by name, group or point."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from heatfleet.errors import InputError
from heatfleet.layout.generate import PictureWFC, wfc_picture
from heatfleet.layout.picture import read_indexed, write_indexed
from tests.conftest import REPO

SAMPLES = REPO / "data/external/wfc-samples"


def test_indexed_pictures_round_trip_with_grey_undecided_cells(tmp_path: Path) -> None:
    colours = np.array([[255, 0, 0], [0, 0, 255]], dtype=np.uint8)
    image = np.array([[0, 1], [-1, 0]])
    write_indexed(tmp_path / "a.png", image, colours, scale=3)
    rgb = np.asarray(Image.open(tmp_path / "a.png"))
    assert (
        rgb.shape == (6, 6, 3) and (rgb[3:, :3] == 128).all() and (rgb[:3, 3:] == [0, 0, 255]).all()
    )
    indices, _ = read_indexed(tmp_path / "a.png")
    assert indices.shape == (6, 6)


def test_wfc_picture_writes_what_it_made(external: Path, tmp_path: Path) -> None:
    spec = PictureWFC(n=3, width=24, height=24, periodic=True, symmetry=2, ground=True, seed=4)
    patterns, result = wfc_picture(SAMPLES / "Flowers.png", tmp_path / "f.png", spec, scale=2)
    assert patterns > 0 and result.complete and result.image.shape == (24, 24)
    assert Image.open(tmp_path / "f.png").size == (48, 48)
    with pytest.raises(InputError, match=r"RedMaze.png: .*larger than the 4×4 sample"):
        wfc_picture(SAMPLES / "RedMaze.png", tmp_path / "x.png", PictureWFC(n=5))
    assert not (tmp_path / "x.png").exists()


def test_goal_points_by_name_group_or_point(external: Path) -> None:
    from heatfleet.layout.access import access_points, goal_points
    from heatfleet.layout.objects_xml import read_objects_xml

    layout = read_objects_xml(REPO / "data/external/layouts/seed_factory_objects.xml")
    access = access_points(layout, layout.heatmap_grid(1.0, (-50, -50, 50, 50)), 0.3)
    assert goal_points("WS8B", layout, access) == [access["WS8B"]]
    threes = goal_points("station3", layout, access)
    assert len(threes) > 1 and set(threes) <= set(access.values())
    assert goal_points("1.5,-2", layout, access) == [(1.5, -2.0)]
    with pytest.raises(InputError, match="goal: 'nowhere' is no station, group"):
        goal_points("nowhere", layout, access)
