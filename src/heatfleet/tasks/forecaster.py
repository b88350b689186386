"""Stage ``forecaster`` (workflow step 7): train the configured forecasters on the simulated
runs, evaluate them beside the baselines on held-out runs, held-out layouts and, zero-shot, on
the real ETH/UCY scenes; write checkpoints, STAR's tables and figures.

The task runs as phases over small typed values: :func:`load_data` (the layouts, in the
split's roles, and the real scenes) → :func:`train_models` → :func:`evaluate_models` →
checkpoints → figures and tables → MLflow models (each checkpoint on the graph layout, logged
to its model run) → the metrics."""

from __future__ import annotations

import json
import logging
import tempfile
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from heatfleet.config import ForecastConfig, HeatfleetConfig
from heatfleet.errors import ConfigError, HeatmapFormatError, InputError
from heatfleet.forecast import figures, skill, tables
from heatfleet.forecast.data import LayoutSet, SplitRule, build_layout_sets
from heatfleet.forecast.evaluate import (
    BASELINE_PREDICTORS,
    PERSISTENCE,
    Predictor,
    baseline_predictors,
    evaluate_predictors,
    model_predictor,
)
from heatfleet.forecast.features import coarsen_occupancy
from heatfleet.forecast.graph import grid_graph
from heatfleet.forecast.models import STGNNForecaster, scores
from heatfleet.forecast.module import save_checkpoint
from heatfleet.forecast.train import Fitted, fit, log_forecaster_model
from heatfleet.forecast.windows import Windows, dense_frames
from heatfleet.heatmap.frame import REAL_LAYOUT_PREFIX
from heatfleet.heatmap.parquet import HEATMAPS_FILE, OBJECTS_FILE, HeatmapFile, read_objects
from heatfleet.heatmap.runs import RecordedRun, find_runs
from heatfleet.io import atomic_dir, write_text_atomic
from heatfleet.tracking import log_run_metrics, model_run
from heatfleet.workspace import Workspace

logger = logging.getLogger(__name__)

SUMMARY_SECONDS = (1, 5, 10, 20, 40)
"""Horizons whose MSE the summary lists."""
HEADLINE = ("ba_0.10", "f2_0.15", "mse")
"""The summary figures of every predictor in ``metrics.json`` (all of them: ``detail.json``)."""
TARGET_BA_010 = 0.88
"""The acceptance target of the STGNN's balanced accuracy at threshold 0.10 on the STAR factory
with 100 workers (:func:`targets`)."""
TARGET_F2_015 = 0.75
"""The acceptance target of the STGNN's F2 score at threshold 0.15, on the same group."""


def split_rule(cfg: HeatfleetConfig) -> SplitRule:
    """The pipeline's split (``split``) restricted to ``forecast.workers``."""
    f = cfg.forecast
    return SplitRule(cfg.split.rule(), None if f.workers is None else tuple(f.workers))


def real_layout_sets(
    f: ForecastConfig, ws: Workspace, cell_m: float, n_features: int
) -> list[LayoutSet]:
    """The real scenes of ``ws`` as test-only layouts on the training cell size (occupancy
    coarsened exactly), with no contextual features (nothing is known of their static
    objects)."""
    out = []
    for scene in f.real_scenes:
        path = ws.real_scene(scene) / HEATMAPS_FILE
        if not path.is_file():
            raise InputError(path, f"real scene {scene!r} (forecast.real_scenes) has no heatmaps")
        meta = HeatmapFile(path).meta
        grid, frames = dense_frames(path)
        grid, occ = coarsen_occupancy(grid, frames, cell_m, path)
        if occ.shape[0] < f.q + f.p:
            raise HeatmapFormatError(path, f"{occ.shape[0]} frames are too few for q + p")
        windows = Windows.from_arrays(grid, [occ], f.q, f.p, f.real_stride)
        out.append(
            LayoutSet(
                meta.layout_id,
                grid,
                False,
                np.zeros((grid.n_cells, n_features), dtype=np.float32),
                grid_graph(np.ones(grid.shape, dtype=bool)),
                {"test": windows},
                {"test": [RecordedRun.read(path)]},
            )
        )
    return out


