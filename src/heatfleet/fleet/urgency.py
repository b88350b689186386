"""Urgency in the fleet: a task's slack to its due time, the right of way between robots, and
the priority-aware choice of follower.

A task's *slack* is the time it can still lose: its due time, minus now, minus the fastest
completion from here (the obstacle-only distance still to drive at the robot's speed, plus the
loading and unloading still to do). The *right of way* orders robots by their task's priority
(0 first; a robot without a task last), then by slack (the least first), then by id: robots
move in that order each second, and a robot held up by a robot with the right of way gives way
to it (:mod:`heatfleet.fleet.sim`).

*Steering* chooses each robot's follower every second: the base follower (the RL agent, say,
which keeps out of the workers' way but takes longer), or the urgent follower (the shortest
path) for a task of an always-urgent priority or one whose slack fell below ``slack_s``, and
for every task while the fleet is *behind* (a task waiting for a robot would be short of slack
even if picked up at once: a burst of tasks that only faster driving clears). So a human-aware
fleet trades exposure for punctuality only where a due time is at stake. A robot that hurries
keeps hurrying to the end of its leg (the two followers take different routes: switching back
and forth would take neither). A task of
an always-urgent priority that finds no idle robot may also take one on its way to pick up a
less urgent task (:func:`heatfleet.fleet.sim._divert`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from heatfleet.rl.evaluate import Policy

RightOfWay = tuple[float, float, str]
"""Sort key of a robot's right of way: (priority, slack, robot id); the smallest goes first."""


def slack_s(due_s: float, t: int, drive_m: float, speed_mps: float, handling_s: float) -> float:
    """Seconds a task can still lose at second ``t``: ``due_s - t`` minus the fastest
    completion, ``drive_m`` metres at ``speed_mps`` plus ``handling_s`` of loading and
    unloading still to do (negative: it will be late whatever the robot does)."""
    return due_s - t - drive_m / speed_mps - handling_s


def right_of_way(priority: int | None, slack: float, robot_id: str) -> RightOfWay:
    """The sort key of a robot's right of way (:data:`RightOfWay`); ``priority`` None: the
    robot has no task (driving back to its bay)."""
    return (math.inf if priority is None else float(priority), slack, robot_id)


@dataclass(frozen=True)
class Steering:
    """Which follower drives a robot (``fleet.urgency``).

    Attributes:
        base: the follower of every task that is not urgent, and of the drives to the bays.
        urgent: the follower of urgent tasks (None: ``base`` drives everything).
        priorities: priorities whose tasks are always urgent.
        slack_s: a task with less slack than this is urgent.
    """

    base: Policy
    urgent: Policy | None = None
    priorities: frozenset[int] = frozenset()
    slack_s: float = 0.0

    def preempts(self, priority: int) -> bool:
        """Whether a task of ``priority`` may take a robot on its way to a less urgent one
        (priority-aware steering, an always-urgent priority)."""
        return self.urgent is not None and priority in self.priorities

    def is_urgent(self, priority: int | None, slack: float, behind: bool = False) -> bool:
        """Whether a robot whose task has ``priority`` (None: no task) and ``slack`` hurries;
        ``behind``: the fleet is behind (a task waiting for a robot is short of slack), so
        every robot with a task hurries."""
        if self.urgent is None or priority is None:
            return False
        return behind or priority in self.priorities or slack < self.slack_s

    def policy(self, hurry: bool) -> Policy:
        """The follower of a robot that hurries (``hurry``) or not."""
        return self.urgent if hurry and self.urgent is not None else self.base
