"""The live fleet: tasks in, robot poses in, each robot's next command out, every second.

A robot reports its pose (and battery, when it knows it); the service keeps its last pose.
Every second the fleet level's dispatcher (:func:`heatfleet.fleet.dispatch.assign`: priority,
then due time, to the nearest idle robot whose battery covers the job) gives released tasks to
idle robots; a robot drives to the task's origin, then to its destination, then is idle again
(a leg ends when the robot reports a pose within ``goal_radius_m`` of its goal). Its command
is a heading, with the point its one-second move reaches: with a baseline follower, the greedy
step on the field to its goal over its own live cost
(:meth:`heatfleet.serve.loop.LiveLoop.robot_fields`): of the 36 headings, the one whose move
ends lowest (:func:`heatfleet.rl.motion.best_heading`); with the RL agent, the trained
policy's choice (:mod:`heatfleet.serve.agent`).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Literal

from heatfleet.fleet.dispatch import Robot, assign
from heatfleet.fleet.tasks import Task, check_tasks
from heatfleet.rl.motion import HEADING_STEP, Stride, best_heading, look_ahead_reach, move
from heatfleet.rl.scenario import Point
from heatfleet.serve.loop import LiveLoop

if TYPE_CHECKING:  # the agent (torch, stable-baselines3) is imported only when it drives
    from heatfleet.serve.agent import LiveAgent

Leg = Literal["idle", "to_origin", "to_destination"]


@dataclass
class LiveRobot:
    """A robot as the service knows it: last pose, battery, task and leg."""

    robot_id: str
    x: float
    y: float
    battery_s: float
    pose_t: float | None = None
    task: Task | None = None
    leg: Leg = "idle"


@dataclass(frozen=True)
class Command:
    """A robot's command for the next second: drive along ``heading_deg`` (None: stop) to
    ``waypoint`` at ``speed_mps``; what for (task, leg, goal)."""

    robot_id: str
    t: int
    heading_deg: float | None
    speed_mps: float
    waypoint: Point
    goal: Point | None
    task_id: str | None
    leg: Leg


@dataclass
class LiveFleet:
    """Tasks and robots of one site (see the module docstring)."""

    loop: LiveLoop
    robots: dict[str, LiveRobot]
    speed_mps: float
    substep_m: float
    goal_radius_m: float
    agent: LiveAgent | None = None
    """The RL agent driving the robots (None: the loop's baseline follower)."""
    pending: list[Task] = field(default_factory=list)
    done: list[str] = field(default_factory=list)
    commands: dict[str, Command] = field(default_factory=dict)

    def add_tasks(self, tasks: Sequence[Task]) -> None:
        """Queue tasks.

        Raises:
            InputError: a station the layout lacks, origin = destination, due before release.
            ValueError: a task id already known.
        """
        stations = self.loop.site.layout.access
        check_tasks(tasks, stations, "tasks")
        known = {t.task_id for t in self.pending} | set(self.done)
        known |= {r.task.task_id for r in self.robots.values() if r.task is not None}
        for t in tasks:
            if t.task_id in known:
                raise ValueError(f"task {t.task_id!r} is already known")
            known.add(t.task_id)
        self.pending.extend(tasks)

    def pose(self, robot_id: str, t: float, x: float, y: float, battery_s: float | None) -> None:
        """Record a robot's reported pose; end its leg when it is at the leg's goal.

        Raises:
            KeyError: an unknown robot. ValueError: a pose off the map or on an obstacle.
        """
        r = self.robots[robot_id]
        g = self.loop.site.layout.grid
        i, j = g.cell_at(x, y)
        if not g.contains(i, j) or self.loop.site.layout.blocked[j, i]:
            raise ValueError(f"pose ({x}, {y}) is off the map or on a cell a robot cannot enter")
        r.x, r.y, r.pose_t = x, y, t
        if battery_s is not None:
            r.battery_s = battery_s
        goal = self._goal(r)
        if goal is not None and math.hypot(x - goal[0], y - goal[1]) <= self.goal_radius_m:
            self._advance(r)

    def step(self, t: int) -> dict[str, Command]:
        """Dispatch released tasks to idle robots; every robot's command for second ``t``."""
        idle = [
            Robot(r.robot_id, r.x, r.y, self.speed_mps, r.battery_s)
            for r in self.robots.values()
            if r.task is None
        ]
        layout = self.loop.site.layout
        for a in assign(idle, self.pending, t, layout, self.loop.site.charger):
            task = next(p for p in self.pending if p.task_id == a.task_id)
            self.pending.remove(task)
            robot = self.robots[a.robot_id]
            robot.task, robot.leg = task, "to_origin"
        robots = [r for _, r in sorted(self.robots.items())]
        goals = {r.robot_id: g for r in robots if (g := self._goal(r)) is not None}
        headings = (
            self._agent_headings(robots, goals, t)
            if self.agent
            else self._field_headings(robots, goals)
        )
        self.commands = {r.robot_id: self._command(r, t, headings.get(r.robot_id)) for r in robots}
        return self.commands

    def _field_headings(
        self, robots: Sequence[LiveRobot], goals: dict[str, Point]
    ) -> dict[str, int | None]:
        """A baseline's headings: the best of 36 on each robot's field to its goal."""
        layout = self.loop.site.layout
        on_leg = [r for r in robots if r.robot_id in goals]
        reach = look_ahead_reach(self.speed_mps)  # what one second's look-ahead reads
        legs = [((r.x, r.y), goals[r.robot_id]) for r in on_leg]
        solved = self.loop.robot_fields(legs, reach, [r.robot_id for r in on_leg])
        return {
            r.robot_id: best_heading(
                layout.grid, layout.blocked, fld, r.x, r.y, self._stride(goals[r.robot_id])
            )
            for r, (_, fld) in zip(on_leg, solved, strict=True)
        }

    def _agent_headings(
        self, robots: Sequence[LiveRobot], goals: dict[str, Point], t: int
    ) -> dict[str, int | None]:
        """The RL agent's headings (:mod:`heatfleet.serve.agent`)."""
        assert self.agent is not None and self.loop.frame is not None
        self.agent.observe(self.loop.frame.counts, self.loop.beliefs)
        out: dict[str, int | None] = {}
        for r in robots:
            if r.robot_id in goals:
                out[r.robot_id] = self.agent.heading(r.robot_id, t, (r.x, r.y), goals[r.robot_id])
            else:
                self.agent.end(r.robot_id)
        return out

    def _stride(self, goal: Point) -> Stride:
        return Stride(self.speed_mps, self.substep_m, goal, self.goal_radius_m)

    def _goal(self, r: LiveRobot) -> Point | None:
        if r.task is None:
            return None
        access = self.loop.site.layout.access
        return access[r.task.origin if r.leg == "to_origin" else r.task.destination]

    def _advance(self, r: LiveRobot) -> None:
        if r.leg == "to_origin":
            r.leg = "to_destination"
        elif r.task is not None:
            self.done.append(r.task.task_id)
            r.task, r.leg = None, "idle"

    def _command(self, r: LiveRobot, t: int, heading: int | None) -> Command:
        """The robot's command for second ``t``: drive along ``heading`` (0..35; None: stop)."""
        goal = self._goal(r)
        task_id = r.task.task_id if r.task is not None else None
        if goal is None:
            return Command(r.robot_id, t, None, 0.0, (r.x, r.y), None, None, r.leg)
        if heading is None:
            if self.agent is not None:
                self.agent.moved(r.robot_id, False)
            return Command(r.robot_id, t, None, 0.0, (r.x, r.y), goal, task_id, r.leg)
        layout = self.loop.site.layout
        m = move(layout.grid, layout.blocked, r.x, r.y, heading, self._stride(goal))
        if self.agent is not None:
            self.agent.moved(r.robot_id, m.bumped)
        deg = math.degrees(heading * HEADING_STEP)
        return Command(r.robot_id, t, deg, self.speed_mps, (m.x, m.y), goal, task_id, r.leg)
