"""Planning baselines (a)-(e) and the evaluation summaries, on crafted halls."""

from __future__ import annotations

import math

import numpy as np
import pytest

from heatfleet.config import compose, validate
from heatfleet.grid import GridSpec
from heatfleet.rl.baselines import arrival_layer, arrival_seconds, baselines
from heatfleet.rl.beliefs import OracleBeliefs
from heatfleet.rl.env import PathFollowEnv
from heatfleet.rl.evaluate import EpisodeResult, compare, markdown, paired_ratio, play, summarise
from heatfleet.rl.scenario import Episode, RunFrames, empty_run
from tests.rl.conftest import env_config, open_layout, still_run

POLICIES = baselines(validate(compose()).rl.baselines)


def _env(layout, run):  # type: ignore[no-untyped-def]
    return PathFollowEnv({layout.key: layout}, [run], {layout.key: [("W", "E")]}, env_config())


def test_every_baseline_drives_the_shortest_path_in_an_empty_hall() -> None:
    layout = open_layout()
    env = _env(layout, empty_run(layout, 200))
    for name, policy in POLICIES.items():
        r = play(env, Episode(0, 0, "W", "E"), policy)
        assert r.success, name
        assert r.time_s == math.ceil(25.0 - 0.5), name
        assert r.exposure == 0 and r.occupied_s == 0


def test_replanning_drives_around_workers_standing_in_the_way() -> None:
    layout = open_layout(30, 20)
    # a crowd standing across the middle row, rows 8..12 at x = 15: a detour of a few metres
    run = still_run(layout, 200, [(15, j) for j in range(8, 13)])
    env = _env(layout, run)
    a = play(env, Episode(0, 0, "W", "E"), POLICIES["shortest"])
    c = play(env, Episode(0, 0, "W", "E"), POLICIES["replan"])
    d = play(env, Episode(0, 0, "W", "E"), POLICIES["replan_oracle"])
    assert a.success and c.success and d.success
    assert a.exposure >= 1 and c.exposure == 0 and d.exposure == 0
    assert c.time_s > a.time_s  # the detour costs time


def test_the_oracle_replanner_sees_a_worker_who_will_arrive() -> None:
    """A worker steps onto the robot's straight path just when the robot would pass: the
    current-heatmap replanner (c) cannot know, the oracle one (d) goes around."""
    layout = open_layout(30, 20)
    frames = np.zeros((200, *layout.grid.shape), dtype=np.uint8)
    frames[10:, 8:13, 12] = 3  # from second 10 on a group blocks x = 12 as the robot arrives
    run = RunFrames("toy/arrive", "toy", 15, 0, frames)
    env = _env(layout, run)
    c = play(env, Episode(0, 0, "W", "E"), POLICIES["replan"])
    d = play(env, Episode(0, 0, "W", "E"), POLICIES["replan_oracle"])
    assert c.exposure > 0 and d.exposure == 0


def test_the_learned_replanner_is_the_oracle_one_on_perfect_beliefs() -> None:
    """(e) on beliefs that are the recording's future at every second up to ``horizon_s``
    drives exactly as (d) (one worker per cell: occupancy is the count); on the agent's
    horizons only it still goes around the group it sees coming; without beliefs it is not
    offered."""
    cfg = validate(compose()).rl.baselines
    layout = open_layout(30, 20)
    frames = np.zeros((200, *layout.grid.shape), dtype=np.uint8)
    frames[10:, 8:13, 12] = 1
    run = RunFrames("toy/arrive", "toy", 5, 0, frames)
    env = _env(layout, run)
    every_second = OracleBeliefs([run], range(1, cfg.horizon_s + 1))
    d = play(env, Episode(0, 0, "W", "E"), POLICIES["replan_oracle"])
    d_trace = list(env.trace)
    e = play(env, Episode(0, 0, "W", "E"), baselines(cfg, every_second)["replan_learned"])
    assert env.trace == d_trace and e == d and d.exposure == 0
    few = baselines(cfg, OracleBeliefs([run], [2, 5, 10]))["replan_learned"]
    assert play(env, Episode(0, 0, "W", "E"), few).exposure == 0
    assert "replan_learned" not in POLICIES


