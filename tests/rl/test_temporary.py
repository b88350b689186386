"""Temporary objects (carts, pallets) in the path-following environment, the baselines and
the fleet: blocked while they stand, free again after."""

from __future__ import annotations

import math

import numpy as np

from heatfleet.config import compose, validate
from heatfleet.heatmap.temporary import TemporaryObject, TemporaryObjects
from heatfleet.rl.baselines import baselines
from heatfleet.rl.env import PathFollowEnv
from heatfleet.rl.evaluate import play
from heatfleet.rl.motion import STOP
from heatfleet.rl.scenario import Episode, PlanningLayout, RunFrames
from tests.rl.conftest import env_config, open_layout

POLICIES = baselines(validate(compose()).rl.baselines)


def _pallet_run(
    layout: PlanningLayout, n_frames: int, cells: list[tuple[int, int]], t_from: int, t_to: int
) -> RunFrames:
    """A run without workers where a pallet covers ``cells`` (i, j) during ``[t_from, t_to)``."""
    g = layout.grid
    flat = tuple(sorted(j * g.nx + i for i, j in cells))
    objects = TemporaryObjects(
        g.n_cells, (TemporaryObject("pallet0", "pallet", t_from, t_to, flat),)
    )
    frames = np.zeros((n_frames, *g.shape), dtype=np.uint8)
    return RunFrames(f"{layout.key}/pallet", layout.key, 0, 0, frames, objects.timeline(n_frames))


def _corridor() -> PlanningLayout:
    """A 30 × 20 hall split by a wall at x = 15 with a one-cell door at row 10 and a second,
    longer way round through row 3."""
    walls = [(15, j) for j in range(1, 19) if j not in (3, 10)]
    return open_layout(30, 20, walls)


def _env(layout: PlanningLayout, run: RunFrames) -> PathFollowEnv:
    return PathFollowEnv({layout.key: layout}, [run], {layout.key: [("W", "E")]}, env_config())


def test_closure_of_a_run_follows_the_seconds_the_pallet_stands() -> None:
    layout = open_layout()
    run = _pallet_run(layout, 50, [(10, 10), (11, 10)], 5, 20)
    assert run.closure(4) is None and run.closure(20) is None
    c = run.closure(5)
    assert c is not None and c.key == ("pallet0",)
    assert c.cells.sum() == 2 and c.cells[10, 10] and c.cells[10, 11]
    assert run.closure(19) is c  # one object per state
    opened = c.opened(layout.grid, [(10.5, 10.5)])
    assert not opened.cells[10, 10] and opened.cells[10, 11] and c.cells[10, 10]
    assert opened.key != c.key


def test_fields_are_cached_by_the_closed_cells_not_by_the_names() -> None:
    """Two runs of one layout name their pallets alike at different places (as the simulator
    does): each gets the field around its own pallet, whichever the cache saw first."""
    layout = _corridor()
    door = _pallet_run(layout, 50, [(15, 10)], 0, 50)  # shuts the door
    elsewhere = _pallet_run(layout, 50, [(5, 16)], 0, 50)  # "pallet0" too, out of the way
    a, b = door.closure(1), elsewhere.closure(1)
    assert a is not None and b is not None and a.key == b.key and a.digest != b.digest
    goal = layout.access["E"]
    start = layout.access["W"]
    via_door = layout.field(goal, "obstacles", b)
    around = layout.field(goal, "obstacles", a)
    assert around is not via_door
    from heatfleet.lattice import value_at

    g = layout.grid
    assert value_at(around, g, *start) > value_at(via_door, g, *start) + 2  # the long way round
    same = _pallet_run(layout, 50, [(5, 16)], 0, 50).closure(1)
    assert same is not None and same.digest == b.digest  # equal cells, one cache entry
    assert layout.field(goal, "obstacles", same) is via_door


def test_the_robot_sees_a_pallet_and_may_not_enter_it() -> None:
    layout = _corridor()
    run = _pallet_run(layout, 200, [(15, 10)], 0, 200)  # the door is shut all run
    env = _env(layout, run)
    env.reset(options={"episode": Episode(0, 0, "W", "E")})
    assert env.blocked[10, 15] and not layout.blocked[10, 15]
    assert env.obstacles_at(0)[10, 15] and env.obstacles_at(0).sum() == layout.blocked.sum() + 1
    for policy in ("shortest", "costmap", "replan", "replan_oracle"):
        r = play(env, Episode(0, 0, "W", "E"), POLICIES[policy])
        cells = {(math.floor(x), math.floor(y)) for _, x, y in env.trace}
        assert r.success, policy
        assert (15, 10) not in cells and (15, 3) in cells, policy  # round through row 3
        assert r.detour_s >= 8, policy  # the pallet stood in its way until it was past it


