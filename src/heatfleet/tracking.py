"""MLflow tracking: one run per stage execution, with flattened params, standard tags, metrics.

The tracking URI is ``$MLFLOW_TRACKING_URI`` when set, else the config's ``tracking.uri``, else
``sqlite:///<repo root>/mlflow.db`` (MLflow's file store is deprecated). Every run carries the
tags ``stage``, ``profile``, ``git_commit`` and ``seed``; open the UI with
``mlflow ui --backend-store-uri sqlite:///mlflow.db``.
"""

from __future__ import annotations

import contextlib
import math
import os
import subprocess
from collections.abc import Iterator, Mapping
from pathlib import Path
from typing import Any

from filelock import FileLock

from heatfleet.config import flatten

MAX_PARAM_CHARS = 6000
"""MLflow's limit on the length of one param value."""


def tracking_uri(configured: str | None = None, root: str | Path | None = None) -> str:
    """The tracking URI to use; see the module docstring for the order."""
    env = os.environ.get("MLFLOW_TRACKING_URI")
    if env:
        return env
    if configured:
        return configured
    base = Path(root) if root is not None else Path.cwd()
    return f"sqlite:///{(base / 'mlflow.db').resolve()}"


def git_commit(root: str | Path | None = None) -> str:
    """The checked-out commit (``+dirty`` when the tree has changes), or ``unknown``."""
    try:
        cwd = str(root) if root is not None else None
        sha = subprocess.run(
            ["git", "rev-parse", "HEAD"], cwd=cwd, capture_output=True, text=True, check=True
        ).stdout.strip()
        dirty = subprocess.run(
            ["git", "status", "--porcelain", "--untracked-files=no"],
            cwd=cwd,
            capture_output=True,
            text=True,
            check=True,
        ).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return "unknown"
    return f"{sha}+dirty" if dirty else sha


def _param_value(value: Any) -> str:
    text = "null" if value is None else str(value)
    return text if len(text) <= MAX_PARAM_CHARS else text[: MAX_PARAM_CHARS - 3] + "..."


def numeric_metrics(metrics: Mapping[str, Any]) -> dict[str, float]:
    """Flatten nested metrics with ``/`` and keep the finite numbers (MLflow logs floats)."""
    return {
        name: float(value)
        for name, value in flatten(metrics, sep="/").items()
        if isinstance(value, int | float) and math.isfinite(value)
    }


def _open_experiment(uri: str, experiment: str) -> None:
    """Point MLflow at ``uri`` and select ``experiment``, creating both if needed.

    A new sqlite store is created (schema migrations) and the experiment inserted under a file
    lock, so parallel sweep jobs starting on a fresh ``mlflow.db`` do not race each other.
    """
    import mlflow

    mlflow.set_tracking_uri(uri)
    if uri.startswith("sqlite:///"):
        db = Path(uri.removeprefix("sqlite:///"))
        db.parent.mkdir(parents=True, exist_ok=True)
        with FileLock(f"{db}.lock"):
            mlflow.set_experiment(experiment)
    else:
        mlflow.set_experiment(experiment)


class StageRun:
    """Handle of the active MLflow run of one stage execution."""

    def __init__(self, run: Any) -> None:
        self._run = run

    @property
    def run_id(self) -> str:
        """MLflow's id of the run."""
        return str(self._run.info.run_id)

    def log_metrics(self, metrics: Mapping[str, Any], step: int | None = None) -> None:
        """Log the numeric leaves of ``metrics`` (nested keys joined with ``/``)."""
        import mlflow

        flat = numeric_metrics(metrics)
        if flat:
            mlflow.log_metrics(flat, step=step)


@contextlib.contextmanager
def stage_run(
    stage: str,
    params: Mapping[str, Any],
    profile: str,
    seed: int,
    uri: str | None = None,
    experiment: str = "heatfleet",
    root: str | Path | None = None,
) -> Iterator[StageRun]:
    """Open an MLflow run for one stage execution, logging flattened params and the tags.

    Args:
        stage: the stage name (tag ``stage``; run name ``<stage>-<profile>``).
        params: the composed config (logged flattened: ``heatmap.human_radius_m``).
        profile: the profile (tag ``profile``).
        seed: the seed (tag ``seed``).
        uri: configured tracking URI (see :func:`tracking_uri`).
        experiment: MLflow experiment name.
        root: repository root, for the default sqlite store and the git commit.
    """
    import mlflow

    _open_experiment(tracking_uri(uri, root), experiment)
    tags = {"stage": stage, "profile": profile, "git_commit": git_commit(root), "seed": str(seed)}
    with mlflow.start_run(run_name=f"{stage}-{profile}", tags=tags) as run:
        flat = {k: _param_value(v) for k, v in flatten(dict(params)).items()}
        items = sorted(flat.items())
        for i in range(0, len(items), 100):  # MLflow takes at most 100 params per batch
            mlflow.log_params(dict(items[i : i + 100]))
        yield StageRun(run)
