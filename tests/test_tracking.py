"""Tracking: URI resolution, one run per stage with params, tags and metrics."""

from __future__ import annotations

from pathlib import Path

import pytest

from heatfleet.tracking import numeric_metrics, stage_run, tracking_uri


def test_uri_order(monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> None:
    monkeypatch.delenv("MLFLOW_TRACKING_URI", raising=False)
    assert tracking_uri(None, tmp_path) == f"sqlite:///{tmp_path.resolve()}/mlflow.db"
    assert tracking_uri("sqlite:///x.db", tmp_path) == "sqlite:///x.db"
    monkeypatch.setenv("MLFLOW_TRACKING_URI", "http://127.0.0.1:5999")
    assert tracking_uri("sqlite:///x.db", tmp_path) == "http://127.0.0.1:5999"


def test_numeric_metrics_flatten_with_slashes() -> None:
    got = numeric_metrics({"a": {"b": 1, "c": "text", "d": float("nan")}, "e": True, "f": 2.5})
    assert got == {"a/b": 1.0, "e": 1.0, "f": 2.5}


def test_stage_run_logs_params_tags_metrics(
    monkeypatch: pytest.MonkeyPatch, tmp_path: Path
) -> None:
    import mlflow

    monkeypatch.delenv("MLFLOW_TRACKING_URI", raising=False)
    params = {
        "heatmap": {"human_radius_m": 0.3},
        "seed": 4,
        **{f"k{i}": i for i in range(150)},
    }  # more than one MLflow params batch
    with stage_run("demo", params, "tiny", 4, None, "exp-test", tmp_path) as run:
        run.log_metrics({"demo": {"rows": 12, "share": 0.5}})
    client = mlflow.MlflowClient(tracking_uri(None, tmp_path))
    got = client.get_run(run.run_id)
    assert got.data.params["heatmap.human_radius_m"] == "0.3"
    assert len(got.data.params) == 152
    assert got.data.metrics == {"demo/rows": 12.0, "demo/share": 0.5}
    tags = got.data.tags
    assert tags["stage"] == "demo" and tags["profile"] == "tiny" and tags["seed"] == "4"
    assert len(tags["git_commit"]) >= 7
    assert (tmp_path / "mlflow.db").is_file()
