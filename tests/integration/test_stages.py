"""Every stage's task runs on the tiny profile and writes its outputs deterministically."""

from __future__ import annotations

import hashlib
import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from heatfleet.heatmap.parquet import HeatmapFile
from heatfleet.tasks import STAGES
from heatfleet.tasks.runner import execute
from tests.conftest import REPO, tiny_params
from tests.integration.browser import browser_images

pytestmark = pytest.mark.integration


def _digests(folder: Path) -> dict[str, str]:
    return {
        str(p.relative_to(folder)): hashlib.sha256(p.read_bytes()).hexdigest()
        for p in sorted(folder.rglob("*"))
        if p.is_file()
        and p.suffix in (".parquet", ".npy", ".xml", ".json", ".pt", ".csv")
        and p.name != "metrics.json"  # holds the stage's wall time
    }


@pytest.fixture(scope="module")
def tiny(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, dict, list]:
    """The tiny DAG twice: through DVC in a standalone copy of the working tree with no
    ``../shared`` beside it (``.ci/tiny``: a user's ``dvc exp run -S profile=tiny``, then dvc
    status, metrics and plots checks), and every stage's task in this process (in ``<tmp>/0``).
    Returns the folder, the in-process run's metrics and both runs' data and model digests."""
    tmp_path = tmp_path_factory.mktemp("tiny")
    env = {k: v for k, v in os.environ.items() if k != "MLFLOW_TRACKING_URI"}
    env["BIN"] = str(Path(sys.executable).parent)
    res = subprocess.run(
        ["bash", str(REPO / ".ci" / "tiny"), str(tmp_path / "dvc")],
        env=env, capture_output=True, text=True, timeout=1500, check=False,
    )  # fmt: skip
    assert res.returncode == 0, f"{res.stdout[-3000:]}\n{res.stderr[-3000:]}"
    assert "dvc status: nothing to do" in res.stdout and "all read" in res.stdout
    runs = [_run_digests(tmp_path / "dvc" / "heatfleet")]
    with pytest.MonkeyPatch.context() as mp:
        mp.delenv("MLFLOW_TRACKING_URI", raising=False)
        out = tmp_path / "0"
        params = tiny_params(out)
        metrics = {stage: execute(stage, params, REPO) for stage in STAGES}
    runs.append(_run_digests(out))
    return tmp_path, metrics, runs


def _run_digests(out: Path) -> dict[str, str]:
    """Digests of a run's outputs (``data/`` without the carried inputs, ``models/``, the fleet's
    reports)."""
    data = {k: v for k, v in _digests(out / "data").items() if not k.startswith("external/")}
    fleet = {f"fleet/{k}": v for k, v in _digests(out / "reports/fleet").items()}
    return {**data, **_digests(out / "models"), **fleet}


