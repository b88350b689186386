"""MLflow tracking: one run per stage execution, with flattened params, standard tags, metrics,
the stage's figures and tables as artifacts, and its trained models as MLflow models.

The tracking URI is ``$MLFLOW_TRACKING_URI`` when set, else the config's ``tracking.uri``, else
``sqlite:///<repo root>/mlflow.db`` (MLflow's file store is deprecated). An experiment created in
a sqlite store keeps its artifacts beside the database, in ``mlruns/<experiment>/``. Every run
carries the tags ``stage``, ``profile``, ``git_commit`` and ``seed``, and under ``dvc exp run``
also ``dvc_exp`` (the experiment's name) and ``dvc_exp_baseline`` (the commit it starts from);
open the UI with ``mlflow ui --backend-store-uri sqlite:///mlflow.db``.
"""

from __future__ import annotations

import contextlib
import math
import os
import re
import subprocess
import time
import warnings
from collections.abc import Iterator, Mapping, Sequence
from importlib.metadata import PackageNotFoundError, version
from pathlib import Path
from typing import Any

from filelock import FileLock

from heatfleet.config import flatten

MAX_PARAM_CHARS = 6000
"""MLflow's limit on the length of one param value."""
DVC_TAGS = {"dvc_exp": "DVC_EXP_NAME", "dvc_exp_baseline": "DVC_EXP_BASELINE_REV"}
"""Tags from the environment ``dvc exp run`` gives a stage's command (tag: variable)."""
STAGE_TAGS = ("stage", "profile", "git_commit", "seed")
"""The tags of every stage run (:func:`stage_run`), besides the :data:`DVC_TAGS`."""
RUN_TAGS = (*STAGE_TAGS, *DVC_TAGS)
"""The tags a model run copies from its stage run."""
MODEL_NAME = "model"
"""The name of a run's logged MLflow model (``runs:/<run id>/model``)."""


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


def dvc_tags() -> dict[str, str]:
    """The DVC experiment's tags (see :data:`DVC_TAGS`) when ``dvc exp run`` runs the stage."""
    return {tag: os.environ[var] for tag, var in DVC_TAGS.items() if os.environ.get(var)}


def _open_experiment(uri: str, experiment: str) -> None:
    """Point MLflow at ``uri`` and select ``experiment``, creating both if needed.

    A new sqlite store is created (schema migrations) and the experiment inserted under a file
    lock, so parallel sweep jobs starting on a fresh ``mlflow.db`` do not race each other; its
    artifacts go to ``mlruns/<experiment>/`` beside the database (not below the working
    directory, MLflow's default).
    """
    import mlflow

    mlflow.set_tracking_uri(uri)
    if uri.startswith("sqlite:///"):
        db = Path(uri.removeprefix("sqlite:///"))
        db.parent.mkdir(parents=True, exist_ok=True)
        with FileLock(f"{db}.lock"):
            if mlflow.get_experiment_by_name(experiment) is None:
                folder = re.sub(r"[^A-Za-z0-9_.-]", "_", experiment)
                mlflow.create_experiment(experiment, str(db.parent.resolve() / "mlruns" / folder))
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

    def log_files(self, folder: Path, files: Sequence[Path]) -> None:
        """Log ``files`` (under ``folder``) as artifacts at their paths relative to ``folder``."""
        import mlflow

        for path in files:
            parent = path.relative_to(folder).parent
            mlflow.log_artifact(str(path), None if parent == Path() else parent.as_posix())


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
    values = (stage, profile, git_commit(root), str(seed))
    tags = {**dict(zip(STAGE_TAGS, values, strict=True)), **dvc_tags()}
    with mlflow.start_run(run_name=f"{stage}-{profile}", tags=tags) as run:
        flat = {k: _param_value(v) for k, v in flatten(dict(params)).items()}
        items = sorted(flat.items())
        for i in range(0, len(items), 100):  # MLflow takes at most 100 params per batch
            mlflow.log_params(dict(items[i : i + 100]))
        yield StageRun(run)


@contextlib.contextmanager
def model_run(name: str, params: Mapping[str, Any]) -> Iterator[Any]:
    """A nested MLflow run for one trained model under the active stage run, handed out as
    Lightning's ``MLFlowLogger`` (training curves, hyperparameters); the stage's tags are copied
    so the model runs filter and compare like the stage runs in the MLflow UI."""
    import mlflow
    from lightning.pytorch.loggers import MLFlowLogger

    parent = mlflow.active_run()
    if parent is None:
        raise RuntimeError("model_run needs an active stage run (see stage_run)")
    tags = {k: v for k, v in mlflow.get_run(parent.info.run_id).data.tags.items() if k in RUN_TAGS}
    with mlflow.start_run(run_name=name, nested=True, tags={**tags, "model": name}) as run:
        logger = MLFlowLogger(tracking_uri=mlflow.get_tracking_uri(), run_id=run.info.run_id)
        logger.log_hyperparams(dict(params))
        yield logger


def log_run_metrics(run_id: str, metrics: Mapping[str, Any]) -> None:
    """Log the numeric leaves of ``metrics`` to a run (also one that has ended)."""
    from mlflow.entities import Metric
    from mlflow.tracking import MlflowClient

    stamp = int(time.time() * 1000)
    rows = [Metric(k, v, stamp, 0) for k, v in numeric_metrics(metrics).items()]
    client = MlflowClient()
    for i in range(0, len(rows), 1000):  # MLflow takes at most 1000 metrics per batch
        client.log_batch(run_id, metrics=rows[i : i + 1000])


def requirements(*distributions: str) -> list[str]:
    """``name==version`` of each installed distribution (a logged model's pip requirements,
    given rather than inferred: MLflow's inference loads the model in a subprocess)."""
    out = []
    for name in distributions:
        try:
            out.append(f"{name}=={version(name)}")
        except PackageNotFoundError:
            out.append(name)
    return out


def log_pyfunc_model(
    run_id: str,
    loader_module: str,
    data_path: Path,
    signature: Any,
    pip_requirements: Sequence[str],
) -> str:
    """Log ``data_path`` as the MLflow pyfunc model :data:`MODEL_NAME` of run ``run_id``
    (reopened when it has ended), loaded by ``loader_module._load_pyfunc(data_path)``; returns
    the model's URI (``mlflow.pyfunc.load_model`` takes it).

    Args:
        run_id: the run (a model run of :func:`model_run`).
        loader_module: an importable module defining ``_load_pyfunc``.
        data_path: a file or folder copied into the model.
        signature: the ``mlflow.models.ModelSignature`` of its ``predict``.
        pip_requirements: what serving it needs (see :func:`requirements`).
    """
    import mlflow

    with (
        mlflow.start_run(run_id=run_id, nested=mlflow.active_run() is not None),
        warnings.catch_warnings(),
    ):
        # the signature says what it takes; an example would be predicted on (and stored)
        warnings.filterwarnings("ignore", ".*An input example was not provided")
        info = mlflow.pyfunc.log_model(
            name=MODEL_NAME,
            loader_module=loader_module,
            data_path=str(data_path),
            signature=signature,
            pip_requirements=list(pip_requirements),
        )
    return str(info.model_uri)
