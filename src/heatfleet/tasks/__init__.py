"""One task function per stage: ``run_<stage>(cfg, root) -> metrics``, called by pipeline/ and
by the Hydra sweep app."""

from __future__ import annotations

import importlib
from collections.abc import Callable
from pathlib import Path
from typing import Any

from heatfleet.config import HeatfleetConfig

Task = Callable[[HeatfleetConfig, Path], dict[str, Any]]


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
    "rl",
    "fleet_runs",
    "fleet",
    "report",
)
"""Stages in DAG order."""

REPORT_FOLDERS = {"forecaster": "forecast"}
"""Stages whose reports folder is not named after the stage (``reports/forecast/``)."""


def report_folder(stage: str) -> str:
    """The folder under ``paths.reports`` where ``stage`` writes ``metrics.json``."""
    return REPORT_FOLDERS.get(stage, stage)


READS_ONLY: dict[str, frozenset[str]] = {
    "forecaster": frozenset({"data"}),
    "rl": frozenset({"data"}),
    "fleet": frozenset({"data", "models"}),
}
"""The paths (``paths.data``, ``paths.models``) a stage only reads: a sweep job keeps them on
the repository's (its outputs go to the job's folder)."""
