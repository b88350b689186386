"""Stage ``report``: ``reports/index.html`` over every stage's outputs (see
:mod:`heatfleet.report`), plus the data of the DVC plots declared in ``dvc.yaml``
(``reports/report/*.csv``: the RL validation curve and the fleet KPIs per follower)."""

from __future__ import annotations

import csv
import io
import json
import logging
from pathlib import Path
from typing import Any

from heatfleet.config import HeatfleetConfig
from heatfleet.errors import InputError
from heatfleet.io import write_text_atomic
from heatfleet.report import build_report
from heatfleet.tasks import STAGES
from heatfleet.workspace import Workspace, report_folder

logger = logging.getLogger(__name__)


def _csv(rows: list[dict[str, Any]], columns: list[str]) -> str:
    buf = io.StringIO()
    writer = csv.DictWriter(buf, fieldnames=columns, lineterminator="\n")
    writer.writeheader()
    writer.writerows(rows)
    return buf.getvalue()


def _json(path: Path, stage: str) -> Any:
    if not path.is_file():
        raise InputError(path, f"missing: run `dvc repro {stage}` first")
    return json.loads(path.read_text())


def run_report(cfg: HeatfleetConfig, root: Path) -> dict[str, Any]:
    """Write the page and the plot data; metrics: how many figures and tables it shows."""
    ws = Workspace.of(cfg, root)
    reports = ws.reports
    folders = [report_folder(s) for s in STAGES if s != "report"]
    page, shown = build_report(reports, root / "docs" / "BENCHMARKS.md", cfg.profile_name, folders)
    rl = _json(ws.report("rl") / "evaluation.json", "rl")
    curve = [
        {k: e[k] for k in ("step", "workers", "success", "exposure")}
        for e in rl["curriculum"]["evaluations"]
    ]
    fleet = _json(ws.report("fleet") / "evaluation.json", "fleet")["kpis"]
    kpis = [
        {"case": f"{layout}/{name}", "on_time_rate": k["on_time_rate"],
         "exposure_per_task": k["exposure_per_task"], "completed": k["completed"]}
        for layout, rows in fleet.items()
        for name, k in rows.items()
    ]  # fmt: skip
    out = ws.report("report")
    write_text_atomic(out / "rl_validation.csv", _csv(curve, list(curve[0]) if curve else []))
    write_text_atomic(out / "fleet_kpis.csv", _csv(kpis, list(kpis[0])))
    write_text_atomic(reports / "index.html", page)
    logger.info("report: %d figures and tables on %s", len(shown), reports / "index.html")
    return {"figures": len(shown), "gifs": sum(p.endswith(".gif") for p in shown)}