def test_replanners_drive_the_same_whether_they_recompute_or_repair() -> None:
    """A crowd walks across the hall: (c) and (d) repairing their fields from the second
    before take the very decisions of recomputing them."""
    layout = open_layout(30, 20)
    frames = np.zeros((200, *layout.grid.shape), dtype=np.uint8)
    for t in range(200):
        frames[t, 6:14, (4 + t // 2) % 30] = 2  # a line of workers walking east
        frames[t, (3 + t) % 20, 10:13] = 1  # and a group walking north
    run = RunFrames("toy/walk", "toy", 15, 0, frames)
    env = _env(layout, run)
    cfg = validate(compose(["rl.baselines.replan=repair"])).rl.baselines
    repairing = baselines(cfg)
    for name in ("replan", "replan_oracle"):
        a = play(env, Episode(0, 0, "W", "E"), POLICIES[name])
        b = play(env, Episode(0, 0, "W", "E"), repairing[name])
        assert a == b, name
        assert a.success and a.time_s > 25  # around the crowd: longer than the 24-s straight run


def test_the_costmap_baseline_follows_the_cost_map() -> None:
    layout = open_layout(30, 20)
    layout.cost[5:15, 10:20] = 16.0  # an expensive block in the middle of the hall
    env = _env(layout, empty_run(layout, 200))
    a = play(env, Episode(0, 0, "W", "E"), POLICIES["shortest"])
    b = play(env, Episode(0, 0, "W", "E"), POLICIES["costmap"])
    inside = [10.1 <= x < 19.9 and 5.1 <= y < 14.9 for _, x, y in env.trace]
    assert b.success and b.path_m > a.path_m + 2 and not any(inside)  # around the block


def _r(success: bool, t: int, exposure: int) -> EpisodeResult:
    return EpisodeResult(success, t, float(t), exposure, exposure, 1.0, float(t))


def test_summaries_and_paired_ratios() -> None:
    a = [_r(True, 10, 2), _r(True, 20, 4), _r(True, 30, 0)]
    b = [_r(True, 12, 0), _r(False, 99, 1), _r(True, 33, 0)]
    s = summarise(b)
    assert s["success"] == pytest.approx(2 / 3)
    assert s["time_s"] == pytest.approx(22.5)  # successful episodes only
    assert s["exposure"] == pytest.approx(1 / 3)  # every episode
    assert paired_ratio(b, a, "time_s") == pytest.approx((12 + 33) / (10 + 30))
    summary, ratios = compare({"shortest": a, "agent": b})
    assert ratios["shortest"]["time_vs_shortest"] == 1.0
    text = markdown({"g": summary}, {"g": ratios})
    assert "| RL agent (Double DQN) | 0.667 | 22.5 | 1.125 |" in text


def test_following_the_replanned_guidance_is_replanner_c() -> None:
    """With ``guidance: replan`` the guidance field is (c)'s, renewed every second: following
    it (action 0 with 36 headings) drives (c)'s very trace, around the crowd and the worker who
    steps in; the replanned field lowers the frame to (c)'s heading each second."""
    layout = open_layout(30, 20)
    frames = np.zeros((200, *layout.grid.shape), dtype=np.uint8)
    frames[:, 8:13, 15] = 1
    frames[10:, 3:6, 22] = 2
    run = RunFrames("toy/replan", "toy", 8, 0, frames)
    c_env = _env(layout, run)
    c = play(c_env, Episode(0, 0, "W", "E"), POLICIES["replan"])
    env = PathFollowEnv(
        {layout.key: layout}, [run], {layout.key: [("W", "E")]}, env_config(guidance="replan")
    )
    follow = play(env, Episode(0, 0, "W", "E"), lambda e, obs: e.heading_of(0))
    assert env.trace == c_env.trace and follow.exposure == c.exposure == 0
    assert follow.time_s > play(c_env, Episode(0, 0, "W", "E"), POLICIES["shortest"]).time_s


def test_arrival_seconds_are_the_rounded_straight_line_times_up_to_the_horizon() -> None:
    """Against the definition on whole grids, robots on and off the grid, on cell edges."""
    rng = np.random.default_rng(0)
    for k in range(200):
        g = GridSpec(float(rng.uniform(-9, 9)), float(rng.uniform(-9, 9)),
                     float(rng.choice([1.0, 0.5, 0.3])), int(rng.integers(1, 50)),
                     int(rng.integers(1, 50)))  # fmt: skip
        x, y = rng.uniform(g.x0 - 3, g.x1 + 3), rng.uniform(g.y0 - 3, g.y1 + 3)
        if k % 4 == 0:  # on cell edges and centres: ties of the rounding
            x, y = (
                g.x0 + 0.5 * g.cell * int(rng.integers(40)),
                g.y0 + g.cell * int(rng.integers(40)),
            )
        speed, horizon = float(rng.choice([1.0, 0.5, 1.2])), int(rng.integers(0, 30))
        xs, ys = g.cell_centers()
        want = np.minimum(np.rint(np.hypot(xs - x, ys - y) / speed), horizon).astype(np.int64)
        assert np.array_equal(arrival_seconds(g, x, y, speed, horizon), want)


def test_a_cell_is_priced_from_the_layer_of_the_last_horizon_it_is_reached_after() -> None:
    tau = np.array([[0, 1, 2], [4, 5, 11]])
    assert arrival_layer(np.array([2, 5, 10]), tau).tolist() == [[0, 0, 1], [1, 2, 3]]
