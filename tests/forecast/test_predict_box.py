"""A forecast on a box of the grid (a robot's window) equals the whole grid's forecast there,
and reads nothing beyond the model's receptive field."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import torch

from heatfleet.forecast.models import build_model
from heatfleet.forecast.module import save_checkpoint
from heatfleet.forecast.predict import Forecaster
from heatfleet.grid import GridSpec
from heatfleet.heatmap.frame import CellObjects

NY, NX = 30, 40
GRID = GridSpec(0.0, 0.0, 1.0, NX, NY)
SPECS = {
    "cnn": {"kind": "cnn", "q": 3, "p": 4, "n_features": 2, "dropout": 0.2},
    "stgnn_transfer": {"kind": "stgnn", "q": 3, "p": 4, "n_features": 2, "hidden": 8,
                       "edge_mode": "transferable"},
}  # fmt: skip
BOXES = [(10, 21, 12, 27), (0, 9, 0, 11), (NY - 7, NY, NX - 15, NX), (0, NY, 0, NX), (5, 6, 7, 8)]


def forecaster(tmp_path: Path, name: str) -> tuple[Forecaster, np.ndarray]:
    """A randomly initialised model on a grid with blocked cells and walls and workbenches."""
    torch.manual_seed(1)
    model = build_model(SPECS[name]).eval()
    info = {"features": ["wall", "workbench"], "cell_m": 1.0}
    save_checkpoint(tmp_path / f"{name}.pt", model, SPECS[name], info)
    rng = np.random.default_rng(2)
    cells = rng.choice(NY * NX, 150, replace=False)
    kinds = {"W": ("wall", 0), "B": ("station", 1)}
    objects = CellObjects.from_names(
        NY * NX, {int(c): ["W" if c % 2 else "B"] for c in cells}, kinds
    )
    nodes = rng.random((NY, NX)) > 0.15
    nodes[:4, 30:] = False  # a corner without nodes
    return Forecaster(tmp_path / f"{name}.pt", GRID, objects, nodes), nodes


@pytest.mark.parametrize("name", list(SPECS))
def test_a_box_gets_the_whole_grids_forecast(tmp_path: Path, name: str) -> None:
    fc, _ = forecaster(tmp_path, name)
    history = np.random.default_rng(3).integers(0, 3, (5, NY, NX))
    full = fc.predict(history)
    for j0, j1, i0, i1 in [*BOXES, (0, 3, 31, 40)]:  # the last one: no node anywhere near
        part = fc.predict_box(history, (j0, j1, i0, i1))
        assert part.shape == (4, j1 - j0, i1 - i0)
        np.testing.assert_allclose(part, full[:, j0:j1, i0:i1], atol=1e-6, rtol=0)
    assert np.count_nonzero(full) > 0


@pytest.mark.parametrize("name", list(SPECS))
def test_a_box_reads_nothing_beyond_the_receptive_field(tmp_path: Path, name: str) -> None:
    """Changing the history beyond ``reach`` of a box leaves it; just inside the history's
    reach it changes (the CNN's: ``reach``; the STGNN's: two hops, its third hop only carries
    the degrees that normalise the graph convolution)."""
    fc, nodes = forecaster(tmp_path, name)
    reach = int(fc.model.reach)
    assert reach == {"cnn": 6, "stgnn_transfer": 3}[name]
    box = (12, 16, 15, 20)
    history = np.zeros((5, NY, NX), dtype=np.int64)
    base = fc.predict(history)[:, 12:16, 15:20]
    nodes_far = np.argwhere(nodes[:, 20 + reach :])
    far = history.copy()
    far[:, :, 20 + reach :] = 1  # every cell more than reach columns right of the box
    np.testing.assert_array_equal(fc.predict(far)[:, 12:16, 15:20], base)
    np.testing.assert_array_equal(fc.predict_box(far, box), fc.predict_box(history, box))
    near = history.copy()
    history_reach = {"cnn": 6, "stgnn_transfer": 2}[name]
    near[:, :, 20 + history_reach - 1 :] = 1
    assert len(nodes_far) and not np.array_equal(fc.predict(near)[:, 12:16, 15:20], base)


def test_a_box_outside_the_grid_is_refused(tmp_path: Path) -> None:
    fc, _ = forecaster(tmp_path, "cnn")
    with pytest.raises(ValueError, match="not inside the grid"):
        fc.predict_box(np.zeros((3, NY, NX)), (0, NY + 1, 0, 5))


@pytest.mark.parametrize("name", list(SPECS))
def test_a_calibrated_checkpoint_maps_the_node_cells_beliefs(tmp_path: Path, name: str) -> None:
    from heatfleet.errors import InputError
    from heatfleet.forecast.calibration import CalibrationMap

    raw, nodes = forecaster(tmp_path, name)
    beliefs = [[0.0, 0.5, 1.0]] * 4
    cmap = CalibrationMap(beliefs, [[0.01, 0.2, 0.3]] * 4)  # a strong, known squeeze
    info = {**raw.info, "calibration": cmap.to_dict()}
    save_checkpoint(tmp_path / "cal.pt", raw.model, raw.spec, info)
    objects = None
    fc = Forecaster(tmp_path / "cal.pt", GRID, objects, nodes)
    plain = Forecaster(tmp_path / "cal.pt", GRID, objects, nodes, calibrated=False)
    history = np.random.default_rng(3).integers(0, 3, (5, NY, NX))
    before, after = plain.predict(history), fc.predict(history)
    want = cmap.apply(before.reshape(4, -1)).reshape(before.shape)
    predicted = nodes if name.startswith("stgnn") else np.ones_like(nodes)  # a CNN: every cell
    np.testing.assert_allclose(after[:, predicted], want[:, predicted], atol=1e-7)
    assert not after[:, ~predicted].any()  # an STGNN predicts nothing off its nodes
    assert after[:, predicted].min() >= 0.01 and after.max() <= 0.3
    box = (10, 21, 12, 27)
    np.testing.assert_allclose(fc.predict_box(history, box), after[:, 10:21, 12:27], atol=1e-6)
    bad = {**info, "calibration": {**cmap.to_dict(), "calibrated": [[0.3, 0.2, 0.1]] * 4}}
    save_checkpoint(tmp_path / "bad.pt", raw.model, raw.spec, bad)
    with pytest.raises(InputError, match="bad.pt.*non-decreasing"):
        Forecaster(tmp_path / "bad.pt", GRID)


def test_a_history_with_a_nan_or_of_the_wrong_shape_is_a_one_line_error(tmp_path: Path) -> None:
    fc, _ = forecaster(tmp_path, "stgnn_transfer")
    history = np.zeros((5, NY, NX), dtype=np.float32)
    history[3, 7, 9] = np.nan
    for bad, message in (  # only the q = 3 frames the model reads are checked
        (history, r"history has 1 non-finite value \(first at frame 3, cell \(7, 9\)\)"),
        (np.full((5, NY, NX), np.inf), r"history has 3600 non-finite values \(first at frame 2,"),
        (np.zeros((5, NY, NX + 1)), r"history must be \[T >= 3, 30, 40\]"),
        (np.zeros((2, NY, NX)), r"history must be \[T >= 3, 30, 40\]"),
    ):
        for call in (fc.predict, lambda h: fc.predict_box(h, BOXES[0])):
            with pytest.raises(ValueError, match=message) as err:
                call(bad)
            assert "\n" not in str(err.value)


@pytest.mark.parametrize("name", list(SPECS))
def test_many_histories_at_once_get_what_one_at_a_time_gets(tmp_path: Path, name: str) -> None:
    fc, _ = forecaster(tmp_path, name)
    histories = np.random.default_rng(5).integers(0, 2, (4, 3, NY, NX))
    histories[1] = 0  # an empty history among busy ones
    many = fc.predict_many(histories)
    assert many.shape == (4, 4, NY, NX)
    for b in range(4):
        np.testing.assert_allclose(many[b], fc.predict(histories[b]), atol=1e-6, rtol=0)
    with pytest.raises(ValueError, match=r"histories must be \[B, T >= 3, 30, 40\]"):
        fc.predict_many(histories[0])


@pytest.mark.parametrize("name", list(SPECS))
def test_a_few_horizons_get_the_full_forecasts_rows_bit_for_bit(tmp_path: Path, name: str) -> None:
    """Asked for some horizons only (and calibrating only those), every entry point gives the
    rows of the full forecast exactly; horizons beyond 1..P are refused."""
    from heatfleet.forecast.calibration import CalibrationMap

    raw, nodes = forecaster(tmp_path, name)
    knots = [[0.0, 0.3, 1.0], [0.0, 0.6, 1.0], [0.0, 0.5, 1.0], [0.0, 0.1, 1.0]]
    values = [[0.0, 0.1, 0.9], [0.05, 0.2, 0.4], [0.0, 0.3, 1.0], [0.2, 0.3, 0.6]]
    info = {**raw.info, "calibration": CalibrationMap(knots, values).to_dict()}
    save_checkpoint(tmp_path / "cal.pt", raw.model, raw.spec, info)
    fc = Forecaster(tmp_path / "cal.pt", GRID, None, nodes)
    histories = np.random.default_rng(6).integers(0, 3, (3, 5, NY, NX))
    box = BOXES[0]
    for horizons in ([2], [4, 1], [1, 2, 3, 4]):
        rows = [h - 1 for h in horizons]
        assert np.array_equal(fc.predict(histories[0], horizons), fc.predict(histories[0])[rows])
        many = fc.predict_many(histories, horizons)
        assert np.array_equal(many, fc.predict_many(histories)[:, rows])
        part = fc.predict_box(histories[1], box, horizons)
        assert np.array_equal(part, fc.predict_box(histories[1], box)[rows])
    for bad in ([0], [5], []):
        with pytest.raises(ValueError, match=r"horizons must be seconds in 1\.\.4"):
            fc.predict(histories[0], bad)
