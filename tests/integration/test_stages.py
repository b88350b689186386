"""Every stage's task runs on the tiny profile and writes its outputs deterministically."""

from __future__ import annotations

import hashlib
import json
import shutil
from pathlib import Path

import numpy as np
import pytest

from heatfleet.heatmap.parquet import HeatmapFile
from heatfleet.tasks import STAGES
from heatfleet.tasks.rl import HEADLINE
from heatfleet.tasks.runner import execute
from heatfleet.workspace import report_folder
from tests.conftest import REPO, tiny_params
from tests.integration.browser import browser_images

# the module's fixture trains the tiny DAG's models again in process: once, on one worker
pytestmark = [pytest.mark.integration, pytest.mark.xdist_group("tiny")]


def _digests(folder: Path) -> dict[str, str]:
    return {
        str(p.relative_to(folder)): hashlib.sha256(p.read_bytes()).hexdigest()
        for p in sorted(folder.rglob("*"))
        if p.is_file()
        and p.suffix in (".parquet", ".npy", ".xml", ".json", ".pt", ".csv")
        and p.name != "metrics.json"  # holds the stage's wall time
    }


RETRAINED = ("forecaster", "beliefs", "rl")
"""The stages the determinism check trains again in this process (the others' determinism:
their own unit tests)."""


def _metrics(out: Path) -> dict[str, dict]:
    """Every stage's metrics.json, with its detail.json under ``detail`` (as
    :func:`heatfleet.tasks.runner.execute` returns them)."""
    metrics = {}
    for stage in STAGES:
        folder = out / "reports" / report_folder(stage)
        metrics[stage] = json.loads((folder / "metrics.json").read_text())
        if (folder / "detail.json").is_file():
            metrics[stage]["detail"] = json.loads((folder / "detail.json").read_text())
    return metrics


@pytest.fixture(scope="module")
def tiny(tiny_dvc: Path, tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, dict, list]:
    """The tiny DAG's DVC run, and the training stages (:data:`RETRAINED`) once more in this
    process on a copy of its inputs. Returns the DVC run's folder, its metrics and the digests
    of both runs' checkpoints and evaluations."""
    again = tmp_path_factory.mktemp("again")
    shutil.copytree(tiny_dvc / "data", again / "data", ignore=shutil.ignore_patterns("external"))
    with pytest.MonkeyPatch.context() as mp:
        mp.delenv("MLFLOW_TRACKING_URI", raising=False)
        params = tiny_params(again)
        for stage in RETRAINED:
            execute(stage, params, REPO)
    runs = [_trained_digests(out) for out in (tiny_dvc, again)]
    return tiny_dvc, _metrics(tiny_dvc), runs


def _trained_digests(out: Path) -> dict[str, str]:
    """Digests of the training stages' outputs: checkpoints, the RL policy, the cached beliefs,
    evaluations."""
    evaluations = {
        f"{k}/evaluation.json": hashlib.sha256((out / "reports" / k / "evaluation.json")
                                               .read_bytes()).hexdigest()
        for k in ("forecast", "rl")
    }  # fmt: skip
    beliefs = {f"beliefs/{k}": v for k, v in _digests(out / "data" / "beliefs").items()}
    return {**_digests(out / "models"), **beliefs, **evaluations}


