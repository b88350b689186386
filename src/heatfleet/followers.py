"""What can move a robot, named once: the RL path follower (``agent``) or a planning baseline
(a)–(d) of :mod:`heatfleet.rl.baselines`, and what the tables and figures call each.

The config schema (``fleet.follower``, ``fleet.compare``), the CLI's ``--follower`` choices, the
RL tables and the fleet's tables and figures all take their names from here.
"""

from __future__ import annotations

from typing import Literal, get_args

Follower = Literal["agent", "shortest", "costmap", "replan", "replan_oracle"]
"""A follower's name."""

FOLLOWERS: tuple[Follower, ...] = get_args(Follower)
"""Every follower, the agent first, then the baselines (a)–(d) in order."""

REPLANNERS: tuple[Follower, ...] = ("replan", "replan_oracle")
"""Followers that compute a Field D* field per robot-second (baselines (c), (d)): about ten
times the others' simulation time (docs/BENCHMARKS.md)."""

POLICY_LABELS: dict[str, str] = {
    "agent": "RL agent (Double DQN)",
    "agent_learned": "RL agent, learned forecast layers",
    "shortest": "(a) shortest path, obstacles only",
    "costmap": "(b) average-heatmap cost map",
    "replan": "(c) replan every second, current heatmap",
    "replan_oracle": "(d) replan every second, oracle forecast",
}
"""Row labels of the RL tables: every follower and ``agent_learned`` (the agent played with a
learned forecaster's layers)."""

FOLLOWER_LABELS: dict[str, str] = {**POLICY_LABELS, "agent": "RL path follower (Double DQN)"}
"""Labels of the fleet's KPI table and bars."""
