"""Dispatch: priority, then due time, then the nearest robot whose battery covers the job;
bad fleets refused naming the robot or the charger."""

from __future__ import annotations

import pytest

from heatfleet.errors import InputError
from heatfleet.fleet.dispatch import Robot, assign, check_fleet
from heatfleet.fleet.tasks import Task
from tests.rl.conftest import open_layout

CHARGER = (15.5, 2.5)


def _layout():  # type: ignore[no-untyped-def]
    lay = open_layout(30, 20)  # stations W (2.5, 10.5) and E (27.5, 10.5)
    lay.access.update({"N": (15.5, 17.5), "S": (15.5, 3.5)})
    return lay


def _robot(rid: str, x: float, y: float, battery_s: float = 1e6) -> Robot:
    return Robot(rid, x, y, 1.0, battery_s)


def test_priority_then_due_time_then_the_nearest_robot() -> None:
    lay = _layout()
    tasks = [
        Task("late", 0.0, "W", "E", 2, 100.0),
        Task("urgent", 5.0, "E", "W", 0, 900.0),
        Task("soon", 0.0, "N", "S", 2, 50.0),
        Task("future", 99.0, "S", "N", 0, 200.0),  # not released at t = 10
    ]
    robots = [_robot("r1", 3.5, 10.5), _robot("r2", 26.5, 10.5)]
    out = assign(robots, tasks, 10.0, lay, CHARGER)
    # urgent (priority 0) first, to the robot nearest its origin E; then "soon" (due 50) before
    # "late" (due 100) at equal priority, to the other robot; "late" waits
    assert [(a.task_id, a.robot_id) for a in out] == [("urgent", "r2"), ("soon", "r1")]
    assert out[0].to_origin_m == pytest.approx(1.0, abs=0.3)
    assert out[0].trip_m == pytest.approx(25.0, abs=0.3)


def test_a_robot_whose_battery_cannot_finish_the_job_is_passed_over() -> None:
    lay = _layout()
    task = Task("t", 0.0, "W", "E", 0, 100.0)
    near_but_low = _robot("r1", 3.5, 10.5, battery_s=30.0)  # 1 + 25 + ~13 m > 30 m
    far_but_full = _robot("r2", 27.5, 17.5)
    out = assign([near_but_low, far_but_full], [task], 0.0, lay, CHARGER)
    assert [(a.task_id, a.robot_id) for a in out] == [("t", "r2")]
    a = out[0]
    assert a.to_charger_m == pytest.approx(lay.distance(lay.access["E"], CHARGER))
    assert assign([near_but_low], [task], 0.0, lay, CHARGER) == []  # the task waits


def test_each_robot_and_task_once() -> None:
    lay = _layout()
    tasks = [Task(f"t{k}", 0.0, "N", "S", 1, 100.0 + k) for k in range(5)]
    robots = [_robot(f"r{k}", 5.5 + 3 * k, 8.5) for k in range(3)]
    out = assign(robots, tasks, 0.0, lay, CHARGER)
    assert len(out) == 3
    assert len({a.robot_id for a in out}) == 3 and len({a.task_id for a in out}) == 3
    assert [a.task_id for a in out] == ["t0", "t1", "t2"]  # earliest due first


def test_bad_fleets_are_refused_naming_the_robot_or_charger() -> None:
    lay = _layout()
    check_fleet([_robot("r1", 3.5, 10.5)], lay, CHARGER)
    with pytest.raises(InputError, match="robot r2: starts at .* on an obstacle"):
        check_fleet([_robot("r1", 3.5, 10.5), _robot("r2", 0.5, 0.5)], lay, CHARGER)
    with pytest.raises(InputError, match="robot r2: starts in the cell of robot r1"):
        check_fleet([_robot("r1", 3.5, 10.5), _robot("r2", 3.7, 10.2)], lay, CHARGER)
    with pytest.raises(InputError, match="fleet.charger: .* on an obstacle"):
        check_fleet([_robot("r1", 3.5, 10.5)], lay, (0.5, 0.5))
    walled = open_layout(30, 20, walls=[(10, j) for j in range(20)])  # x < 10 cut off
    with pytest.raises(InputError, match="robot r1: cannot reach the charger"):
        check_fleet([_robot("r1", 3.5, 10.5)], walled, CHARGER)
    too_many = [_robot(f"r{k}", 1.5 + (k % 28), 1.5 + k // 28) for k in range(600)]
    with pytest.raises(InputError, match="600 robots but only 504 free cells"):
        check_fleet(too_many, lay, CHARGER)
