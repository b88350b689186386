"""The forecaster stage's figures of merit from the evaluation: per group and predictor the
headline numbers, the acceptance targets, and whether the learned models beat persistence."""

from __future__ import annotations

from typing import Any

import numpy as np

from heatfleet.config import ForecastConfig
from heatfleet.forecast import skill
from heatfleet.forecast.evaluate import BASELINE_PREDICTORS, CALIBRATED, CELLS_SEP, PERSISTENCE
from heatfleet.forecast.groups import OUT_OF_RANGE
from heatfleet.forecast.skill import PRIOR

SUMMARY_SECONDS = (1, 5, 10, 20, 40, 60)
"""Horizons whose MSE the summary lists."""

HEADLINE = ("ba_0.10", "f2_0.15", "mse", "ece")
"""The summary figures of every predictor in ``metrics.json`` (all of them: ``detail.json``)."""

TARGET_BA_010 = 0.88
"""The acceptance target of the STGNN's balanced accuracy at threshold 0.10 on the STAR factory
with 100 workers (:func:`targets`)."""

TARGET_F2_015 = 0.75
"""The acceptance target of the STGNN's F2 score at threshold 0.15, on the same group."""

TARGET_1S_AT_050 = {"recall": 0.85, "precision": 0.65}
"""STAR Table 2's quality one second ahead, at threshold 0.5: the STGNN's targets there."""


def is_window_group(group: str) -> bool:
    """Whether ``group`` is a group of windows (not a cell subgroup ``<group>/at_<cells>``)."""
    return CELLS_SEP not in group


def is_learned(name: str) -> bool:
    """Whether predictor ``name`` is a learned model's raw beliefs (not a baseline, not a
    calibrated twin)."""
    return name not in BASELINE_PREDICTORS and not name.endswith(CALIBRATED)


def summarise(results: dict[str, dict[str, dict[str, Any]]]) -> dict[str, Any]:
    """The headline numbers per group and predictor (``ece``: the mean expected calibration
    error over the horizon, in window groups)."""
    out: dict[str, Any] = {}
    for group, by in results.items():
        out[group] = {}
        for name, m in by.items():
            p = len(m["mse"])
            out[group][name] = {
                "mse": m["mean_mse"],
                "ba_0.10": m["by_threshold"]["0.10"]["mean_balanced_accuracy"],
                "f2_0.15": m["by_threshold"]["0.15"]["mean_f2"],
                "recall_0.10": m["by_threshold"]["0.10"]["mean_recall"],
                "precision_0.10": m["by_threshold"]["0.10"]["mean_precision"],
                "mse_at_s": {str(s): m["mse"][s - 1] for s in SUMMARY_SECONDS if s <= p},
                "ece": m["calibration"]["mean_ece"] if "calibration" in m else None,
            }
    return out


def beats_persistence(m: dict[str, Any], persistence: dict[str, Any], from_s: int = 5) -> bool:
    """Whether a model's MSE is below persistence's (or another reference's) at every horizon
    from ``from_s`` on."""
    a, b = np.asarray(m["mse"]), np.asarray(persistence["mse"])
    return bool(np.all(a[from_s - 1 :] < b[from_s - 1 :]))


