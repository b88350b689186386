"""Shared fixtures: paths to the repository, its external inputs, and small synthetic runs."""

from __future__ import annotations

import os
import shutil
import subprocess
import tempfile
from pathlib import Path

import numpy as np
import pytest

from heatfleet.grid import GridSpec
from heatfleet.heatmap.frame import HeatmapMeta
from tests.integration import tiny_run

REPO = Path(__file__).resolve().parents[1]
EXTERNAL = REPO / "data" / "external"
DATA = Path(__file__).resolve().parent / "data"
_RUN = pytest.StashKey[subprocess.Popen]()
"""The tiny DAG's background run, where this process started it."""
_OWN_FOLDER = pytest.StashKey[bool]()
"""Whether this process named the run's folder (and removes it at the end)."""


@pytest.fixture(scope="session")
def external() -> Path:
    """``data/external``: the third-party inputs the repository carries (see its SOURCES)."""
    if not EXTERNAL.is_dir():
        pytest.fail(f"{EXTERNAL} is missing: it is part of the repository (git checkout it)")
    return EXTERNAL


@pytest.fixture(autouse=True)
def _world_cache(tmp_path_factory: pytest.TempPathFactory, monkeypatch: pytest.MonkeyPatch) -> None:
    """Commands that keep built worlds keep them in the session's temporary folder, never in
    the user's ``~/.cache``."""
    monkeypatch.setenv("HEATFLEET_CACHE", str(tmp_path_factory.getbasetemp() / "cache"))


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


TESTS_NICENESS = 5
"""How much the test processes lower their priority below the tiny DAG's run."""


def _is_worker(config: pytest.Config) -> bool:
    return hasattr(config, "workerinput")


ONE_THREAD = ("OMP_NUM_THREADS", "MKL_NUM_THREADS")
"""Thread pools the tests' processes keep to one thread: two pytest workers and the tiny DAG
share the machine's cores, and torch's default of a thread per core made them wait on each
other (the forecasters' learning tests ran 5x slower beside the DAG than alone)."""


def pytest_configure(config: pytest.Config) -> None:
    """The controller (or the only process) keeps the thread pools of every process it starts
    to one thread and names the folder of the tiny DAG's run."""
    if _is_worker(config):
        return
    for name in ONE_THREAD:
        os.environ.setdefault(name, "1")
    if tiny_run.FOLDER_ENV not in os.environ:
        os.environ[tiny_run.FOLDER_ENV] = tempfile.mkdtemp(prefix="heatfleet-tiny-")
        config.stash[_OWN_FOLDER] = True


def pytest_collection_modifyitems(items: list[pytest.Item]) -> None:
    """The tests that read the tiny DAG's run last: it runs while the others do."""
    items.sort(key=lambda item: tiny_run.FIXTURE in getattr(item, "fixturenames", ()))


def pytest_collection_finish(session: pytest.Session) -> None:
    """The first worker (or the only process) starts the tiny DAG's run if a test needs it;
    then every test process yields the CPU to it (``nice``): the run is the longest chain of
    work, the other tests fill what it leaves."""
    config = session.config
    first = not _is_worker(config) or config.workerinput["workerid"] == "gw0"
    needed = any(tiny_run.FIXTURE in getattr(i, "fixturenames", ()) for i in session.items)
    if first and needed:
        config.stash[_RUN] = tiny_run.start()
    if needed:
        os.nice(TESTS_NICENESS)


def pytest_sessionfinish(session: pytest.Session, exitstatus: int) -> None:
    """The run outlives no session: waited for (a test on another worker may be reading it),
    or stopped when the session was interrupted."""
    run = session.config.stash.get(_RUN, None)
    if run is None or run.poll() is not None:
        return
    if exitstatus == pytest.ExitCode.INTERRUPTED:
        os.killpg(run.pid, 15)
    try:
        run.wait(timeout=tiny_run.TIMEOUT_S + 60)
    except subprocess.TimeoutExpired:
        os.killpg(run.pid, 9)


def pytest_unconfigure(config: pytest.Config) -> None:
    """The controller removes the run's folder once every worker has finished."""
    if config.stash.get(_OWN_FOLDER, False):
        shutil.rmtree(os.environ.pop(tiny_run.FOLDER_ENV), ignore_errors=True)
