"""The forecaster stage's report: ``tables.md`` (skill, STAR's Tables 1–6 beside ours, where
forecasting is hard, calibration, transfer and zero-shot) and its figures."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from heatfleet.config import ForecastConfig
from heatfleet.forecast import figures, skill, tables
from heatfleet.forecast.calibration import CURVE_SECONDS
from heatfleet.forecast.data import LayoutSet
from heatfleet.forecast.evaluate import (
    BASELINE_PREDICTORS,
    CALIBRATED,
    CELLS_SEP,
    LOCAL_PATTERN,
    PERSISTENCE,
)
from heatfleet.forecast.groups import OUT_OF_RANGE
from heatfleet.forecast.models import STGNNForecaster, scores
from heatfleet.forecast.results import headline_group, is_learned, is_window_group
from heatfleet.forecast.train import Fitted
from heatfleet.heatmap.parquet import OBJECTS_FILE, read_objects
from heatfleet.io import write_text_atomic
from heatfleet.workspace import Workspace


def write_tables(
    results: dict[str, dict[str, dict[str, Any]]],
    skills: dict[str, Any],
    f: ForecastConfig,
    test_seeds: Sequence[int],
    out: Path,
) -> None:
    """``tables.md``: the skill over the occupancy prior, persistence and the local pattern,
    STAR's Tables 1–6 beside ours, where forecasting is hard, calibration, then the transfer,
    out-of-range and zero-shot tables."""
    g = f.graph_layout
    headline = headline_group(results, g)
    parts = [
        "# Forecasting results beside STAR's\n",
        "STAR figures come from STAR's simulations, ours from heatfleet's (different data, "
        f"different simulator). Ours: test runs (seeds {list(test_seeds)}) of layout `{g}`, "
        "never seen in training; metrics exclude cells never occupied in training (STAR "
        f"§4.3.3). Horizon {f.p} s.\n",
        "## Skill over the occupancy prior, persistence and the local pattern\n",
        "MSE skill 1 − MSE/MSE_ref per horizon (0: no better than the reference), and the mean "
        "gains of BA@0.10 and F2@0.15 over the horizon. `layout_average` is the occupancy "
        "prior (the layout's training average; held-out layouts have none); `local_pattern` "
        "looks a cell's future up from its 3×3 neighbourhood's last two frames and its prior "
        "(counted in the training runs, no learning: the strongest simple reference a second "
        "ahead).\n",
        *(skill.table(skills[grp], grp) for grp in (headline, "held_out") if grp in skills),
        *_star_tables(results, f),
        *_hard_and_calibration(results, skills, headline),
        *_beyond_training(results),
    ]
    write_text_atomic(out, "\n".join(parts) + "\n")


def _star_tables(results: dict[str, dict[str, dict[str, Any]]], f: ForecastConfig) -> list[str]:
    """STAR's Tables 1–6 beside ours (the graph layout's per-worker groups)."""
    g = f.graph_layout

    def get(group: str, name: str) -> dict[str, Any] | None:
        return results.get(group, {}).get(name)

    def cnn_schemes(group: str) -> dict[str, dict[str, Any] | None]:
        return {scheme: get(group, name) for scheme, name in CNN_SCHEMES.items()}

    feats = tables.feature_key(f.features)
    return [
        "## Table 1: CNN, all horizons, per threshold\n",
        "Ours in two schemes: `rollout` (STAR's: a one-step CNN rolled out over the horizon on "
        "its own beliefs, model `cnn_rollout`) and `direct` (one multi-horizon head, `cnn`); "
        f"means over all {f.p} s.\n",
        tables.table1({w: cnn_schemes(f"{g}/n{w:03d}") for w in (50, 100)}),
        f"\n## Table 2: CNN per horizon, 50 workers (threshold {tables.TABLE23_THRESHOLD})\n",
        tables.table23(cnn_schemes(f"{g}/n050"), 50),
        f"\n## Table 3: CNN per horizon, 100 workers (threshold {tables.TABLE23_THRESHOLD})\n",
        tables.table23(cnn_schemes(f"{g}/n100"), 100),
        "\n## Table 4: STGNN, learnable against unweighted edges (100 workers)\n",
        tables.table4(get(f"{g}/n100", "stgnn"), get(f"{g}/n100", "stgnn_unweighted")),
        "\n## Table 5: STGNN by contextual features (this run's feature set only; the factorial "
        "is `heatfleet forecast compare` over the sweep in the README)\n",
        tables.table5({feats: m} if (m := get(f"{g}/n100", "stgnn")) else {}),
        "\n## Table 6: STGNN by contextual features, first 10 s\n",
        tables.table6({feats: m} if (m := get(f"{g}/n100", "stgnn")) else {}),
    ]


def _hard_and_calibration(
    results: dict[str, dict[str, dict[str, Any]]], skills: dict[str, Any], headline: str
) -> list[str]:
    """The tables of hard places (:func:`places_table`) and of calibration."""
    return [
        "\n## Where forecasting is hard: cells near stations, doors, aisle crossings; by density\n",
        "MSE skill over the occupancy prior at 1, 10 and 40 s on the cells of each subgroup "
        "(`at_station`, `at_door`, `at_crossing`: static places; `at_quiet`, `at_near_one`, "
        "`at_crowded`: workers within 2 m in the last history frame, per window), and the "
        "prior's own MSE "
        "there (how much there is to predict).\n",
        *(places_table(results, skills, grp) for grp in (headline, "held_out") if grp in results),
        "\n## Calibration (expected calibration error, test runs)\n",
        "ECE: count-weighted mean |mean belief − observed frequency| over 20 belief bins (exact "
        "zeros in a bin of their own). `_calibrated`: the model's beliefs through its isotonic "
        "map fitted on the graph layout's validation runs (stored in its checkpoint).\n",
        *(
            calibration_table(results[grp], grp)
            for grp in (headline, "held_out", "real")
            if grp in results
        ),
    ]


def _beyond_training(results: dict[str, dict[str, dict[str, Any]]]) -> list[str]:
    """Held-out layouts, out-of-range behaviour, real scenes, and every group."""
    return [
        "\n## Held-out layouts (never seen in training)\n",
        "`stgnn` runs there with the mean of its learned weights on every edge (its per-edge "
        "weights exist only on its own layout's graph); nodes and metrics are the reachable "
        "cells.\n",
        overview(results, ["held_out"]),
        "\n## Behaviour outside the training ranges (`sim.out_of_range`)\n",
        "Runs of the seen layouts whose workers' behaviour (speeds, work and coffee times, "
        "arrivals, ORCA and queueing parameters) was drawn outside the ranges of every "
        "training run (`sim.randomize`); no stage trains or selects on them.\n",
        overview(results, sorted(g for g in results if g.startswith(OUT_OF_RANGE))),
        "\n## Real scenes, zero-shot (ETH/UCY, trained on simulated factories only)\n",
        "Occupancy coarsened exactly to the training cell size; no contextual features.\n",
        overview(results, sorted(g for g in results if g.startswith("real"))),
        "\n## Every model and baseline, per evaluation group\n",
        overview(results),
    ]


PLACE_SECONDS = (1, 10, 40)
"""The horizons of the table of hard places."""


def places_table(
    results: dict[str, dict[str, dict[str, Any]]], skills: dict[str, Any], group: str
) -> str:
    """Markdown: per cell subgroup of ``group`` (and the whole group), every learned model's
    MSE skill over the prior at :data:`PLACE_SECONDS` and the prior's MSE there."""
    subgroups = [group, *sorted(g for g in results if g.startswith(group + CELLS_SEP))]
    heads = " | ".join(f"{s} s" for s in PLACE_SECONDS)
    lines = [
        f"{group}:",
        "",
        f"| cells | predictor | skill over the prior: {heads} | prior MSE: {heads} |",
        "|---|---|" + "---|" * 2 * len(PLACE_SECONDS),
    ]
    for sub in subgroups:
        prior = results[sub].get(skill.PRIOR)
        if prior is None:
            continue
        mse = " | ".join(tables.fmt(v, 4) for v in _at(prior["mse"]))
        cells = sub.split(CELLS_SEP)[1] if CELLS_SEP in sub else "all"
        for name, by in sorted(skills.get(sub, {}).get(skill.PRIOR, {}).items()):
            if is_learned(name) or name in ("history_mean", LOCAL_PATTERN):
                row = " | ".join(tables.fmt(v) for v in _at(by["mse"]))
                lines.append(f"| {cells} | {name} | {row} | {mse} |")
    return "\n".join(lines) + "\n"


