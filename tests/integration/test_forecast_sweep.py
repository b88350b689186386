"""A Hydra multirun of the forecaster stage over contextual features (STAR's Table 5
experiment) on tiny data, and the tables `heatfleet forecast compare` makes of it."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
from typer.testing import CliRunner

from heatfleet.cli import app
from tests.conftest import REPO

pytestmark = pytest.mark.integration


def test_feature_sweep_and_compare(tiny_dvc: Path, tmp_path: Path) -> None:
    """On a copy of the tiny DAG's simulated and real heatmaps."""
    db = f"sqlite:///{tmp_path / 'mlflow.db'}"
    shutil.copytree(tiny_dvc / "data", tmp_path / "data", ignore=shutil.ignore_patterns("external"))
    result = subprocess.run(
        [
            sys.executable, "-m", "heatfleet.sweep", "-m", "stage=forecaster", "profile=tiny",
            f"paths.data={tmp_path / 'data'}", "forecast.train=[stgnn]",
            "forecast.features=[],[wall]", f"hydra.sweep.dir={tmp_path / 'sweep'}",
            "hydra.launcher.n_jobs=1",
        ],
        cwd=REPO, env={**os.environ, "MLFLOW_TRACKING_URI": db}, capture_output=True, text=True,
        timeout=1800,
    )  # fmt: skip
    assert result.returncode == 0, result.stderr[-3000:]
    for job in ("0", "1"):
        assert (tmp_path / "sweep" / job / "models/forecaster/stgnn.pt").is_file()
    out = CliRunner().invoke(app, ["forecast", "compare", str(tmp_path / "sweep")])
    assert out.exit_code == 0, out.output
    text = (tmp_path / "sweep" / "tables.md").read_text()
    table5 = text.split("## Table 5")[1].split("## Table 6")[0]
    rows = [line for line in table5.splitlines() if line.startswith(("| None |", "| Wall |"))]
    assert len(rows) == 2 and all(" / –" not in r for r in rows)  # both feature sets measured

    import mlflow

    mlflow.set_tracking_uri(db)
    runs = mlflow.search_runs(search_all_experiments=True)
    assert (runs["tags.mlflow.runName"] == "stgnn").sum() == 2  # one model run per job
    assert "params.forecast.features" in runs.columns
