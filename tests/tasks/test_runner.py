"""A stage run through the runner: its figures and tables become artifacts of its MLflow run,
its start and end are logged; parallel jobs come back in their order."""

from __future__ import annotations

import logging
import time
from pathlib import Path

import pytest

from heatfleet.tasks import in_parallel
from heatfleet.tasks.runner import execute, report_files
from tests.conftest import REPO, tiny_params


def test_a_stage_logs_its_report_files_to_its_run(
    monkeypatch: pytest.MonkeyPatch, tmp_path: Path, caplog: pytest.LogCaptureFixture
) -> None:
    import mlflow

    monkeypatch.delenv("MLFLOW_TRACKING_URI", raising=False)
    params = tiny_params(tmp_path)
    with caplog.at_level(logging.INFO, logger="heatfleet"):
        execute("samples", params, REPO)
    reports = tmp_path / "reports" / "samples"
    assert [p.name for p in report_files(reports)] == ["metrics.json", "samples.png"]
    client = mlflow.MlflowClient(params["tracking"]["uri"])
    (run,) = client.search_runs(
        [client.get_experiment_by_name(params["tracking"]["experiment"]).experiment_id],
        "tags.stage = 'samples'",
    )
    assert sorted(a.path for a in client.list_artifacts(run.info.run_id)) == [
        "metrics.json",
        "samples.png",
    ]
    logged = Path(client.download_artifacts(run.info.run_id, "samples.png", str(tmp_path / "dl")))
    assert logged.read_bytes() == (reports / "samples.png").read_bytes()
    messages = [r.getMessage() for r in caplog.records if r.name.startswith("heatfleet")]
    assert messages[0] == "stage samples: start (profile tiny, seed 0)"
    assert any(m.startswith("samples: ") and "sample pictures" in m for m in messages)
    assert messages[-1].startswith("stage samples: done in ")
    assert messages[-1].endswith(f"2 report files logged to MLflow run {run.info.run_id}")


def _late(k: int, n: int) -> int:
    time.sleep(0.05 * (n - k))  # the first jobs finish last
    return k * k


@pytest.mark.parametrize("backend", ["threading", "multiprocessing", "sequential"])
def test_in_parallel_keeps_the_jobs_order(backend: str) -> None:
    jobs = [(k, 6) for k in range(6)]
    assert in_parallel(_late, jobs, 2, backend, "test", "job") == [k * k for k in range(6)]
