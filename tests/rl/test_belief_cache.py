"""Cached learned beliefs: the live forecaster's beliefs to the cache's resolution, read back
by the environment and the learned-forecast replanner; bad caches refused."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import torch

from heatfleet.errors import InputError
from heatfleet.forecast.models import build_model
from heatfleet.forecast.module import save_checkpoint
from heatfleet.rl.beliefs import (
    META_FILE,
    SCALE,
    CachedBeliefs,
    LearnedBeliefs,
    cache_path,
    precompute,
)
from heatfleet.rl.scenario import PlanningLayout, RunFrames, empty_run
from tests.rl.conftest import open_layout

SPEC = {"kind": "stgnn", "q": 3, "p": 6, "n_features": 0, "hidden": 8,
        "edge_mode": "transferable"}  # fmt: skip
HORIZONS = [1, 2, 5]


def checkpoint(tmp_path: Path) -> Path:
    torch.manual_seed(4)
    path = tmp_path / "tiny_stgnn.pt"
    save_checkpoint(path, build_model(SPEC).eval(), SPEC, {"features": [], "cell_m": 1.0})
    return path


def walking_run(layout: PlanningLayout, n_frames: int = 40) -> RunFrames:
    """Three workers walking east along rows 5, 9 and 13, one cell a second."""
    frames = np.zeros((n_frames, *layout.grid.shape), dtype=np.uint8)
    for t in range(n_frames):
        for row in (5, 9, 13):
            frames[t, row, 1 + (t + row) % (layout.grid.nx - 2)] = 1
    return RunFrames(f"{layout.key}/n003_s02", layout.key, 3, 2, frames)


def write_cache(tmp_path: Path, ckpt: Path, layout: PlanningLayout, run: RunFrames) -> Path:
    """A cache as the beliefs stage writes it, for one run and its layout's empty forecast."""
    from heatfleet.forecast.predict import Forecaster

    model = Forecaster(ckpt, layout.grid, None, ~layout.blocked)
    out = tmp_path / "beliefs"
    for name, frames in ((run.name, run.frames), (f"{layout.key}/empty", None)):
        path = cache_path(out, name)
        path.parent.mkdir(parents=True, exist_ok=True)
        if frames is None:
            empty = np.zeros((model.q, *layout.grid.shape), dtype=np.uint8)
            np.save(path, precompute(model, empty, HORIZONS)[-1])
        else:
            np.save(path, precompute(model, frames, HORIZONS, batch=7))
    meta = {"forecaster": "tiny_stgnn", "q": model.q, "horizons": HORIZONS}
    (out / META_FILE).write_text(json.dumps(meta))
    return out


def test_the_cache_holds_the_live_forecasters_beliefs(tmp_path: Path) -> None:
    layout = open_layout()
    run = walking_run(layout)
    ckpt = checkpoint(tmp_path)
    cache = CachedBeliefs([run], write_cache(tmp_path, ckpt, layout, run), "tiny_stgnn", [2, 5])
    live = LearnedBeliefs([run], {layout.key: layout}, ckpt, [2, 5])
    assert cache.history_s == live.history_s == 3
    for t in (2, 3, 17, 39):  # from the first full history on; batches of 7 cut at 7, 14 …
        np.testing.assert_allclose(cache.at(0, t), live.at(0, t), atol=0.5 / SCALE + 1e-6)
    assert np.ptp(cache.at(0, 17)) >= 2 / SCALE  # not flat: the walkers are seen


def test_a_run_without_workers_reads_its_layouts_empty_forecast(tmp_path: Path) -> None:
    layout = open_layout()
    run = walking_run(layout)
    ckpt = checkpoint(tmp_path)
    out = write_cache(tmp_path, ckpt, layout, run)
    empty = empty_run(layout, 50)
    cache = CachedBeliefs([run, empty], out, "tiny_stgnn", [5])
    live = LearnedBeliefs([empty], {layout.key: layout}, ckpt, [5])
    np.testing.assert_allclose(cache.at(1, 30), live.at(0, 30), atol=0.5 / SCALE + 1e-6)


def test_bad_caches_are_refused(tmp_path: Path) -> None:
    layout = open_layout()
    run = walking_run(layout)
    out = write_cache(tmp_path, checkpoint(tmp_path), layout, run)
    with pytest.raises(InputError, match="holds 'tiny_stgnn''s beliefs, rl.env.forecaster is"):
        CachedBeliefs([run], out, "stgnn", [2])
    with pytest.raises(InputError, match=r"horizons \[1, 2, 5\]; rl.env.horizons asks \[3\]"):
        CachedBeliefs([run], out, "tiny_stgnn", [2, 3])
    other = RunFrames(f"{layout.key}/n003_s09", layout.key, 3, 9, run.frames)
    with pytest.raises(InputError, match="n003_s09.npy: missing: run 'toy/n003_s09' is not in"):
        CachedBeliefs([other], out, "tiny_stgnn", [2])
    longer = RunFrames(run.name, layout.key, 3, 2, np.concatenate([run.frames, run.frames]))
    with pytest.raises(InputError, match=r"holds uint8 \(40, 3, 20, 30\), expected uint8 \(80,"):
        CachedBeliefs([longer], out, "tiny_stgnn", [2])
    with pytest.raises(InputError, match="meta.json: missing: rl.env.forecast is learned"):
        CachedBeliefs([run], tmp_path / "nowhere", "tiny_stgnn", [2])
