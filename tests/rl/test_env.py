"""The path-following environment: gymnasium's and SB3's checkers, the guidance frame, the
reward terms, episode ends, forecast layers and bad input."""

from __future__ import annotations

import math

import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env
from stable_baselines3.common.env_checker import check_env as sb3_check_env

from heatfleet.errors import InputError
from heatfleet.rl.beliefs import OracleBeliefs
from heatfleet.rl.env import PathFollowEnv
from heatfleet.rl.motion import STOP
from heatfleet.rl.scenario import Episode, empty_run, station_pairs
from tests.rl.conftest import env_config, open_layout, still_run


def _env(layout=None, runs=None, **cfg):  # type: ignore[no-untyped-def]
    layout = layout or open_layout()
    runs = runs or [empty_run(layout, 200)]
    return PathFollowEnv(
        {layout.key: layout}, runs, {layout.key: [("W", "E"), ("E", "W")]}, env_config(**cfg)
    )


def test_passes_gymnasium_and_sb3_checkers() -> None:
    layout = open_layout()
    env = _env(layout, [still_run(layout, 200, [(10, 10), (20, 9)])])
    check_env(env, skip_render_check=True)
    with pytest.warns(UserWarning):  # SB3 only warns that a float map is not a uint8 image
        sb3_check_env(env)


def test_made_by_gymnasium_with_an_rgb_array_render() -> None:
    import gymnasium as gym

    from heatfleet.rl import ENV_ID
    from heatfleet.rl.render import GOAL, ROBOT, WORKER

    layout = open_layout()
    runs = [still_run(layout, 200, [(10, 10), (20, 9)])]
    pairs = {layout.key: [("W", "E")]}
    env = gym.make(
        ENV_ID, layouts={layout.key: layout}, runs=runs, pairs=pairs, cfg=env_config(),
        render_mode="rgb_array",
    )  # fmt: skip
    check_env(env.unwrapped)  # the render check included
    env.reset(seed=0)
    env.step(0)
    img = env.render()
    ny, nx = layout.grid.shape
    assert img.shape == (ny * 4, nx * 4, 3) and img.dtype == np.uint8
    colours = {tuple(c) for c in img.reshape(-1, 3)}
    assert {ROBOT, GOAL, WORKER} <= colours
    assert _env().render() is None  # no render mode: nothing drawn
    with pytest.raises(InputError, match="render_mode"):
        PathFollowEnv({layout.key: layout}, runs, {layout.key: [("W", "E")]}, env_config(),
                      render_mode="human")  # fmt: skip


def test_following_the_guidance_reaches_the_goal_in_the_shortest_time() -> None:
    env = _env()
    _, info = env.reset(seed=0, options={"episode": Episode(0, 0, "W", "E")})
    assert info["shortest_m"] == pytest.approx(25.0, abs=0.25)  # Field D* near a point goal
    info0_shortest = info["shortest_m"]
    total, steps = 0.0, 0
    while True:
        _, r, term, trunc, info = env.step(0)
        total += r
        steps += 1
        if term or trunc:
            break
    assert term and info["is_success"]
    assert steps == math.ceil(25.0 - 0.5)  # 1 m per second until within 0.5 m of the goal
    w = env.cfg.reward
    # progress telescopes to the distance covered; time is charged per second
    gained = info0_shortest - env.f
    assert total == pytest.approx(w.progress * gained - w.time * steps + w.goal, abs=1e-6)
    assert info["exposure"] == 0 and info["path_m"] == pytest.approx(steps - 0.5, abs=0.3)


def test_observation_is_the_same_for_a_rotated_world() -> None:
    """Driving east in a hall and driving north in the same hall transposed give the same
    observation: the window and actions turn with the guidance heading."""
    east = open_layout(30, 30)
    north = open_layout(30, 30)
    north.blocked[:] = east.blocked.T
    north.access.update({"W": east.access["W"][::-1], "E": east.access["E"][::-1]})
    obs_e, _ = _env(east).reset(options={"episode": Episode(0, 0, "W", "E")})
    obs_n, _ = _env(north).reset(options={"episode": Episode(0, 0, "W", "E")})
    # transposing mirrors the world, which swaps left and right in the window
    np.testing.assert_allclose(obs_e["map"], obs_n["map"][:, :, ::-1], atol=1e-6)
    np.testing.assert_allclose(obs_e["scalars"], obs_n["scalars"], atol=1e-6)


def test_a_worker_in_the_way_is_penalised_per_worker_second() -> None:
    layout = open_layout()
    clear = _env(layout)
    busy = _env(layout, [still_run(layout, 200, [(3, 10)], n=2)])  # 2 workers one cell east
    for env in (clear, busy):
        env.reset(options={"episode": Episode(0, 0, "W", "E")})
    _, r_clear, *_ = clear.step(0)
    _, r_busy, _, _, info = busy.step(0)
    w = busy.cfg.reward
    assert info["count"] == 2 and info["exposure"] == 2 and info["occupied_s"] == 1
    # (and entering the cell its oracle layer shows them in 2 s ahead costs the entry penalty)
    assert r_clear - r_busy == pytest.approx(w.occupied * 2 + w.entry)
    # standing next to them costs the near penalty instead
    busy.reset(options={"episode": Episode(0, 0, "W", "E")})
    _, r_stop, _, _, info = busy.step(STOP)
    assert info["count"] == 0 and info["near"] == 2
    assert r_stop == pytest.approx(-w.time - w.near * 2)


