"""One fleet simulation set up from files: a layout, a recorded run, a task list, a follower."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from heatfleet.config import FleetConfig, FleetTasksConfig, HeatfleetConfig, RLConfig, RLEnvConfig
from heatfleet.errors import InputError
from heatfleet.fleet.depot import auto_charger, bays
from heatfleet.fleet.dispatch import check_fleet
from heatfleet.fleet.figures import render_fleet
from heatfleet.fleet.kpis import fleet_kpis, json_ready, task_rows
from heatfleet.fleet.sim import FleetResult, Site, Window, simulate_fleet
from heatfleet.fleet.tasks import Task, check_tasks, generate_tasks, read_tasks, working_stations
from heatfleet.fleet.urgency import Steering
from heatfleet.followers import AGENT, REPLAN_LEARNED, Follower, fleet_row
from heatfleet.heatmap.parquet import HeatmapFile
from heatfleet.heatmap.runs import RecordedRun
from heatfleet.io import write_json_atomic
from heatfleet.rl.agent import load_policy
from heatfleet.rl.baselines import baselines
from heatfleet.rl.beliefs import Beliefs, LearnedBeliefs, make_beliefs
from heatfleet.rl.env import PathFollowEnv
from heatfleet.rl.evaluate import Policy, model_policy
from heatfleet.rl.scenario import (
    PlanningLayout,
    Point,
    RunFrames,
    check_unplanned,
    load_layout,
    load_run,
)
from heatfleet.workspace import Workspace


@dataclass(frozen=True)
class Driver:
    """What moves the robots: follower ``name`` (the trained agent, in the ``rl.env`` it was
    trained in, or a baseline of ``rl.baselines`` in ``rl.env``), with ``urgent``, urgent
    tasks driven by ``fleet.urgency.follower`` (:class:`~heatfleet.fleet.urgency.Steering`),
    and the workspace whose models hold the agent's policy and the learned forecaster."""

    name: Follower
    rl: RLConfig
    workspace: Workspace
    urgent: bool = False

    @property
    def row(self) -> str:
        """Its row in the KPI tables (:func:`heatfleet.followers.fleet_row`)."""
        return fleet_row(self.name, self.urgent)


def follower(
    name: Follower, rl: RLConfig, policy_file: Path, learned: Beliefs | None = None
) -> tuple[Policy, RLEnvConfig]:
    """The policy that moves the robots and the environment config it drives in: the trained
    agent (``policy_file``, with the ``rl.env`` it was trained in) or a baseline (``rl.env``;
    replanner (e) on the ``learned`` beliefs).

    Raises:
        InputError: naming the policy file when the agent is asked for and there is none.
        ValueError: when (e) is asked for without beliefs.
    """
    if name == AGENT:
        policy, env_cfg = load_policy(policy_file)
        return model_policy(policy), env_cfg
    if name == REPLAN_LEARNED and learned is None:
        raise ValueError("replanner (e) needs the learned forecaster's beliefs")
    return baselines(rl.baselines, learned)[name], rl.env


def charger_of(layout: PlanningLayout, cfg: FleetConfig) -> Point:
    """The charger's position (``fleet.charger``), checked against the layout.

    Raises:
        InputError: naming ``fleet.charger`` when it is on an obstacle, outside the grid or
            reachable from no station.
    """
    charger = auto_charger(layout) if cfg.charger == "auto" else (cfg.charger[0], cfg.charger[1])
    check_fleet([], layout, charger)
    return charger