def grouping(graph_layout: str) -> Callable[[LayoutSet, int], list[str]]:
    """The groups a window counts in (:data:`~heatfleet.forecast.evaluate.GroupOf`): the graph
    layout (also by worker count), held-out layouts, real scenes (also each scene)."""

    def group_of(ls: LayoutSet, n_workers: int) -> list[str]:
        if ls.key.startswith(REAL_LAYOUT_PREFIX):
            return ["real", ls.key]
        if not ls.seen:
            return ["held_out"]
        return [graph_layout, f"{graph_layout}/n{n_workers:03d}"]

    return group_of


def fitted_predictor(fm: Fitted, layouts: Sequence[LayoutSet], graph_layout: str) -> Predictor:
    """A fitted model's predictor; a per-edge STGNN runs on its own layout and, with the mean of
    its weights on every edge, on held-out layouts (never on other seen ones nor real scenes)."""
    tensors = [ls.tensors() for ls in layouts]
    inner = model_predictor(fm.model, tensors)
    if not fm.per_edge:
        return inner
    assert isinstance(fm.model, STGNNForecaster)  # edge modes are the STGNN's
    fm.model.edges.on_unseen_graph = "mean"

    def predict(history: Any, i: int) -> Any:
        ls = layouts[i]
        if ls.key == graph_layout or (not ls.seen and not ls.key.startswith(REAL_LAYOUT_PREFIX)):
            return inner(history, i)
        return None

    return predict


def summarise(results: dict[str, dict[str, dict[str, Any]]]) -> dict[str, Any]:
    """The headline numbers per group and predictor."""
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
            }
    return out


def beats_persistence(m: dict[str, Any], persistence: dict[str, Any], from_s: int = 5) -> bool:
    """Whether a model's MSE is below persistence's at every horizon from ``from_s`` on."""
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
    beats = beats_persistence_by_group(results)
    out["beats_persistence_from_5s"] = {
        name: round(float(np.mean(list(by.values()))), 4) for name, by in beats.items()
    }
    return out


def beats_persistence_by_group(
    results: dict[str, dict[str, dict[str, Any]]],
) -> dict[str, dict[str, bool]]:
    """For every learned model and group with persistence: whether it beats persistence from
    5 s on (:func:`beats_persistence`)."""
    beats: dict[str, dict[str, bool]] = {}
    for group, by in results.items():
        if PERSISTENCE not in by:
            continue
        for name, m in by.items():
            if name in BASELINE_PREDICTORS:
                continue
            beats.setdefault(name, {})[group] = beats_persistence(m, by[PERSISTENCE])
    return beats


