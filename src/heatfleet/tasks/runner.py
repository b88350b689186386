"""Run one stage: validated params in, an MLflow run around the task, metrics.json out."""

from __future__ import annotations

import logging
import time
from pathlib import Path
from typing import Any

from heatfleet.config import HeatfleetConfig, load_params, validate
from heatfleet.errors import ConfigError, InputError
from heatfleet.io import write_json_atomic
from heatfleet.tasks import get_task
from heatfleet.tracking import stage_run
from heatfleet.workspace import Workspace

logger = logging.getLogger(__name__)

DETAIL = "detail"
"""The key under which a task returns per-run or per-layout figures: they go to
``detail.json`` beside ``metrics.json``, which keeps the headline figures ``dvc exp show`` lists."""
REPORT_SUFFIXES = (".png", ".gif", ".md", ".json", ".csv")
"""The files of a stage's reports folder (figures and tables) logged as its run's artifacts."""
LOG_FORMAT = "%(asctime)s %(levelname)s %(name)s: %(message)s"
"""How a stage's command prints heatfleet's log records (on stderr)."""


def execute(stage: str, params: dict[str, Any], root: Path) -> dict[str, Any]:
    """Run ``stage`` on a composed config mapping under an MLflow run; write its metrics.

    Headline metrics go to ``<paths.reports>/<stage>/metrics.json`` (see
    :meth:`~heatfleet.workspace.Workspace.report`) and to MLflow under ``<stage>/…``, with
    ``<stage>/wall_s`` added; what the task returns under :data:`DETAIL` goes to
    ``detail.json`` beside it (not a DVC metric, not logged). Then the folder's figures and
    tables (:func:`report_files`) are logged as the run's artifacts.
    """
    cfg: HeatfleetConfig = validate(params)
    task = get_task(stage)
    reports = Workspace.of(cfg, root).report(stage)
    logger.info("stage %s: start (profile %s, seed %d)", stage, cfg.profile_name, cfg.seed)
    with stage_run(
        stage, params, cfg.profile_name, cfg.seed, cfg.tracking.uri, cfg.tracking.experiment, root
    ) as run:
        start = time.perf_counter()
        metrics = task(cfg, root)
        detail = metrics.pop(DETAIL, None)
        metrics["wall_s"] = round(time.perf_counter() - start, 3)
        run.log_metrics({stage: metrics})
        write_metrics(reports, metrics, detail)
        files = report_files(reports)
        run.log_files(reports, files)
    logger.info(
        "stage %s: done in %.1f s; %d report files logged to MLflow run %s",
        stage, metrics["wall_s"], len(files), run.run_id,
    )  # fmt: skip
    return metrics if detail is None else {**metrics, DETAIL: detail}


def write_metrics(reports: Path, metrics: dict[str, Any], detail: Any) -> None:
    """``metrics.json`` and, when the task returned any, ``detail.json`` in ``reports``."""
    if detail is not None:
        write_json_atomic(reports / "detail.json", detail)
    else:
        (reports / "detail.json").unlink(missing_ok=True)  # none left from an older version
    write_json_atomic(reports / "metrics.json", metrics)


def report_files(reports: Path) -> list[Path]:
    """The figures and tables under a stage's reports folder (:data:`REPORT_SUFFIXES`)."""
    return sorted(p for p in reports.rglob("*") if p.is_file() and p.suffix in REPORT_SUFFIXES)


def main(stage: str, params_path: str = "params.yaml") -> None:
    """Entry point of ``pipeline/<stage>.py``: run from the repository root by DVC."""
    handler = logging.StreamHandler()
    handler.setFormatter(logging.Formatter(LOG_FORMAT))
    package = logging.getLogger("heatfleet")
    package.addHandler(handler)
    package.setLevel(logging.INFO)
    root = Path.cwd()
    try:
        params, _ = load_params(root / params_path)
        execute(stage, params, root)
    except (ConfigError, InputError) as exc:
        logger.error("stage %s: %s", stage, exc)
        raise SystemExit(2) from None
