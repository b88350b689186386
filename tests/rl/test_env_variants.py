"""The environment's ablation switches: 4 + 1 against 36 + 1 actions, the guidance shown as a
path against a distance map, and the episodes every variant shares."""

from __future__ import annotations

import numpy as np
import pytest

from heatfleet.config import compose, validate
from heatfleet.rl.baselines import baselines
from heatfleet.rl.env import PathFollowEnv, descent_path, descent_successors
from heatfleet.rl.evaluate import play
from heatfleet.rl.motion import N_HEADINGS
from heatfleet.rl.scenario import Episode, empty_run
from tests.rl.conftest import env_config, open_layout, still_run


def _env(layout=None, runs=None, **cfg):  # type: ignore[no-untyped-def]
    layout = layout or open_layout()
    runs = runs or [empty_run(layout, 200)]
    return PathFollowEnv(
        {layout.key: layout}, runs, {layout.key: [("W", "E"), ("E", "W")]}, env_config(**cfg)
    )


def _diagonal_layout():  # type: ignore[no-untyped-def]
    """A square hall whose stations lie on a diagonal: the guidance points at about 45°."""
    layout = open_layout(30, 30)
    layout.access.update({"W": (3.5, 3.5), "E": (26.5, 26.5)})
    return layout


def test_four_actions_drive_the_axes_of_the_frame_nearest_the_guidance() -> None:
    env = _env(_diagonal_layout(), actions=4)
    assert env.action_space.n == 5 and env.stop_action == 4
    env.reset(options={"episode": Episode(0, 0, "W", "E")})
    assert env.h % 9 == 0 and min((env.g - env.h) % N_HEADINGS, (env.h - env.g) % N_HEADINGS) <= 4
    assert [env.heading_of(a) for a in range(4)] == [(env.h + 9 * a) % N_HEADINGS for a in range(4)]
    assert env.heading_of(4) is None
    with pytest.raises(ValueError, match="not in 0..4"):
        env.step(5)
    # every move is axis-aligned: x or y stays
    x0, y0 = env.x, env.y
    env.step(0)
    assert min(abs(env.x - x0), abs(env.y - y0)) < 1e-9


def test_four_actions_charge_deviation_from_the_true_guidance_heading() -> None:
    """On the diagonal the frame axis is ~45° off the guidance: driving it costs the deviation
    penalty of those degrees, as 36 headings would charge the same heading."""
    four = _env(_diagonal_layout(), actions=4)
    many = _env(_diagonal_layout(), actions=36)
    for env in (four, many):
        env.reset(options={"episode": Episode(0, 0, "W", "E")})
    assert four.g == many.g
    heading = four.heading_of(0)
    assert heading is not None
    _, r4, *_ = four.step(0)
    _, r36, *_ = many.step((heading - many.h) % N_HEADINGS)
    assert r4 == pytest.approx(r36)
    turn = min((heading - many.g) % N_HEADINGS, (many.g - heading) % N_HEADINGS)
    assert turn > 0  # the frame axis is not the guidance itself here


def test_four_action_episode_reaches_the_goal_along_the_axes() -> None:
    env = _env(actions=4)
    env.reset(options={"episode": Episode(0, 0, "W", "E")})
    for _ in range(60):
        *_, term, trunc, info = env.step(0)
        if term or trunc:
            break
    assert term and info["is_success"]


def test_planning_baselines_drive_all_headings_whatever_the_agents_action_set() -> None:
    layout = _diagonal_layout()
    run = still_run(layout, 200, [(12, 12), (13, 13), (12, 13)])
    policies = baselines(validate(compose()).rl.baselines)
    ep = Episode(0, 0, "W", "E")
    for name, policy in policies.items():
        a = play(_env(layout, [run], actions=36), ep, policy)
        b = play(_env(layout, [run], actions=4), ep, policy)
        assert a == b, name


def test_path_layer_marks_the_descent_from_the_robot() -> None:
    """Driving east along an empty hall's middle row, the path is the window's centre column
    from the robot forward, and nothing else."""
    env = _env(guidance_layer="path")
    obs, _ = env.reset(options={"episode": Episode(0, 0, "W", "E")})
    w = env.cfg.window_cells
    c = w // 2
    layer = obs["map"][1]
    assert set(np.unique(layer)) <= {0.0, 1.0}
    assert layer[c, c] == 1.0  # the robot's own cell
    assert layer[c:, c].sum() == w - c and layer.sum() == w - c  # forward only, straight
    distance = _env().reset(options={"episode": Episode(0, 0, "W", "E")})[0]
    np.testing.assert_array_equal(np.delete(obs["map"], 1, 0), np.delete(distance["map"], 1, 0))


def test_descent_successors_go_down_through_free_cells_without_cutting_corners() -> None:
    rng = np.random.default_rng(3)
    ny, nx = 12, 15
    blocked = rng.random((ny, nx)) < 0.25
    centres = np.where(blocked.ravel(), np.inf, rng.random(ny * nx))
    succ = descent_successors(centres, blocked, nx)
    for cell, nxt in enumerate(succ):
        if nxt < 0:
            continue
        j, i = divmod(cell, nx)
        nj, ni = divmod(int(nxt), nx)
        assert max(abs(nj - j), abs(ni - i)) == 1 and not blocked[nj, ni]
        assert centres[nxt] < centres[cell]
        if nj != j and ni != i:
            assert not blocked[j, ni] and not blocked[nj, i]
        # the lowest admissible neighbour
        lower = [
            centres[(j + dj) * nx + i + di]
            for dj in (-1, 0, 1)
            for di in (-1, 0, 1)
            if (dj or di)
            and 0 <= j + dj < ny
            and 0 <= i + di < nx
            and not blocked[j + dj, i + di]
            and (not (dj and di) or (not blocked[j, i + di] and not blocked[j + dj, i]))
        ]
        assert centres[nxt] == min(lower)
    path = descent_path(succ, int(np.argmax(np.where(np.isfinite(centres), centres, -1))), 50)
    assert np.all(np.diff(centres[path]) < 0) and len(path) <= 50


def test_every_variant_draws_the_same_episodes() -> None:
    """The recording an episode needs does not depend on whether forecast layers are shown,
    so an ablation's variants share their evaluation episodes."""
    lengths = {
        (forecast, actions, layer): _env(forecast=forecast, actions=actions,
                                         guidance_layer=layer).episode_frames
        for forecast in ("oracle", "none")
        for actions in (4, 36)
        for layer in ("distance", "path")
    }  # fmt: skip
    assert len(set(lengths.values())) == 1


def test_the_obstacle_layer_shows_the_cells_the_robot_may_not_enter() -> None:
    """A fleet adds the other robots' cells to :attr:`motion_blocked` before each step: the
    agent sees them as obstacles (in training they are the layout's obstacles alone)."""
    env = _env()
    obs, _ = env.reset(options={"episode": Episode(0, 0, "W", "E")})
    c = env.cfg.window_cells // 2
    assert obs["map"][0, c + 2, c] == 0.0  # two cells ahead: free
    i, j = env.layout.grid.cell_at(env.x + 2.0, env.y)
    mask = env.blocked.copy()
    mask[j, i] = True  # another robot there
    env.motion_blocked = mask
    assert env.observation()["map"][0, c + 2, c] == 1.0
