"""One fleet simulation set up from files: a layout, a recorded run, a task list, a follower."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

from heatfleet.config import FleetConfig, RLConfig, RLEnvConfig
from heatfleet.errors import InputError
from heatfleet.fleet.depot import auto_charger, bays
from heatfleet.fleet.dispatch import check_fleet
from heatfleet.fleet.sim import FleetResult, simulate_fleet
from heatfleet.fleet.tasks import Task, check_tasks
from heatfleet.rl.agent import load_policy
from heatfleet.rl.baselines import baselines
from heatfleet.rl.beliefs import make_beliefs
from heatfleet.rl.env import PathFollowEnv
from heatfleet.rl.evaluate import Policy, model_policy
from heatfleet.rl.scenario import Layout, Point, Run


def follower(name: str, rl: RLConfig, policy_file: Path) -> tuple[Policy, RLEnvConfig]:
    """The policy that moves the robots and the environment config it drives in: the trained
    agent (``policy_file``, with the ``rl.env`` it was trained in) or a baseline (``rl.env``).

    Raises:
        InputError: naming the policy file when the agent is asked for and there is none.
    """
    if name == "agent":
        policy, env_cfg = load_policy(policy_file)
        return model_policy(policy), env_cfg
    return baselines(rl.baselines)[name], rl.env


def charger_of(layout: Layout, cfg: FleetConfig) -> Point:
    """The charger's position (``fleet.charger``), checked against the layout.

    Raises:
        InputError: naming ``fleet.charger`` when it is on an obstacle, outside the grid or
            reachable from no station.
    """
    charger = auto_charger(layout) if cfg.charger == "auto" else (cfg.charger[0], cfg.charger[1])
    check_fleet([], layout, charger)
    return charger


def play_fleet(
    layout: Layout,
    run: Run,
    tasks: Sequence[Task],
    cfg: FleetConfig,
    name: str,
    rl: RLConfig,
    models_dir: Path,
    seed: int,
    keep: range = range(0),
) -> FleetResult:
    """Simulate ``cfg.robots.count`` robots moved by follower ``name`` serving ``tasks``
    through ``run`` of ``layout``, over every second of the recording the forecast layers
    allow, keeping snapshots of the seconds in ``keep``.

    Raises:
        InputError: naming the task, robot, charger or file that makes the fleet unworkable.
    """
    if run.layout_id != layout.key:
        raise InputError(run.name, f"records layout {run.layout_id!r}, not {layout.key!r}")
    check_tasks(tasks, layout.access, f"tasks of layout {layout.key}")
    if not tasks:
        raise InputError(f"tasks of layout {layout.key}", "the task list is empty")
    policy, env_cfg = follower(name, rl, models_dir / "rl" / "policy.pt")
    charger = charger_of(layout, cfg)
    homes = bays(layout, charger, cfg.robots.count)
    layouts = {layout.key: layout}
    beliefs = make_beliefs(env_cfg, [run], layouts, models_dir / "forecaster")
    pairs = {layout.key: sorted({(t.origin, t.destination) for t in tasks})}
    envs = [PathFollowEnv(layouts, [run], pairs, env_cfg, beliefs) for _ in range(cfg.robots.count)]
    start = beliefs.history_s if beliefs is not None else 0
    end = run.frames.shape[0] - 1 - (max(env_cfg.horizons) if beliefs is not None else 0)
    if end <= start:
        raise InputError(run.name, f"{run.frames.shape[0]} s recorded: too short for the fleet")
    return simulate_fleet(
        envs, policy, tasks, cfg, charger, homes, start, end, seed, keep, f"{layout.key} {name}"
    )