def test_tiny_stages_run_and_are_deterministic(tiny: tuple[Path, dict, list]) -> None:
    out, metrics, runs = tiny
    assert (out / "reports/layouts/gallery.png").stat().st_size > 10_000
    assert (out / "reports/detections/figures/zara1.gif").stat().st_size > 10_000
    # training byte-identical across processes, and between DVC's run and the task functions'
    assert runs[0].keys() == runs[1].keys() and len(runs[0]) >= 7
    differ = sorted(k for k in runs[0] if runs[0][k] != runs[1][k])
    assert not differ, f"outputs that differ between the two runs: {differ}"
    assert metrics["layouts"]["accepted"] == 2
    assert (
        metrics["sim_configs"]["round_trip_exact"] == 2 and metrics["sim_configs"]["layouts"] == 3
    )
    assert metrics["detections"]["zara1"]["seconds"] == 120
    # 6 runs of the split's seeds and one out-of-range run (behaviour beyond every training range)
    assert metrics["simulate"]["runs"] == 7 and metrics["simulate"]["all"]["wall_penetrations"] == 0
    assert metrics["simulate"]["behaviour"]["out_of_range"]["runs"] == 1
    # the STAR factory's cost map from its training run; the held-out layout's from its runs of
    # the training and validation seeds (preparation runs); no test run
    assert metrics["costmaps"]["detail"]["by_layout"]["star_factory"]["runs"] == 1
    assert metrics["costmaps"]["detail"]["by_layout"]["wfc_000"]["runs"] == 2
    assert metrics["average"]["runs_left_out"] == 4  # the test runs and the out-of-range run
    fc = metrics["forecaster"]["detail"]
    assert set(fc["training"]) == {
        "cnn_rollout",
        "cnn",
        "stgnn",
        "stgnn_unweighted",
        "stgnn_transfer",
    }
    assert all(t["best_epoch"] is not None for t in fc["training"].values())  # validated
    assert fc["layouts"]["wfc_000"] == {"seen": False, "nodes": fc["layouts"]["wfc_000"]["nodes"]}
    assert {"star_factory", "star_factory/n030", "held_out", "real", "real:zara1"} <= set(
        fc["summary"]
    )
    assert "stgnn" not in fc["summary"]["real"]  # per-edge weights do not exist on real scenes
    assert "stgnn" in fc["summary"]["held_out"]  # … but run with their mean on held-out layouts
    assert "cnn_rollout" not in fc["summary"]["held_out"]  # rolled out on the graph and real only
    assert {"star_factory/n030/at_station", "held_out/at_quiet", "real/at_crowded"} <= set(
        fc["summary"]
    )  # cell subgroups by place and density
    assert fc["summary"]["star_factory/n030"]["stgnn_calibrated"]["ece"] is not None
    assert {"stgnn", "history_mean", "layout_average", "local_pattern"} <= set(
        fc["summary"]["out_of_range"]
    )
    assert "local_pattern" in fc["summary"]["star_factory/n030"]
    assert "local_pattern" not in fc["summary"]["held_out"]  # no training runs there
    assert "out_of_range_vs_history_mean" in metrics["forecaster"]["targets"]
    for name in ("fig22_edge_weights_stgnn", "fig23_balanced_accuracy", "fig24_predicted"):
        assert (out / f"reports/forecast/figures/{name}.png").stat().st_size > 10_000
    assert "Table 4" in (out / "reports/forecast/tables.md").read_text()
    assert sum(name.endswith(".pt") for name in runs[0]) == 6  # 5 forecasters, the RL policy
    cached = metrics["beliefs"]  # the rl stage's evaluation runs (it trains on oracle layers)
    arrays = [k for k in runs[0] if k.startswith("beliefs/") and k.endswith(".npy")]
    assert cached["runs"] == sum(not k.endswith("/empty.npy") for k in arrays)
    assert cached["runs"] == 2 and cached["seconds"] == 2 * 240
    rl = metrics["rl"]
    stages = rl["detail"]["stages"]
    assert (stages[0]["workers"], stages[0]["reason"]) == (0, "start")
    assert rl["final_stage_workers"] == 30 and rl["train_episodes"] > 0
    assert set(rl["detail"]["groups"]) == {"held_out_runs/n030", "held_out_layouts/n030"}
    shown = rl["detail"]["groups"][rl["headline_group"]]
    assert rl["headline"] == {n: {k: m[k] for k in HEADLINE} for n, m in shown.items()}
    for group in rl["detail"]["groups"].values():
        assert set(group) == {
            "agent", "shortest", "costmap", "replan", "replan_oracle", "replan_learned",
            "agent_learned",
        }  # fmt: skip
        assert group["shortest"]["success"] == 1.0
    assert set(rl["targets"]) >= {"success", "exposure_vs_a", "exposure_below_b", "time_vs_a"}
    for name in ("learning_curves.png", "policies.png", "episode.gif"):
        assert (out / f"reports/rl/figures/{name}").stat().st_size > 10_000
    table = (out / "reports/rl/table.md").read_text()
    assert "(d) replan every second, oracle forecast" in table
    assert "(e) replan every second, learned forecast" in table
    assert "RL agent, learned forecast layers" in table
    hf = HeatmapFile(out / "data/heatmaps/real/zara1/heatmaps.parquet")
    assert hf.meta.duration_s == 120 and np.count_nonzero(hf.to_dense()) == hf.num_rows
    _rl_commands(out)


def test_tiny_fleet(tiny: tuple[Path, dict, list]) -> None:
    out, metrics, _ = tiny
    fl = metrics["fleet"]
    assert fl["follower"] == "agent" and fl["robots"] == 2
    assert set(fl["layouts"]["star_factory"]["agent"]) >= {"on_time_rate", "exposure_per_task"}
    rows = fl["detail"]["layouts"]["star_factory"]
    assert set(rows) == {"agent", "shortest", "costmap", "replan", "agent_urgent", "costmap_urgent"}
    assert all(k["diverted"] >= 0 and k["gave_way_s"] >= 0 for k in rows.values())
    for k in rows.values():
        assert k["released"] > 0 and k["completed"] > 0 and k["stranded"] == 0
        assert set(k["by_priority"]) == {"0", "1", "2"}
    assert len({k["released"] for k in rows.values()}) == 1  # one task list for all
    assert (
        (out / "reports/fleet/tasks/star_factory.csv").read_text().startswith("task_id,release_s")
    )
    for name in ("kpis.png", "fleet.gif"):
        assert (out / f"reports/fleet/figures/{name}").stat().st_size > 10_000
    assert "RL path follower (Double DQN)" in (out / "reports/fleet/table.md").read_text()
    _fleet_commands(out)


def _fleet_commands(out: Path) -> None:
    """`heatfleet fleet run` on the tiny fleet run, with a user's task list, good and bad."""
    from typer.testing import CliRunner

    from heatfleet.cli import app

    run = str(out / "data/heatmaps/fleet/star_factory/n030_s03/heatmaps.parquet")
    common = ["--data", str(out / "data"), "--models", str(out / "models")]
    tasks = out / "reports/fleet/tasks/star_factory.csv"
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
    out, metrics, _ = tiny
    page = out / "reports/index.html"
    assert metrics["report"]["figures"] >= 30 and metrics["report"]["gifs"] >= 4
    loaded = browser_images(page)
    assert len(loaded) == metrics["report"]["figures"]
    broken = [src for src, ok, width in loaded if not (ok and width > 0)]
    assert not broken, f"figures that did not load: {broken}"
    text = page.read_text()
    for heading in ("Heatmap forecasting", "RL path follower", "Fleet", "Benchmarks"):
        assert f">{heading}</h2>" in text
    assert "<table>" in text and "Table 4" in text  # the forecast tables beside STAR's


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
