"""Dispatching logistic tasks to idle AMRs (STAR §5.1).

Released tasks are served in order of priority (0 first), then due time, then release time; each
goes to the idle robot with the shortest travel to its origin among those whose battery covers
the whole job: to the origin, to the destination, and from there to the charger. A task no idle
robot can finish waits for the next call. Travel is measured on the layout's obstacle-only
Field D* fields (metres), the same fields the robots drive on.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

from heatfleet.errors import InputError
from heatfleet.fleet.tasks import Task
from heatfleet.rl.scenario import PlanningLayout, Point

Distance = Callable[[Point, str], float]
"""Metres from a point to a station's access point (``inf`` when unreachable)."""


@dataclass(frozen=True)
class Robot:
    """An AMR's dispatch-relevant state.

    Attributes:
        robot_id: unique id.
        x, y: position (m).
        speed_mps: driving speed.
        battery_s: seconds of driving left on its battery.
    """

    robot_id: str
    x: float
    y: float
    speed_mps: float
    battery_s: float


@dataclass(frozen=True)
class Assignment:
    """A task given to a robot, with the planned metres to pick-up, of the trip, and to the
    charger afterwards."""

    robot_id: str
    task_id: str
    to_origin_m: float
    trip_m: float
    to_charger_m: float


def job_metres(
    robot: Robot, task: Task, distance: Distance, layout: PlanningLayout, charger: Point
) -> tuple[float, float, float]:
    """Metres to the task's origin, origin → destination, destination → charger."""
    to_origin = distance((robot.x, robot.y), task.origin)
    trip = distance(layout.access[task.origin], task.destination)
    to_charger = layout.distance(layout.access[task.destination], charger)
    return to_origin, trip, to_charger


def assign(
    idle: Sequence[Robot],
    pending: Sequence[Task],
    now_s: float,
    layout: PlanningLayout,
    charger: Point,
    distance: Distance | None = None,
) -> list[Assignment]:
    """Assignments of released pending tasks to idle robots (see the module docstring).

    Args:
        idle: robots without a task.
        pending: tasks not yet assigned (released or not).
        now_s: the current second; tasks released later wait.
        layout: the layout (station access points, fields).
        charger: the charger's position; every job must leave enough battery to reach it.
        distance: point → station metres (default: the layout's obstacle-only fields).
    """
    dist = distance or (lambda p, station: layout.distance(p, layout.access[station]))
    ready = sorted(
        (t for t in pending if t.release_s <= now_s),
        key=lambda t: (t.priority, t.due_s, t.release_s, t.task_id),
    )
    free = sorted(idle, key=lambda r: r.robot_id)
    out = []
    for task in ready:
        best: tuple[float, Robot, tuple[float, float, float]] | None = None
        for robot in free:
            legs = job_metres(robot, task, dist, layout, charger)
            total = sum(legs)
            if not math.isfinite(total) or total > robot.battery_s * robot.speed_mps:
                continue
            if best is None or legs[0] < best[0]:
                best = (legs[0], robot, legs)
        if best is not None:
            _, robot, legs = best
            out.append(Assignment(robot.robot_id, task.task_id, *legs))
            free.remove(robot)
            if not free:
                break
    return out


def check_fleet(robots: Sequence[Robot], layout: PlanningLayout, charger: Point) -> None:
    """Refuse a fleet that cannot work on the layout.

    Raises:
        InputError: naming the robot that starts on an obstacle, shares a cell with another or
            cannot reach the charger, the charger when it is on an obstacle or no working station
            reaches it, or the fleet when it has more robots than free cells.
    """
    g = layout.grid
    free_cells = int((~layout.blocked).sum())
    if len(robots) > free_cells:
        raise InputError("fleet", f"{len(robots)} robots but only {free_cells} free cells")
    ci, cj = g.cell_at(*charger)
    if not g.contains(ci, cj) or layout.blocked[cj, ci]:
        raise InputError("fleet.charger", f"charger at {charger} is on an obstacle or outside")
    if not any(math.isfinite(layout.distance(p, charger)) for p in layout.access.values()):
        raise InputError("fleet.charger", f"charger at {charger} is reachable from no station")
    seen: dict[tuple[int, int], str] = {}
    for r in robots:
        i, j = g.cell_at(r.x, r.y)
        if not g.contains(i, j) or layout.blocked[j, i]:
            raise InputError(f"robot {r.robot_id}", f"starts at ({r.x}, {r.y}), on an obstacle")
        if (i, j) in seen:
            raise InputError(f"robot {r.robot_id}", f"starts in the cell of robot {seen[i, j]}")
        seen[i, j] = r.robot_id
        if not math.isfinite(layout.distance((r.x, r.y), charger)):
            raise InputError(f"robot {r.robot_id}", f"cannot reach the charger at {charger}")
