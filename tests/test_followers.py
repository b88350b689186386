"""Follower names, defined once: the config, the baselines, the labels and the CLI agree."""

from __future__ import annotations

from typing import get_args

import pytest
from typer.testing import CliRunner

from heatfleet.cli import app
from heatfleet.config import FleetConfig, compose, validate
from heatfleet.errors import ConfigError
from heatfleet.followers import (
    AGENT,
    AGENT_LEARNED,
    BASELINES,
    FOLLOWER_LABELS,
    FOLLOWERS,
    POLICY_LABELS,
    REFERENCE,
    REPLANNERS,
    SHORTEST,
    Follower,
)
from heatfleet.rl.baselines import baselines
from heatfleet.rl.beliefs import OracleBeliefs


def test_every_follower_is_the_agent_or_a_baseline() -> None:
    cfg = validate(compose())
    every = baselines(cfg.rl.baselines, OracleBeliefs([], [2]))  # (e) needs beliefs
    assert FOLLOWERS == get_args(Follower) == ("agent", *every)
    assert get_args(FleetConfig.model_fields["follower"].annotation) == FOLLOWERS
    assert set(REPLANNERS) < set(FOLLOWERS)
    assert (AGENT, *BASELINES) == FOLLOWERS and tuple(every) == BASELINES
    assert tuple(baselines(cfg.rl.baselines)) == BASELINES[:-1]  # without beliefs, no (e)
    assert REFERENCE == SHORTEST == BASELINES[0] and AGENT_LEARNED not in FOLLOWERS


def test_every_follower_has_its_labels() -> None:
    assert set(FOLLOWERS) < set(POLICY_LABELS) and set(FOLLOWERS) < set(FOLLOWER_LABELS)
    assert FOLLOWER_LABELS["agent"] == "RL path follower (Double DQN)"
    assert POLICY_LABELS["agent"] == "RL agent (Double DQN)"
    assert {k: v for k, v in FOLLOWER_LABELS.items() if k != "agent"} == {
        k: v for k, v in POLICY_LABELS.items() if k != "agent"
    }


def test_config_refuses_an_unknown_follower() -> None:
    with pytest.raises(ConfigError, match=r"fleet.follower must be one of 'agent', 'shortest'"):
        compose(["fleet.follower=walk"])


@pytest.mark.parametrize(
    "command", [["rl", "render", "run.parquet"], ["fleet", "run", "run.parquet"]]
)
def test_cli_offers_the_followers(command: list[str]) -> None:
    wide = CliRunner(env={"COLUMNS": "250"})  # the choices on one line, whatever the options
    res = wide.invoke(app, [*command, "--help"])
    assert res.exit_code == 0 and "replan_oracle" in res.output
    res = wide.invoke(app, [*command, "--out", "x", "--follower", "walk"])
    assert res.exit_code == 2 and "'walk' is not one of 'agent', 'shortest'" in res.output
