"""Urgency in the fleet: slack, the right of way, the priority-aware follower choice and the
rule by which a robot gives way to another."""

from __future__ import annotations

import math

import numpy as np
import pytest

from heatfleet.config import compose, validate
from heatfleet.fleet.sim import RobotState, TaskRecord, _heading
from heatfleet.fleet.tasks import Task
from heatfleet.fleet.urgency import Steering, right_of_way, slack_s
from heatfleet.rl.env import PathFollowEnv
from heatfleet.rl.motion import heading_index
from heatfleet.rl.scenario import empty_run
from tests.rl.conftest import env_config, open_layout

CFG = validate(compose())
HANDLING = 30


def test_slack_is_the_time_to_spare_over_the_fastest_completion() -> None:
    # due at 500 s, now 100 s: 150 m at 1.5 m/s (100 s) and 60 s of handling leave 240 s
    assert slack_s(500.0, 100, 150.0, 1.5, 60.0) == pytest.approx(240.0)
    assert slack_s(100.0, 90, 20.0, 1.0, 0.0) < 0  # late whatever the robot does


def test_right_of_way_goes_by_priority_then_slack_then_id() -> None:
    keys = [
        right_of_way(None, math.inf, "R0"),
        right_of_way(2, 10.0, "R1"),
        right_of_way(0, 500.0, "R2"),
        right_of_way(0, 50.0, "R4"),
        right_of_way(0, 50.0, "R3"),
    ]
    assert [k[2] for k in sorted(keys)] == ["R3", "R4", "R2", "R1", "R0"]


def test_steering_drives_urgent_tasks_by_the_urgent_follower() -> None:
    def base(env, obs):  # type: ignore[no-untyped-def]
        return 1

    def urgent(env, obs):  # type: ignore[no-untyped-def]
        return 2

    s = Steering(base, urgent, frozenset({0}), 120.0)
    assert s.is_urgent(0, 1000.0)  # an always-urgent priority
    assert s.is_urgent(2, 119.0)  # little slack
    assert not s.is_urgent(2, 121.0)
    assert s.is_urgent(2, 1000.0, behind=True)  # the fleet is behind: every task hurries
    assert not s.is_urgent(None, -5.0)  # no task: back to the bay
    assert not Steering(base).is_urgent(0, -5.0, behind=True)  # not priority-aware
    assert (s.policy(True), s.policy(False), Steering(base).policy(True)) == (urgent, base, base)


def _robot(robot_id: str, x: float, y: float, goal: tuple[float, float], task: Task | None):  # type: ignore[no-untyped-def]
    layout = open_layout(30, 20)
    env = PathFollowEnv({layout.key: layout}, [empty_run(layout, 400)],
                        {layout.key: [("W", "E")]}, env_config())  # fmt: skip
    env.start_leg(0, 0, (x, y), goal)
    r = RobotState(robot_id, (x, y), env, 3600.0, 3600.0, mode="to_destination")
    r.record = TaskRecord(task) if task is not None else None
    return r


def test_a_robots_slack_counts_the_rest_of_its_leg_and_task() -> None:
    task = Task("T0", 0.0, "W", "E", 1, 400.0)
    r = _robot("R0", 10.5, 10.5, (27.5, 10.5), task)
    left = r.env.d
    assert left == pytest.approx(17.0, abs=0.3)
    assert r.slack(50, HANDLING) == pytest.approx(400 - 50 - left - HANDLING)
    r.mode = "to_origin"  # then the whole trip W -> E and both handlings
    trip = r.env.layout.distance(r.env.layout.access["W"], r.env.layout.access["E"])
    assert r.slack(50, HANDLING) == pytest.approx(400 - 50 - left - trip - 2 * HANDLING)
    r.mode, r.until_s = "unloading", 60
    assert r.slack(50, HANDLING) == pytest.approx(400 - 50 - 10)
    assert _robot("R1", 10.5, 10.5, (2.5, 10.5), None).slack(50, HANDLING) == math.inf


def _standoff(first: int | None, second: int | None, held_s: int):  # type: ignore[no-untyped-def]
    """Robot A held up by robot B one cell east of it, A of task priority ``first``, B of
    ``second`` (None: B is not driving)."""
    a = _robot("A", 10.5, 10.5, (27.5, 10.5), Task("TA", 0.0, "W", "E", first or 0, 900.0))
    b = _robot("B", 11.5, 10.5, (2.5, 10.5), Task("TB", 0.0, "E", "W", second or 0, 900.0))
    a.held_s = held_s
    robots = [a, b]
    occupied = {r.robot_id: r.env.layout.grid.cell_at(*r.xy) for r in robots}
    ranks = {"A": a.right_of_way(0, HANDLING)}
    if second is not None:
        ranks["B"] = b.right_of_way(0, HANDLING)
    rng = np.random.default_rng(0)
    return a, _heading(a, robots, occupied, ranks, lambda env, obs: 7, 0, CFG.fleet.yield_s, rng)