def write_tables(
    results: dict[str, dict[str, dict[str, Any]]],
    skills: dict[str, Any],
    f: ForecastConfig,
    test_seeds: Sequence[int],
    out: Path,
) -> None:
    """``tables.md``: the skill over the occupancy prior and persistence, STAR's Tables 1–6
    beside ours, then transfer and zero-shot tables."""
    g = f.graph_layout
    headline = headline_group(results, g)

    def get(group: str, name: str) -> dict[str, Any] | None:
        return results.get(group, {}).get(name)

    feats = tables.feature_key(f.features)
    parts = [
        "# Forecasting results beside STAR's\n",
        "STAR figures come from STAR's simulations, ours from heatfleet's (different data, "
        f"different simulator). Ours: test runs (seeds {list(test_seeds)}) of layout `{g}`, "
        "never seen in training; metrics exclude cells never occupied in training (STAR "
        f"§4.3.3). Horizon {f.p} s.\n",
        "## Skill over the occupancy prior and persistence\n",
        "MSE skill 1 − MSE/MSE_ref per horizon (0: no better than the reference), and the mean "
        "gains of BA@0.10 and F2@0.15 over the horizon. `layout_average` is the occupancy "
        "prior (the layout's training average; held-out layouts have none).\n",
        *(skill.table(skills[grp], grp) for grp in (headline, "held_out") if grp in skills),
        "## Table 1: CNN, all horizons, per threshold\n",
        tables.table1({w: get(f"{g}/n{w:03d}", "cnn") for w in (50, 100)}),
        f"\n## Table 2: CNN per horizon, 50 workers (threshold {tables.TABLE23_THRESHOLD})\n",
        tables.table23(get(f"{g}/n050", "cnn"), 50),
        f"\n## Table 3: CNN per horizon, 100 workers (threshold {tables.TABLE23_THRESHOLD})\n",
        tables.table23(get(f"{g}/n100", "cnn"), 100),
        "\n## Table 4: STGNN, learnable against unweighted edges (100 workers)\n",
        tables.table4(get(f"{g}/n100", "stgnn"), get(f"{g}/n100", "stgnn_unweighted")),
        "\n## Table 5: STGNN by contextual features (this run's feature set only; the factorial "
        "is `heatfleet forecast compare` over the sweep in the README)\n",
        tables.table5({feats: m} if (m := get(f"{g}/n100", "stgnn")) else {}),
        "\n## Table 6: STGNN by contextual features, first 10 s\n",
        tables.table6({feats: m} if (m := get(f"{g}/n100", "stgnn")) else {}),
        "\n## Held-out layouts (never seen in training)\n",
        "`stgnn` runs there with the mean of its learned weights on every edge (its per-edge "
        "weights exist only on its own layout's graph); nodes and metrics are the reachable "
        "cells.\n",
        overview(results, ["held_out"]),
        "\n## Real scenes, zero-shot (ETH/UCY, trained on simulated factories only)\n",
        "Occupancy coarsened exactly to the training cell size; no contextual features.\n",
        overview(results, sorted(g for g in results if g.startswith("real"))),
        "\n## Every model and baseline, per evaluation group\n",
        overview(results),
    ]
    write_text_atomic(out, "\n".join(parts) + "\n")


def overview(results: dict[str, dict[str, dict[str, Any]]], groups: Sequence[str] = ()) -> str:
    """Mean MSE, MSE at 5 and 20 s, BA@0.10 and F2@0.15 of every predictor in ``groups``
    (default: every group)."""
    lines = [
        "| group | predictor | MSE | MSE at 5 s | MSE at 20 s | BA@0.10 | F2@0.15 |",
        "|---|---|---|---|---|---|---|",
    ]
    for group in groups or sorted(results):
        for name, m in sorted(results.get(group, {}).items()):
            at = [m["mse"][s - 1] if s <= len(m["mse"]) else None for s in (5, 20)]
            lines.append(
                f"| {group} | {name} | {tables.fmt(m['mean_mse'])} | {tables.fmt(at[0])} | "
                f"{tables.fmt(at[1])} | "
                f"{tables.fmt(m['by_threshold']['0.10']['mean_balanced_accuracy'])} | "
                f"{tables.fmt(m['by_threshold']['0.15']['mean_f2'])} |"
            )
    return "\n".join(lines)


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


@dataclass(frozen=True)
class ForecastData:
    """The layouts the stage works on.

    Attributes:
        layouts: the simulated layouts (:func:`build_layout_sets`; their windows are memory
            mapped from the stage's frame cache).
        real: the real scenes (:func:`real_layout_sets`) when ``forecast.evaluate`` has
            ``real``.
        evaluated: the layouts whose test windows are evaluated: the graph layout, held-out
            layouts and real scenes, as ``forecast.evaluate`` asks.
    """

    layouts: list[LayoutSet]
    real: list[LayoutSet]
    evaluated: list[LayoutSet]

    def served(self, graph_layout: str) -> LayoutSet:
        """The layout the logged MLflow models predict on: the graph layout (else the first)."""
        return next((ls for ls in self.layouts if ls.key == graph_layout), self.layouts[0])


@dataclass(frozen=True)
class Trained:
    """The fitted models by name (``forecast.train``'s order), with their MLflow run ids."""

    fitted: dict[str, Fitted]
    run_ids: dict[str, str]


@dataclass(frozen=True)
class Evaluation:
    """Metrics per group and predictor (``evaluation.json``), their summary (:func:`summarise`),
    the targets (:func:`targets`) and the skills over the references."""

    results: dict[str, dict[str, dict[str, Any]]]
    summary: dict[str, Any]
    targets: dict[str, Any]
    skills: dict[str, Any]
    """``{group: {reference: {predictor: skill}}}`` (:func:`heatfleet.forecast.skill.skills`)."""


