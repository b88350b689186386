"""Stage ``workers`` (workflow step 5): the generic worker-behaviour profiles file."""

from __future__ import annotations

import logging
from pathlib import Path
from typing import Any

import yaml

from heatfleet.config import HeatfleetConfig
from heatfleet.io import write_text_atomic
from heatfleet.workspace import Workspace

logger = logging.getLogger(__name__)


def run_workers(cfg: HeatfleetConfig, root: Path) -> dict[str, Any]:
    """Write the validated ``workers`` config as the profile file the simulator reads."""
    data = cfg.workers.model_dump(mode="json")
    path = Workspace.of(cfg, root).worker_profiles
    write_text_atomic(path, yaml.safe_dump(data, sort_keys=True))
    logger.info("workers: %d profiles into %s", len(cfg.workers.profiles), path)
    return {
        "profiles": len(cfg.workers.profiles),
        "station_types": len(cfg.workers.station_types()),
        "coffee_probability": cfg.workers.coffee_probability,
    }
