"""One task function per stage: ``run_<stage>(cfg, root) -> metrics``, called by pipeline/ and
by the Hydra sweep app."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

from heatfleet.config import HeatfleetConfig

Task = Callable[[HeatfleetConfig, Path], dict[str, Any]]


def get_task(stage: str) -> Task:
    """The task function of a stage, imported lazily (stages pull in heavy libraries)."""
    if stage == "seed_layout":
        from heatfleet.tasks.seed_layout import run_seed_layout

        return run_seed_layout
    if stage == "detections":
        from heatfleet.tasks.detections import run_detections

        return run_detections
    raise KeyError(f"unknown stage {stage!r}; known: {', '.join(STAGES)}")


STAGES = ("seed_layout", "detections")
"""Stages in DAG order."""
