"""A real `mlflow server` on 127.0.0.1 with a sqlite backend: log through heatfleet.tracking,
read back over the REST API."""

from __future__ import annotations

import os
import shutil
import socket
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path

import pytest
import requests

from heatfleet.tracking import stage_run

pytestmark = pytest.mark.integration


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


@pytest.fixture(scope="module")
def server(tmp_path_factory: pytest.TempPathFactory) -> Iterator[str]:
    root = tmp_path_factory.mktemp("mlflow")
    port = _free_port()
    exe = shutil.which("mlflow", path=str(Path(sys.executable).parent)) or "mlflow"
    proc = subprocess.Popen(
        [
            exe,
            "server",
            "--host",
            "127.0.0.1",
            "--port",
            str(port),
            "--backend-store-uri",
            f"sqlite:///{root / 'mlflow.db'}",
            "--default-artifact-root",
            str(root / "artifacts"),
            "--workers",
            "1",
        ],
        stdout=subprocess.DEVNULL,
        stderr=open(root / "server.log", "w"),
        start_new_session=True,
    )
    url = f"http://127.0.0.1:{port}"
    try:
        deadline = time.monotonic() + 600  # a hang guard: the CI machine can run 6 x slower
        while time.monotonic() < deadline:
            if proc.poll() is not None:
                pytest.fail(f"mlflow server exited: {(root / 'server.log').read_text()[-2000:]}")
            try:
                if requests.get(f"{url}/health", timeout=2).status_code == 200:
                    break
            except (requests.ConnectionError, requests.Timeout):  # not up yet, or busy starting
                time.sleep(0.5)
        else:
            pytest.fail("mlflow server did not become healthy within 90 s")
        yield url
    finally:
        os.killpg(proc.pid, 15)
        proc.wait(timeout=30)


def test_log_and_read_back_over_rest(server: str, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("MLFLOW_TRACKING_URI", server)
    params = {
        "heatmap": {"human_radius_m": 0.3},
        "layout": {"star_factory": {"id": "star_factory"}},
    }
    with stage_run("detections", params, "tiny", 7, experiment="rest-check") as run:
        run.log_metrics({"detections": {"zara1": {"seconds": 120}}})
    r = requests.get(f"{server}/api/2.0/mlflow/runs/get", params={"run_id": run.run_id}, timeout=10)
    r.raise_for_status()
    data = r.json()["run"]["data"]
    params_back = {p["key"]: p["value"] for p in data["params"]}
    tags = {t["key"]: t["value"] for t in data["tags"]}
    metrics = {m["key"]: m["value"] for m in data["metrics"]}
    assert params_back == {
        "heatmap.human_radius_m": "0.3",
        "layout.star_factory.id": "star_factory",
    }
    assert tags["stage"] == "detections" and tags["profile"] == "tiny" and tags["seed"] == "7"
    assert "git_commit" in tags
    assert metrics == {"detections/zara1/seconds": 120.0}
    r = requests.post(
        f"{server}/api/2.0/mlflow/runs/search",
        json={
            "experiment_ids": [r.json()["run"]["info"]["experiment_id"]],
            "filter": "tags.stage = 'detections'",
        },
        timeout=10,
    )
    assert [x["info"]["run_id"] for x in r.json()["runs"]] == [run.run_id]
