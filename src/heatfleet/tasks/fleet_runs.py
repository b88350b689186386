"""Stage ``fleet_runs``: the recorded runs the fleet works through (``fleet.run``: one run of
``fleet.run.duration_s`` seconds with ``fleet.run.workers`` workers on each of
``fleet.layouts``), simulated exactly as the ``simulate`` stage's runs, into
``data/heatmaps/fleet/<layout>/<run>/``. Its seed should be one no ``rl`` run uses, so that the
agent drives through a recording it has never seen."""

from __future__ import annotations

import logging
from pathlib import Path
from typing import Any

from heatfleet.config import HeatfleetConfig
from heatfleet.io import atomic_dir
from heatfleet.tasks.simulate import known_layouts, run_jobs, sim_job
from heatfleet.workspace import Workspace

logger = logging.getLogger(__name__)


def run_fleet_runs(cfg: HeatfleetConfig, root: Path) -> dict[str, Any]:
    """Simulate one long run per fleet layout.

    Raises:
        ConfigError: naming ``fleet.layouts`` when a layout is not in ``data/layouts``.
    """
    f, ws = cfg.fleet, Workspace.of(cfg, root)
    layouts = known_layouts(ws, f.layouts, "fleet.layouts")
    params = cfg.sim.params()
    with atomic_dir(ws.fleet_heatmaps) as out:
        jobs = [
            sim_job(ws, k, f.run.workers, f.run.seed, f.run.duration_s, out, params)
            for k in layouts
        ]
        results = run_jobs(jobs, cfg.sim, "fleet runs")
    logger.info("fleet_runs: %d runs of %d s", len(results), f.run.duration_s)
    keys = ("wall_penetrations", "overlap_p99_m", "stuck_events", "cycles_mean")
    return {
        "runs": len(results),
        "detail": {
            "by_run": {f"{r['layout']}/{r['run_id']}": {k: r[k] for k in keys} for r in results}
        },
    }
