"""The tiny DAG through DVC (``.ci/tiny``), started in the background as soon as the tests that
read it are collected, so both pytest workers go on with the other tests meanwhile.

One run per pytest invocation: the controller names a folder (:data:`FOLDER_ENV`, inherited by
the xdist workers), the first worker (or the only process) starts the run there, and every
test that needs it waits for the exit status the run writes beside its log.
"""

from __future__ import annotations

import os
import subprocess
import sys
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]
FOLDER_ENV = "HEATFLEET_TINY_RUN_DIR"
"""The environment variable naming the folder the run writes to (set by the controller)."""
TIMEOUT_S = 4200
"""A hang guard, not a budget: the run takes about 10 min here on a quiet day, several times
that when the machine is shared (4-5 times on 2026-12-17)."""
FIXTURE = "tiny_dvc"
"""The fixture of the tests that read the run: they are collected last, the run starts first."""


def folder() -> Path:
    """The run's folder: ``heatfleet/`` (the standalone copy), ``log`` and ``rc`` in it."""
    return Path(os.environ[FOLDER_ENV])


def start() -> subprocess.Popen[bytes]:
    """Start ``.ci/tiny`` into :func:`folder` (stdout and stderr to ``log``; the exit status to
    ``rc`` once it ends, written last so that a reader never sees a half-written status)."""
    top = folder()
    env = {k: v for k, v in os.environ.items() if k != "MLFLOW_TRACKING_URI"}
    env["BIN"] = str(Path(sys.executable).parent)
    script = (
        f'timeout {TIMEOUT_S} bash "{REPO}/.ci/tiny" "{top}/dvc" > "{top}/log" 2>&1; '
        f'echo $? > "{top}/rc.tmp" && mv "{top}/rc.tmp" "{top}/rc"'
    )
    return subprocess.Popen(["bash", "-c", script], env=env, start_new_session=True)


def wait() -> Path:
    """Wait for the run; return its standalone copy (tests only read it).

    Raises:
        AssertionError: the run failed or did not finish in time (with the log's tail).
    """
    top = folder()
    deadline = time.monotonic() + TIMEOUT_S + 60
    while not (top / "rc").is_file():
        if time.monotonic() > deadline:
            raise AssertionError(f"the tiny DAG did not finish in {TIMEOUT_S} s")
        time.sleep(1)
    log = (top / "log").read_text(errors="replace")
    rc = int((top / "rc").read_text())
    assert rc == 0, f"the tiny DAG failed ({rc}):\n{log[-6000:]}"
    assert "dvc status: nothing to do" in log and "all read" in log, log[-6000:]
    return top / "dvc" / "heatfleet"
