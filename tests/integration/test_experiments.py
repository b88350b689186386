"""DVC experiments compare: two queued tiny experiments of the samples stage (one and two WFC
samples), run by the queue, show their differing metrics in `dvc exp show --json`."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import time
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
GIT_ID = {
    "GIT_AUTHOR_NAME": "heatfleet",
    "GIT_AUTHOR_EMAIL": "heatfleet@localhost",
    "GIT_COMMITTER_NAME": "heatfleet",
    "GIT_COMMITTER_EMAIL": "heatfleet@localhost",
}


def sh(args: list[str], cwd: Path, env: dict[str, str], timeout: float = 2400) -> str:
    """Run a command (a hang guard of ``timeout`` s: a shared CI machine ran 6 times slower)."""
    res = subprocess.run(
        args, cwd=cwd, env=env, capture_output=True, text=True, timeout=timeout, check=False
    )
    assert res.returncode == 0, f"{' '.join(args)}: {res.stdout}\n{res.stderr}"
    return res.stdout


def copy_repo(dst: Path, env: dict[str, str]) -> None:
    """The working tree's tracked and unignored files as a fresh git repository."""
    files = sh(["git", "ls-files", "-co", "--exclude-standard"], REPO, env).splitlines()
    for rel in files:
        if (REPO / rel).is_file():
            (dst / rel).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(REPO / rel, dst / rel)
    sh(["git", "init", "-q"], dst, env)
    sh(["git", "add", "-A"], dst, env)
    sh(["git", "commit", "-qm", "copy"], dst, env)


def metrics_of(shown: list[dict], name: str) -> dict:
    """The samples stage's metrics of the experiment ``name`` in `dvc exp show --json`."""
    for commit in shown:
        for exp in commit.get("experiments") or []:
            for rev in exp.get("revs", []):
                if rev.get("name") == name:
                    data = rev["data"]["metrics"]["reports/samples/metrics.json"]["data"]
                    return data
    raise AssertionError(f"experiment {name!r} not in dvc exp show: {json.dumps(shown)[:2000]}")


@pytest.mark.integration
def test_queued_experiments_show_their_metrics(tmp_path: Path) -> None:
    env = {**os.environ, **GIT_ID, "PYTHONPATH": str(tmp_path / "repo" / "src")}
    env["PATH"] = f"{Path(sys.executable).parent}:{env['PATH']}"
    env.pop("MLFLOW_TRACKING_URI", None)
    repo = tmp_path / "repo"
    repo.mkdir()
    copy_repo(repo, env)
    dvc = [str(Path(sys.executable).parent / "dvc")]
    for count, samples in ((1, "[hall]"), (2, "[hall,bays]")):
        sh([*dvc, "exp", "run", "samples", "--queue", "-S", "profile=tiny", "-S",
            f"layout.samples={samples}", "-n", f"tiny-count{count}"], repo, env)  # fmt: skip
    sh([*dvc, "queue", "start", "-j", "1"], repo, env)
    deadline = time.monotonic() + 1800
    while time.monotonic() < deadline:
        status = sh([*dvc, "queue", "status"], repo, env)
        if "Queued" not in status and "Running" not in status:
            break
        time.sleep(3)
    else:
        pytest.fail(f"the queue did not finish in 600 s: {status}")
    assert "Failed" not in status, sh([*dvc, "queue", "logs", "tiny-count1"], repo, env)
    shown = json.loads(sh([*dvc, "exp", "show", "--json"], repo, env))
    one, two = (metrics_of(shown, f"tiny-count{c}") for c in (1, 2))
    assert (sorted(one), sorted(two)) == (["hall", "wall_s"], ["bays", "hall", "wall_s"])  # each
    # experiment's params reached it