def _at(values: Sequence[float]) -> list[float | None]:
    """``values`` at :data:`PLACE_SECONDS` (None past the horizon)."""
    return [values[s - 1] if s <= len(values) else None for s in PLACE_SECONDS]


def calibration_table(by: dict[str, dict[str, Any]], group: str) -> str:
    """Markdown: per learned model of one group, its ECE (mean over the horizon and at
    :data:`~heatfleet.forecast.calibration.CURVE_SECONDS`), MSE and BA@0.10, raw and through
    its calibration map."""
    heads = " | ".join(f"ECE at {s} s" for s in CURVE_SECONDS)
    lines = [
        f"{group}:",
        "",
        f"| predictor | mean ECE | {heads} | MSE | BA@0.10 |",
        "|---|---|" + "---|" * (len(CURVE_SECONDS) + 2),
    ]
    for name, m in sorted(by.items()):
        if "calibration" not in m or not (is_learned(name) or name.endswith(CALIBRATED)):
            continue
        c = m["calibration"]
        at = [tables.fmt(c["ece"][s - 1] if s <= len(c["ece"]) else None, 4) for s in CURVE_SECONDS]
        lines.append(
            f"| {name} | {tables.fmt(c['mean_ece'], 4)} | {' | '.join(at)} | "
            f"{tables.fmt(m['mean_mse'], 4)} | "
            f"{tables.fmt(m['by_threshold']['0.10']['mean_balanced_accuracy'])} |"
        )
    return "\n".join(lines) + "\n"


