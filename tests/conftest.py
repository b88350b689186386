"""Shared fixtures: paths to the repository, its external inputs, and small synthetic runs."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from heatfleet.grid import GridSpec
from heatfleet.heatmap.frame import HeatmapMeta

REPO = Path(__file__).resolve().parents[1]
EXTERNAL = REPO / "data" / "external"
DATA = Path(__file__).resolve().parent / "data"


@pytest.fixture(scope="session")
def external() -> Path:
    """``data/external``: the third-party inputs the repository carries (see its SOURCES)."""
    if not EXTERNAL.is_dir():
        pytest.fail(f"{EXTERNAL} is missing: it is part of the repository (git checkout it)")
    return EXTERNAL


def random_run(
    n_frames: int = 30, nx: int = 7, ny: int = 5, density: float = 0.2, seed: int = 0
) -> tuple[HeatmapMeta, np.ndarray]:
    """A synthetic run: metadata and dense uint16 frames ``[n_frames, ny, nx]``."""
    rng = np.random.default_rng(seed)
    frames = (rng.random((n_frames, ny, nx)) < density) * rng.integers(1, 4, (n_frames, ny, nx))
    frames[n_frames // 2] = 0  # an all-zero frame stores no rows but must come back
    meta = HeatmapMeta(
        grid=GridSpec(-1.0, 2.0, 0.8, nx, ny),
        run_id=f"r{seed}",
        layout_id="toy",
        duration_s=n_frames,
        n_workers=3,
        seed=seed,
    )
    return meta, frames.astype(np.uint16)


def tiny_params(tmp: Path) -> dict:
    """The tiny profile's composed config with outputs (and the MLflow store) under ``tmp``."""
    from heatfleet.config import compose_under

    return compose_under(["profile=tiny"], REPO, tmp)
