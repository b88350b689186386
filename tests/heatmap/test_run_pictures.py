"""Pictures of a run file: a frame, an average over a time range, a GIF."""

from __future__ import annotations

from pathlib import Path

import pytest
from PIL import Image

from heatfleet.errors import InputError
from heatfleet.heatmap.parquet import write_heatmaps
from heatfleet.run_pictures import animate_run, plot_run
from tests.conftest import random_run


def test_frames_averages_and_gifs(tmp_path: Path) -> None:
    meta, frames = random_run(n_frames=12)
    run = tmp_path / "heatmaps.parquet"
    write_heatmaps(run, meta, frames)
    assert animate_run(run, tmp_path / "a.gif", t0=2, t1=6) == 4
    assert Image.open(tmp_path / "a.gif").n_frames == 4
    plot_run(run, tmp_path / "frame.png", t=3)
    plot_run(run, tmp_path / "mean.png", span=(0, 6), statistic="mean-count")
    assert (tmp_path / "frame.png").stat().st_size > 1000
    assert (tmp_path / "mean.png").stat().st_size > 1000
    with pytest.raises(InputError, match=r"12 is not a frame time of the run \(0..11\)"):
        plot_run(run, tmp_path / "x.png", t=12)