def test_advancing_moves_and_scores_as_driving_without_the_reward_and_observation() -> None:
    """What the field followers and the fleet step with: the same moves, seconds, guidance
    and totals as :meth:`PathFollowEnv.drive`."""
    layout = open_layout()
    runs = [still_run(layout, 200, [(3, 10), (6, 9)], n=2)]
    driven, advanced = _env(layout, runs), _env(layout, runs)
    for env in (driven, advanced):
        env.reset(options={"episode": Episode(0, 0, "W", "E")})
    rng = np.random.default_rng(0)
    for _ in range(12):
        heading = None if rng.random() < 0.2 else int(rng.integers(36))
        _, reward, term, trunc, info = driven.drive(heading)
        term2, trunc2, info2 = advanced.advance(heading)
        assert (term, trunc, info) == (term2, trunc2, info2)
        assert (driven.x, driven.y, driven.t, driven.g) == (advanced.x, advanced.y, advanced.t,
                                                            advanced.g)  # fmt: skip
        assert math.isfinite(reward) and math.isfinite(info["progress"])
        if term or trunc:
            break
    assert driven.trace == advanced.trace


def test_stopping_forever_truncates_at_the_limit() -> None:
    env = _env(time_factor=1.0, slack_s=5)
    _, info = env.reset(options={"episode": Episode(0, 0, "W", "E")})
    assert info["limit_s"] == math.ceil(info["shortest_m"]) + 5
    for k in range(info["limit_s"]):
        _, _, term, trunc, _ = env.step(STOP)
        assert not term and trunc == (k == info["limit_s"] - 1)


def test_oracle_layers_show_the_recordings_future() -> None:
    layout = open_layout()
    run = empty_run(layout, 200)
    frames = run.frames.copy()
    frames[7, 10, 4] = 1  # a worker at (4, 10) at second 7 only: 2 cells ahead of the robot
    run = type(run)(run.name, run.layout_id, 1, 0, frames)
    env = _env(layout, [run], horizons=[2, 5], history_s=0)
    obs, _ = env.reset(options={"episode": Episode(0, 5, "W", "E")})
    c = env.cfg.window_cells // 2
    assert obs["map"][3, c + 2, c] == 1.0  # t + 2 = 7: forward 2 cells, on the centre column
    assert obs["map"][2].sum() == 0 and obs["map"][4].sum() == 0
    assert isinstance(env.beliefs, OracleBeliefs)


def test_history_layers_show_where_workers_were() -> None:
    """Layer ``2 + k`` is the occupancy ``k`` seconds ago in the current window: standing
    still, a second's current layer is the next second's first history layer."""
    layout = open_layout()
    run = empty_run(layout, 200)
    frames = run.frames.copy()
    for t in range(200):
        frames[t, 13, 2 + t % 25] = 1  # a worker walking east three rows above the robot
    run = type(run)(run.name, run.layout_id, 1, 0, frames)
    env = _env(layout, [run], history_s=2, forecast="none")
    assert env.observation_space["map"].shape[0] == 5 and env.history_s == 2
    obs, _ = env.reset(options={"episode": Episode(0, 2, "W", "E")})
    seen = [obs]
    for _ in range(2):
        obs, *_ = env.step(STOP)
        seen.append(obs)
    for k in (1, 2):
        np.testing.assert_array_equal(seen[2]["map"][2 + k], seen[2 - k]["map"][2])
    assert seen[2]["map"][2].sum() == 1 and not np.array_equal(seen[2]["map"][2], seen[2]["map"][3])
    with pytest.raises(InputError, match="does not fit its recording"):
        env.reset(options={"episode": Episode(0, 1, "W", "E")})  # two seconds of history needed


def test_sampled_episodes_follow_the_stage() -> None:
    layout = open_layout()
    runs = [empty_run(layout, 200), still_run(layout, 200, [(5, 5)])]
    env = _env(layout, runs)
    env.set_workers(1)
    env.reset(seed=3)
    assert all(env.run.n_workers == 1 for _ in range(5) if env.reset() is not None)
    with pytest.raises(InputError, match="no run with 7 workers"):
        env.set_workers(7)


def test_bad_input_is_refused_before_training() -> None:
    layout = open_layout()
    with pytest.raises(InputError, match="window_cells"):
        _env(layout, window_cells=41)
    other = open_layout(key="other")
    with pytest.raises(InputError, match="not among the layouts"):
        _env(layout, [empty_run(other, 200)])
    walled = open_layout(walls=[(15, j) for j in range(20)])  # a wall cuts the hall in two
    env = _env(walled)
    with pytest.raises(InputError, match="unreachable"):
        env.reset(options={"episode": Episode(0, 0, "W", "E")})
    with pytest.raises(InputError, match="no other station is reachable"):
        station_pairs(walled, 1.0, None)
    with pytest.raises(InputError, match="does not fit its recording"):
        _env(layout, [empty_run(layout, 50)]).reset(options={"episode": Episode(0, 0, "W", "E")})
