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
)
"""Stages in DAG order."""
