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
from collections.abc import Sequence
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np

from heatfleet.config import ForecastConfig, HeatfleetConfig
from heatfleet.errors import ConfigError, HeatmapFormatError, InputError
from heatfleet.forecast import skill
from heatfleet.forecast.calibration import FIT_BINS, CalibrationMap, fit_isotonic
from heatfleet.forecast.data import LayoutSet, SplitRule, build_layout_sets
from heatfleet.forecast.evaluate import (
    CALIBRATED,
    Predictor,
    baseline_predictors,
    evaluate_predictors,
    model_predictor,
    reliability_stats,
    with_calibration,
)
from heatfleet.forecast.features import coarsen_occupancy
from heatfleet.forecast.graph import grid_graph
from heatfleet.forecast.groups import OUT_OF_RANGE, cell_groups, grouping, test_set
from heatfleet.forecast.models import STGNNForecaster
from heatfleet.forecast.module import save_checkpoint
from heatfleet.forecast.report import draw, draw_reliability, draw_skill, write_tables
from heatfleet.forecast.results import (
    HEADLINE,
    beats_persistence_by_group,
    headline_group,
    summarise,
    targets,
)
from heatfleet.forecast.train import Fitted, fit, log_forecaster_model
from heatfleet.forecast.windows import Windows, dense_frames
from heatfleet.heatmap.parquet import HEATMAPS_FILE, OBJECTS_FILE, HeatmapFile
from heatfleet.heatmap.runs import RecordedRun, find_runs
from heatfleet.io import atomic_dir, write_text_atomic
from heatfleet.tracking import log_run_metrics, model_run
from heatfleet.workspace import Workspace

logger = logging.getLogger(__name__)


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


def fitted_predictor(
    fm: Fitted, layouts: Sequence[LayoutSet], graph_layout: str, sets: Sequence[str] | None = None
) -> Predictor:
    """A fitted model's predictor on the test sets ``sets`` (None: all); a per-edge STGNN runs
    on its own layout and, with the mean of its weights on every edge, on held-out layouts
    (never on other seen ones nor real scenes)."""
    tensors = [ls.tensors() for ls in layouts]
    inner = model_predictor(fm.model, tensors)
    allowed = {"graph", "held_out", OUT_OF_RANGE}
    if not fm.per_edge:
        allowed.add("real")
    if sets is not None:
        allowed &= set(sets)
    if fm.per_edge:
        assert isinstance(fm.model, STGNNForecaster)  # edge modes are the STGNN's
        fm.model.edges.on_unseen_graph = "mean"

    def predict(history: Any, i: int) -> Any:
        return inner(history, i) if test_set(layouts[i], graph_layout) in allowed else None

    return predict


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
        maps = calibrate(cfg.forecast, data, trained)
        ev = evaluate_models(cfg.forecast, ws, data, trained, maps)
        _save_checkpoints(cfg.forecast, ws, data, trained, maps)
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
    if OUT_OF_RANGE in f.evaluate:
        tested += out_of_range_sets(cfg, runs, layouts, cache)
    logger.info(
        "forecaster: %d simulated runs on %d layouts (%d seen), %d real scenes; %d evaluated",
        len(runs), len(layouts), sum(ls.seen for ls in layouts), len(real), len(tested) + len(real),
    )  # fmt: skip
    return ForecastData(layouts, real, [*tested, *real])


def out_of_range_sets(
    cfg: HeatfleetConfig, runs: Sequence[RecordedRun], layouts: Sequence[LayoutSet], cache: str
) -> list[LayoutSet]:
    """Test-only layouts of the runs of ``sim.out_of_range`` (behaviour outside the training
    ranges) on the seen layouts: the seen layout's graph, features and training windows (for
    the occupancy prior), their own runs as test windows. Their seeds have no role in the
    split, so nothing trains, selects or plans on them."""
    o, f = cfg.sim.out_of_range, cfg.forecast
    if o is None:
        return []
    out = []
    for ls in layouts:
        mine = [
            r
            for r in runs
            if r.layout_id == ls.key
            and r.seed in o.seeds
            and (f.workers is None or r.n_workers in f.workers)
        ]
        if ls.seen and mine:
            test = Windows.from_runs([r.path for r in mine], f.q, f.p, f.stride.test, cache)
            windows = {"train": ls.windows["train"], "test": test}
            out.append(replace(ls, windows=windows, runs={"test": mine}, out_of_range=True))
    return out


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


def calibrate(f: ForecastConfig, data: ForecastData, trained: Trained) -> dict[str, CalibrationMap]:
    """Per fitted model, the isotonic calibration map of its beliefs fitted on the graph
    layout's validation windows (none without them)."""
    graph = [ls for ls in data.layouts if ls.key == f.graph_layout and "val" in ls.windows]
    if not graph:
        return {}
    models = {n: fitted_predictor(fm, graph, f.graph_layout) for n, fm in trained.fitted.items()}
    stats = reliability_stats(models, graph, "val", FIT_BINS, f.batch_size)
    return {name: fit_isotonic(acc) for name, acc in stats.items()}


def evaluate_models(
    f: ForecastConfig,
    ws: Workspace,
    data: ForecastData,
    trained: Trained,
    maps: dict[str, CalibrationMap],
) -> Evaluation:
    """The fitted models (also through their calibration ``maps``) and the baselines on the
    evaluated layouts' test windows, by group and cell subgroup (the layouts' places from
    ``ws``)."""
    predictors = baseline_predictors(data.evaluated, f.p, f.pattern)
    for name, fm in trained.fitted.items():
        sets = f.models[name].evaluate
        predictors[name] = fitted_predictor(fm, data.evaluated, f.graph_layout, sets)
        if name in maps:
            predictors[name], predictors[name + CALIBRATED] = with_calibration(
                predictors[name], maps[name]
            )
    results = evaluate_predictors(
        predictors,
        data.evaluated,
        grouping(f.graph_layout),
        batch_size=f.batch_size,
        mean_s=f.summary_s,
        cells_of=cell_groups(ws.layouts, f.graph_layout),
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
    f: ForecastConfig,
    ws: Workspace,
    data: ForecastData,
    trained: Trained,
    maps: dict[str, CalibrationMap],
) -> None:
    """``models/forecaster/<name>.pt`` for every fitted model, with its calibration map."""
    with atomic_dir(ws.forecaster_models) as out:
        for name, fm in trained.fitted.items():
            info = checkpoint_info(f, data, fm)
            if name in maps:
                info["calibration"] = maps[name].to_dict()
            save_checkpoint(out / f"{name}.pt", fm.model, fm.spec, info)


def _write_reports(
    cfg: HeatfleetConfig, ws: Workspace, data: ForecastData, trained: Trained, ev: Evaluation
) -> None:
    """``reports/forecast``: the figures (:func:`draw`), ``evaluation.json`` and ``tables.md``."""
    f = cfg.forecast
    reports = ws.report("forecaster")
    with atomic_dir(ws.figures("forecaster")) as fig:
        draw(ev.results, trained.fitted, data.layouts, f, ws, fig)
        headline = headline_group(ev.summary, f.graph_layout)
        draw_skill(ev.skills, [headline, "held_out"], fig)
        if headline in ev.results:
            draw_reliability(ev.results[headline], headline, fig)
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
            "epochs": len(fm.epoch_s),
            "best_epoch": fm.best_epoch,
            "val_loss": fm.val_loss,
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
