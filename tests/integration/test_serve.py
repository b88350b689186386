"""The live loop as users run it: a real `heatfleet serve` process on loopback, a recorded run
replayed into it by cameras that overlap and leave a blind spot, robots driven by its
commands, the live page in headless Chromium, a crash (SIGKILL) and a restart that resumes the
recording."""

from __future__ import annotations

import contextlib
import itertools
import os
import signal
import socket
import subprocess
import sys
import threading
import time
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest

from heatfleet.fleet.tasks import Task
from heatfleet.heatmap.parquet import HeatmapFile
from heatfleet.serve.cameras import Camera, write_cameras
from heatfleet.serve.record import export_run, segments
from heatfleet.serve.replay import Client, replay, run_people
from tests.integration.browser import live_page
from tests.serve.conftest import TOKEN, site_overrides, write_site, write_walkers

pytestmark = pytest.mark.integration

CAMERAS = [  # overlap at 10 <= x <= 14; x > 24 is seen by no camera
    Camera("west", ((0, 0), (14, 0), (14, 20), (0, 20))),
    Camera("east", ((10, 0), (24, 0), (24, 20), (10, 20))),
]


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


TOY = [
    *site_overrides(),
    "serve.cameras.file=cams.yaml",
    "serve.record_dir=rec",
    "serve.segment_s=5",
]
"""The toy site's service: its cameras file, recorded in 5-s segments."""


@contextlib.contextmanager
def serving(root: Path, *overrides: str) -> Iterator[tuple[subprocess.Popen[str], str]]:
    """A `heatfleet serve` process with ``overrides`` in ``root``; yields it and its URL."""
    port = free_port()
    cli = [sys.executable, "-c", "from heatfleet.cli import main; main()"]
    cmd = [*cli, "serve", "--port", str(port), *overrides]
    env = {**os.environ, "HEATFLEET_TOKEN": TOKEN}
    proc = subprocess.Popen(
        cmd, cwd=root, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True
    )
    url = f"http://127.0.0.1:{port}"
    try:
        deadline = time.monotonic() + 600  # a hang guard: the CI machine can run 6 x slower
        while True:
            if proc.poll() is not None:
                raise AssertionError(
                    f"serve exited {proc.returncode}: {proc.stdout.read() if proc.stdout else ''}"
                )
            with contextlib.suppress(OSError):
                if Client(url, None, timeout_s=2).call("GET", "/v1/health")[0] == 200:
                    break
            assert time.monotonic() < deadline, "serve did not come up"
            time.sleep(0.2)
        yield proc, url
    finally:
        if proc.poll() is None:
            proc.terminate()
            proc.wait(300)


def wait_frames(client: Client, frames: int, timeout_s: float = 600) -> dict:
    deadline = time.monotonic() + timeout_s
    while True:
        status = client.call("GET", "/v1/status")[1]
        if (
            status["last_frame"] is not None
            and status["last_frame"] >= frames - 1
            and status["queue"] == 0
        ):
            return status
        assert time.monotonic() < deadline, status
        time.sleep(0.1)


@pytest.fixture
def site(tmp_path: Path) -> Path:
    write_site(tmp_path)
    write_cameras(tmp_path / "cams.yaml", CAMERAS)
    write_walkers(tmp_path / "run", seconds=60, n=6)
    return tmp_path


