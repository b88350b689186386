"""Fleet KPIs (STAR §5.1: tasks in due time, by priority) and their table."""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import asdict
from typing import TYPE_CHECKING, Any

import numpy as np

from heatfleet.fleet.sim import FleetResult
from heatfleet.followers import REFERENCE

if TYPE_CHECKING:
    import pandas as pd


def fleet_kpis(result: FleetResult) -> dict[str, Any]:
    """The KPIs of one fleet simulation.

    ``released``: tasks released before the end; ``completed``: of those, delivered;
    ``on_time_rate`` (overall and ``by_priority``, for every priority in the task list): of
    the released tasks due before the end,
    the share delivered by their due time (an undelivered task is late); ``mean_lateness_s``:
    over delivered tasks, seconds past due (0 when on time); ``mean_service_s``: release to
    delivery; ``distance_km``: every robot's driving, to tasks and back to the bays;
    ``occupied_s_per_task`` and ``exposure_per_task``: over delivered tasks, the driving legs'
    seconds in a worker-occupied cell and worker-seconds shared with the robot's cell;
    ``held_s``: robot-seconds held up by other robots; ``gave_way_s``: robot-seconds driving
    away from a robot with the right of way; ``diverted``: pickups given up for a more urgent
    task; ``sidesteps`` and ``stranded``.
    """
    released = [r for r in result.records if r.task.release_s < result.end_s]
    done = [(r, r.done_s) for r in released if r.done_s is not None]  # with the delivery second
    due = [r for r in released if r.task.due_s <= result.end_s]

    def on_time(rows: list) -> float:
        ok = [r for r in rows if r.done_s is not None and r.done_s <= r.task.due_s]
        return len(ok) / len(rows) if rows else float("nan")

    def mean(values: list[float]) -> float:
        return float(np.mean(values)) if values else float("nan")

    return {
        "released": len(released),
        "completed": len(done),
        "completion_rate": len(done) / len(released) if released else float("nan"),
        "on_time_rate": on_time(due),
        "by_priority": {
            str(p): on_time([r for r in due if r.task.priority == p])
            for p in sorted({r.task.priority for r in result.records})
        },
        "mean_lateness_s": mean([max(0.0, done_s - r.task.due_s) for r, done_s in done]),
        "mean_service_s": mean([done_s - r.task.release_s for r, done_s in done]),
        "distance_km": sum(r.path_m for r in result.robots) / 1000.0,
        "occupied_s_per_task": mean([r.occupied_s for r, _ in done]),
        "exposure_per_task": mean([r.exposure for r, _ in done]),
        "held_s": int(sum(r.held_total_s for r in result.robots)),
        "gave_way_s": int(sum(r.gave_way_s for r in result.robots)),
        "diverted": int(sum(r.diverted for r in result.robots)),
        "sidesteps": int(sum(r.sidesteps for r in result.robots)),
        "stranded": int(sum(r.mode == "stranded" for r in result.robots)),
        "charges": int(sum(r.charges for r in result.robots)),
        "min_battery_share": min(
            min(r.min_battery_s, r.battery_s) / r.capacity_s for r in result.robots
        ),
    }


def json_ready(kpis: Mapping[str, Any]) -> dict[str, Any]:
    """KPIs (nested) for strict JSON: floats to 4 decimals, NaN (a rate with nothing to count)
    to None."""

    def one(v: Any) -> Any:
        if isinstance(v, Mapping):
            return json_ready(v)
        if isinstance(v, float):
            return None if math.isnan(v) else round(v, 4)
        return v

    return {k: one(v) for k, v in kpis.items()}


def kpis_frame(kpis: Mapping[str, Mapping[str, Mapping[str, Any]]]) -> pd.DataFrame:
    """KPIs by layout and follower (``{layout: {follower: fleet_kpis(...)}}``, as the fleet
    stage's ``evaluation.json`` holds them) as one DataFrame indexed by ``(layout, follower)``,
    one column per KPI; the per-priority on-time rates become ``on_time_rate_p<k>`` (NaN where
    no task of that priority fell due)."""
    import pandas as pd

    rows = []
    for layout, by in kpis.items():
        for follower, k in by.items():
            flat = {name: v for name, v in k.items() if not isinstance(v, Mapping)}
            for prio, rate in (k.get("by_priority") or {}).items():
                flat[f"on_time_rate_p{prio}"] = math.nan if rate is None else rate
            rows.append({"layout": layout, "follower": follower, **flat})
    return pd.DataFrame(rows).set_index(["layout", "follower"])


def task_rows(result: FleetResult) -> list[dict[str, Any]]:
    """Every task's record as a flat dict (the task's columns, then what became of it)."""
    return [
        {**asdict(rec.task), **{k: v for k, v in asdict(rec).items() if k != "task"}}
        for rec in result.records
    ]


def markdown(kpis: Mapping[str, Mapping[str, Mapping[str, Any]]], labels: Mapping[str, str]) -> str:
    """One table per layout: a row per follower (``labels``: their names), the KPIs as
    columns, on-time rates per priority included, and the exposure per task relative to the
    shortest path's (:data:`~heatfleet.followers.REFERENCE`) where that row is there."""
    lines = [
        "# Fleet KPIs: the RL path follower against the planning baselines",
        "",
        "The same recorded run, task list and fleet for every follower. On time: of the tasks "
        "due within the run, the share delivered by their due time (undelivered: late). "
        "Occupied and exposure per delivered task: its driving legs' seconds in a cell with a "
        "worker, and worker-seconds shared with the robot's cell. Held: robot-seconds held up "
        "by other robots; gave way: driving away from a robot with the right of way.",
        "",
    ]
    for layout, rows in kpis.items():
        first = next(iter(rows.values()))
        prios = list(first["by_priority"])
        ref = rows.get(REFERENCE) or {}
        ref_exposure = ref.get("exposure_per_task") or math.nan
        lines += [
            f"## {layout} ({first['released']} tasks released)",
            "",
            "| follower | completed | on time | "
            + " | ".join(f"on time p{p}" for p in prios)
            + " | lateness (s) | service (s) | km | occupied s/task | exposure/task "
            "| exposure vs (a) | held (s) | gave way (s) | sidesteps | stranded |",
            "|---" * (13 + len(prios)) + "|",
        ]
        for name, k in rows.items():
            per = " | ".join(_rate(k["by_priority"][p]) for p in prios)
            lines.append(
                f"| {labels.get(name, name)} | {k['completed']} | {_rate(k['on_time_rate'])} | "
                f"{per} | {k['mean_lateness_s']:.1f} | {k['mean_service_s']:.1f} | "
                f"{k['distance_km']:.2f} | {k['occupied_s_per_task']:.2f} | "
                f"{k['exposure_per_task']:.2f} | {_rate(k['exposure_per_task'] / ref_exposure)} | "
                f"{k['held_s']} | {k['gave_way_s']} | {k['sidesteps']} | {k['stranded']} |"
            )
        lines.append("")
    return "\n".join(lines)


def _rate(v: float) -> str:
    return "n/a" if math.isnan(v) else f"{v:.3f}"
