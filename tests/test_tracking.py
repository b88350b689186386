"""Tracking: URI resolution, one run per stage with params, tags and metrics."""

from __future__ import annotations

from pathlib import Path

import pytest

from heatfleet.tracking import (
    model_run,
    numeric_metrics,
    requirements,
    stage_run,
    tracking_uri,
)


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


def test_runs_carry_the_dvc_experiment_when_dvc_runs_one(
    monkeypatch: pytest.MonkeyPatch, tmp_path: Path
) -> None:
    import mlflow

    monkeypatch.delenv("MLFLOW_TRACKING_URI", raising=False)
    with stage_run("demo", {}, "tiny", 0, None, "exp-dvc", tmp_path) as plain:
        pass
    monkeypatch.setenv("DVC_EXP_NAME", "sunny-dace")
    monkeypatch.setenv("DVC_EXP_BASELINE_REV", "0123abc")
    with stage_run("demo", {}, "tiny", 0, None, "exp-dvc", tmp_path) as run:
        with model_run("cnn", {}) as child:
            pass
    client = mlflow.MlflowClient(tracking_uri(None, tmp_path))
    for run_id in (run.run_id, child.run_id):
        tags = client.get_run(run_id).data.tags
        assert tags["dvc_exp"] == "sunny-dace" and tags["dvc_exp_baseline"] == "0123abc"
    assert client.get_run(child.run_id).data.tags["model"] == "cnn"
    assert not {"dvc_exp", "dvc_exp_baseline"} & set(client.get_run(plain.run_id).data.tags)


def test_log_files_keeps_their_paths_beside_the_store(
    monkeypatch: pytest.MonkeyPatch, tmp_path: Path
) -> None:
    import mlflow

    monkeypatch.delenv("MLFLOW_TRACKING_URI", raising=False)
    reports = tmp_path / "reports" / "demo"
    (reports / "figures").mkdir(parents=True)
    (reports / "figures" / "a.png").write_bytes(b"\x89PNG fake")
    (reports / "table.md").write_text("| a |\n")
    files = [reports / "figures" / "a.png", reports / "table.md"]
    with stage_run("demo", {}, "tiny", 0, None, "exp-files", tmp_path) as run:
        run.log_files(reports, files)
    client = mlflow.MlflowClient(tracking_uri(None, tmp_path))
    assert [a.path for a in client.list_artifacts(run.run_id)] == ["figures", "table.md"]
    assert [a.path for a in client.list_artifacts(run.run_id, "figures")] == ["figures/a.png"]
    got = Path(client.download_artifacts(run.run_id, "figures/a.png", str(tmp_path / "dl")))
    assert got.read_bytes() == b"\x89PNG fake"
    location = client.get_experiment_by_name("exp-files").artifact_location
    assert Path(location) == tmp_path.resolve() / "mlruns" / "exp-files"
    assert (Path(location) / run.run_id / "artifacts" / "table.md").is_file()


def test_requirements_pin_installed_distributions() -> None:
    from importlib.metadata import version

    assert requirements("mlflow", "no-such-distribution-xyz") == [
        f"mlflow=={version('mlflow')}",
        "no-such-distribution-xyz",
    ]
