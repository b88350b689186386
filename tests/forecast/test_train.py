"""A saved forecaster logged as an MLflow model: loadable, with its signature, and predicting
what the checkpoint predicts on the layout it was logged with."""

from __future__ import annotations

from pathlib import Path

import mlflow
import numpy as np
import pytest
import torch

from heatfleet.forecast.data import LayoutSet
from heatfleet.forecast.features import context_features
from heatfleet.forecast.graph import grid_graph
from heatfleet.forecast.models import build_model
from heatfleet.forecast.module import save_checkpoint
from heatfleet.forecast.predict import Forecaster
from heatfleet.forecast.train import log_forecaster_model
from heatfleet.grid import GridSpec
from heatfleet.heatmap.frame import CellObjects
from heatfleet.heatmap.parquet import read_objects, write_objects
from heatfleet.tracking import model_run, stage_run

NY, NX = 9, 12
GRID = GridSpec(0.0, 0.0, 1.0, NX, NY)
FEATURES = ["wall", "workbench"]
SPECS = {
    "cnn": {"kind": "cnn", "q": 3, "p": 4, "n_features": 2, "dropout": 0.2},
    "stgnn": {"kind": "stgnn", "q": 3, "p": 4, "n_features": 2, "hidden": 8,
              "edge_mode": "transferable"},
}  # fmt: skip


def _layout(tmp_path: Path) -> tuple[LayoutSet, Path]:
    """A layout with walls, workbenches and cells that are no nodes; its objects.parquet."""
    rng = np.random.default_rng(5)
    cells = rng.choice(NY * NX, 30, replace=False)
    kinds = {"W": ("wall", 0), "B": ("station", 1)}
    objects = CellObjects.from_names(
        NY * NX, {int(c): ["W" if c % 2 else "B"] for c in cells}, kinds
    )
    path = tmp_path / "objects.parquet"
    write_objects(path, objects, "toy")
    nodes = rng.random((NY, NX)) > 0.2
    context = context_features(objects, GRID.n_cells, FEATURES)
    return LayoutSet("toy", GRID, True, context, grid_graph(nodes)), path


@pytest.mark.parametrize("name", list(SPECS))
def test_logged_forecaster_predicts_as_its_checkpoint(
    monkeypatch: pytest.MonkeyPatch, tmp_path: Path, name: str
) -> None:
    monkeypatch.delenv("MLFLOW_TRACKING_URI", raising=False)
    torch.manual_seed(0)
    model = build_model(SPECS[name]).eval()
    checkpoint = tmp_path / f"{name}.pt"
    save_checkpoint(checkpoint, model, SPECS[name], {"features": FEATURES, "cell_m": 1.0})
    served, objects = _layout(tmp_path)
    with stage_run("forecaster", {}, "tiny", 0, None, "models-test", tmp_path):
        with model_run(name, {}) as run:
            pass
    uri = log_forecaster_model(run.run_id, checkpoint, SPECS[name], served, objects)

    loaded = mlflow.pyfunc.load_model(uri)
    history = np.random.default_rng(1).integers(0, 3, (5, NY, NX)).astype(np.float32)
    nodes = served.graph.node_mask().reshape(NY, NX)
    expected = Forecaster(checkpoint, GRID, read_objects(objects), nodes).predict(history)
    got = loaded.predict(history)
    assert got.shape == (4, NY, NX) and np.count_nonzero(got) > 0
    np.testing.assert_array_equal(got, expected)
    if name == "stgnn":  # the graph's nodes are the layout's (the CNN sees every cell)
        assert not got[:, ~nodes].any()
    inputs = loaded.metadata.get_input_schema().inputs[0]
    outputs = loaded.metadata.get_output_schema().inputs[0]
    assert inputs.shape == (-1, NY, NX) and outputs.shape == (4, NY, NX)
    by_run = mlflow.pyfunc.load_model(f"runs:/{run.run_id}/model")
    np.testing.assert_array_equal(by_run.predict(history), expected)
