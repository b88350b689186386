"""Stage ``beliefs``: the learned forecaster's beliefs for every second of every run the path
follower replays, computed once.

Workers do not react to the robot (STAR step 10a), so a recording's beliefs depend on the
recording alone: the ``rl`` stage trains and evaluates with learned forecast layers read from
this cache (:class:`heatfleet.rl.beliefs.CachedBeliefs`) as fast as with the oracle's, and the
learned-forecast replanner (e) plans on them. The runs are the ``rl`` stage's evaluation runs
(:func:`heatfleet.tasks.rl.split_runs`) and, when it trains on learned layers
(``rl.env.forecast: learned``), its training and validation runs too; the forecaster is
``rl.env.forecaster``, trained on the split's training runs only.

Inputs: ``models/forecaster/<rl.env.forecaster>.pt``, the layouts, the simulated runs. Output:
``data/beliefs/`` (:func:`heatfleet.rl.beliefs.cache_path`): ``<layout>/<run>.npy`` uint8
``[T, H, ny, nx]`` at ``rl.beliefs.horizons``, ``<layout>/empty.npy`` ``[H, ny, nx]`` (the
forecast from an empty history, for the curriculum's runs without workers) and ``meta.json``.
"""

from __future__ import annotations

import json
import logging
import time
from pathlib import Path
from typing import Any

import numpy as np

from heatfleet.config import HeatfleetConfig
from heatfleet.errors import InputError
from heatfleet.heatmap.runs import RecordedRun, find_runs
from heatfleet.io import atomic_dir
from heatfleet.rl.beliefs import META_FILE, cache_path, precompute
from heatfleet.rl.scenario import PlanningLayout, load_run
from heatfleet.tasks import in_parallel
from heatfleet.tasks.rl import load_layouts, split_runs
from heatfleet.workspace import Workspace

logger = logging.getLogger(__name__)


def run_beliefs(cfg: HeatfleetConfig, root: Path) -> dict[str, Any]:
    """Precompute the beliefs of every run the ``rl`` stage replays into ``data/beliefs``."""
    ws = Workspace.of(cfg, root)
    b, env = cfg.rl.beliefs, cfg.rl.env
    checkpoint = ws.forecaster_models / f"{env.forecaster}.pt"
    if not checkpoint.is_file():
        raise InputError(checkpoint, "missing: run `dvc repro forecaster` first")
    layouts = load_layouts(ws)
    runs = replayed_runs(cfg, ws, layouts)
    start = time.perf_counter()
    with atomic_dir(ws.beliefs) as out:
        jobs = [(checkpoint, layouts[i.layout_id], i, out, b.horizons, b.batch) for i in runs]
        seconds = in_parallel(_one_run, jobs, b.n_jobs, "loky", "beliefs", "run")
        for key in sorted({i.layout_id for i in runs}):
            _empty(checkpoint, layouts[key], out, b.horizons)
        meta = {"forecaster": env.forecaster, "q": _q(checkpoint), "horizons": b.horizons}
        (out / META_FILE).write_text(json.dumps(meta, indent=2) + "\n")
    wall = time.perf_counter() - start
    total = int(sum(seconds))
    logger.info("beliefs: %d runs, %d s of recording in %.1f s", len(runs), total, wall)
    return {
        "runs": len(runs),
        "seconds": total,
        "forecasts_per_s": round(total / wall, 1),
        "megabytes": round(_size(ws.beliefs) / 1e6, 1),
    }


def replayed_runs(
    cfg: HeatfleetConfig, ws: Workspace, layouts: dict[str, PlanningLayout]
) -> list[RecordedRun]:
    """The runs the ``rl`` stage replays with learned layers (:func:`~heatfleet.tasks.rl.
    split_runs`: its evaluation runs, and its training and validation runs when it trains on
    learned layers), each once, in path order."""
    sets = split_runs(find_runs(ws.sim_heatmaps), cfg.split.rule(), cfg.rl, layouts)
    every = [i for g in sets.groups.values() for i in g]
    if cfg.rl.env.forecast == "learned":
        every += [*sets.train, *sets.val]
    return sorted({i.path: i for i in every}.values(), key=lambda i: str(i.path))


def _one_run(
    checkpoint: Path,
    layout: PlanningLayout,
    info: RecordedRun,
    out: Path,
    horizons: list[int],
    batch: int,
) -> int:
    """Write one run's beliefs in a worker process (one torch thread: the jobs share the
    cores); its length in seconds."""
    from heatfleet.forecast.predict import Forecaster
    from heatfleet.rl.train import torch_threads

    run = load_run(info, layout)
    with torch_threads(1):
        model = Forecaster(checkpoint, layout.grid, layout.objects, ~layout.blocked)
        _save(cache_path(out, run.name), precompute(model, run.frames, horizons, batch))
    return int(run.frames.shape[0])


def _empty(checkpoint: Path, layout: PlanningLayout, out: Path, horizons: list[int]) -> None:
    """The layout's forecast from an empty history (``<layout>/empty.npy``, ``[H, ny, nx]``)."""
    from heatfleet.forecast.predict import Forecaster

    model = Forecaster(checkpoint, layout.grid, layout.objects, ~layout.blocked)
    empty = np.zeros((model.q, *layout.grid.shape), dtype=np.uint8)
    beliefs = precompute(model, empty, horizons)[-1]
    _save(cache_path(out, f"{layout.key}/empty"), beliefs)


def _q(checkpoint: Path) -> int:
    """The history length the checkpoint's model reads."""
    from heatfleet.forecast.module import load_checkpoint

    return int(load_checkpoint(checkpoint)[1]["q"])


def _save(path: Path, array: np.ndarray) -> None:
    """``array`` to ``path`` inside the stage's temporary folder (swapped in whole)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    np.save(path, array)


def _size(folder: Path) -> int:
    return sum(p.stat().st_size for p in folder.rglob("*") if p.is_file())
