"""Stage ``simulate`` (workflow step 6): runs over layouts × worker counts × seeds, in parallel.

Each run writes ``data/heatmaps/sim/<layout>/<run>/`` (see :mod:`heatfleet.sim.run`) and the
layout's ``objects.parquet`` beside its runs. Runs go through joblib (``loky`` processes by
default, ``ray`` with the ``cluster`` extra); a run's bytes depend only on its layout, profiles,
worker count and seed, never on the backend or the order.
"""

from __future__ import annotations

import json
import logging
import shutil
from pathlib import Path
from typing import Any

import numpy as np

from heatfleet.config import HeatfleetConfig, SimConfig
from heatfleet.errors import ConfigError
from heatfleet.grid import GridSpec
from heatfleet.io import atomic_dir
from heatfleet.layout.objects_xml import read_objects_xml
from heatfleet.sim.params import SimParams
from heatfleet.sim.profiles import read_profiles
from heatfleet.sim.run import Recording, RunSpec, simulate_run
from heatfleet.sim.world import build_world
from heatfleet.tasks import in_parallel
from heatfleet.workspace import Workspace

logger = logging.getLogger(__name__)


def sim_params(cfg: HeatfleetConfig) -> SimParams:
    """``sim`` as simulation parameters."""
    return cfg.sim.params()


def run_one(
    layout_dir: str,
    profiles_file: str,
    n: int,
    seed: int,
    duration: int,
    out: str,
    params: SimParams,
    trajectories: bool,
) -> dict[str, Any]:
    """One job: build the layout's world and simulate one run (picklable for process pools)."""
    folder = Path(layout_dir)
    layout = read_objects_xml(folder / "objects.xml", layout_id=folder.name)
    grid = GridSpec.from_dict(json.loads((folder / "grid.json").read_text()))
    profiles = read_profiles(profiles_file)
    world = build_world(layout, radius=profiles.radius_m)
    spec = RunSpec(world, profiles, n, seed, duration, params)
    return simulate_run(spec, Recording(Path(out), grid, trajectories))


def run_jobs(jobs: list[tuple[Any, ...]], s: SimConfig, desc: str) -> list[dict[str, Any]]:
    """:func:`run_one` on every job, in parallel on ``sim.backend`` with ``sim.n_jobs``."""
    if s.backend == "ray":
        from ray.util.joblib import register_ray

        register_ray()
    return in_parallel(run_one, jobs, s.n_jobs, s.backend, desc, "run")


def run_simulate(cfg: HeatfleetConfig, root: Path) -> dict[str, Any]:
    """All runs of the profile, then a GIF of the first and the average heatmap pictures.

    Returns:
        Metrics: per run, and the worst validity figures over all runs.
    """
    names = simulated_layouts(cfg, root)
    ws = Workspace.of(cfg, root)
    with atomic_dir(ws.sim_heatmaps) as out:
        jobs = [job for name in names for job in _layout_jobs(cfg, ws, name, out)]
        results = run_jobs(jobs, cfg.sim, "simulate")
    runs = {f"{r['layout']}/{r['run_id']}": r for r in results}
    first_run = ws.sim_run(names[0], Path(jobs[0][5]).name) if jobs else None
    _pictures(cfg, ws, names[0], first_run)
    logger.info(
        "simulate: %d runs on %d layouts into %s", len(results), len(names), ws.sim_heatmaps
    )
    return {"runs": len(results), "all": worst(results), "detail": {"by_run": runs}}


def simulated_layouts(cfg: HeatfleetConfig, root: Path) -> list[str]:
    """The layouts ``sim.layouts`` names (``all``: every one in ``data/layouts``).

    Raises:
        ConfigError: naming ``sim.layouts`` when it names a layout not in ``data/layouts``.
    """
    available = sorted(p.name for p in Workspace.of(cfg, root).layouts.iterdir() if p.is_dir())
    names = available if cfg.sim.layouts == "all" else list(cfg.sim.layouts)
    missing = [n for n in names if n not in available]
    if missing:
        raise ConfigError(
            f"sim.layouts names {missing}, not among data/layouts ({', '.join(available)})"
        )
    return names


def _layout_jobs(
    cfg: HeatfleetConfig, ws: Workspace, name: str, out: Path
) -> list[tuple[Any, ...]]:
    """The :func:`run_one` jobs of one layout (every worker count and seed) into
    ``out/<name>/``, which gets the layout's ``objects.parquet``."""
    s = cfg.sim
    (out / name).mkdir()
    shutil.copyfile(ws.layout(name) / "objects.parquet", out / name / "objects.parquet")
    jobs = []
    first = True
    for n in s.worker_counts:
        for seed in s.seeds:
            run = f"n{n:03d}_s{seed:02d}"
            traj = s.trajectories == "all" or (s.trajectories == "first" and first)
            first = False
            jobs.append(
                (str(ws.layout(name)), str(ws.worker_profiles), n, seed,
                 s.duration_s, str(out / name / run), sim_params(cfg), traj)
            )  # fmt: skip
    return jobs


def worst(results: list[dict[str, Any]]) -> dict[str, Any]:
    """The worst validity figures over all runs (sums, maxima, the mean cycle count)."""
    return {
        "wall_penetrations": int(sum(r["wall_penetrations"] for r in results)),
        "overlap_p99_m": float(max(r["overlap_p99_m"] for r in results)),
        "overlap_max_m": float(max(r["overlap_max_m"] for r in results)),
        "stuck_events": int(sum(r["stuck_events"] for r in results)),
        "cycles_mean": float(np.mean([r["cycles_mean"] for r in results])),
    }


def _pictures(cfg: HeatfleetConfig, ws: Workspace, layout: str, run_dir: Path | None) -> None:
    """The GIF of workers over the layout and the average heatmap of the first run."""
    from heatfleet.sim.render import render_run

    if run_dir is None:
        return
    with atomic_dir(ws.figures("simulate")) as fig:
        render_run(run_dir, ws.layout(layout) / "objects.xml", fig, seconds=cfg.sim.render_seconds)