def play_fleet(
    layout: PlanningLayout,
    run: RunFrames,
    tasks: Sequence[Task],
    cfg: FleetConfig,
    driver: Driver,
    seed: int,
    keep: range = range(0),
) -> FleetResult:
    """Simulate ``cfg.robots.count`` robots moved by ``driver`` serving ``tasks`` through
    ``run`` of ``layout``, over every second of the recording the forecast layers allow
    (sidesteps drawn with ``seed``), keeping snapshots of the seconds in ``keep``.

    Raises:
        InputError: naming the task, robot, charger or file that makes the fleet unworkable.
    """
    if run.layout_id != layout.key:
        raise InputError(run.name, f"records layout {run.layout_id!r}, not {layout.key!r}")
    check_tasks(tasks, layout.access, f"tasks of layout {layout.key}")
    if not tasks:
        raise InputError(f"tasks of layout {layout.key}", "the task list is empty")
    ws = driver.workspace
    layouts = {layout.key: layout}
    learned = None
    if driver.name == REPLAN_LEARNED:  # live: a fleet recording is not in the beliefs cache
        checkpoint = ws.forecaster_models / f"{driver.rl.env.forecaster}.pt"
        learned = LearnedBeliefs([run], layouts, checkpoint, driver.rl.beliefs.horizons)
    policy, env_cfg = follower(driver.name, driver.rl, ws.rl_policy, learned)
    steering = Steering(policy)
    if driver.urgent:
        u = cfg.urgency
        urgent, _ = follower(u.follower, driver.rl, ws.rl_policy)
        steering = Steering(policy, urgent, frozenset(u.priorities), u.slack_s)
    charger = charger_of(layout, cfg)
    site = Site(charger, tuple(bays(layout, charger, cfg.robots.count)))
    beliefs = make_beliefs(env_cfg, [run], layouts, ws.forecaster_models)
    pairs = {layout.key: sorted({(t.origin, t.destination) for t in tasks})}
    envs = [PathFollowEnv(layouts, [run], pairs, env_cfg, beliefs) for _ in range(cfg.robots.count)]
    start = max(envs[0].history_s, learned.history_s if learned is not None else 0)
    end = run.frames.shape[0] - 1 - (max(env_cfg.horizons) if beliefs is not None else 0)
    if end <= start:
        raise InputError(run.name, f"{run.frames.shape[0]} s recorded: too short for the fleet")
    window = Window(start, end, seed, keep)
    return simulate_fleet(envs, steering, tasks, cfg, site, window, f"{layout.key} {driver.row}")


def drawn_tasks(
    ws: Workspace, layout_id: str, duration_s: int, cfg: FleetTasksConfig, seed: int
) -> list[Task]:
    """The task list ``cfg`` draws with ``seed`` for a recording of ``duration_s`` seconds on
    layout ``layout_id`` of ``ws`` (between its working stations)."""
    return generate_tasks(working_stations(ws.layout(layout_id)), cfg, duration_s, seed)


def open_recording(info: RecordedRun, ws: Workspace) -> tuple[PlanningLayout, RunFrames]:
    """The layout of the recorded run ``info``, with its cost map in ``ws``, and the run's
    frames, once the run is known not to be one that cost map was built from.

    Raises:
        InputError: naming the file that is missing, or the run when it built its layout's cost
            map.
    """
    layout = load_layout(ws.layouts, ws.costmaps, info.layout_id)
    check_unplanned([info], {info.layout_id: layout})
    return layout, load_run(info, layout)


def replay_recording(
    run: Path,
    out: Path,
    cfg: HeatfleetConfig,
    driver: Driver,
    tasks: Path | None = None,
    gif: bool = False,
) -> dict[str, dict[str, dict[str, Any]]]:
    """Simulate the fleet of ``cfg.fleet`` moved by ``driver`` serving a task list
    (``tasks``, else drawn from ``fleet.tasks``) through the recorded run ``run`` (a
    ``heatmaps.parquet`` of a layout with a cost map in the driver's workspace, whose models
    hold the agent and the learned forecaster); write ``kpis.json``, ``tasks.json`` (every
    task's record) and, with ``gif``, ``fleet.gif`` (``fleet.gif_seconds`` from
    ``fleet.gif_start_s``) into ``out``.

    Returns:
        The KPIs by layout and row (one of each: :attr:`Driver.row`), as
        :func:`heatfleet.fleet.kpis.markdown` takes them.

    Raises:
        InputError: naming the file or setting that makes the run unplayable, or the run when
            it built its layout's cost map.
    """
    info, ws = RecordedRun.read(run), driver.workspace
    layout, recording = open_recording(info, ws)
    if tasks is not None:
        items = read_tasks(tasks)
    else:
        duration = HeatmapFile(run).meta.duration_s
        items = drawn_tasks(ws, info.layout_id, duration, cfg.fleet.tasks, cfg.seed)
    f = cfg.fleet
    keep = range(f.gif_start_s, f.gif_start_s + f.gif_seconds) if gif else range(0)
    res = play_fleet(layout, recording, items, f, driver, cfg.seed, keep)
    kpis = fleet_kpis(res)
    write_json_atomic(out / "kpis.json", json_ready(kpis))
    write_json_atomic(out / "tasks.json", task_rows(res))
    if gif:
        render_fleet(res, layout, recording, res.charger, out / "fleet.gif", driver.row)
    return {info.layout_id: {driver.row: kpis}}
