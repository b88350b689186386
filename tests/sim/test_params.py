"""Simulation parameters, defined once: conf/sim sets every one with the simulation's defaults,
the stage and ``heatfleet simulate`` run with conf/sim and its overrides."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import pytest
import yaml
from typer.testing import CliRunner

from heatfleet.cli import app
from heatfleet.config import compose, validate
from heatfleet.sim.params import SimParams
from tests.conftest import REPO

STAR_XML = REPO / "data/external/layouts/seed_factory_objects.xml"


def test_conf_sim_sets_every_parameter_to_its_default() -> None:
    conf = yaml.safe_load((REPO / "conf/sim/default.yaml").read_text())
    assert {k: conf[k] for k in SimParams.model_fields} == SimParams().model_dump()
    for profile in ("tiny", "small", "full"):
        assert validate(compose([f"profile={profile}"])).sim.params() == SimParams()


def test_the_stage_runs_with_the_conf_sim_values() -> None:
    cfg = validate(compose(["sim.dt=0.1", "sim.arrive_tol=0.5", "sim.stuck_after_s=30"]))
    params = cfg.sim.params()  # what the stage (tasks.simulate.run_simulate) runs with
    assert type(params) is SimParams
    assert params == SimParams(dt=0.1, arrive_tol=0.5, stuck_after_s=30.0)


def test_simulation_parameters_are_checked_when_made() -> None:
    assert SimParams(dt=1).dt == 1.0
    for bad in ({"dt": 0.3}, {"dt": 0}, {"neighbor_dist": -1.0}, {"unknown": 1}):
        with pytest.raises(ValueError):
            SimParams(**bad)  # type: ignore[arg-type]


@pytest.fixture
def simulated(monkeypatch: pytest.MonkeyPatch) -> dict[str, Any]:
    """What ``heatfleet simulate`` hands the simulation (the run itself is not made)."""
    seen: dict[str, Any] = {}

    def simulate_run(*args: Any, **kwargs: Any) -> dict[str, Any]:
        seen["params"], seen["profiles"] = args[0].params, args[0].profiles
        return {"run_id": "r"}

    monkeypatch.setattr("heatfleet.sim.run.simulate_run", simulate_run)
    monkeypatch.setattr("heatfleet.sim.world.build_world", lambda layout, radius, threads: None)
    return seen


def test_simulate_command_runs_with_conf_sim_and_overrides(
    external: Path, tmp_path: Path, simulated: dict[str, Any]
) -> None:
    runner = CliRunner()
    args = ["simulate", str(STAR_XML), "--out", str(tmp_path / "run"), "--duration", "10"]
    args.append("--no-world-cache")  # build_world is the stand-in above
    res = runner.invoke(app, args)
    assert res.exit_code == 0, res.output
    assert simulated["params"] == SimParams()
    assert simulated["profiles"] == validate(compose()).workers
    res = runner.invoke(
        app, [*args, "--dt", "0.5", "sim.queue_join_dist=2.5", "sim.time_horizon=4"]
    )
    assert res.exit_code == 0, res.output
    assert simulated["params"] == SimParams(dt=0.5, queue_join_dist=2.5, time_horizon=4.0)
    res = runner.invoke(app, [*args, "--dt", "0.3"])
    assert res.exit_code == 2 and "sim.dt: must divide one second" in res.output
