"""Tables of forecasting experiments from a Hydra multirun of the ``forecaster`` stage
(``python -m heatfleet.sweep -m stage=forecaster …``, README): each job folder holds
``reports/forecast/evaluation.json`` and Hydra's ``.hydra/config.yaml`` and
``overrides.yaml``, which label its rows."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from heatfleet import sweep_jobs
from heatfleet.forecast import tables
from heatfleet.sweep_jobs import Job


def collect_jobs(sweep_dir: str | Path) -> list[Job]:
    """Every forecaster job under ``sweep_dir`` (:func:`heatfleet.sweep_jobs.collect_jobs`),
    with its ``forecast`` config section.

    Raises:
        InputError: naming the folder when it holds no finished forecaster job, or a job whose
            Hydra files are missing.
    """
    return sweep_jobs.collect_jobs(sweep_dir, "forecast", "forecast", "forecaster")


def compare_tables(jobs: list[Job]) -> str:
    """Markdown: Tables 5 and 6 over the jobs' feature sets, Tables 2–3 over their worker
    counts, and every job's headline figures."""
    by_features: dict[tuple[str, ...], dict[str, Any]] = {}
    cnn_by_workers: dict[int, dict[str, Any]] = {}
    rows = [
        "| job | group | predictor | MSE | BA@0.10 | F2@0.15 |",
        "|---|---|---|---|---|---|",
    ]
    for job in jobs:
        g = job.section["graph_layout"]
        groups = sorted(k for k in job.results if k.startswith(f"{g}/n"))
        if not groups:
            continue
        top = groups[-1]
        stgnn = job.results[top].get("stgnn")
        if stgnn is not None:
            by_features[tables.feature_key(job.section["features"])] = stgnn
        workers = job.section.get("workers")
        if workers and len(workers) == 1 and "cnn" in job.results.get(f"{g}/n{workers[0]:03d}", {}):
            cnn_by_workers[int(workers[0])] = job.results[f"{g}/n{workers[0]:03d}"]["cnn"]
        for name, m in sorted(job.results[top].items()):
            rows.append(
                f"| {job.label} | {top} | {name} | {tables.fmt(m['mean_mse'])} | "
                f"{tables.fmt(m['by_threshold']['0.10']['mean_balanced_accuracy'])} | "
                f"{tables.fmt(m['by_threshold']['0.15']['mean_f2'])} |"
            )
    parts = ["# Forecasting experiments beside STAR's\n"]
    parts += [
        "STAR figures from STAR's simulations, ours from heatfleet's: different data.\n",
        "## Table 5: STGNN MSE by contextual features\n",
        tables.table5(by_features),
        "\n## Table 6: STGNN by contextual features, first 10 s\n",
        tables.table6(by_features),
    ]
    for w in (50, 100):
        parts += [
            f"\n## Table {2 if w == 50 else 3}: CNN trained and tested with {w} workers\n",
            tables.table23({"cnn": cnn_by_workers.get(w)}, w),
        ]
    parts += ["\n## Every job\n", "\n".join(rows)]
    return "\n".join(parts) + "\n"
