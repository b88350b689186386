"""What can move a robot, named once: the RL path follower (``agent``) or a planning baseline
(a)–(e) of :mod:`heatfleet.rl.baselines`, and what the tables and figures call each.

The config schema (``fleet.follower``, ``fleet.compare``), the CLI's ``--follower`` choices, the
baselines' names, the RL tables and the fleet's tables and figures all take their names from
here.
"""

from __future__ import annotations

from typing import Literal, get_args

Follower = Literal["agent", "shortest", "costmap", "replan", "replan_oracle", "replan_learned"]
"""A follower's name."""

ReplanMode = Literal["recompute", "repair"]
"""How the replanning followers get their field every second: recomputed around the robot, or
repaired from the second before (:class:`heatfleet.planning.repair.Replanner`)."""

FOLLOWERS: tuple[Follower, ...] = get_args(Follower)
"""Every follower, the agent first, then the baselines (a)–(e) in order."""

AGENT: Follower = "agent"
"""The RL path follower (the trained Double DQN)."""
SHORTEST: Follower = "shortest"
"""Baseline (a): the shortest path around the obstacles, ignoring workers."""
COSTMAP: Follower = "costmap"
"""Baseline (b): the path on the average-heatmap cost map."""
REPLAN: Follower = "replan"
"""Baseline (c): replanned every second on the current heatmap."""
REPLAN_ORACLE: Follower = "replan_oracle"
"""Baseline (d): replanned every second on the recording read ahead (an oracle forecast)."""
REPLAN_LEARNED: Follower = "replan_learned"
"""Baseline (e): replanned every second on the learned forecaster's beliefs (the planning
counterpart of the agent with learned layers)."""

BASELINES: tuple[Follower, ...] = tuple(name for name in FOLLOWERS if name != AGENT)
"""The planning baselines (a)–(e) in order, as :func:`heatfleet.rl.baselines.baselines` names
them."""

REPLANNERS: tuple[Follower, ...] = (REPLAN, REPLAN_ORACLE, REPLAN_LEARNED)
"""Followers that compute a Field D* field per robot-second (baselines (c)–(e)): about ten
times the others' simulation time (docs/BENCHMARKS.md)."""

LIVE: tuple[Follower, ...] = (AGENT, SHORTEST, COSTMAP, REPLAN, REPLAN_LEARNED)
"""Followers the live service can run (``serve.follower``): all but baseline (d), which reads
the recording ahead."""

REFERENCE: Follower = SHORTEST
"""The follower the RL tables measure the others' time and exposure against (baseline (a))."""

AGENT_LEARNED = "agent_learned"
"""The RL tables' row of the agent played with a learned forecaster's layers (not a follower:
the agent with other inputs)."""

POLICY_LABELS: dict[str, str] = {
    AGENT: "RL agent (Double DQN)",
    AGENT_LEARNED: "RL agent, learned forecast layers",
    SHORTEST: "(a) shortest path, obstacles only",
    COSTMAP: "(b) average-heatmap cost map",
    REPLAN: "(c) replan every second, current heatmap",
    REPLAN_ORACLE: "(d) replan every second, oracle forecast",
    REPLAN_LEARNED: "(e) replan every second, learned forecast",
}
"""Row labels of the RL tables: every follower and :data:`AGENT_LEARNED`."""

FOLLOWER_LABELS: dict[str, str] = {**POLICY_LABELS, AGENT: "RL path follower (Double DQN)"}
"""Labels of the fleet's KPI table and bars."""

URGENT = "_urgent"
"""Suffix of a fleet row whose urgent tasks ``fleet.urgency.follower`` drives (a name MLflow
takes in a metric key: letters, digits, ``_``)."""


def fleet_row(name: Follower, urgent: bool) -> str:
    """The fleet tables' row of follower ``name``, priority-aware with ``urgent``."""
    return f"{name}{URGENT}" if urgent else name


def fleet_labels(urgent_follower: Follower) -> dict[str, str]:
    """Labels of every fleet row: :data:`FOLLOWER_LABELS` and each follower priority-aware,
    its urgent tasks driven by ``urgent_follower``."""
    short = FOLLOWER_LABELS[urgent_follower].split(" ", 1)[0]  # "(a)" for the shortest path
    urgent = {
        fleet_row(n, True): f"{FOLLOWER_LABELS[n]}, urgent tasks by {short}" for n in FOLLOWERS
    }
    return {**FOLLOWER_LABELS, **urgent}
