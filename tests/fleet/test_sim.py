"""The fleet simulation: tasks delivered in the time the legs take, robots never sharing a
cell, charging at the bays, determinism, KPIs, and bad fleets refused by name."""

from __future__ import annotations

import math
from pathlib import Path

import pytest

from heatfleet.config import FleetConfig, compose, validate
from heatfleet.errors import InputError
from heatfleet.fleet.depot import auto_charger, bays
from heatfleet.fleet.kpis import fleet_kpis, json_ready, markdown, task_rows
from heatfleet.fleet.replay import Driver, play_fleet
from heatfleet.fleet.sim import FleetResult, RobotState, TaskRecord, _handle
from heatfleet.fleet.tasks import Task
from heatfleet.rl.scenario import PlanningLayout
from heatfleet.workspace import Workspace
from tests.rl.conftest import open_layout, still_run

CFG = validate(compose())


def _fleet(**robots: object) -> FleetConfig:
    f = CFG.fleet
    return f.model_copy(update={"robots": f.robots.model_copy(update=robots)})


def _hall() -> PlanningLayout:
    lay = open_layout(30, 20)  # W (2.5, 10.5), E (27.5, 10.5)
    lay.access.update({"N": (15.5, 17.5), "S": (15.5, 2.5)})
    return lay


def _play(
    lay: PlanningLayout, tasks: list[Task], fleet: FleetConfig, frames: int = 400, **kw: object
):  # type: ignore[no-untyped-def]
    run = still_run(lay, frames, [])
    driver = Driver("shortest", CFG.rl, Workspace.from_data(Path("no-data"), Path("no-models")))
    return play_fleet(lay, run, tasks, fleet, driver, 0, **kw)


def test_a_task_takes_the_legs_and_the_handling() -> None:
    lay = _hall()
    fleet = _fleet(count=1, handling_s=10)
    res = _play(lay, [Task("T0", 5.0, "W", "E", 0, 300.0)], fleet)
    rec = res.records[0]
    bay = bays(lay, auto_charger(lay), 1)[0]
    to_origin = lay.distance(bay, lay.access["W"])
    trip = lay.distance(lay.access["W"], lay.access["E"])
    speed = CFG.rl.env.speed_mps
    assert rec.assigned_s == 5
    # driving at 1 m/s on near-shortest paths, arriving within the goal radius: a few seconds
    # of rounding per leg
    assert rec.picked_s == pytest.approx(5 + to_origin / speed + 10, abs=4)
    assert rec.done_s == pytest.approx(rec.picked_s + trip / speed + 10, abs=4)
    assert rec.path_m == pytest.approx(to_origin + trip, rel=0.1)
    k = fleet_kpis(res)
    assert (k["released"], k["completed"], k["on_time_rate"], k["mean_lateness_s"]) == (1, 1, 1, 0)
    # the robot drove back to its bay afterwards
    assert res.robots[0].mode == "parked"
    assert k["distance_km"] * 1000 == pytest.approx(2 * to_origin + trip, rel=0.15)


def test_robots_never_share_a_cell_and_all_deliver() -> None:
    # a wall with one 3-cell opening between the west and the east half: every trip crosses it
    walls = [(15, j) for j in range(1, 19) if j not in (9, 10, 11)]
    lay = open_layout(30, 20, walls)
    lay.access.update({"NW": (4.5, 16.5), "SE": (25.5, 3.5)})
    tasks = [
        Task(f"T{k}", 10.0 * k, o, d, k % 3, 10.0 * k + 900.0)
        for k, (o, d) in enumerate([("W", "E"), ("E", "W"), ("NW", "SE"), ("SE", "NW")] * 2)
    ]
    res = _play(lay, tasks, _fleet(count=3, handling_s=5), frames=900, keep=range(900))
    assert len(res.snapshots) > 800
    for snap in res.snapshots:
        cells = {(math.floor(x), math.floor(y)) for _, x, y, _, _ in snap.robots}
        assert len(cells) == len(snap.robots), f"two robots in one cell at t = {snap.t}"
        for _, x, y, _, _ in snap.robots:
            assert not lay.blocked[math.floor(y), math.floor(x)]
    k = fleet_kpis(res)
    assert k["completed"] == len(tasks)
    assert k["stranded"] == 0


def test_a_robot_charges_at_its_bay_until_its_battery_covers_the_next_job() -> None:
    lay = _hall()  # the bay is at the top middle, beside N
    fleet = _fleet(count=1, battery_s=100.0, charge_rate=1.0, recharge_below=0.25, handling_s=0)
    reserve = 25.0
    bay = bays(lay, auto_charger(lay), 1)[0]
    d, w, e, n, s_ = lay.distance, *(lay.access[k] for k in "WENS")
    job0, back0 = d(bay, w) + d(w, e), d(e, bay)
    job1 = d(bay, n) + d(n, s_) + d(s_, bay)
    assert job0 + back0 <= 100 - reserve  # T0 fits
    assert d(e, n) + d(n, s_) + d(s_, bay) > 100 - reserve - job0  # T1 not from E after T0
    tasks = [Task("T0", 0.0, "W", "E", 0, 2000.0), Task("T1", 1.0, "N", "S", 0, 2000.0)]
    res = _play(lay, tasks, fleet, frames=1200)
    r = res.robots[0]
    t0, t1 = res.records
    assert t0.done_s is not None and t1.done_s is not None
    assert r.min_battery_s >= reserve - 3 and r.mode == "parked" and r.charges == 0
    # T1 waited for the drive back and the charge (1 s per s) until the battery covered it
    # above the reserve
    charge = reserve + job1 - (100 - job0 - back0)
    assert t1.assigned_s - t0.done_s == pytest.approx(back0 + charge, abs=6)


