"""The fleet simulation: AMRs serving logistic tasks through a recorded heatmap run.

Every second: robots that finished loading or unloading move on; robots parked at their bays
charge; the dispatcher (:func:`heatfleet.fleet.dispatch.assign`) gives released tasks to idle
robots (parked, or driving back to their bays) whose battery covers the job above the
``recharge_below`` reserve; then every driving robot takes one step of its follower, the RL
path follower or a planning baseline, in a :class:`~heatfleet.rl.env.PathFollowEnv` of its own
(the same observation, kinematics and worker replay as in training and evaluation).

Robots avoid each other by cell reservation: a robot never drives into a cell another robot
occupies (the other robots' cells are obstacles to its move, so it slides past or waits), and
robots move one after the other in order of right of way (:mod:`heatfleet.fleet.urgency`:
priority, then slack to the due time), so no two ever share a cell. A robot held up by robots
for ``yield_s`` seconds in a row gives way when one of them is a driving robot with the right
of way: it drives straight away from that robot for ``yield_s`` seconds, which clears a narrow
aisle for it. A robot held up only by robots it outranks waits for them to give way, up to
three times ``yield_s``; held up by robots that are not driving (loading at a station, say),
or for longer, it sidesteps (a random heading of the seeded generator).

Steering (:class:`heatfleet.fleet.urgency.Steering`) picks every robot's follower every
second: the base follower, or the urgent one for an urgent task.

Battery: a driving robot uses one second of ``battery_s`` per second; parked at its bay it gains
``charge_rate`` seconds per second. An idle robot below ``recharge_below`` of its capacity
takes no task until it has charged above ``resume_above``. A robot whose battery runs out on a
leg stops where it is (stranded) and its task is never done.

Workers are replayed and never react to the robots (as in the RL environment, STAR step 10a).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray
from tqdm import tqdm

from heatfleet.config import FleetConfig, FleetRobotsConfig
from heatfleet.fleet.dispatch import Robot, assign, check_fleet
from heatfleet.fleet.tasks import Task
from heatfleet.fleet.urgency import RightOfWay, Steering, right_of_way, slack_s
from heatfleet.rl.env import PathFollowEnv
from heatfleet.rl.evaluate import Policy, observes
from heatfleet.rl.motion import N_HEADINGS, heading_index
from heatfleet.rl.scenario import PlanningLayout, Point

DRIVING = ("to_origin", "to_destination", "to_bay")
"""Modes in which a robot drives (the others: parked, loading, unloading, stranded)."""


@dataclass
class TaskRecord:
    """What became of one task: when it was assigned, picked up and delivered (None: not
    done), by which robot, and its driving legs' seconds in worker-occupied cells, exposure
    (worker-seconds shared with the robot's cell) and metres."""

    task: Task
    robot_id: str | None = None
    assigned_s: int | None = None
    picked_s: int | None = None
    done_s: int | None = None
    occupied_s: int = 0
    exposure: int = 0
    path_m: float = 0.0


def trip_m(layout: PlanningLayout, task: Task) -> float:
    """Obstacle-only metres from a task's origin to its destination."""
    return layout.distance(layout.access[task.origin], layout.access[task.destination])


@dataclass
class RobotState:
    """One AMR during the simulation."""

    robot_id: str
    bay: Point
    env: PathFollowEnv
    capacity_s: float
    battery_s: float
    mode: str = "parked"
    record: TaskRecord | None = None
    until_s: int = 0
    held_s: int = 0
    needs_charge: bool = False
    path_m: float = 0.0
    held_total_s: int = 0
    sidesteps: int = 0
    gave_way_s: int = 0
    """Seconds spent driving away from a robot with the right of way."""
    diverted: int = 0
    """Pickups given up for a more urgent task (:func:`_divert`)."""
    hurry: bool = False
    """Whether its leg is driven by the urgent follower (to the leg's end)."""
    yield_until: int = -1
    yield_to: str | None = None
    charges: int = 0
    min_battery_s: float = math.inf

    @property
    def xy(self) -> Point:
        return self.env.x, self.env.y

    @property
    def priority(self) -> int | None:
        """Its task's priority (None: no task)."""
        return None if self.record is None else self.record.task.priority

    def slack(self, t: int, handling_s: int) -> float:
        """Its task's slack at second ``t`` (:func:`heatfleet.fleet.urgency.slack_s`; inf
        without a task): the rest of the leg driving, then the rest of the task."""
        if self.record is None:
            return math.inf
        task, env = self.record.task, self.env
        between = trip_m(env.layout, task)
        drive, handling = {
            "to_origin": (env.d + between, 2 * handling_s),
            "loading": (between, self.until_s - t + handling_s),
            "to_destination": (env.d, handling_s),
            "unloading": (0.0, self.until_s - t),
        }.get(self.mode, (0.0, 0.0))
        return slack_s(task.due_s, t, drive, env.cfg.speed_mps, handling)

    def right_of_way(self, t: int, handling_s: int) -> RightOfWay:
        """Its right of way at second ``t`` (:func:`heatfleet.fleet.urgency.right_of_way`)."""
        return right_of_way(self.priority, self.slack(t, handling_s), self.robot_id)


@dataclass
class Snapshot:
    """The fleet at one second (for the animation): per robot its position, mode and goal."""

    t: int
    robots: list[tuple[str, float, float, str, Point | None]]


@dataclass
class FleetResult:
    """A fleet simulation's outcome: every task's record, every robot's final state, the
    charger and the snapshots of the seconds asked for (the animation's)."""

    start_s: int
    end_s: int
    charger: Point
    records: list[TaskRecord]
    robots: list[RobotState]
    snapshots: list[Snapshot] = field(default_factory=list)


@dataclass(frozen=True)
class Site:
    """Where the fleet lives on its layout: the charger and one bay per robot (its start)."""

    charger: Point
    bays: tuple[Point, ...]


@dataclass(frozen=True)
class Window:
    """How the recording is simulated: its seconds ``[start_s, end_s)`` (of run 0), the seed
    of the sidesteps, and the seconds to keep a snapshot of the fleet at (the animation's)."""

    start_s: int
    end_s: int
    seed: int
    keep: range = range(0)


def simulate_fleet(
    envs: Sequence[PathFollowEnv],
    steering: Steering,
    tasks: Sequence[Task],
    cfg: FleetConfig,
    site: Site,
    window: Window,
    desc: str = "fleet",
) -> FleetResult:
    """Simulate the fleet over ``window`` of run 0 of ``envs``, one second after the other:
    handling and charging (:func:`_tend`), dispatch of the released tasks
    (:func:`_dispatch`), then one step of every driving robot (:func:`_drive`).

    Args:
        envs: one environment per robot, all over the same layout and run (index 0).
        steering: the followers, and when each drives.
        tasks: the task list (checked against the layout by the caller).
        cfg: ``fleet`` (robots, yield_s).
        site: the charger and the robots' bays.
        window: the simulated seconds, the seed of the sidesteps, the snapshots kept.
        desc: the progress bar's label.

    Raises:
        InputError: naming the robot or the charger when the fleet cannot work on the layout
            (:func:`heatfleet.fleet.dispatch.check_fleet`).
    """
    robots = _set_up_robots(envs, site, cfg.robots.battery_s, window.start_s)
    records = {t.task_id: TaskRecord(t) for t in tasks}
    pending = sorted(tasks, key=lambda t: (t.release_s, t.task_id))
    result = FleetResult(window.start_s, window.end_s, site.charger, list(records.values()), robots)
    rng = np.random.default_rng(window.seed)
    seconds = range(window.start_s, window.end_s)
    for t in tqdm(seconds, desc=desc, unit="s", leave=False, mininterval=2):
        _tend(robots, t, cfg.robots)
        pending = _dispatch(robots, pending, records, t, site.charger, cfg.robots)
        pending = _divert(robots, pending, records, t, site.charger, cfg.robots, steering)
        blocked = envs[0].obstacles_at(t)  # the layout's and the temporary objects standing
        behind = _behind(pending, t, envs[0], cfg.robots.handling_s, steering)
        _drive(robots, blocked, steering, t, cfg, rng, behind)
        if t + 1 in window.keep:
            result.snapshots.append(_snapshot(t + 1, robots))
    return result


def _set_up_robots(
    envs: Sequence[PathFollowEnv], site: Site, battery_s: float, start_s: int
) -> list[RobotState]:
    """One robot per environment, parked at its bay at ``start_s`` with a full battery; the
    fleet checked against the layout."""
    robots: list[RobotState] = []
    for k, (env, bay) in enumerate(zip(envs, site.bays, strict=True)):
        env.start_leg(0, start_s, bay, bay)
        robots.append(RobotState(f"R{k}", bay, env, battery_s, battery_s))
    speed = envs[0].cfg.speed_mps
    check_fleet(
        [Robot(r.robot_id, *r.bay, speed, r.battery_s) for r in robots],
        envs[0].layout,
        site.charger,
    )
    return robots


def _tend(robots: Sequence[RobotState], t: int, rc: FleetRobotsConfig) -> None:
    """Second ``t`` at the stations and bays: loading and unloading that end, charging, and
    the robots whose battery fell below the reserve sent to charge."""
    reserve = rc.recharge_below * rc.battery_s
    for r in robots:
        _handle(r, t, rc.handling_s, rc.battery_s, rc.charge_rate, rc.resume_above)
        if r.mode in ("parked", "to_bay") and r.battery_s < reserve and not r.needs_charge:
            r.needs_charge = True
            r.charges += 1


def _dispatch(
    robots: Sequence[RobotState],
    pending: list[Task],
    records: Mapping[str, TaskRecord],
    t: int,
    charger: Point,
    rc: FleetRobotsConfig,
) -> list[Task]:
    """Second ``t``'s dispatch: the released tasks :func:`~heatfleet.fleet.dispatch.assign`
    gives to idle robots start their first leg; the tasks still pending."""
    reserve = rc.recharge_below * rc.battery_s
    layout, speed = robots[0].env.layout, robots[0].env.cfg.speed_mps
    idle = [
        Robot(r.robot_id, *r.xy, speed, r.battery_s - reserve)
        for r in robots
        if r.mode in ("parked", "to_bay") and not r.needs_charge
    ]
    if idle and pending and pending[0].release_s <= t:
        by_id = {r.robot_id: r for r in robots}
        for a in assign(idle, pending, t, layout, charger):
            r, rec = by_id[a.robot_id], records[a.task_id]
            rec.robot_id, rec.assigned_s = r.robot_id, t
            r.record = rec
            _start(r, "to_origin", t, layout.access[rec.task.origin], rc.handling_s)
            pending = [p for p in pending if p.task_id != a.task_id]
    return pending


def _behind(
    pending: Sequence[Task], t: int, env: PathFollowEnv, handling_s: int, steering: Steering
) -> bool:
    """Whether the fleet is behind at second ``t``: a released task still waiting for a robot
    has less slack than ``steering.slack_s`` even if it were picked up at once (the trip
    from its origin to its destination and both handlings; priority-aware steering only)."""
    if steering.urgent is None:
        return False
    speed = env.cfg.speed_mps
    return any(
        slack_s(p.due_s, t, trip_m(env.layout, p), speed, 2 * handling_s) < steering.slack_s
        for p in pending
        if p.release_s <= t
    )


def _divert(
    robots: Sequence[RobotState],
    pending: list[Task],
    records: Mapping[str, TaskRecord],
    t: int,
    charger: Point,
    rc: FleetRobotsConfig,
    steering: Steering,
) -> list[Task]:
    """Second ``t``'s diversions: a released task that :meth:`Steering.preempts` and that no
    idle robot took goes to the nearest robot still on its way to pick up a task of a lower
    priority (its battery covering the new job), whose task returns to the queue with the
    metres it drove for it booked. The tasks still pending."""
    urgent = [p for p in pending if p.release_s <= t and steering.preempts(p.priority)]
    reserve = rc.recharge_below * rc.battery_s
    layout, speed = robots[0].env.layout, robots[0].env.cfg.speed_mps
    for task in sorted(urgent, key=lambda p: (p.priority, p.due_s, p.task_id)):
        on_way = {r.robot_id: r for r in robots if r.mode == "to_origin" and r.record
                  is not None and r.record.task.priority > task.priority}  # fmt: skip
        candidates = [Robot(k, *r.xy, speed, r.battery_s - reserve) for k, r in on_way.items()]
        for a in assign(candidates, [task], t, layout, charger):
            r = on_way[a.robot_id]
            assert r.record is not None
            _book(r.record, r.env.totals)
            r.record.robot_id = r.record.assigned_s = None
            pending = sorted([*(p for p in pending if p.task_id != task.task_id),
                              r.record.task], key=lambda p: (p.release_s, p.task_id))  # fmt: skip
            r.record, r.diverted = records[task.task_id], r.diverted + 1
            r.record.robot_id, r.record.assigned_s = r.robot_id, t
            _start(r, "to_origin", t, layout.access[task.origin], rc.handling_s)
    return pending


def _snapshot(t: int, robots: Sequence[RobotState]) -> Snapshot:
    rows = [(r.robot_id, *r.xy, r.mode, r.env.goal if r.mode in DRIVING else None) for r in robots]
    return Snapshot(t, rows)


def _handle(
    r: RobotState, t: int, handling_s: int, capacity: float, rate: float, resume: float
) -> None:
    """Loading/unloading that ends at ``t`` and charging at the bay."""
    if r.mode == "loading" and t >= r.until_s:
        assert r.record is not None
        r.record.picked_s = t
        _start(r, "to_destination", t, r.env.layout.access[r.record.task.destination], handling_s)
    elif r.mode == "unloading" and t >= r.until_s:
        assert r.record is not None
        r.record.done_s = t
        r.record = None
        _start(r, "to_bay", t, r.bay, handling_s)
    elif r.mode == "parked":
        r.battery_s = min(capacity, r.battery_s + rate)
        if r.needs_charge and r.battery_s >= resume * capacity:
            r.needs_charge = False


def _drive(
    robots: list[RobotState],
    blocked: NDArray[np.bool_],
    steering: Steering,
    t: int,
    cfg: FleetConfig,
    rng: np.random.Generator,
    behind: bool,
) -> None:
    """Second ``t``'s driving: every driving robot in order of right of way, each treating
    the other robots' cells (where they are at that moment) as obstacles, its follower chosen
    by ``steering`` (``behind``: the fleet is behind, :func:`_behind`)."""
    occupied = {r.robot_id: r.env.layout.grid.cell_at(r.env.x, r.env.y) for r in robots}
    mask = blocked.copy()  # the obstacles and every robot's cell, kept current below
    for i, j in occupied.values():
        mask[j, i] = True
    handling = cfg.robots.handling_s
    ranks = {r.robot_id: r.right_of_way(t, handling) for r in robots if r.mode in DRIVING}
    for r in sorted((r for r in robots if r.robot_id in ranks), key=lambda r: ranks[r.robot_id]):
        env = r.env
        if r.battery_s <= 0:
            r.mode = "stranded"
            continue
        i, j = occupied[r.robot_id]
        mask[j, i] = env.blocked[j, i]  # its own cell (no other robot shares it)
        env.motion_blocked = mask
        r.hurry |= steering.is_urgent(r.priority, ranks[r.robot_id][1], behind)  # task's slack
        policy = steering.policy(r.hurry)
        heading, free_move = _heading(r, robots, occupied, ranks, policy, t, cfg.yield_s, rng)
        x0, y0 = r.xy
        reached, _, info = env.advance(heading)  # which renews env.motion_blocked
        moved = math.hypot(env.x - x0, env.y - y0)
        r.battery_s -= 1.0
        r.min_battery_s = min(r.min_battery_s, r.battery_s)
        r.path_m += moved
        occupied[r.robot_id] = env.layout.grid.cell_at(env.x, env.y)
        i, j = occupied[r.robot_id]
        mask[j, i] = True
        if not reached and not free_move and moved < 0.5 * env.cfg.speed_mps:
            near = bool(_near(r, robots, occupied))
            r.held_s = r.held_s + 1 if near else 0
            r.held_total_s += int(near)
        else:
            r.held_s = 0
        if reached:
            _arrive(r, info, handling)


def _near(
    r: RobotState, robots: Sequence[RobotState], occupied: Mapping[str, tuple[int, int]]
) -> list[RobotState]:
    """The other robots within two cells of ``r``."""
    i0, j0 = occupied[r.robot_id]
    return [
        o
        for o in robots
        if o.robot_id != r.robot_id
        and max(abs(occupied[o.robot_id][0] - i0), abs(occupied[o.robot_id][1] - j0)) <= 2
    ]


def _heading(
    r: RobotState,
    robots: Sequence[RobotState],
    occupied: Mapping[str, tuple[int, int]],
    ranks: Mapping[str, RightOfWay],
    policy: Policy,
    t: int,
    yield_s: int,
    rng: np.random.Generator,
) -> tuple[int | None, bool]:
    """The heading ``r`` drives this second and whether it is a free move (giving way or a
    sidestep, not its follower ``policy``'s): see the module for the rule."""
    by_id = {o.robot_id: o for o in robots}
    if t < r.yield_until and r.yield_to is not None and r.yield_to in ranks:
        r.gave_way_s += 1
        return _away(r, by_id[r.yield_to]), True
    if r.held_s >= yield_s:
        near = _near(r, robots, occupied)
        ahead = [o for o in near if o.robot_id in ranks and ranks[o.robot_id] < ranks[r.robot_id]]
        behind = [o for o in near if o.robot_id in ranks and ranks[o.robot_id] > ranks[r.robot_id]]
        if ahead:
            o = min(ahead, key=lambda o: ranks[o.robot_id])
            r.yield_until, r.yield_to, r.held_s = t + yield_s, o.robot_id, 0
            r.gave_way_s += 1
            return _away(r, o), True
        if not behind or r.held_s >= 3 * yield_s:
            r.sidesteps += 1
            r.held_s = 0
            return int(rng.integers(N_HEADINGS)), True
    return policy(r.env, r.env.observation() if observes(policy) else None), False


def _away(r: RobotState, o: RobotState) -> int:
    """The heading straight away from robot ``o``."""
    return heading_index(r.env.x - o.env.x, r.env.y - o.env.y)


def _start(r: RobotState, mode: str, t: int, goal: Point, handling_s: int) -> None:
    """Start a leg to ``goal`` at second ``t``; a robot already within the goal radius
    arrives at once."""
    r.mode, r.hurry = mode, False
    r.env.start_leg(0, t, r.xy, goal)
    if math.hypot(goal[0] - r.env.x, goal[1] - r.env.y) <= r.env.cfg.goal_radius_m:
        _arrive(r, r.env.totals, handling_s)


def _book(record: TaskRecord, totals: Mapping[str, float]) -> None:
    """Book a leg's totals (:attr:`PathFollowEnv.totals`) on the task it was driven for."""
    record.occupied_s += int(totals["occupied_s"])
    record.exposure += int(totals["exposure"])
    record.path_m += float(totals["path_m"])


def _arrive(r: RobotState, totals: Mapping[str, float], handling_s: int) -> None:
    """End of a leg: book its totals on the task, start handling or park."""
    if r.record is not None:
        _book(r.record, totals)
    if r.mode == "to_origin":
        r.mode, r.until_s = "loading", r.env.t + handling_s
    elif r.mode == "to_destination":
        r.mode, r.until_s = "unloading", r.env.t + handling_s
    else:
        r.mode = "parked"
