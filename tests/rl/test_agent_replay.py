"""The replay setup of ``heatfleet rl evaluate|render``: policies, drawn and chosen episodes."""

from __future__ import annotations

from pathlib import Path

import pytest
import torch

from heatfleet.config import compose, validate
from heatfleet.errors import InputError
from heatfleet.followers import FOLLOWERS
from heatfleet.forecast.models import build_model
from heatfleet.forecast.module import save_checkpoint
from heatfleet.rl.agent import chosen_episode, replay_episodes, replay_policies
from heatfleet.rl.env import PathFollowEnv
from heatfleet.rl.scenario import empty_run
from heatfleet.workspace import Workspace
from tests.rl.conftest import env_config, open_layout


def _env() -> PathFollowEnv:
    layout = open_layout()
    pairs = {layout.key: [("W", "E"), ("E", "W")]}
    return PathFollowEnv({layout.key: layout}, [empty_run(layout, 400)], pairs, env_config())


def test_replay_policies_are_the_agent_and_the_baselines(
    tmp_path: Path, caplog: pytest.LogCaptureFixture
) -> None:
    agent, env, rl = object(), _env(), validate(compose()).rl
    ws = Workspace.from_data(tmp_path / "data")
    assert list(replay_policies(agent, env, ws)) == ["agent"]
    without = replay_policies(agent, env, ws, rl)  # no forecaster checkpoint: no (e)
    assert tuple(without) == FOLLOWERS[:-1] and "replanner (e) left out" in caplog.text
    ws.forecaster_models.mkdir(parents=True)
    torch.manual_seed(0)
    spec = {"kind": "stgnn", "q": 3, "p": 10, "n_features": 0, "hidden": 4,
            "edge_mode": "transferable"}  # fmt: skip
    info = {"features": [], "cell_m": 1.0}
    save_checkpoint(ws.forecaster_models / f"{rl.env.forecaster}.pt", build_model(spec), spec, info)
    assert tuple(replay_policies(agent, env, ws, rl)) == FOLLOWERS


def test_episodes_are_drawn_with_the_seed() -> None:
    env = _env()
    eps = replay_episodes(env, 6, seed=3)
    assert len(eps) == 6 and eps == replay_episodes(env, 6, seed=3)
    assert {(e.start, e.goal) for e in eps} <= {("W", "E"), ("E", "W")}


def test_a_chosen_episode_keeps_what_is_given() -> None:
    env = _env()
    drawn = chosen_episode(env, seed=1)
    assert drawn == replay_episodes(env, 1, seed=1)[0]
    ep = chosen_episode(env, seed=1, start="E", goal="W", t0=7)
    assert (ep.run, ep.t0, ep.start, ep.goal) == (0, 7, "E", "W")
    with pytest.raises(
        InputError, match=r"--goal: no station 'X' in layout 'toy' \(stations: E, W\)"
    ):
        chosen_episode(env, seed=1, goal="X")
