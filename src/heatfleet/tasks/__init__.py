"""One task function per stage: ``run_<stage>(cfg, root) -> metrics``, called by pipeline/ and
by the Hydra sweep app."""

from __future__ import annotations

import importlib
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any, TypeVar

from heatfleet.config import HeatfleetConfig

Task = Callable[[HeatfleetConfig, Path], dict[str, Any]]
R = TypeVar("R")


def get_task(stage: str) -> Task:
    """The task function ``heatfleet.tasks.<stage>.run_<stage>``, imported lazily (stages pull
    in heavy libraries)."""
    if stage not in STAGES:
        raise KeyError(f"unknown stage {stage!r}; known: {', '.join(STAGES)}")
    module = importlib.import_module(f"heatfleet.tasks.{stage}")
    return getattr(module, f"run_{stage}")


STAGES = (
    "samples",
    "layouts",
    "sim_configs",
    "workers",
    "simulate",
    "detections",
    "average",
    "costmaps",
    "forecaster",
    "beliefs",
    "rl",
    "fleet_runs",
    "fleet",
    "report",
)
"""Stages in DAG order."""

READS_ONLY: dict[str, frozenset[str]] = {
    "forecaster": frozenset({"data"}),
    "rl": frozenset({"data"}),
    "fleet": frozenset({"data", "models"}),
}
"""The paths (``paths.data``, ``paths.models``) a stage only reads: a sweep job keeps them on
the repository's (its outputs go to the job's folder)."""


def in_parallel(
    func: Callable[..., R],
    jobs: Sequence[tuple[Any, ...]],
    n_jobs: int,
    backend: str,
    desc: str,
    unit: str,
) -> list[R]:
    """``func(*job)`` for every job on joblib's ``backend`` with ``n_jobs`` workers, results in
    the jobs' order. A progress bar counts the jobs as they finish, in any order; a backend
    that cannot hand results out as they come (those on multiprocessing pools, as Ray's) fills
    it when all are done."""
    from joblib import Parallel, delayed
    from tqdm import tqdm

    try:
        parallel = Parallel(n_jobs=n_jobs, backend=backend, return_as="generator_unordered")
    except ValueError:  # the backend returns lists only
        parallel = Parallel(n_jobs=n_jobs, backend=backend)
    out: list[Any] = [None] * len(jobs)
    done = parallel(delayed(_numbered)(func, k, job) for k, job in enumerate(jobs))
    for k, result in tqdm(done, total=len(jobs), desc=desc, unit=unit):
        out[k] = result
    return out


def _numbered(func: Callable[..., R], k: int, job: tuple[Any, ...]) -> tuple[int, R]:
    """One job of :func:`in_parallel` with its number (results may come in any order)."""
    return k, func(*job)