def run_forecaster(cfg: HeatfleetConfig, root: Path) -> dict[str, Any]:
    """Train ``forecast.train``, evaluate everything, write models/forecaster/ and
    reports/forecast/ (see the module docstring); log the models to their MLflow runs."""
    ws = Workspace.of(cfg, root)
    with tempfile.TemporaryDirectory(prefix="heatfleet-frames-") as cache:
        data = load_data(cfg, ws, cache)
        trained = train_models(cfg, data)
        ev = evaluate_models(cfg.forecast, data, trained)
        _save_checkpoints(cfg.forecast, ws, data, trained)
        _write_reports(cfg, ws, data, trained, ev)
    _log_models(cfg.forecast, ws, data, trained, ev)
    return _metrics(cfg.forecast, data, trained, ev)


def load_data(cfg: HeatfleetConfig, ws: Workspace, cache: str) -> ForecastData:
    """The simulated runs' layouts of ``ws`` in the split's roles (windows cached under
    ``cache``), the real scenes and the evaluated layouts.

    Raises:
        InputError: when there is no simulated run.
        ConfigError: when no run has a role in the split.
    """
    f = cfg.forecast
    runs = find_runs(ws.sim_heatmaps)
    if not runs:
        raise InputError(ws.sim_heatmaps, "no simulated runs (stage simulate)")
    cfg.split.rule().check_layouts({r.layout_id for r in runs}, "layouts of the simulated runs")
    strides = f.stride.model_dump()
    layouts = build_layout_sets(
        runs, split_rule(cfg), ws.layouts, f.features, f.q, f.p, strides, cache
    )
    if not layouts:
        raise ConfigError("split, forecast.workers: no simulated run has a train, val or test role")
    cell_m = layouts[0].grid.cell
    real = real_layout_sets(f, ws, cell_m, len(f.features)) if "real" in f.evaluate else []
    tested = [
        ls
        for ls in layouts
        if (ls.key == f.graph_layout and "graph" in f.evaluate)
        or (not ls.seen and "held_out" in f.evaluate)
    ]
    logger.info(
        "forecaster: %d simulated runs on %d layouts (%d seen), %d real scenes; %d evaluated",
        len(runs), len(layouts), sum(ls.seen for ls in layouts), len(real), len(tested) + len(real),
    )  # fmt: skip
    return ForecastData(layouts, real, [*tested, *real])


def train_models(cfg: HeatfleetConfig, data: ForecastData) -> Trained:
    """Fit every model of ``forecast.train``, each under its MLflow model run."""
    f = cfg.forecast
    fitted: dict[str, Fitted] = {}
    run_ids: dict[str, str] = {}
    for name in f.train:
        with model_run(name, f.models[name].model_dump()) as run_logger:
            fitted[name] = fit(name, f, data.layouts, cfg.seed, run_logger)
            run_ids[name] = run_logger.run_id
        logger.info("forecaster: trained %s on %s", name, ", ".join(fitted[name].layouts))
    return Trained(fitted, run_ids)


def evaluate_models(f: ForecastConfig, data: ForecastData, trained: Trained) -> Evaluation:
    """The fitted models and the baselines on the evaluated layouts' test windows."""
    predictors = baseline_predictors(data.evaluated, f.p)
    for name, fm in trained.fitted.items():
        predictors[name] = fitted_predictor(fm, data.evaluated, f.graph_layout)
    results = evaluate_predictors(
        predictors, data.evaluated, grouping(f.graph_layout), batch_size=f.batch_size
    )
    logger.info("forecaster: %d predictors evaluated in %d groups", len(predictors), len(results))
    return Evaluation(results, summarise(results), targets(results, f), skill.skills(results))