def targets(results: dict[str, dict[str, dict[str, Any]]], f: ForecastConfig) -> dict[str, Any]:
    """The acceptance figures, measured: the STGNN's balanced accuracy and F2 on the graph
    layout with the most workers (against :data:`TARGET_BA_010`, :data:`TARGET_F2_015`) and its
    MSE skill over the occupancy prior there (:func:`heatfleet.forecast.skill.targets`), and per
    learned model the share of evaluated groups in which it beats persistence from 5 s on (per
    group: :func:`beats_persistence_by_group`)."""
    out: dict[str, Any] = {}
    group = headline_group(results, f.graph_layout)
    if group.startswith(f"{f.graph_layout}/n"):
        stgnn = results[group].get("stgnn")
        if stgnn is not None:
            ba = stgnn["by_threshold"]["0.10"]["mean_balanced_accuracy"]
            f2 = stgnn["by_threshold"]["0.15"]["mean_f2"]
            out["stgnn_group"] = group
            out["stgnn_ba_0.10"] = {
                "value": ba,
                "target": TARGET_BA_010,
                "met": ba >= TARGET_BA_010,
            }
            out["stgnn_f2_0.15"] = {
                "value": f2,
                "target": TARGET_F2_015,
                "met": f2 >= TARGET_F2_015,
            }
            by_ref = skill.skills({group: results[group]}).get(group, {})
            out["stgnn_skill_vs_prior"] = skill.targets(by_ref, "stgnn")
            out["stgnn_1s_at_0.50"] = one_second_targets(stgnn)
        out["beat_references_from_5s"] = beat_references(results[group])
    if OUT_OF_RANGE in results:
        out["out_of_range_vs_history_mean"] = beats_history_mean(results[OUT_OF_RANGE])
    beats = beats_persistence_by_group(results)
    out["beats_persistence_from_5s"] = {
        name: round(float(np.mean(list(by.values()))), 4) for name, by in beats.items()
    }
    return out


def beats_history_mean(by: dict[str, dict[str, Any]]) -> dict[str, Any]:
    """Per learned model of one group, whether its mean MSE is below the history mean's and its
    BA@0.10 above it, and ``any``: whether some model beats it on both."""
    ref = by.get("history_mean")
    if ref is None:
        return {}
    out: dict[str, Any] = {}
    for name, m in sorted(by.items()):
        if is_learned(name):
            out[name] = {
                "mse": bool(m["mean_mse"] < ref["mean_mse"]),
                "ba_0.10": bool(_ba(m) > _ba(ref)),
            }
    out["any"] = bool(any(v["mse"] and v["ba_0.10"] for v in out.values()))
    return out


def _ba(m: dict[str, Any]) -> float:
    return float(m["by_threshold"]["0.10"]["mean_balanced_accuracy"])


def one_second_targets(m: dict[str, Any]) -> dict[str, Any]:
    """Recall and precision 1 s ahead at threshold 0.5 against :data:`TARGET_1S_AT_050`."""
    at = m["by_threshold"]["0.50"]
    out: dict[str, Any] = {}
    for k, target in TARGET_1S_AT_050.items():
        value = float(at[k][0])
        out[k] = {"value": value, "target": target, "met": bool(value >= target)}
    return out


def beat_references(by: dict[str, dict[str, Any]], from_s: int = 5) -> dict[str, Any]:
    """Per learned model of one group, whether its MSE is below the prior's and persistence's
    at every horizon from ``from_s`` on (:func:`beats_persistence`), and ``all``: whether every
    one does."""
    out: dict[str, Any] = {}
    refs = [r for r in (PRIOR, PERSISTENCE) if r in by]
    for name, m in sorted(by.items()):
        if is_learned(name):
            out[name] = {r: beats_persistence(m, by[r], from_s) for r in refs}
    out["all"] = bool(all(all(v.values()) for v in out.values()))
    return out


def beats_persistence_by_group(
    results: dict[str, dict[str, dict[str, Any]]],
) -> dict[str, dict[str, bool]]:
    """For every learned model and window group with persistence: whether it beats persistence
    from 5 s on (:func:`beats_persistence`)."""
    beats: dict[str, dict[str, bool]] = {}
    for group, by in results.items():
        if PERSISTENCE not in by or not is_window_group(group):
            continue
        for name, m in by.items():
            if is_learned(name):
                beats.setdefault(name, {})[group] = beats_persistence(m, by[PERSISTENCE])
    return beats


def headline_group(summary: dict[str, Any], graph_layout: str) -> str:
    """The group the headline metrics show: the graph layout's window group with the most
    workers (else the first group)."""
    mine = sorted(g for g in summary if g.startswith(f"{graph_layout}/n") and is_window_group(g))
    return mine[-1] if mine else next(iter(summary), "")
