"""The replay setup of ``heatfleet rl evaluate|render``: policies, drawn and chosen episodes."""

from __future__ import annotations

import pytest

from heatfleet.config import compose, validate
from heatfleet.errors import InputError
from heatfleet.followers import FOLLOWERS
from heatfleet.rl.agent import chosen_episode, replay_episodes, replay_policies
from heatfleet.rl.env import PathFollowEnv
from heatfleet.rl.scenario import empty_run
from tests.rl.conftest import env_config, open_layout


def _env() -> PathFollowEnv:
    layout = open_layout()
    pairs = {layout.key: [("W", "E"), ("E", "W")]}
    return PathFollowEnv({layout.key: layout}, [empty_run(layout, 400)], pairs, env_config())


def test_replay_policies_are_the_agent_and_the_baselines() -> None:
    agent = object()
    assert list(replay_policies(agent)) == ["agent"]
    both = replay_policies(agent, validate(compose()).rl.baselines)
    assert tuple(both) == FOLLOWERS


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
