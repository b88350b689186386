"""Stage ``fleet`` (STAR §5.1): the AMR fleet serving logistic tasks through the recorded runs
of ``fleet_runs``, once per follower of ``fleet.compare`` (the RL path follower and planning
baselines) and once more, priority-aware, per follower of ``fleet.urgency.compare`` (rows
``<follower>_urgent``), with the same run, task list and fleet for each.

Inputs: layouts and cost maps, ``data/heatmaps/fleet``, ``models/rl`` (the agent) and
``models/forecaster`` (when the agent's layers are learned). Outputs, all under
``reports/fleet/`` (the stage only reads ``data/`` and ``models/``, so it can be swept):
``tasks/<layout>.csv`` (the generated task lists, replayable with ``heatfleet fleet run``),
``metrics.json`` (headline KPIs per layout and follower), ``detail.json`` (every KPI),
``evaluation.json`` (every task's record),
``table.md`` and ``figures/`` (KPI bars and an animation of ``fleet.follower`` on the first
layout).
"""

from __future__ import annotations

import logging
from pathlib import Path
from typing import Any

from heatfleet.config import HeatfleetConfig
from heatfleet.errors import InputError
from heatfleet.fleet.figures import plot_kpis, render_fleet
from heatfleet.fleet.kpis import fleet_kpis, json_ready, markdown, task_rows
from heatfleet.fleet.replay import Driver, drawn_tasks, open_recording, play_fleet
from heatfleet.fleet.tasks import read_tasks, write_tasks
from heatfleet.followers import REPLANNERS, Follower, fleet_labels, fleet_row
from heatfleet.heatmap.parquet import HeatmapFile
from heatfleet.heatmap.runs import RecordedRun, find_runs
from heatfleet.io import atomic_dir, write_json_atomic, write_text_atomic
from heatfleet.rl.scenario import check_unplanned, load_layout, load_run
from heatfleet.rl.train import torch_threads
from heatfleet.tasks import in_parallel
from heatfleet.workspace import Workspace

logger = logging.getLogger(__name__)

HEADLINE = ("on_time_rate", "exposure_per_task")
"""The KPIs of every layout and follower that ``metrics.json`` shows (all: ``detail.json``)."""


def fleet_run_infos(cfg: HeatfleetConfig, ws: Workspace) -> dict[str, RecordedRun]:
    """The recorded run in ``ws`` of every fleet layout (``fleet.run``'s workers and seed).

    Raises:
        InputError: naming the folder when a layout has no such run.
    """
    folder = ws.fleet_heatmaps
    r = cfg.fleet.run
    found = {
        i.layout_id: i
        for i in (find_runs(folder) if folder.is_dir() else [])
        if i.n_workers == r.workers and i.seed == r.seed
    }
    for k in cfg.fleet.layouts:
        if k not in found:
            raise InputError(
                folder, f"no run of layout {k!r} with {r.workers} workers, seed {r.seed}: "
                "run `dvc repro fleet_runs`"
            )  # fmt: skip
    return {k: found[k] for k in cfg.fleet.layouts}


def _job(
    cfg: HeatfleetConfig,
    ws: Workspace,
    info: RecordedRun,
    tasks_file: Path,
    driver: tuple[Follower, bool],
    keep: range,
) -> tuple[dict[str, Any], list[dict[str, Any]], Any]:
    """One fleet simulation in a worker process (``driver``: the follower, and whether it is
    priority-aware): KPIs, task records, the result (when its snapshots are kept, for the
    animation)."""
    layout, run = open_recording(info, ws)
    name, urgent = driver
    with torch_threads(1):
        res = play_fleet(
            layout, run, read_tasks(tasks_file), cfg.fleet, Driver(name, cfg.rl, ws, urgent),
            cfg.seed, keep,
        )  # fmt: skip
    return fleet_kpis(res), task_rows(res), res if keep else None


def run_fleet(cfg: HeatfleetConfig, root: Path) -> dict[str, Any]:
    """Every follower on every fleet layout; the KPIs, tables and pictures."""
    f = cfg.fleet
    ws = Workspace.of(cfg, root)
    infos = fleet_run_infos(cfg, ws)
    layouts = {k: load_layout(ws.layouts, ws.costmaps, k) for k in infos}
    check_unplanned(list(infos.values()), layouts)
    reports = ws.report("fleet")
    with atomic_dir(ws.fleet_tasks) as out:
        for k, info in infos.items():
            duration = HeatmapFile(info.path).meta.duration_s
            write_tasks(out / f"{k}.csv", drawn_tasks(ws, k, duration, f.tasks, cfg.seed))
    first = f.layouts[0]
    shown_s = range(f.gif_start_s, f.gif_start_s + f.gif_seconds)
    drivers = [(n, False) for n in f.compare] + [(n, True) for n in f.urgency.compare]
    rows = [fleet_row(*d) for d in drivers]
    jobs = sorted(
        [
            (k, d, shown_s if (k, d) == (first, (f.follower, False)) else range(0))
            for k in f.layouts
            for d in drivers
        ],
        key=lambda job: job[1][0] not in REPLANNERS,  # the long jobs first, the short fill in
    )
    calls = [(cfg, ws, infos[k], ws.fleet_tasks / f"{k}.csv", d, keep) for k, d, keep in jobs]
    outputs = in_parallel(_job, calls, f.n_jobs, "loky", "fleet", "simulation")
    kpis: dict[str, dict[str, Any]] = {k: dict.fromkeys(rows) for k in f.layouts}
    records: dict[str, dict[str, Any]] = {k: dict.fromkeys(rows) for k in f.layouts}
    labels = fleet_labels(f.urgency.follower)
    shown = None
    for (k, d, _), (kp, rec, res) in zip(jobs, outputs, strict=True):
        kpis[k][fleet_row(*d)], records[k][fleet_row(*d)] = kp, rec
        shown = res if res is not None else shown
    assert shown is not None  # the job of the first layout and the follower keeps its snapshots
    with atomic_dir(ws.figures("fleet")) as fig:
        plot_kpis(kpis, labels, fig / "kpis.png")
        layout = layouts[first]
        render_fleet(
            shown, layout, load_run(infos[first], layout), shown.charger,
            fig / "fleet.gif", f"{first}: {f.robots.count} robots, {f.follower}",
        )  # fmt: skip
    write_json_atomic(reports / "evaluation.json", {"kpis": json_ready(kpis), "tasks": records})
    logger.info(
        "fleet: %d simulations (%d layouts x %d followers)",
        len(jobs), len(f.layouts), len(drivers),
    )  # fmt: skip
    write_text_atomic(reports / "table.md", markdown(kpis, labels))
    return {
        "robots": f.robots.count,
        "follower": f.follower,
        "layouts": {
            k: {name: {m: kp[m] for m in HEADLINE} for name, kp in json_ready(by).items()}
            for k, by in kpis.items()
        },
        "detail": {"layouts": json_ready(kpis)},
    }
