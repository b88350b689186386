"""The optional reward terms: exposure weighted by proximity (off by default), and the penalty
for entering a cell a worker is forecast to be in (on); the config refuses an entry penalty
without forecast layers."""

from __future__ import annotations

import math

import numpy as np
import pytest

from heatfleet.config import compose, validate
from heatfleet.errors import ConfigError
from heatfleet.rl.env import PathFollowEnv
from heatfleet.rl.scenario import Episode, RunFrames
from tests.rl.conftest import env_config, open_layout, still_run


def _pair(run: RunFrames, **reward: float) -> tuple[PathFollowEnv, PathFollowEnv]:
    """The same episode without the optional terms and with ``reward`` weights changed."""
    layout = open_layout()
    envs = []
    for weights in ({"entry": 0.0, "proximity": 0.0}, {"entry": 0.0, **reward}):
        cfg = env_config(horizons=[2, 5])
        cfg = cfg.model_copy(update={"reward": cfg.reward.model_copy(update=weights)})
        env = PathFollowEnv({layout.key: layout}, [run], {layout.key: [("W", "E")]}, cfg)
        env.reset(options={"episode": Episode(0, 0, "W", "E")})
        envs.append(env)
    return envs[0], envs[1]


def _proximity_by_hand(frame: np.ndarray, x: float, y: float, radius: float) -> float:
    """Σ workers × (1 - d / radius)+ over every cell of the grid (1-m cells from the origin)."""
    jj, ii = np.nonzero(frame)
    d = np.hypot(ii + 0.5 - x, jj + 0.5 - y)
    return float((frame[jj, ii] * np.clip(1 - d / radius, 0, None)).sum())


def test_proximity_weights_each_worker_by_its_distance() -> None:
    run = still_run(open_layout(), 200, [(5, 10), (4, 12), (20, 3)], n=2)
    plain, weighted = _pair(run, proximity=1.5, proximity_m=3.0)
    for _ in range(3):
        _, r0, *_ = plain.step(0)
        _, r1, *_ = weighted.step(0)
        assert (plain.x, plain.y) == (weighted.x, weighted.y)
        expected = _proximity_by_hand(run.frames[weighted.t], weighted.x, weighted.y, 3.0)
        assert expected > 0  # the two workers near the west station are within 3 m
        assert r0 - r1 == pytest.approx(1.5 * expected)


def test_entry_penalty_charges_the_forecast_of_the_cell_entered() -> None:
    layout = open_layout()
    frames = np.zeros((200, *layout.grid.shape), dtype=np.uint8)
    frames[2, 10, 3] = 1  # a worker in the cell east of W two seconds after the start
    run = RunFrames("toy/entry", layout.key, 1, 0, frames)
    plain, charged = _pair(run, entry=4.0)
    i0 = layout.grid.cell_at(plain.x, plain.y)
    _, r0, *_ = plain.step(0)
    _, r1, *_ = charged.step(0)
    assert layout.grid.cell_at(charged.x, charged.y) == (3, 10) != i0
    assert r0 - r1 == pytest.approx(4.0)  # oracle layers: the belief is 1
    # staying put enters no cell, and a cell with no forecast worker costs nothing
    plain, charged = _pair(run, entry=4.0)
    assert plain.step(plain.stop_action)[1] == charged.step(charged.stop_action)[1]
    _, r0, *_ = plain.step(0)
    _, r1, *_ = charged.step(0)
    assert r0 == r1  # at t = 1 the forecast 2 s ahead (t = 3) is empty


def test_default_reward_charges_forecast_entries_not_proximity() -> None:
    reward = validate(compose()).rl.env.reward
    assert reward.proximity == 0 and reward.entry == 2.0


def test_entry_penalty_without_forecast_layers_is_refused() -> None:
    with pytest.raises(ConfigError, match=r"rl.*entry.*forecast=none set env.reward.entry=0"):
        validate(compose(["rl.env.reward.entry=1.0", "rl.env.forecast=none"]))
    none = validate(compose(["rl.env.forecast=none", "rl.env.reward.entry=0"])).rl.env
    assert none.forecast == "none" and math.isfinite(none.reward.entry)
