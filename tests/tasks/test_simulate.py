"""The simulation stages' jobs: the layouts a setting names, one job per run."""

from __future__ import annotations

from pathlib import Path

import pytest

from heatfleet.errors import ConfigError
from heatfleet.sim.params import SimParams
from heatfleet.tasks.simulate import known_layouts, sim_job
from heatfleet.workspace import Workspace, run_name


def _workspace(root: Path, layouts: list[str]) -> Workspace:
    ws = Workspace(root / "data", root / "models", root / "reports", root / "external")
    for key in layouts:
        ws.layout(key).mkdir(parents=True)
    return ws


def test_known_layouts_are_all_or_the_named_ones(tmp_path: Path) -> None:
    ws = _workspace(tmp_path, ["b", "a"])
    assert known_layouts(ws, "all", "sim.layouts") == ["a", "b"]
    assert known_layouts(ws, ["b"], "fleet.layouts") == ["b"]
    with pytest.raises(ConfigError, match=r"fleet.layouts names \['c'\], not among data/layouts"):
        known_layouts(ws, ["a", "c"], "fleet.layouts")


def test_a_job_writes_its_run_folder_under_the_layout(tmp_path: Path) -> None:
    ws = _workspace(tmp_path, ["a"])
    params = SimParams()
    job = sim_job(ws, "a", 15, 2, 90, tmp_path / "out", params)
    assert Path(job.out) == tmp_path / "out" / "a" / run_name(15, 2) == tmp_path / "out/a/n015_s02"
    assert (job.layout_dir, job.profiles_file) == (str(ws.layout("a")), str(ws.worker_profiles))
    assert (job.n, job.seed, job.duration, job.params, job.trajectories) == (
        15,
        2,
        90,
        params,
        False,
    )