def overview(results: dict[str, dict[str, dict[str, Any]]], groups: Sequence[str] = ()) -> str:
    """Mean MSE, MSE at 5 and 20 s, BA@0.10 and F2@0.15 of every predictor (calibrated twins
    aside) in ``groups`` (default: every window group)."""
    lines = [
        "| group | predictor | MSE | MSE at 5 s | MSE at 20 s | BA@0.10 | F2@0.15 |",
        "|---|---|---|---|---|---|---|",
    ]
    for group in groups or sorted(g for g in results if is_window_group(g)):
        for name, m in sorted(results.get(group, {}).items()):
            if name.endswith(CALIBRATED):
                continue
            at = [m["mse"][s - 1] if s <= len(m["mse"]) else None for s in (5, 20)]
            lines.append(
                f"| {group} | {name} | {tables.fmt(m['mean_mse'])} | {tables.fmt(at[0])} | "
                f"{tables.fmt(at[1])} | "
                f"{tables.fmt(m['by_threshold']['0.10']['mean_balanced_accuracy'])} | "
                f"{tables.fmt(m['by_threshold']['0.15']['mean_f2'])} |"
            )
    return "\n".join(lines)


CNN_SCHEMES = {"rollout": "cnn_rollout", "direct": "cnn"}
"""The models Tables 1–3 show, by CNN scheme."""

MAIN_MODELS = ("stgnn", "stgnn_transfer", "cnn")
"""The model Figures 23–25 show: the first of these that was trained."""


def draw(
    results: dict[str, dict[str, dict[str, Any]]],
    fitted: dict[str, Fitted],
    layouts: Sequence[LayoutSet],
    f: ForecastConfig,
    ws: Workspace,
    fig: Path,
) -> None:
    """STAR's Figures 22–25 and MSE over the horizon per group (the static objects drawn from
    the graph layout's folder in ``ws``)."""
    graph_ls = next((ls for ls in layouts if ls.key == f.graph_layout), None)
    if graph_ls is not None:
        draw_edge_weights(fitted, graph_ls, fig)
    draw_horizons(results, fig)
    groups = sorted((g for g in results if g.startswith(f"{f.graph_layout}/n")), reverse=True)
    main = next((n for n in MAIN_MODELS if n in fitted), None)
    if not groups or main is None:
        return
    assert graph_ls is not None  # groups of the graph layout exist, so it does
    draw_balanced_accuracy(results[groups[0]], main, groups[0], fig)
    draw_forecast(fitted[main], graph_ls, ws.layout(graph_ls.key) / OBJECTS_FILE, fig)


