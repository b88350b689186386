"""Replay sources: a run's trajectories and detection tracks, second by second; the cameras'
batches (who each camera sees, watermarks)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from heatfleet.errors import InputError
from heatfleet.heatmap.detections import Detections
from heatfleet.serve.cameras import Camera
from heatfleet.serve.replay import camera_batches, run_people, track_people
from tests.serve.conftest import write_walkers


def test_a_runs_trajectories_come_second_by_second(tmp_path: Path) -> None:
    write_walkers(tmp_path / "run", seconds=7, n=3)
    seconds = list(run_people(tmp_path / "run"))
    assert [s[0] for s in seconds] == list(range(7))
    assert all(s[1].tolist() == [0, 1, 2] for s in seconds)
    with pytest.raises(InputError, match="recorded no trajectories"):
        list(run_people(tmp_path))


def test_tracks_are_resampled_to_whole_seconds() -> None:
    det = Detections(
        t=np.array([10.0, 10.5, 11.0, 10.0, 12.0]),
        x=np.array([0.0, 1.0, 2.0, 5.0, 5.0]),
        y=np.zeros(5),
        track=np.array([1, 1, 1, 2, 2]),
        source="toy.csv",
        format="csv",
    )
    seconds = {s[0]: (s[1].tolist(), s[2].tolist()) for s in track_people(det)}
    assert seconds == {10: ([0, 1], [0.0, 5.0]), 11: ([0, 1], [2.0, 5.0]), 12: ([0], [5.0])}


def test_each_camera_reports_whom_it_sees_with_the_next_second_as_watermark() -> None:
    cams = [
        Camera("a", ((0, 0), (5, 0), (5, 5), (0, 5))),
        Camera("b", ((4, 0), (9, 0), (9, 5), (4, 5))),
    ]
    second = (3, np.array([7, 8]), np.array([1.0, 4.5]), np.array([1.0, 1.0]))
    a, b = camera_batches(cams, second, 0.0, np.random.default_rng(0))
    assert a["until"] == b["until"] == 4.0
    assert [d["track_id"] for d in a["detections"]] == [7, 8]
    assert [(d["track_id"], d["x"]) for d in b["detections"]] == [(8, 4.5)]


def test_noise_never_takes_a_detection_out_of_its_cameras_view() -> None:
    cam = Camera("edge", ((0, 0), (5, 0), (5, 5), (0, 5)))
    second = (0, np.arange(400), np.full(400, 4.99), np.full(400, 0.01))
    (batch,) = camera_batches([cam], second, 0.5, np.random.default_rng(1))
    xs = np.array([d["x"] for d in batch["detections"]])
    ys = np.array([d["y"] for d in batch["detections"]])
    assert xs.max() < 5.0 and ys.min() >= 0.0  # the map's upper edges are outside it
    assert xs.std() > 0.1 and (xs < 4.9).any()  # still noisy where it can be
    wide = Camera("wide", ((-20, -20), (5, -20), (5, 5), (-20, 5)))  # reaching past the map
    (batch,) = camera_batches([wide], second, 0.5, np.random.default_rng(1), (0.0, 30.0, 0.0, 20.0))
    assert min(d["y"] for d in batch["detections"]) >= 0.0
