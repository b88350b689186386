"""The ``fleet`` stage over a sweep's seeds and variants (``python -m heatfleet.sweep -m
stage=fleet seed=0,1,2 fleet.urgency.slack_s=60,120 …``): the seed draws the task stream, so a
variant's jobs are the same fleet, recording and followers on other task lists, and each row's
KPIs are given as mean ± sample standard deviation and range over them — what one task list
cannot tell apart (single tasks of priority 0 move its on-time rate by 0.05)."""

from __future__ import annotations

from collections import defaultdict
from collections.abc import Sequence
from pathlib import Path

from heatfleet import sweep_jobs
from heatfleet.errors import InputError
from heatfleet.followers import REFERENCE, Follower, fleet_labels
from heatfleet.sweep_jobs import Job, spread, spread_cell, variant

FIGURES = ("on_time_rate", "on_time_p0", "exposure_per_task", "exposure_vs_a", "completed")
"""The KPIs the table gives per row: on-time rate, overall and of priority 0; exposure per
delivered task, and relative to the shortest path's of the same job; tasks delivered."""

Stats = dict[str, dict[str, dict[str, dict[str, dict[str, float]]]]]
"""``{variant: {layout: {row: {figure: {"mean", "sd", "min", "max", "n"}}}}}``."""


def collect_jobs(*sweep_dirs: str | Path) -> list[Job]:
    """Every ``fleet`` job under each of ``sweep_dirs``, with its ``fleet`` config section."""
    return [j for d in sweep_dirs for j in sweep_jobs.collect_jobs(d, "fleet", "fleet", "fleet")]


def job_figures(job: Job, layout: str, row: str) -> dict[str, float]:
    """One job's :data:`FIGURES` of ``row`` on ``layout``.

    Raises:
        InputError: naming the job when it has no shortest-path row to relate exposure to.
    """
    kpis = job.results["kpis"][layout]
    if REFERENCE not in kpis:
        raise InputError(job.folder, f"{layout}: no {REFERENCE} row (fleet.compare must list it)")
    k, ref = kpis[row], kpis[REFERENCE]["exposure_per_task"]
    return {
        "on_time_rate": float(k["on_time_rate"]),
        "on_time_p0": float(k["by_priority"].get("0", float("nan"))),
        "exposure_per_task": float(k["exposure_per_task"]),
        "exposure_vs_a": float(k["exposure_per_task"]) / ref if ref > 0 else float("nan"),
        "completed": float(k["completed"]),
    }


def shared_overrides(jobs: Sequence[Job]) -> list[str]:
    """The overrides (but the seed and stage) every job has, when the jobs make several
    variants: left out of the variants' names."""
    names = [variant(j).split(" ") for j in jobs]
    if len({tuple(n) for n in names}) < 2:
        return []
    common = set.intersection(*(set(n) for n in names))
    return [o for o in names[0] if o in common]


def fleet_statistics(jobs: Sequence[Job]) -> Stats:
    """Each variant's :data:`FIGURES` per layout and row over its jobs (:data:`Stats`), the
    variants named by their overrides but the :func:`shared_overrides`."""
    shared = set(shared_overrides(jobs))
    by_variant: dict[str, list[Job]] = defaultdict(list)
    for job in jobs:
        own = [o for o in variant(job).split(" ") if o not in shared]
        by_variant[" ".join(own) or "default"].append(job)
    out: Stats = {}
    for name, group in by_variant.items():
        out[name] = {}
        for layout, rows in group[0].results["kpis"].items():
            figures = {row: [job_figures(j, layout, row) for j in group] for row in rows}
            out[name][layout] = {
                row: {k: spread([f[k] for f in fs]) for k in FIGURES} for row, fs in figures.items()
            }
    return out


def fleet_table(stats: Stats, urgent_follower: Follower, shared: Sequence[str] = ()) -> str:
    """Markdown: per variant and layout, every row's mean ± sd [min – max] over the seeds
    (``urgent_follower``: ``fleet.urgency.follower``, for the priority-aware rows' labels;
    ``shared``: the overrides of every job, named once at the top)."""
    labels = fleet_labels(urgent_follower)
    lines = ["# Fleet KPIs over task seeds", ""]
    if shared:
        lines += [f"Every job: `{' '.join(shared)}`.", ""]
    heads = " | ".join(FIGURES)
    for name, layouts in stats.items():
        for layout, rows in layouts.items():
            n = max(int(s["n"]) for r in rows.values() for s in r.values())
            lines += [f"## {name}: {layout} ({n} task seed{'s' if n != 1 else ''})", "",
                      f"| row | {heads} |", "|---|" + "---|" * len(FIGURES)]  # fmt: skip
            for row, figs in rows.items():
                cells = " | ".join(spread_cell(figs[k]) for k in FIGURES)
                lines.append(f"| {labels.get(row, row)} | {cells} |")
            lines.append("")
    lines.append(f"exposure_vs_a: exposure per task over the same job's {REFERENCE} row's.")
    return "\n".join(lines) + "\n"
