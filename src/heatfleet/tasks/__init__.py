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
    if stage == "samples":
        from heatfleet.tasks.samples import run_samples

        return run_samples
    if stage == "layouts":
        from heatfleet.tasks.layouts import run_layouts

        return run_layouts
    if stage == "sim_configs":
        from heatfleet.tasks.sim_configs import run_sim_configs

        return run_sim_configs
    if stage == "workers":
        from heatfleet.tasks.workers import run_workers

        return run_workers
    if stage == "simulate":
        from heatfleet.tasks.simulate import run_simulate

        return run_simulate
    if stage == "average":
        from heatfleet.tasks.average import run_average

        return run_average
    if stage == "costmaps":
        from heatfleet.tasks.costmaps import run_costmaps

        return run_costmaps
    if stage == "detections":
        from heatfleet.tasks.detections import run_detections

        return run_detections
    raise KeyError(f"unknown stage {stage!r}; known: {', '.join(STAGES)}")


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
