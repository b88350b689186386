"""Run one stage: validated params in, an MLflow run around the task, metrics.json out."""

from __future__ import annotations

import sys
import time
from pathlib import Path
from typing import Any

from heatfleet.config import HeatfleetConfig, load_params, validate
from heatfleet.errors import ConfigError, InputError
from heatfleet.io import write_json_atomic
from heatfleet.tasks import get_task, report_folder
from heatfleet.tracking import stage_run

DETAIL = "detail"
"""The key under which a task returns per-run or per-layout figures: they go to
``detail.json`` beside ``metrics.json``, which keeps the headline figures ``dvc exp show`` lists."""


def execute(stage: str, params: dict[str, Any], root: Path) -> dict[str, Any]:
    """Run ``stage`` on a composed config mapping under an MLflow run; write its metrics.

    Headline metrics go to ``<paths.reports>/<stage>/metrics.json`` (see :func:`report_folder`)
    and to MLflow under ``<stage>/…``, with ``<stage>/wall_s`` added; what the task returns under
    :data:`DETAIL` goes to ``detail.json`` beside it (not a DVC metric, not logged).
    """
    cfg: HeatfleetConfig = validate(params)
    task = get_task(stage)
    with stage_run(
        stage, params, cfg.profile_name, cfg.seed, cfg.tracking.uri, cfg.tracking.experiment, root
    ) as run:
        start = time.perf_counter()
        metrics = task(cfg, root)
        detail = metrics.pop(DETAIL, None)
        metrics["wall_s"] = round(time.perf_counter() - start, 3)
        run.log_metrics({stage: metrics})
    reports = root / cfg.paths.reports / report_folder(stage)
    if detail is not None:
        write_json_atomic(reports / "detail.json", detail)
    else:
        (reports / "detail.json").unlink(missing_ok=True)  # none left from an older version
    write_json_atomic(reports / "metrics.json", metrics)
    return metrics if detail is None else {**metrics, DETAIL: detail}


def main(stage: str, params_path: str = "params.yaml") -> None:
    """Entry point of ``pipeline/<stage>.py``: run from the repository root by DVC."""
    root = Path.cwd()
    try:
        params, _ = load_params(root / params_path)
        execute(stage, params, root)
    except (ConfigError, InputError) as exc:
        print(f"error: stage {stage}: {exc}", file=sys.stderr)
        raise SystemExit(2) from None
