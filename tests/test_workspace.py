"""The workspace: every folder under its root, named as dvc.yaml declares the stages' outputs,
and where the stages really write."""

from __future__ import annotations

from pathlib import Path

import pytest
import yaml

from heatfleet.config import compose, validate
from heatfleet.tasks import STAGES
from heatfleet.workspace import Workspace, report_folder, run_name
from tests.conftest import REPO, tiny_params

WS = Workspace(Path("D"), Path("M"), Path("R"), Path("E"))

FOLDERS = {
    "samples": (WS.samples, "data/samples", "samples"),
    "pictures": (WS.pictures, "data/pictures", "layouts"),
    "layouts": (WS.layouts, "data/layouts", "sim_configs"),
    "worker_profiles": (WS.worker_profiles, "data/workers/profiles.yaml", "workers"),
    "sim_heatmaps": (WS.sim_heatmaps, "data/heatmaps/sim", "simulate"),
    "real_heatmaps": (WS.real_heatmaps, "data/heatmaps/real", "detections"),
    "average": (WS.average, "data/average", "average"),
    "costmaps": (WS.costmaps, "data/costmaps", "costmaps"),
    "fleet_heatmaps": (WS.fleet_heatmaps, "data/heatmaps/fleet", "fleet_runs"),
    "forecaster_models": (WS.forecaster_models, "models/forecaster", "forecaster"),
    "rl_models": (WS.rl_models, "models/rl", "rl"),
    "fleet_tasks": (WS.fleet_tasks, "reports/fleet/tasks", "fleet"),
}
"""Each folder of the workspace: its value in ``WS``, its path under the default ``paths``
and the stage that writes it."""
ROOTS = {"data": WS.data, "models": WS.models, "reports": WS.reports}


def _outs(stage: str) -> list[str]:
    """What dvc.yaml declares stage ``stage`` writes: its outs and metrics."""
    spec = yaml.safe_load((REPO / "dvc.yaml").read_text())["stages"][stage]
    written = [*spec.get("outs", []), *spec.get("metrics", [])]
    return [o if isinstance(o, str) else next(iter(o)) for o in written]


def _on_default_paths(path: Path) -> str:
    """``path`` of ``WS`` with its root named as the default ``paths`` name it."""
    root = path.parts[0]
    named = {"D": "data", "M": "models", "R": "reports", "E": "data/external"}[root]
    return str(Path(named, *path.parts[1:]))


@pytest.mark.parametrize("name", sorted(FOLDERS))
def test_every_folder_lies_under_its_root_as_the_stage_declares_it(name: str) -> None:
    path, default, stage = FOLDERS[name]
    root = default.split("/")[0]
    assert ROOTS[root] in path.parents
    assert _on_default_paths(path) == default
    assert default in _outs(stage), f"{default} is not an output of stage {stage}"


def test_keyed_folders() -> None:
    assert WS.layout("wfc_003") == Path("D/layouts/wfc_003")
    assert WS.sim_run("star_factory", "n100_s02") == Path("D/heatmaps/sim/star_factory/n100_s02")
    assert WS.average_of("real_zara1") == Path("D/average/real_zara1/average.parquet")
    assert WS.real_scene("zara1") == Path("D/heatmaps/real/zara1")
    assert run_name(100, 2) == "n100_s02"
    assert WS.costmap("star_factory") == Path("D/costmaps/star_factory")
    assert WS.rl_policy == Path("M/rl/policy.pt")
    assert WS.report("forecaster") == Path("R/forecast")


@pytest.mark.parametrize("stage", STAGES)
def test_reports_and_figures_of_every_stage(stage: str) -> None:
    report = WS.report(stage)
    assert report == Path("R") / report_folder(stage)
    assert WS.figures(stage) == report / "figures"
    outs = _outs(stage)
    assert f"{_on_default_paths(report)}/metrics.json" in outs
    if any(o.endswith("/figures") for o in outs):
        assert _on_default_paths(WS.figures(stage)) in outs


def test_of_a_config_and_from_a_data_folder(tmp_path: Path) -> None:
    cfg = validate(compose())
    ws = Workspace.of(cfg, REPO)
    assert ws == Workspace(REPO / "data", REPO / "models", REPO / "reports", REPO / "data/external")
    assert Workspace.from_data(REPO / "data") == ws
    other = Workspace.from_data(tmp_path / "d", tmp_path / "m")
    assert (other.layouts, other.forecaster_models) == (
        tmp_path / "d/layouts",
        tmp_path / "m/forecaster",
    )
    # a sweep job's absolute paths are kept
    swept = Workspace.of(validate(tiny_params(tmp_path)), REPO)
    assert (swept.data, swept.models, swept.reports) == (
        tmp_path / "data",
        tmp_path / "models",
        tmp_path / "reports",
    )


def test_the_stages_write_where_the_workspace_says(tmp_path: Path) -> None:
    from heatfleet.tasks.samples import run_samples
    from heatfleet.tasks.sim_configs import run_sim_configs
    from heatfleet.tasks.simulate import _layout_jobs
    from heatfleet.tasks.workers import run_workers

    cfg = validate(tiny_params(tmp_path))
    ws = Workspace.of(cfg, REPO)
    run_samples(cfg, REPO)
    assert sorted(p.stem for p in ws.samples.glob("*.png")) == sorted(cfg.layout.samples)
    assert (ws.report("samples") / "samples.png").is_file()
    run_workers(cfg, REPO)
    assert yaml.safe_load(ws.worker_profiles.read_text())["profiles"]
    run_sim_configs(cfg, REPO)  # no pictures: the STAR factory only
    seed = ws.layout(cfg.layout.star_factory.id)
    assert sorted(p.name for p in seed.iterdir()) == [
        "grid.json", "objects.parquet", "objects.xml", "picture.png", "stations.json",
        "walkable.npy",
    ]  # fmt: skip
    assert (ws.figures("sim_configs") / f"{cfg.layout.star_factory.id}.png").is_file()
    out = tmp_path / "sim"  # what simulate fills, then renames onto ws.sim_heatmaps
    out.mkdir()
    jobs = _layout_jobs(cfg, ws, cfg.layout.star_factory.id, out, cfg.sim.params())
    assert len(jobs) == len(cfg.sim.worker_counts) * len(cfg.sim.seeds)
    for job in jobs:
        assert (job.layout_dir, job.profiles_file) == (str(seed), str(ws.worker_profiles))
        run = ws.sim_run(cfg.layout.star_factory.id, Path(job.out).name)
        assert run.relative_to(ws.sim_heatmaps) == Path(job.out).relative_to(out)
        assert Path(job.out).name == run_name(job.n, job.seed)
