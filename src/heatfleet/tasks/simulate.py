"""Stage ``simulate`` (workflow step 6): runs over layouts × worker counts × seeds, in parallel.

Each run writes ``data/heatmaps/sim/<layout>/<run>/`` (see :mod:`heatfleet.sim.run`) and the
layout's ``objects.parquet`` beside its runs. Runs go through joblib (``loky`` processes by
default, ``ray`` with the ``cluster`` extra); a run's bytes depend only on its layout, profiles,
worker count and seed, never on the backend or the order. With ``sim.randomize`` each run draws
its behaviour from those three (:func:`heatfleet.sim.randomize.draw`) when its job is made, and
``sim.out_of_range`` adds runs drawn outside the training ranges.
"""

from __future__ import annotations

import json
import logging
import shutil
from collections.abc import Sequence
from pathlib import Path
from typing import Any, Literal, NamedTuple

import numpy as np

from heatfleet.config import HeatfleetConfig, SimConfig
from heatfleet.errors import ConfigError
from heatfleet.grid import GridSpec
from heatfleet.heatmap.parquet import GRID_FILE, OBJECTS_FILE, OBJECTS_XML_FILE
from heatfleet.io import atomic_dir
from heatfleet.layout.objects_xml import read_objects_xml
from heatfleet.sim.params import SimParams
from heatfleet.sim.profiles import read_profiles
from heatfleet.sim.randomize import Behaviour, coverage, draw
from heatfleet.sim.run import Recording, RunSpec, simulate_run
from heatfleet.sim.world import build_world
from heatfleet.tasks import in_parallel
from heatfleet.workspace import Workspace, run_name

logger = logging.getLogger(__name__)


class SimJob(NamedTuple):
    """One :func:`run_one` job, its arguments by name (a tuple, so that the process pools pickle
    it and :func:`~heatfleet.tasks.in_parallel` spreads it into :func:`run_one`'s)."""

    layout_dir: str
    """The layout folder (``data/layouts/<layout>``) whose world is simulated."""
    profiles_file: str
    """The worker-behaviour profiles (``data/workers/profiles.yaml``)."""
    n: int
    """Workers."""
    seed: int
    """The run's seed."""
    duration: int
    """Simulated seconds."""
    out: str
    """The run folder to write (its name is the run id)."""
    params: SimParams
    """The simulation parameters (``sim``)."""
    trajectories: bool
    """Whether the run also records the workers' trajectories."""
    behaviour: Behaviour | None = None
    """The run's drawn behaviour over the profiles and ``params`` (None: them as they are)."""


def run_one(
    layout_dir: str,
    profiles_file: str,
    n: int,
    seed: int,
    duration: int,
    out: str,
    params: SimParams,
    trajectories: bool,
    behaviour: Behaviour | None = None,
) -> dict[str, Any]:
    """One job: build the layout's world and simulate one run (picklable for process pools)."""
    folder = Path(layout_dir)
    layout = read_objects_xml(folder / OBJECTS_XML_FILE, layout_id=folder.name)
    grid = GridSpec.from_dict(json.loads((folder / GRID_FILE).read_text()))
    profiles = read_profiles(profiles_file)
    world = build_world(layout, radius=profiles.radius_m)
    spec = RunSpec(world, profiles, n, seed, duration, params, behaviour)
    return simulate_run(spec, Recording(Path(out), grid, trajectories))


def run_jobs(jobs: list[SimJob], s: SimConfig, desc: str) -> list[dict[str, Any]]:
    """:func:`run_one` on every job, in parallel on ``sim.backend`` with ``sim.n_jobs``."""
    if s.backend == "ray":
        from ray.util.joblib import register_ray

        register_ray()
    return in_parallel(run_one, jobs, s.n_jobs, s.backend, desc, "run")


def run_simulate(cfg: HeatfleetConfig, root: Path) -> dict[str, Any]:
    """All runs of the profile, then a GIF of the first and the average heatmap pictures.

    Returns:
        Metrics: per run, the worst validity figures over all runs and, with ``sim.randomize``,
        how the drawn behaviour covers its ranges (``behaviour``, see
        :func:`heatfleet.sim.randomize.coverage`).

    Raises:
        ConfigError: naming the key when ``sim.layouts`` or ``sim.out_of_range.layouts`` names
            a layout not in ``data/layouts``, or an out-of-range seed has a role in the split.
    """
    ws = Workspace.of(cfg, root)
    names = known_layouts(ws, cfg.sim.layouts, "sim.layouts")
    shifted = _out_of_range_layouts(cfg, ws)
    params = cfg.sim.params()
    with atomic_dir(ws.sim_heatmaps) as out:
        jobs = [job for name in names for job in _layout_jobs(cfg, ws, name, out, params)]
        jobs += _out_of_range_jobs(cfg, ws, shifted, out, params)
        results = run_jobs(jobs, cfg.sim, "simulate")
    runs = {f"{r['layout']}/{r['run_id']}": r for r in results}
    first_run = ws.sim_run(names[0], Path(jobs[0].out).name) if jobs else None
    _pictures(cfg, ws, names[0], first_run)
    logger.info(
        "simulate: %d runs on %d layouts into %s", len(results), len(names), ws.sim_heatmaps
    )
    metrics = {"runs": len(results), "all": worst(results), "detail": {"by_run": runs}}
    if cfg.sim.randomize is not None:
        metrics["behaviour"] = coverage(j.behaviour for j in jobs if j.behaviour is not None)
    return metrics