def test_a_robot_held_up_by_one_with_the_right_of_way_gives_way() -> None:
    yield_s = CFG.fleet.yield_s
    a, (heading, free) = _standoff(2, 0, yield_s)
    assert free and heading == heading_index(-1.0, 0.0)  # straight away from B, west
    assert (a.yield_to, a.yield_until, a.gave_way_s, a.sidesteps) == ("B", yield_s, 1, 0)


def test_a_robot_with_the_right_of_way_keeps_its_follower_then_sidesteps() -> None:
    yield_s = CFG.fleet.yield_s
    a, (heading, free) = _standoff(0, 2, yield_s)
    assert (heading, free, a.sidesteps, a.gave_way_s) == (7, False, 0, 0)  # B is to give way
    a, (heading, free) = _standoff(0, 2, 3 * yield_s)  # B did not: a random sidestep
    assert free and a.sidesteps == 1 and a.held_s == 0


def test_a_robot_held_up_by_one_that_does_not_drive_sidesteps() -> None:
    a, (_, free) = _standoff(2, None, CFG.fleet.yield_s)
    assert free and a.sidesteps == 1 and a.gave_way_s == 0
    a, (heading, free) = _standoff(2, None, CFG.fleet.yield_s - 1)  # not held long enough yet
    assert (heading, free) == (7, False)


def _hall_fleet(tasks: list[Task], urgent: bool):  # type: ignore[no-untyped-def]
    from pathlib import Path

    from heatfleet.fleet.replay import Driver, play_fleet
    from heatfleet.workspace import Workspace
    from tests.rl.conftest import still_run

    lay = open_layout(30, 20)  # W (2.5, 10.5), E (27.5, 10.5)
    lay.access.update({"N": (15.5, 17.5), "S": (15.5, 2.5)})
    f = CFG.fleet
    fleet = f.model_copy(update={"robots": f.robots.model_copy(update={"count": 1})})
    ws = Workspace.from_data(Path("no-data"), Path("no-models"))
    driver = Driver("costmap", CFG.rl, ws, urgent)
    return play_fleet(lay, still_run(lay, 600, []), tasks, fleet, driver, 0)


def test_an_urgent_task_takes_the_robot_on_its_way_to_a_less_urgent_one() -> None:
    tasks = [Task("slow", 0.0, "W", "E", 2, 1200.0), Task("rush", 5.0, "N", "S", 0, 300.0)]
    plain = {r.task.task_id: r for r in _hall_fleet(tasks, urgent=False).records}
    res = _hall_fleet(tasks, urgent=True)
    aware = {r.task.task_id: r for r in res.records}
    # without priority-awareness the rush task waits until the slow one is delivered
    assert plain["rush"].assigned_s >= plain["slow"].done_s
    # with it, the robot on its way to W turns to N at once, and W's task is served after
    assert aware["rush"].assigned_s == 5 and res.robots[0].diverted == 1
    assert aware["rush"].done_s < plain["rush"].done_s
    assert aware["slow"].assigned_s >= aware["rush"].done_s and aware["slow"].done_s is not None
    assert aware["slow"].path_m > plain["slow"].path_m * 0.5  # the aborted approach is booked


def test_the_fleet_is_behind_when_a_waiting_task_runs_short_of_slack() -> None:
    from heatfleet.fleet.sim import _behind

    env = _robot("R0", 10.5, 10.5, (27.5, 10.5), None).env
    trip = env.layout.distance(env.layout.access["W"], env.layout.access["E"])  # 25 m
    aware = Steering(lambda env, obs: 0, lambda env, obs: 1, frozenset(), 120.0)
    due = 100 + trip + 2 * HANDLING + 120  # at t = 100 its slack is 120 s exactly
    waiting = [Task("T", 50.0, "W", "E", 2, due)]
    assert not _behind(waiting, 100, env, HANDLING, aware)
    assert _behind(waiting, 101, env, HANDLING, aware)
    assert not _behind(waiting, 101, env, HANDLING, Steering(lambda env, obs: 0))
    later = [Task("T", 200.0, "W", "E", 2, due)]  # not released yet
    assert not _behind(later, 101, env, HANDLING, aware)


def test_fleet_rows_are_names_mlflow_takes_in_metric_keys() -> None:
    import re

    from heatfleet.followers import FOLLOWERS, fleet_labels, fleet_row

    rows = [fleet_row(n, u) for n in FOLLOWERS for u in (False, True)]
    assert all(re.fullmatch(r"[A-Za-z0-9_.\- :/]+", r) for r in rows)
    assert fleet_row("agent", True) in fleet_labels("shortest")
    assert fleet_labels("shortest")["agent_urgent"].endswith("urgent tasks by (a)")


def test_an_urgent_follower_that_needs_a_model_is_refused_by_key() -> None:
    from heatfleet.errors import ConfigError

    for name in ("agent", "replan_learned"):
        with pytest.raises(ConfigError, match="fleet.urgency.*planning baseline"):
            validate(compose([f"fleet.urgency.follower={name}"]))
    with pytest.raises(ConfigError, match="slack_s"):
        validate(compose(["fleet.urgency.slack_s=-1"]))