def draw_edge_weights(fitted: dict[str, Fitted], graph_ls: LayoutSet, fig: Path) -> None:
    """Figure 22: the learned edge weights of the STGNNs that have any on the graph layout."""
    for name in ("stgnn", "stgnn_transfer"):
        fm = fitted.get(name)
        if fm is None or fm.spec.get("edge_mode") in (None, "none"):
            continue
        assert isinstance(fm.model, STGNNForecaster)  # edge modes are the STGNN's
        w = fm.model.edges(graph_ls.tensors()).detach().numpy()
        figures.plot_edge_weights(
            w, fig / f"fig22_edge_weights_{name}.png", f"{name}: edge weights on {graph_ls.key}"
        )


def draw_horizons(results: dict[str, dict[str, dict[str, Any]]], fig: Path) -> None:
    """Every group's MSE over the horizon, baselines dashed (``mse_<group>.png``)."""
    for group, by in sorted(results.items()):
        if CELLS_SEP in group:
            continue  # the cell subgroups are in the skill figures and tables
        slug = group.replace("/", "_").replace(":", "_")
        figures.plot_over_horizon(
            figures.horizon_series(by, "mse"),
            fig / f"mse_{slug}.png",
            "MSE",
            f"{group}: MSE over the horizon",
            dashed=BASELINE_PREDICTORS,
        )


def draw_skill(skills: dict[str, Any], groups: Sequence[str], fig: Path) -> None:
    """MSE skill over each reference across the horizon, per group of ``groups`` evaluated
    (``skill_<reference>_<group>.png``)."""
    for group in groups:
        for ref, by in skills.get(group, {}).items():
            slug = group.replace("/", "_").replace(":", "_")
            figures.plot_over_horizon(
                {name: s["mse"] for name, s in sorted(by.items())},
                fig / f"skill_{ref}_{slug}.png",
                f"MSE skill over {ref} (1 − MSE/MSE_ref)",
                f"{group}: skill over {ref}",
                dashed=BASELINE_PREDICTORS,
            )


def draw_reliability(by: dict[str, dict[str, Any]], group: str, fig: Path) -> None:
    """Reliability diagrams of every learned model of one group, raw and calibrated
    (``reliability_<predictor>.png``)."""
    for name, m in sorted(by.items()):
        if "calibration" in m and (is_learned(name) or name.endswith(CALIBRATED)):
            c = m["calibration"]
            figures.plot_reliability(
                c["curves"],
                fig / f"reliability_{name}.png",
                f"{group}: {name}, mean ECE {c['mean_ece']:.4f}",
            )


def draw_balanced_accuracy(by: dict[str, dict[str, Any]], main: str, group: str, fig: Path) -> None:
    """Figure 23: ``main``'s balanced accuracy over the horizon per threshold on ``group``,
    beside persistence's."""
    series = {
        f"{main} > {th}": by[main]["by_threshold"][th]["balanced_accuracy"]
        for th in ("0.00", "0.05", "0.10", "0.15", "0.25", "0.60")
    }
    series[PERSISTENCE] = by[PERSISTENCE]["by_threshold"]["0.10"]["balanced_accuracy"]
    figures.plot_over_horizon(
        series,
        fig / "fig23_balanced_accuracy.png",
        "balanced accuracy",
        f"{group}: {main} balanced accuracy over the horizon",
        dashed=(PERSISTENCE,),
    )


def draw_forecast(fm: Fitted, ls: LayoutSet, objects_file: Path, fig: Path) -> None:
    """Figures 24–25: ``fm``'s beliefs on the middle test window of the run of ``ls`` with the
    most workers, beside what happened, and as occupancy grids over the layout's static objects
    (``objects_file``)."""
    from torch import from_numpy

    w = ls.windows["test"]
    runs = ls.runs["test"]
    r = max(range(len(runs)), key=lambda k: runs[k].n_workers)
    rows = np.flatnonzero(w.index[:, 0] == r)
    hist, targ = w.batch(rows[len(rows) // 2 : len(rows) // 2 + 1])
    belief = scores(fm.model(from_numpy((hist > 0).astype(np.float32)), ls.tensors()))
    belief = belief.detach().numpy()[0]
    objects = read_objects(objects_file)
    title = f"{fm.name} on {ls.key}, {runs[r].n_workers} workers, test run seed {runs[r].seed}"
    figures.plot_predicted_heatmaps(
        belief, (targ[0] > 0).astype(float), ls.grid, objects, fig / "fig24_predicted.png", title
    )
    figures.plot_occupancy_grids(
        belief, ls.grid, objects, (0.05, 0.10, 0.25, 0.60), fig / "fig25_occupancy.png", title
    )