def test_a_robot_below_its_reserve_takes_no_task_until_resume_above() -> None:
    r = RobotState("R0", (0.0, 0.0), None, 100.0, 20.0, needs_charge=True)  # type: ignore[arg-type]
    seen = []
    for t in range(8):
        _handle(r, t, 0, 100.0, 10.0, 0.8)
        seen.append((r.battery_s, r.needs_charge))
    assert seen[4] == (70.0, True)  # charging, not yet dispatchable
    assert seen[5] == (80.0, False)  # resume_above reached
    assert seen[7] == (100.0, False)  # capped at the capacity


def test_the_same_seed_gives_the_same_records() -> None:
    lay = _hall()
    tasks = [
        Task(f"T{k}", 15.0 * k, o, d, k % 3, 15.0 * k + 400.0)
        for k, (o, d) in enumerate([("W", "E"), ("N", "S"), ("E", "N"), ("S", "W")] * 3)
    ]
    a = task_rows(_play(lay, tasks, _fleet(count=3), frames=600))
    b = task_rows(_play(lay, tasks, _fleet(count=3), frames=600))
    assert a == b


def test_kpis_on_constructed_records() -> None:
    def rec(tid: str, prio: int, due: float, done: int | None, occ: int) -> TaskRecord:
        return TaskRecord(Task(tid, 0.0, "W", "E", prio, due), "R0", 0, 0, done, occ, occ, 10.0)

    records = [
        rec("a", 0, 100.0, 90, 2),  # on time
        rec("b", 0, 100.0, 130, 4),  # 30 s late
        rec("c", 1, 200.0, None, 0),  # due in the run, never delivered: late
        rec("d", 1, 5000.0, None, 0),  # due after the end: not counted in on-time
    ]
    robot = RobotState("R0", (0.0, 0.0), None, 100.0, 50.0, path_m=1234.0)  # type: ignore[arg-type]
    robot.min_battery_s = 40.0
    k = fleet_kpis(FleetResult(0, 1000, (0.0, 0.0), records, [robot]))
    assert k["released"] == 4 and k["completed"] == 2
    assert k["on_time_rate"] == pytest.approx(1 / 3)
    assert k["by_priority"] == {"0": 0.5, "1": 0.0}
    assert k["mean_lateness_s"] == pytest.approx(15.0)
    assert k["occupied_s_per_task"] == pytest.approx(3.0)
    assert k["distance_km"] == pytest.approx(1.234)
    assert k["min_battery_share"] == pytest.approx(0.4)
    table = markdown({"toy": {"shortest": k}}, {})
    assert "| shortest | 2 | 0.333 | 0.500 | 0.000 | 15.0 |" in table
    # exposure per task, relative to the shortest path's; held, gave way, sidesteps, stranded
    assert "| 3.00 | 1.000 | 0 | 0 | 0 | 0 |" in table
    assert "| 3.00 | n/a |" in markdown({"toy": {"agent": k}}, {})  # no shortest-path row
    nan = fleet_kpis(FleetResult(0, 10, (0.0, 0.0), [rec("x", 0, 50.0, None, 0)], [robot]))
    assert json_ready(nan)["mean_lateness_s"] is None


def test_depot_charger_beside_a_wall_and_distinct_bays() -> None:
    lay = _hall()
    x, y = auto_charger(lay)
    i, j = math.floor(x), math.floor(y)
    assert not lay.blocked[j, i]
    around = lay.blocked[j - 1 : j + 2, i - 1 : i + 2]
    assert around[0, 1] or around[2, 1] or around[1, 0] or around[1, 2]
    homes = bays(lay, (x, y), 5)
    assert homes[0] == (x, y) and len(set(homes)) == 5
    assert max(lay.distance(h, (x, y)) for h in homes) < 3.0
    with pytest.raises(InputError, match=r"fleet\.robots\.count"):
        bays(lay, (x, y), int((~lay.blocked).sum()) + 1)


def test_bad_fleets_and_tasks_are_refused_by_name() -> None:
    lay = _hall()
    ok = Task("T0", 0.0, "W", "E", 0, 300.0)
    with pytest.raises(InputError, match=r"task 'T9'.*'Nowhere'"):
        _play(lay, [ok, Task("T9", 0.0, "Nowhere", "E", 0, 300.0)], _fleet(count=1))
    with pytest.raises(InputError, match=r"fleet\.robots\.count"):
        _play(lay, [ok], _fleet(count=10_000))
    walled = open_layout(30, 20, [(i, j) for i in range(19, 24) for j in range(13, 19)
                                  if i in (19, 23) or j == 13])  # fmt: skip
    walled.access.update({"N": (15.5, 17.5)})
    fleet = CFG.fleet.model_copy(update={"charger": [21.5, 16.5]})  # inside the walled box
    with pytest.raises(InputError, match=r"fleet\.charger.*reachable from no station"):
        _play(walled, [ok], fleet)
    with pytest.raises(InputError, match=r"fleet\.charger.*on an obstacle"):
        _play(lay, [ok], CFG.fleet.model_copy(update={"charger": [0.5, 0.5]}))
