"""The Hydra sweep app runs a stage's task per job with the joblib launcher."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from tests.conftest import REPO

pytestmark = pytest.mark.integration


def test_multirun_over_cell_size(external: Path, tmp_path: Path) -> None:
    env = {**os.environ, "MLFLOW_TRACKING_URI": f"sqlite:///{tmp_path / 'mlflow.db'}"}
    result = subprocess.run(
        [
            sys.executable,
            "-m",
            "heatfleet.sweep",
            "-m",
            "stage=sim_configs",
            "layout.star_factory.cell_m=1.0,0.5",
            f"hydra.sweep.dir={tmp_path / 'sweep'}",
        ],
        cwd=REPO,
        env=env,
        capture_output=True,
        text=True,
        timeout=1800,
    )
    assert result.returncode == 0, result.stderr[-3000:]
    assert "Joblib" in result.stderr + result.stdout
    grids = {}
    for job in ("0", "1"):
        seed = tmp_path / "sweep" / job / "data/layouts/star_factory"
        grid = json.loads((seed / "grid.json").read_text())
        grids[grid["cell"]] = grid["nx"]
        assert (seed / "objects.parquet").is_file()
        assert (tmp_path / "sweep" / job / "reports/sim_configs/metrics.json").is_file()
    assert grids == {1.0: 100, 0.5: 200}
    assert not (REPO / "multirun").joinpath(tmp_path.name).exists()


def test_unknown_stage_is_refused(tmp_path: Path) -> None:
    result = subprocess.run(
        [sys.executable, "-m", "heatfleet.sweep", "stage=nope", f"hydra.run.dir={tmp_path}"],
        cwd=REPO,
        capture_output=True,
        text=True,
        timeout=900,
    )
    assert result.returncode != 0
    assert "stage must be one of samples, layouts, sim_configs, workers, simulate" in result.stderr