def checkpoint_info(f: ForecastConfig, data: ForecastData, fm: Fitted) -> dict[str, Any]:
    """What a checkpoint says of its model: features, cell size, training layouts and, for a
    per-edge STGNN, the layout and grid its edge weights belong to."""
    info: dict[str, Any] = {
        "name": fm.name,
        "features": list(f.features),
        "cell_m": data.layouts[0].grid.cell,
        "trained_on": fm.layouts,
    }
    if fm.per_edge:
        ls = next(ls for ls in data.layouts if ls.key == f.graph_layout)
        info.update(layout=ls.key, grid=ls.grid.to_dict())
    return info


def _save_checkpoints(
    f: ForecastConfig, ws: Workspace, data: ForecastData, trained: Trained
) -> None:
    """``models/forecaster/<name>.pt`` for every fitted model."""
    with atomic_dir(ws.forecaster_models) as out:
        for name, fm in trained.fitted.items():
            save_checkpoint(out / f"{name}.pt", fm.model, fm.spec, checkpoint_info(f, data, fm))


def _write_reports(
    cfg: HeatfleetConfig, ws: Workspace, data: ForecastData, trained: Trained, ev: Evaluation
) -> None:
    """``reports/forecast``: the figures (:func:`draw`), ``evaluation.json`` and ``tables.md``."""
    f = cfg.forecast
    reports = ws.report("forecaster")
    with atomic_dir(ws.figures("forecaster")) as fig:
        draw(ev.results, trained.fitted, data.layouts, f, ws, fig)
        draw_skill(ev.skills, [headline_group(ev.summary, f.graph_layout), "held_out"], fig)
    write_text_atomic(
        reports / "evaluation.json", json.dumps(ev.results, indent=1, sort_keys=True) + "\n"
    )
    write_tables(ev.results, ev.skills, f, cfg.split.test_seeds, reports / "tables.md")


def _log_models(
    f: ForecastConfig, ws: Workspace, data: ForecastData, trained: Trained, ev: Evaluation
) -> None:
    """Each saved checkpoint as an MLflow model of its run, on the graph layout
    (:func:`~heatfleet.forecast.train.log_forecaster_model`), and the run's summary figures."""
    served = data.served(f.graph_layout)
    objects = ws.layout(served.key) / OBJECTS_FILE
    for name, fm in trained.fitted.items():
        run_id = trained.run_ids[name]
        start = time.perf_counter()
        checkpoint = ws.forecaster_models / f"{name}.pt"
        log_forecaster_model(run_id, checkpoint, fm.spec, served, objects)
        logger.info(
            "forecaster: %s logged as an MLflow model on %s in %.2f s",
            name, served.key, time.perf_counter() - start,
        )  # fmt: skip
        log_run_metrics(run_id, {g: by[name] for g, by in ev.summary.items() if name in by})


def _metrics(
    f: ForecastConfig, data: ForecastData, trained: Trained, ev: Evaluation
) -> dict[str, Any]:
    """The stage's metrics: the headline group's figures and the targets; per group, layout
    and model under ``detail``."""
    training = {
        name: {
            "layouts": fm.layouts,
            "train_windows": fm.train_windows,
            "epoch_s_median": float(np.median(fm.epoch_s)) if fm.epoch_s else None,
            "parameters": int(sum(p.numel() for p in fm.model.parameters())),
        }
        for name, fm in trained.fitted.items()
    }
    headline = headline_group(ev.summary, f.graph_layout)
    return {
        "headline_group": headline,
        "headline": {
            name: {k: m[k] for k in HEADLINE} for name, m in ev.summary.get(headline, {}).items()
        },
        "targets": ev.targets,
        "skill": skill.headline(ev.skills.get(headline, {})),
        "detail": {
            "skill": ev.skills,
            "beats_persistence_from_5s": beats_persistence_by_group(ev.results),
            "layouts": {
                ls.key: {"seen": ls.seen, "nodes": ls.graph.n_nodes}
                for ls in [*data.layouts, *data.real]
            },
            "training": training,
            "summary": ev.summary,
        },
    }


def headline_group(summary: dict[str, Any], graph_layout: str) -> str:
    """The group the headline metrics show: the graph layout with the most workers (else the
    first group)."""
    mine = sorted(g for g in summary if g.startswith(f"{graph_layout}/n"))
    return mine[-1] if mine else next(iter(summary), "")