def test_tiny_stages_run_and_are_deterministic(tiny: tuple[Path, dict, list]) -> None:
    tmp_path, metrics, runs = tiny
    for k in ("0", "dvc/heatfleet"):
        assert (tmp_path / f"{k}/reports/layouts/gallery.png").stat().st_size > 10_000
        assert (tmp_path / f"{k}/reports/detections/figures/zara1.gif").stat().st_size > 10_000
    # byte-identical across processes, and between DVC's run and the task functions'
    assert runs[0].keys() == runs[1].keys() and len(runs[0]) >= 5
    differ = sorted(k for k in runs[0] if runs[0][k] != runs[1][k])
    assert not differ, f"outputs that differ between the two runs: {differ}"
    assert metrics["layouts"]["accepted"] == 2
    assert (
        metrics["sim_configs"]["round_trip_exact"] == 2 and metrics["sim_configs"]["layouts"] == 3
    )
    assert metrics["detections"]["zara1"]["seconds"] == 120
    assert metrics["simulate"]["runs"] == 6 and metrics["simulate"]["all"]["wall_penetrations"] == 0
    # the seed factory's cost map from its training run; the held-out layout's from its runs of
    # the training and validation seeds (preparation runs); no test run
    assert metrics["costmaps"]["detail"]["by_layout"]["seed"]["runs"] == 1
    assert metrics["costmaps"]["detail"]["by_layout"]["wfc_000"]["runs"] == 2
    assert metrics["average"]["runs_left_out"] == 3
    fc = metrics["forecaster"]["detail"]
    assert set(fc["training"]) == {"cnn", "stgnn", "stgnn_unweighted", "stgnn_transfer"}
    assert fc["layouts"]["wfc_000"] == {"seen": False, "nodes": fc["layouts"]["wfc_000"]["nodes"]}
    assert {"seed", "seed/n030", "held_out", "real", "real:zara1"} <= set(fc["summary"])
    assert "stgnn" not in fc["summary"]["real"]  # per-edge weights do not exist on real scenes
    assert "stgnn" in fc["summary"]["held_out"]  # … but run with their mean on held-out layouts
    for name in ("fig22_edge_weights_stgnn", "fig23_balanced_accuracy", "fig24_predicted"):
        assert (tmp_path / f"0/reports/forecast/figures/{name}.png").stat().st_size > 10_000
    assert "Table 4" in (tmp_path / "0/reports/forecast/tables.md").read_text()
    assert sum(name.endswith(".pt") for name in runs[0]) == 5  # 4 forecasters, the RL policy
    rl = metrics["rl"]
    assert (rl["stages"][0]["workers"], rl["stages"][0]["reason"]) == (0, "start")
    assert rl["final_stage_workers"] == 30 and rl["train_episodes"] > 0
    assert set(rl["detail"]["groups"]) == {"held_out_runs/n030", "held_out_layouts/n030"}
    assert rl["headline"] == rl["detail"]["groups"][rl["headline_group"]]
    for group in rl["detail"]["groups"].values():
        assert set(group) == {
            "agent", "shortest", "costmap", "replan", "replan_oracle", "agent_learned"
        }  # fmt: skip
        assert group["shortest"]["success"] == 1.0
    assert set(rl["targets"]) >= {"success", "exposure_vs_a", "exposure_below_b", "time_vs_a"}
    for name in ("learning_curves.png", "policies.png", "episode.gif"):
        assert (tmp_path / f"0/reports/rl/figures/{name}").stat().st_size > 10_000
    table = (tmp_path / "0/reports/rl/table.md").read_text()
    assert "(d) replan every second, oracle forecast" in table
    assert "RL agent, learned forecast layers" in table
    hf = HeatmapFile(tmp_path / "0/data/heatmaps/real/zara1/heatmaps.parquet")
    assert hf.meta.duration_s == 120 and np.count_nonzero(hf.to_dense()) == hf.num_rows
    _rl_commands(tmp_path / "0")


def test_tiny_fleet(tiny: tuple[Path, dict, list]) -> None:
    tmp_path, metrics, _ = tiny
    fl = metrics["fleet"]
    assert fl["follower"] == "agent" and fl["robots"] == 2
    assert set(fl["layouts"]["seed"]["agent"]) >= {"on_time_rate", "exposure_per_task"}
    rows = fl["detail"]["layouts"]["seed"]
    assert set(rows) == {"agent", "shortest", "costmap", "replan"}
    for k in rows.values():
        assert k["released"] > 0 and k["completed"] > 0 and k["stranded"] == 0
        assert set(k["by_priority"]) == {"0", "1", "2"}
    assert len({k["released"] for k in rows.values()}) == 1  # one task list for all
    out = tmp_path / "0"
    assert (out / "reports/fleet/tasks/seed.csv").read_text().startswith("task_id,release_s")
    for name in ("kpis.png", "fleet.gif"):
        assert (out / f"reports/fleet/figures/{name}").stat().st_size > 10_000
    assert "RL path follower (Double DQN)" in (out / "reports/fleet/table.md").read_text()
    _fleet_commands(out)


