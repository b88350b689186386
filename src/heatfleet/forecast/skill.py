"""Skill over reference forecasts: how much a predictor improves, horizon by horizon, on the
occupancy prior (the layout's training average, :data:`PRIOR`), on persistence and on the
local-pattern table (:mod:`~heatfleet.forecast.pattern`).

MSE skill is ``1 - MSE / MSE_ref`` (1: perfect, 0: no better than the reference, negative:
worse); the classification gains are differences of balanced accuracy at threshold 0.10 and of
F2 at 0.15. A group's skills exist for every reference it evaluated.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from heatfleet.forecast.evaluate import LOCAL_PATTERN, PERSISTENCE
from heatfleet.forecast.tables import Metrics, fmt

PRIOR = "layout_average"
"""The occupancy prior: the layout's average occupancy over its training runs."""
REFERENCES = (PRIOR, PERSISTENCE, LOCAL_PATTERN)
"""What skill is measured against."""
SKILL_SECONDS = (1, 5, 10, 20, 40, 60)
"""Horizons the tables and the headline list."""
TARGET_SKILL_PRIOR = {1: 0.6, 10: 0.4, 40: 0.2}
"""The STGNN's acceptance targets of MSE skill over the prior, by horizon (seconds)."""

Skills = Mapping[str, Mapping[str, Mapping[str, list[float]]]]
"""One group's skills: ``{reference: {predictor: {"mse" | "ba_0.10" | "f2_0.15": [P]}}}``."""


def _per_horizon(m: Metrics) -> dict[str, np.ndarray]:
    by = m["by_threshold"]
    return {
        "mse": np.asarray(m["mse"], dtype=np.float64),
        "ba_0.10": np.asarray(by["0.10"]["balanced_accuracy"], dtype=np.float64),
        "f2_0.15": np.asarray(by["0.15"]["f2"], dtype=np.float64),
    }


def skill(m: Metrics, ref: Metrics) -> dict[str, list[float]]:
    """``{"mse": [P], "ba_0.10": [P], "f2_0.15": [P]}``: MSE skill and the gains of ``m`` over
    ``ref`` per horizon (NaN where the reference's MSE is 0)."""
    a, b = _per_horizon(m), _per_horizon(ref)
    with np.errstate(divide="ignore", invalid="ignore"):
        mse = np.where(b["mse"] > 0, 1.0 - a["mse"] / b["mse"], np.nan)
    return {
        "mse": mse.tolist(),
        "ba_0.10": (a["ba_0.10"] - b["ba_0.10"]).tolist(),
        "f2_0.15": (a["f2_0.15"] - b["f2_0.15"]).tolist(),
    }


def skills(
    results: Mapping[str, Mapping[str, Metrics]],
) -> dict[str, dict[str, dict[str, dict[str, list[float]]]]]:
    """``{group: {reference: {predictor: skill}}}`` of every predictor but the reference, for
    each reference a group evaluated."""
    out: dict[str, dict[str, dict[str, dict[str, list[float]]]]] = {}
    for group, by in results.items():
        for ref in REFERENCES:
            if ref in by:
                out.setdefault(group, {})[ref] = {
                    name: skill(m, by[ref]) for name, m in by.items() if name != ref
                }
    return out


def at_seconds(values: Sequence[float], seconds: Sequence[int] = SKILL_SECONDS) -> dict[str, float]:
    """``{"<s>s": value}`` at the listed horizons the series reaches."""
    return {f"{s}s": float(values[s - 1]) for s in seconds if s <= len(values)}


def headline(by_ref: Skills) -> dict[str, Any]:
    """Per predictor, the MSE skill over each reference at 1, 10 and 40 s (``metrics.json``)."""
    out: dict[str, dict[str, float]] = {}
    for ref, by in by_ref.items():
        for name, s in by.items():
            for k, v in at_seconds(s["mse"], (1, 10, 40)).items():
                out.setdefault(name, {})[f"vs_{ref}_{k}"] = v
    return out


def targets(by_ref: Skills, model: str) -> dict[str, Any]:
    """``model``'s MSE skill over the prior at the horizons of :data:`TARGET_SKILL_PRIOR`, each
    with its target and whether it is met (empty without the prior or the model)."""
    series = by_ref.get(PRIOR, {}).get(model)
    if series is None:
        return {}
    out: dict[str, Any] = {}
    for s, target in TARGET_SKILL_PRIOR.items():
        if s <= len(series["mse"]):
            value = float(series["mse"][s - 1])
            out[f"{s}s"] = {"value": value, "target": target, "met": bool(value >= target)}
    return out


def table(by_ref: Skills, group: str) -> str:
    """Markdown: per reference, every predictor's MSE skill at :data:`SKILL_SECONDS` and its
    mean BA@0.10 and F2@0.15 gains over the horizon."""
    lines = []
    for ref, by in by_ref.items():
        heads = [f"{s} s" for s in SKILL_SECONDS]
        lines += [
            f"{group}, against `{ref}`:",
            "",
            f"| predictor | {' | '.join(heads)} | BA@0.10 gain | F2@0.15 gain |",
            "|---|" + "---|" * (len(heads) + 2),
        ]
        for name, s in sorted(by.items()):
            cells = [fmt(v) for v in at_seconds(s["mse"]).values()]
            cells += [fmt(None)] * (len(heads) - len(cells))
            gains = [fmt(float(np.nanmean(s[k]))) for k in ("ba_0.10", "f2_0.15")]
            lines.append(f"| {name} | {' | '.join(cells)} | {' | '.join(gains)} |")
        lines.append("")
    return "\n".join(lines)
