"""The integration tests' shared fixture: the tiny DAG, run once through DVC."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

from tests.conftest import REPO


@pytest.fixture(scope="session")
def tiny_dvc(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The tiny DAG as a user runs it (``.ci/tiny``: ``dvc exp run -S profile=tiny`` in a
    standalone copy of the working tree with no ``../shared`` beside it, then the dvc status,
    metrics and plots checks). Returns the copy's folder (tests only read its outputs).

    Session-scoped per pytest-xdist worker: every test using it is in the xdist group
    ``tiny``, so the DAG runs once."""
    top = tmp_path_factory.mktemp("tiny") / "dvc"
    env = {k: v for k, v in os.environ.items() if k != "MLFLOW_TRACKING_URI"}
    env["BIN"] = str(Path(sys.executable).parent)
    res = subprocess.run(
        ["bash", str(REPO / ".ci" / "tiny"), str(top)],
        env=env, capture_output=True, text=True, timeout=1500, check=False,
    )  # fmt: skip
    assert res.returncode == 0, f"{res.stdout[-3000:]}\n{res.stderr[-3000:]}"
    assert "dvc status: nothing to do" in res.stdout and "all read" in res.stdout
    return top / "heatfleet"
