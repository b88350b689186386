"""Tables of forecasting experiments from a Hydra multirun of the ``forecaster`` stage
(``python -m heatfleet.sweep -m stage=forecaster …``, README): each job folder holds
``reports/forecast/evaluation.json`` and Hydra's ``.hydra/config.yaml`` and
``overrides.yaml``, which label its rows."""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import yaml

from heatfleet.errors import InputError
from heatfleet.forecast import tables
from heatfleet.io import read_yaml_mapping


@dataclass(frozen=True)
class Job:
    """One finished sweep job."""

    folder: Path
    overrides: tuple[str, ...]
    forecast: dict[str, Any]
    results: dict[str, dict[str, dict[str, Any]]]

    @property
    def label(self) -> str:
        """Its overrides, or the job folder's name."""
        return " ".join(self.overrides) or self.folder.name


def collect_jobs(sweep_dir: str | Path) -> list[Job]:
    """Every job under ``sweep_dir`` with an evaluation (sorted by folder).

    Raises:
        InputError: naming the folder when it holds no finished forecaster job, or a job whose
            Hydra files are missing.
    """
    root = Path(sweep_dir)
    jobs = []
    for ev in sorted(root.rglob("reports/forecast/evaluation.json")):
        folder = ev.parents[2]
        hydra = folder / ".hydra"
        config = read_yaml_mapping(hydra / "config.yaml", "not a Hydra job folder")
        overrides_path = hydra / "overrides.yaml"
        if not overrides_path.is_file():
            raise InputError(overrides_path, "missing: not a Hydra job folder")
        overrides = yaml.safe_load(overrides_path.read_text()) or []
        if "forecast" not in config:
            raise InputError(hydra / "config.yaml", "has no forecast section")
        results = json.loads(ev.read_text())
        jobs.append(Job(folder, tuple(str(o) for o in overrides), config["forecast"], results))
    if not jobs:
        raise InputError(root, "no finished forecaster job (no reports/forecast/evaluation.json)")
    return jobs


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
        g = job.forecast["graph_layout"]
        groups = sorted(k for k in job.results if k.startswith(f"{g}/n"))
        if not groups:
            continue
        top = groups[-1]
        stgnn = job.results[top].get("stgnn")
        if stgnn is not None:
            by_features[tables.feature_key(job.forecast["features"])] = stgnn
        workers = job.forecast.get("workers")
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