def test_replay_overlaps_blind_spot_crash_and_resume(site: Path) -> None:
    people = list(run_people(site / "run"))
    with serving(site, *TOY) as (proc, url):
        client = Client(url, TOKEN)
        stats = replay(
            iter(people[:32]),
            client,
            speed=0,
            noise_m=0.05,
            seed=1,
            drive=True,
            tasks=[Task("T1", 0.0, "W", "E", 0, 900.0)],
        )
        assert stats.refused == {} and stats.seconds == 32
        status = wait_frames(client, 32)  # each second's batches carry the watermark t + 1
        assert status["counts"].get("dropped_batches", 0) == 0 and status["counts"]["frames"] == 32
        frame = client.call("GET", "/v1/frame")[1]
        t = frame["t"]
        x = people[t][2]
        assert len(frame["people"]) == int(np.sum(x <= 24))  # each person once, overlap merged
        grid = client.call("GET", "/v1/site")[1]["grid"]
        xs = (np.arange(grid["nx"]) + 0.5) * grid["cell"] + grid["x0"]
        blind = {
            j * grid["nx"] + i for j in range(grid["ny"]) for i in range(grid["nx"]) if xs[i] > 24
        }
        assert set(frame["unobserved"]) <= blind and len(frame["unobserved"]) > 0.8 * len(blind)
        robots = client.call("GET", "/v1/robots")[1]
        assert any(r["task_id"] == "T1" for r in robots["robots"]) or "T1" in robots["done"]
        done = threading.Event()
        feed = itertools.takewhile(lambda _: not done.is_set(), iter(people[32:]))
        feeder = threading.Thread(target=replay, args=(feed, client, 1.0))
        feeder.start()  # the live page while the replay goes on (up to 28 s)
        try:
            before, after, errors = live_page(url, seconds=3.0)
        finally:
            done.set()
            feeder.join()
        assert before != after, "the picture did not change over three seconds"
        assert errors == []
        status = wait_frames(client, 33)
        written = status["last_recorded"]
        assert written is not None and (written + 1) % 5 == 0
        proc.send_signal(signal.SIGKILL)  # a crash: frames buffered since the last segment are lost
        proc.wait(300)
    files = segments(site / "rec")
    assert (
        files
        and all(HeatmapFile(p).masked for p in files)
        and not list((site / "rec").glob(".*.tmp"))
    )
    on_disk = HeatmapFile(files[-1]).meta
    last = on_disk.source["t0_s"] + on_disk.duration_s - 1
    assert last == written  # the seconds after it were buffered when it died
    with serving(site, *TOY) as (_, url):
        client = Client(url, TOKEN)
        status = client.call("GET", "/v1/status")[1]
        assert status["last_recorded"] == last and status["open_second"] == last + 1
        late = client.call(
            "POST",
            "/v1/detections",
            {"camera": "west", "detections": [{"t": float(last), "x": 2.0, "y": 5.0}]},
        )
        assert late[0] == 409  # a second already on disk is never written twice
        rest = people[last + 1 :]  # what the page's replay did not reach
        stats = replay(iter(rest), client, speed=0, seed=2)
        assert stats.refused == {}
        if rest:
            wait_frames(client, 60)
    joined = export_run(site / "rec", site / "joined.parquet")
    f = HeatmapFile(site / "joined.parquet")
    assert joined.duration_s == 60 and f.meta.duration_s == 60
    blind_frames = f.unobserved()
    assert blind_frames[:, :, 25:].all()  # x > 24: never seen
    assert not blind_frames[:, :, :24].any()


def test_the_tiny_dags_models_serve_its_first_run(tiny_dvc: Path, tmp_path: Path) -> None:
    """The STAR factory of the tiny profile, its cost map and STGNN, its first run replayed."""
    run = tiny_dvc / "data/heatmaps/sim/star_factory/n030_s00"
    people = list(run_people(run))
    record = tmp_path / "live"
    with serving(tiny_dvc, "profile=tiny", f"serve.record_dir={record}", "serve.segment_s=30") as (
        _,
        url,
    ):
        client = Client(url, TOKEN)
        site = client.call("GET", "/v1/site")[1]
        assert site["layout"] == "star_factory" and site["forecaster"] == "stgnn_transfer"
        stats = replay(iter(people[:90]), client, speed=0, drive=True)
        assert stats.refused == {} and stats.seconds == 90
        status = wait_frames(client, 90)
        assert status["counts"]["frames"] == 90 and status["counts"].get("loop_errors", 0) == 0
        fc = client.call("GET", "/v1/forecast?horizon=5")
        assert fc[0] == 200 and fc[1]["beliefs"]["cells"]
        plan = client.call(
            "POST",
            "/v1/plan",
            {"start": site["stations"]["WS1A"], "goal": site["stations"]["WS4C"]},
        )
        assert plan[0] == 200 and plan[1]["length_m"] > 0
    joined = export_run(record, tmp_path / "joined.parquet")  # every second written, once
    assert joined.duration_s == 90 and len(segments(record)) in (3, 4)