def _fleet_commands(out: Path) -> None:
    """`heatfleet fleet run` on the tiny fleet run, with a user's task list, good and bad."""
    from typer.testing import CliRunner

    from heatfleet.cli import app

    run = str(out / "data/heatmaps/fleet/seed/n030_s03/heatmaps.parquet")
    common = ["--data", str(out / "data"), "--models", str(out / "models")]
    tasks = out / "reports/fleet/tasks/seed.csv"
    cli = CliRunner()
    res = cli.invoke(app, ["fleet", "run", run, "--out", str(out / "cli"), "--tasks", str(tasks),
                           "--follower", "costmap", *common, "fleet.robots.count=1"])  # fmt: skip
    assert res.exit_code == 0, res.output
    assert "| (b) average-heatmap cost map |" in res.output
    assert json.loads((out / "cli/kpis.json").read_text())["released"] > 0
    bad = out / "bad.csv"
    bad.write_text(tasks.read_text().replace("WS1", "WS99", 1))
    res = cli.invoke(app, ["fleet", "run", run, "--out", str(out / "cli2"), "--tasks", str(bad),
                           "--follower", "shortest", *common])  # fmt: skip
    assert res.exit_code == 2 and "is not a working station" in res.output, res.output
    assert not (out / "cli2").exists()
    res = cli.invoke(app, ["fleet", "run", run, "--out", str(out / "cli3"), *common,
                           "fleet.robots.count=100000"])  # fmt: skip
    assert res.exit_code == 2 and "fleet.robots.count" in res.output, res.output


def test_tiny_report_opens_in_headless_chromium(tiny: tuple[Path, dict, list]) -> None:
    """Every figure of reports/index.html loads in a real browser."""
    tmp_path, metrics, _ = tiny
    page = tmp_path / "0/reports/index.html"
    assert metrics["report"]["figures"] >= 30 and metrics["report"]["gifs"] >= 4
    loaded = browser_images(page)
    assert len(loaded) == metrics["report"]["figures"]
    broken = [src for src, ok, width in loaded if not (ok and width > 0)]
    assert not broken, f"figures that did not load: {broken}"
    text = page.read_text()
    for heading in ("Heatmap forecasting", "RL path follower", "Fleet", "Benchmarks"):
        assert f">{heading}</h2>" in text
    assert "<table>" in text and "Table 4" in text  # the forecast tables beside the seed's


def _rl_commands(out: Path) -> None:
    """`heatfleet rl evaluate` and `rl render` on the tiny stage's policy and runs."""
    from typer.testing import CliRunner

    from heatfleet.cli import app

    run = str(out / "data/heatmaps/sim/wfc_000/n030_s02/heatmaps.parquet")  # a test run
    common = ["--policy", str(out / "models/rl/policy.pt"), "--data", str(out / "data")]
    common += ["--models", str(out / "models")]
    cli = CliRunner()
    res = cli.invoke(app, ["rl", "evaluate", run, *common, "--episodes", "2", "--no-baselines"])
    assert res.exit_code == 0, res.output
    assert "| RL agent (Double DQN) |" in res.output
    planned = str(out / "data/heatmaps/sim/wfc_000/n030_s00/heatmaps.parquet")  # in the cost map
    res = cli.invoke(app, ["rl", "evaluate", planned, *common, "--episodes", "2"])
    assert res.exit_code == 2 and "built the cost map of layout 'wfc_000'" in res.output
    gif = out / "ep.gif"
    res = cli.invoke(app, ["rl", "render", run, "--out", str(gif), *common, "--seconds", "5"])
    assert res.exit_code == 0 and gif.stat().st_size > 1000, res.output
    res = cli.invoke(app, ["rl", "render", run, "--out", str(gif), *common, "--goal", "NOPE"])
    assert res.exit_code == 2 and "no station 'NOPE'" in res.output
    res = cli.invoke(app, ["rl", "evaluate", run, "--policy", str(out / "missing.pt")])
    assert res.exit_code == 2 and "missing.pt: missing" in res.output
