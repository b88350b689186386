"""The samples and layouts stages on the tiny profile, with either WFC model."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from heatfleet.tasks.runner import execute
from heatfleet.workspace import Workspace
from tests.conftest import REPO, tiny_params


@pytest.mark.parametrize("model", ["overlapping", "tiled"])
def test_layouts_are_measured_beside_the_star_factory_and_the_samples(
    tmp_path: Path, model: str, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.delenv("MLFLOW_TRACKING_URI", raising=False)
    params = tiny_params(tmp_path)
    params["layout"]["model"] = model
    for stage in ("samples", "layouts"):
        metrics = execute(stage, params, REPO)
    ws = Workspace.from_data(tmp_path / "data")
    assert (ws.samples / "factory.xml").is_file()  # the tiled model's tileset, always written
    stats = (tmp_path / "reports/layouts/stats.md").read_text()
    rows = [line.split(" | ")[0].lstrip("| ") for line in stats.splitlines()[2:]]
    assert rows == [
        "star_factory",
        "sample hall",
        "sample bays",
        "sample cells",
        "wfc_000",
        "wfc_001",
    ]
    detail = json.loads((tmp_path / "reports/layouts/detail.json").read_text())
    assert set(detail) == set(rows)
    structure = metrics["structure"]
    assert structure["aisle_access_share_mean"] == 1.0 or model == "overlapping"
    if model == "tiled":  # the tiled model's structure targets, on the two tiny layouts
        assert structure["fragment_wall_share_mean"] < 0.05 and structure["closed_rooms"] == 0
        size = json.loads((ws.pictures / "wfc_000.json").read_text())["size_cells"]
        assert size == [6 * params["layout"]["tiled"]["tiles_x"]] * 2
    assert (tmp_path / "reports/layouts/gallery.png").stat().st_size > 10_000
