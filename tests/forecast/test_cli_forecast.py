"""`heatfleet forecast predict` on a recorded run with a saved checkpoint."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import torch
from typer.testing import CliRunner

from heatfleet.cli import app
from heatfleet.forecast.models import build_model
from heatfleet.forecast.module import save_checkpoint
from heatfleet.heatmap.parquet import write_heatmaps
from tests.conftest import random_run

runner = CliRunner()


def test_forecast_predict(tmp_path: Path) -> None:
    meta, frames = random_run(n_frames=30, nx=7, ny=5)
    write_heatmaps(tmp_path / "run.parquet", meta, frames)
    torch.manual_seed(0)
    spec = {"kind": "cnn", "q": 3, "p": 6, "n_features": 0}
    save_checkpoint(
        tmp_path / "cnn.pt", build_model(spec).eval(), spec, {"features": [], "cell_m": 0.8}
    )
    out = tmp_path / "f.npy"
    args = ["forecast", "predict", str(tmp_path / "cnn.pt"), str(tmp_path / "run.parquet")]
    result = runner.invoke(app, [*args, "--t", "10", "--out", str(out)])
    assert result.exit_code == 0, result.output
    beliefs = np.load(out)
    assert beliefs.shape == (6, 5, 7) and 0 <= beliefs.min() and beliefs.max() <= 1
    assert out.with_suffix(".png").stat().st_size > 5_000
    bad = runner.invoke(app, [*args, "--t", "1", "--out", str(out)])
    assert bad.exit_code == 2 and "--t must lie in 3..30" in bad.output
    spec_wrong = {"features": [], "cell_m": 1.0}
    save_checkpoint(tmp_path / "m1.pt", build_model(spec).eval(), spec, spec_wrong)
    other = ["forecast", "predict", str(tmp_path / "m1.pt"), str(tmp_path / "run.parquet")]
    res = runner.invoke(app, [*other, "--t", "10", "--out", str(out)])
    assert res.exit_code == 2 and "trained on 1.0 m cells" in res.output


def test_forecast_run_beside_what_happened(tmp_path: Path) -> None:
    from heatfleet.forecast.figures import save_forecast
    from heatfleet.forecast.predict import forecast_run

    meta, frames = random_run(n_frames=30, nx=7, ny=5)
    write_heatmaps(tmp_path / "run.parquet", meta, frames)
    spec = {"kind": "cnn", "q": 3, "p": 6, "n_features": 0}
    info = {"features": [], "cell_m": 0.8}
    save_checkpoint(tmp_path / "cnn.pt", build_model(spec).eval(), spec, info)
    fc = forecast_run(tmp_path / "cnn.pt", tmp_path / "run.parquet", 27)
    assert fc.beliefs.shape == fc.truth.shape == (6, 5, 7) and fc.q == 3
    assert np.array_equal(fc.truth[:3], frames[27:] > 0) and not fc.truth[3:].any()
    assert fc.meta == meta and fc.objects is None and fc.latency_s >= 0
    png = save_forecast(tmp_path / "b.npy", fc.beliefs, fc.truth, meta.grid, None, "t")
    assert np.array_equal(np.load(tmp_path / "b.npy"), fc.beliefs) and png.is_file()