def test_an_open_door_is_taken_and_a_pallet_that_leaves_frees_it() -> None:
    layout = _corridor()
    free = play(_env(layout, _pallet_run(layout, 200, [(2, 2)], 0, 1)), Episode(0, 0, "W", "E"),
                POLICIES["shortest"])  # fmt: skip
    assert free.success and free.detour_s == 0  # a pallet off the way is no detour
    # the pallet shuts the door for the first 8 s only: the field opens again and the robot,
    # which set off the long way round, turns back to the door once it is free
    env = _env(layout, _pallet_run(layout, 200, [(15, 10)], 0, 8))
    r = play(env, Episode(0, 0, "W", "E"), POLICIES["shortest"])
    cells = {(math.floor(x), math.floor(y)) for _, x, y in env.trace}
    assert r.success and (15, 10) in cells and (15, 3) not in cells
    assert free.time_s <= r.time_s < free.time_s + 8


def test_progress_is_paid_on_the_field_of_the_second_it_started_in() -> None:
    """A pallet appearing on the route raises the guidance field under the robot: that jump is
    not charged as lost progress (the reward of a stop stays the time penalty alone)."""
    layout = _corridor()
    env = _env(layout, _pallet_run(layout, 200, [(15, 10)], 1, 200))
    env.reset(options={"episode": Episode(0, 0, "W", "E")})
    f_before = env.f
    _, reward, *_ = env.step(STOP)
    assert env.f > f_before + 3  # the way round through row 3 is longer
    assert reward == -env.cfg.reward.time


def test_a_pallet_standing_on_the_robot_leaves_its_own_cell_open() -> None:
    layout = open_layout()
    # the pallet appears at second 1 on the cells around the start (W at 2.5, 10.5)
    cells = [(i, j) for i in (1, 2, 3) for j in (9, 10, 11)]
    env = _env(layout, _pallet_run(layout, 200, cells, 1, 30))
    env.reset(options={"episode": Episode(0, 0, "W", "E")})
    env.step(STOP)
    assert env.closure is not None and not env.blocked[10, 2] and env.blocked[10, 3]
    assert math.isfinite(env.f)  # the field of the empty layout when shut in
    r = play(env, Episode(0, 0, "W", "E"), POLICIES["replan"])
    assert r.success  # it waits for the pallet to go, then drives


def test_fleet_robots_never_enter_a_standing_pallet_and_all_deliver() -> None:
    from pathlib import Path

    from heatfleet.fleet.kpis import fleet_kpis
    from heatfleet.fleet.replay import Driver, play_fleet
    from heatfleet.fleet.tasks import Task
    from heatfleet.workspace import Workspace

    cfg = validate(compose())
    layout = _corridor()
    # the door is shut for the first 300 s of a 600-s run, then free
    run = _pallet_run(layout, 600, [(15, 10)], 0, 300)
    tasks = [Task(f"T{k}", 20.0 * k, *od, 0, 20.0 * k + 500.0)
             for k, od in enumerate([("W", "E"), ("E", "W")] * 3)]  # fmt: skip
    fleet = cfg.fleet.model_copy(
        update={"robots": cfg.fleet.robots.model_copy(update={"count": 2, "handling_s": 5})}
    )
    driver = Driver("shortest", cfg.rl, Workspace.from_data(Path("no-data"), Path("no-models")))
    res = play_fleet(layout, run, tasks, fleet, driver, 0, keep=range(600))
    seen, last = set(), {}
    for snap in res.snapshots:  # a robot parked in the door when the pallet came may leave
        for rid, x, y, _, _ in snap.robots:
            cell = (math.floor(x), math.floor(y))
            seen.add(cell)
            entered = cell == (15, 10) and last.get(rid, cell) != cell
            assert not (snap.t < 300 and entered), f"{rid} entered the pallet at {snap.t}"
            last[rid] = cell
    assert (15, 3) in seen and (15, 10) in seen  # round it while it stands, through the door after
    assert fleet_kpis(res)["completed"] == len(tasks)