def known_layouts(ws: Workspace, names: Sequence[str] | Literal["all"], key: str) -> list[str]:
    """The layouts the setting ``key`` names (``names``; ``all``: every one in ``data/layouts``).

    Raises:
        ConfigError: naming ``key`` when it names a layout not in ``data/layouts``.
    """
    available = sorted(p.name for p in ws.layouts.iterdir() if p.is_dir())
    chosen = available if names == "all" else list(names)
    missing = [n for n in chosen if n not in available]
    if missing:
        raise ConfigError(f"{key} names {missing}, not among data/layouts ({', '.join(available)})")
    return chosen


def sim_job(
    ws: Workspace, layout: str, n: int, seed: int, duration: int, out: Path, params: SimParams
) -> SimJob:
    """The job of run ``n<n>_s<seed>`` of ``layout`` into ``out/<layout>/``, without
    trajectories."""
    return SimJob(
        layout_dir=str(ws.layout(layout)),
        profiles_file=str(ws.worker_profiles),
        n=n,
        seed=seed,
        duration=duration,
        out=str(out / layout / run_name(n, seed)),
        params=params,
        trajectories=False,
    )


def _layout_jobs(
    cfg: HeatfleetConfig, ws: Workspace, name: str, out: Path, params: SimParams
) -> list[SimJob]:
    """The :func:`run_one` jobs of one layout (every worker count and seed) into
    ``out/<name>/``, which gets the layout's ``objects.parquet``; with ``sim.randomize`` each
    with its behaviour drawn from the training ranges."""
    s = cfg.sim
    _layout_folder(ws, name, out)
    jobs = []
    first = True
    for n in s.worker_counts:
        for seed in s.seeds:
            job = sim_job(ws, name, n, seed, s.duration_s, out, params)
            traj = s.trajectories == "all" or (s.trajectories == "first" and first)
            first = False
            behaviour = None if s.randomize is None else draw(s.randomize, name, n, seed)
            jobs.append(job._replace(trajectories=traj, behaviour=behaviour))
    return jobs


def _out_of_range_layouts(cfg: HeatfleetConfig, ws: Workspace) -> list[str]:
    """The layouts of ``sim.out_of_range`` (none without it).

    Raises:
        ConfigError: naming ``sim.out_of_range.layouts`` for a layout not in ``data/layouts``,
            or ``sim.out_of_range.seeds`` for a seed with a role in the split (its runs would
            train, select or join the usual test sets).
    """
    o = cfg.sim.out_of_range
    if o is None:
        return []
    split = cfg.split.rule()
    taken = sorted(set(o.seeds) & set(split.seeds))
    if taken:
        raise ConfigError(
            f"sim.out_of_range.seeds {taken} have a role in split (train_seeds, val_seeds, "
            "test_seeds): out-of-range runs take seeds of none, so that no stage trains, "
            "selects or tests on them"
        )
    return known_layouts(ws, o.layouts, "sim.out_of_range.layouts")


def _out_of_range_jobs(
    cfg: HeatfleetConfig, ws: Workspace, names: list[str], out: Path, params: SimParams
) -> list[SimJob]:
    """The out-of-range jobs (layouts ``names`` × the worker counts and seeds of
    ``sim.out_of_range``) into ``out/<layout>/``, trajectories only with ``sim.trajectories:
    all``; none without ``sim.out_of_range`` (which needs ``sim.randomize``)."""
    s, o = cfg.sim, cfg.sim.out_of_range
    if o is None or s.randomize is None:
        return []
    for name in names:
        if not (out / name).is_dir():  # a layout without runs of the training grid
            _layout_folder(ws, name, out)
    return [
        sim_job(ws, name, n, seed, s.duration_s, out, params)._replace(
            trajectories=s.trajectories == "all",
            behaviour=draw(s.randomize, name, n, seed, o.ranges),
        )
        for name in names
        for n in o.worker_counts
        for seed in o.seeds
    ]


def _layout_folder(ws: Workspace, name: str, out: Path) -> None:
    """Make ``out/<name>/`` with the layout's ``objects.parquet``."""
    (out / name).mkdir()
    shutil.copyfile(ws.layout(name) / OBJECTS_FILE, out / name / OBJECTS_FILE)


def worst(results: list[dict[str, Any]]) -> dict[str, Any]:
    """The worst validity figures over all runs (sums, maxima, the mean cycle count) and the
    temporary obstacles that stood in them."""
    return {
        "wall_penetrations": int(sum(r["wall_penetrations"] for r in results)),
        "overlap_p99_m": float(max(r["overlap_p99_m"] for r in results)),
        "overlap_max_m": float(max(r["overlap_max_m"] for r in results)),
        "stuck_events": int(sum(r["stuck_events"] for r in results)),
        "cycles_mean": float(np.mean([r["cycles_mean"] for r in results])),
        "temporary_obstacles": int(sum(r["temporary_obstacles"] for r in results)),
    }


def _pictures(cfg: HeatfleetConfig, ws: Workspace, layout: str, run_dir: Path | None) -> None:
    """The GIF of workers over the layout and the average heatmap of the first run."""
    from heatfleet.sim.render import render_run

    if run_dir is None:
        return
    with atomic_dir(ws.figures("simulate")) as fig:
        render_run(
            run_dir, ws.layout(layout) / OBJECTS_XML_FILE, fig, seconds=cfg.sim.render_seconds
        )
