"""Evaluate learned models and baselines on the same test windows with the same code.

Every predictor maps a batch (occupancy history ``[B, Q, C]`` of one layout) to beliefs
``[B, P, N]`` on that layout's node cells, or None when it cannot run there (the layout
average on a layout without training runs). Metrics are accumulated per group of windows.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import torch
from numpy.typing import NDArray
from tqdm import tqdm

from heatfleet.config import ForecastPatternConfig
from heatfleet.forecast import baselines
from heatfleet.forecast.calibration import CalibrationMap, ReliabilityAccumulator, kept_curves
from heatfleet.forecast.data import LayoutSet, WindowDataset
from heatfleet.forecast.inference import Engine, build_engine
from heatfleet.forecast.metrics import ALL_THRESHOLDS, MetricAccumulator
from heatfleet.forecast.models import ForecastModel, LayoutTensors
from heatfleet.forecast.pattern import LocalPattern

Predictor = Callable[[torch.Tensor, int], NDArray[np.floating] | None]
"""``(history [B, Q, C], layout index) -> beliefs [B, P, N]`` or None."""
GroupOf = Callable[[LayoutSet, int], Sequence[str]]
"""``(layout, n_workers of the window's run) -> group names`` the window counts in."""
CELLS_SEP = "/at_"
"""Joins a group and a cell subgroup: ``<group>/at_<cells>``."""
CellGroupsOf = Callable[[LayoutSet, str, NDArray[np.bool_]], dict[str, NDArray[np.bool_]]]
"""``(layout, group, last history frame's occupancy [B, C] of every cell) -> {cell group:
keep [B, N] of the node cells}``: the subgroups of cells a group's windows are also measured
on."""
PERSISTENCE = "persistence"
"""The baseline every learned model is measured against (the last frame, held)."""
LOCAL_PATTERN = "local_pattern"
"""The strongest simple reference a second ahead (:mod:`~heatfleet.forecast.pattern`)."""
BASELINE_PREDICTORS = (PERSISTENCE, "history_mean", "layout_average", LOCAL_PATTERN)
"""The baselines' names (:func:`baseline_predictors`), every other predictor being a model."""


def model_predictor(model: ForecastModel, layouts: Sequence[LayoutTensors]) -> Predictor:
    """A predictor of a trained model (eval mode, no gradients) through its exact inference
    engine per layout (:func:`~heatfleet.forecast.inference.build_engine`, built on first use:
    a per-edge STGNN's edge mode is read then)."""
    model.eval()
    engines: dict[int, Engine] = {}

    def predict(history: torch.Tensor, i: int) -> NDArray[np.floating]:
        if i not in engines:
            engines[i] = build_engine(model, layouts[i])
        with torch.inference_mode():
            return engines[i](history)[:, :, layouts[i].cells].numpy()

    return predict


CALIBRATED = "_calibrated"
"""The suffix of a model's predictor whose beliefs go through its calibration map."""


def with_calibration(inner: Predictor, cmap: CalibrationMap) -> tuple[Predictor, Predictor]:
    """``inner`` and its calibrated twin (``cmap`` applied to its beliefs), the twin reusing
    the beliefs ``inner`` gave for the same history tensor just before (evaluation calls every
    predictor on one batch in turn), so a model runs once per batch."""
    last: list[Any] = [None, -1, None]  # the history tensor (kept alive), layout, beliefs

    def raw(history: torch.Tensor, i: int) -> NDArray[np.floating] | None:
        last[:] = [history, i, inner(history, i)]
        return last[2]

    def calibrated(history: torch.Tensor, i: int) -> NDArray[np.floating] | None:
        out = last[2] if last[0] is history and last[1] == i else inner(history, i)
        return None if out is None else cmap.apply(out)

    return raw, calibrated


def baseline_predictors(
    layouts: Sequence[LayoutSet], horizon: int, pattern: ForecastPatternConfig
) -> dict[str, Predictor]:
    """Persistence, the history mean, the layout's average over its training runs and the
    local-pattern table fitted on them (:mod:`~heatfleet.forecast.pattern`, fitted on first use,
    once per set of training windows)."""
    averages = [
        train_occupancy(ls)[ls.graph.cells] if "train" in ls.windows else None for ls in layouts
    ]
    tables: dict[int, LocalPattern] = {}

    def nodes(history: torch.Tensor, i: int) -> NDArray[np.floating]:
        return history[:, :, layouts[i].graph.cells].numpy()

    def average(history: torch.Tensor, i: int) -> NDArray[np.floating] | None:
        avg = averages[i]
        return None if avg is None else baselines.layout_average(nodes(history, i), horizon, avg)

    def local(history: torch.Tensor, i: int) -> NDArray[np.floating] | None:
        ls = layouts[i]
        if "train" not in ls.windows:
            return None
        w = ls.windows["train"]
        if id(w) not in tables:
            tables[id(w)] = LocalPattern.fit(w.runs, ls.grid, train_occupancy(ls), horizon, pattern)
        return tables[id(w)].predict(history.numpy())[:, :, ls.graph.cells]

    predictors: tuple[Predictor, ...] = (
        lambda h, i: baselines.persistence(nodes(h, i), horizon),
        lambda h, i: baselines.history_mean(nodes(h, i), horizon),
        average,
        local,
    )
    return dict(zip(BASELINE_PREDICTORS, predictors, strict=True))


def train_occupancy(layout: LayoutSet) -> NDArray[np.float64]:
    """``[C]`` share of training frames in which each cell was occupied."""
    w = layout.windows["train"]
    total = sum(int(np.asarray(f).shape[0]) for f in w.runs)
    occupied = sum((np.asarray(f) > 0).sum(axis=0, dtype=np.int64) for f in w.runs)
    return occupied / total


def evaluate_predictors(
    predictors: dict[str, Predictor],
    layouts: Sequence[LayoutSet],
    group_of: GroupOf,
    split: str = "test",
    batch_size: int = 32,
    thresholds: Sequence[float] = ALL_THRESHOLDS,
    mean_s: int | None = None,
    cells_of: CellGroupsOf | None = None,
) -> dict[str, dict[str, dict[str, Any]]]:
    """``{group: {predictor: metrics}}`` over every ``split`` window of ``layouts``.

    A predictor that returns None for a layout is left out of that layout's groups. With
    ``cells_of``, a group also has subgroups ``<group>/at_<cells>`` (:data:`CELLS_SEP`) of the
    cells it names per window. ``mean_s``: the metrics' ``mean_*`` figures cover the first
    ``mean_s`` seconds.
    """
    ds = WindowDataset(layouts, split)
    acc = _Accumulators(thresholds, mean_s)
    for i, ls in enumerate(tqdm(layouts, desc=f"evaluate {split}", unit="layout")):
        if split not in ls.windows:
            continue
        rows = np.flatnonzero(ds.items[:, 0] == i)
        for k in range(0, rows.size, batch_size):
            batch = _Batch.of(ds, ls, split, rows[k : k + batch_size], group_of, cells_of)
            for name, predict in predictors.items():
                pred = predict(batch.history, i)
                if pred is not None:
                    batch.add_to(acc, name, pred)
    if not acc.by:
        raise ValueError(f"no {split} windows to evaluate")
    return acc.results()


def reliability_stats(
    predictors: dict[str, Predictor],
    layouts: Sequence[LayoutSet],
    split: str,
    n_bins: int,
    batch_size: int = 32,
) -> dict[str, ReliabilityAccumulator]:
    """Per predictor, the reliability of its beliefs over every ``split`` window of
    ``layouts`` in ``n_bins`` bins (what a calibration map is fitted on); a predictor that
    never ran is left out."""
    ds = WindowDataset(layouts, split)
    out: dict[str, ReliabilityAccumulator] = {}
    for i, ls in enumerate(layouts):
        if split not in ls.windows:
            continue
        rows = np.flatnonzero(ds.items[:, 0] == i)
        for k in range(0, rows.size, batch_size):
            batch = _Batch.of(ds, ls, split, rows[k : k + batch_size], lambda ls, n: (), None)
            for name, predict in predictors.items():
                pred = predict(batch.history, i)
                if pred is not None:
                    out.setdefault(name, ReliabilityAccumulator(pred.shape[1], n_bins))
                    out[name].add(pred, batch.target[:, : pred.shape[1]])
    return out


class _Accumulators:
    """One :class:`MetricAccumulator` per group and predictor, made on first use, and a
    :class:`~heatfleet.forecast.calibration.ReliabilityAccumulator` per window group (not
    per cell subgroup) and predictor."""

    def __init__(self, thresholds: Sequence[float], mean_s: int | None) -> None:
        self.thresholds, self.mean_s = thresholds, mean_s
        self.by: dict[str, dict[str, MetricAccumulator]] = {}
        self.reliability: dict[tuple[str, str], ReliabilityAccumulator] = {}

    def add(
        self,
        group: str,
        name: str,
        pred: NDArray[np.floating],
        target: NDArray[np.floating],
        keep: NDArray[np.bool_] | None = None,
    ) -> None:
        """Windows ``[B, P, N]`` (``keep [B, N]``: the cells counted; a subgroup that never
        has a cell gets no metrics) into ``group``."""
        if keep is not None and not keep.any():
            return
        by = self.by.setdefault(group, {})
        if name not in by:
            by[name] = MetricAccumulator(pred.shape[1], self.thresholds, self.mean_s)
        by[name].add(pred, target, keep)
        if keep is None:
            rel = self.reliability.setdefault((group, name), ReliabilityAccumulator(pred.shape[1]))
            rel.add(pred, target)

    def results(self) -> dict[str, dict[str, dict[str, Any]]]:
        """The metrics of every group and predictor, with ``calibration`` (the reliability,
        curves at :data:`~heatfleet.forecast.calibration.CURVE_SECONDS`) in window groups."""
        out = {g: {n: a.result() for n, a in by.items()} for g, by in self.by.items()}
        for (g, n), rel in self.reliability.items():
            out[g][n]["calibration"] = kept_curves(rel.result())
        return out


@dataclass
class _Batch:
    """Test windows of one layout with the groups each counts in.

    Attributes:
        history: ``[B, Q, C]`` occupancy.
        target: ``[B, P, N]`` occupancy of the node cells.
        groups: per run of the batch and group it counts in: the group, the run's windows
            ``[B]`` and its cell subgroups ``{name: keep [B_run, N]}``.
    """

    history: torch.Tensor
    target: NDArray[np.floating]
    groups: list[tuple[str, NDArray[np.bool_], dict[str, NDArray[np.bool_]]]]

    @classmethod
    def of(
        cls,
        ds: WindowDataset,
        ls: LayoutSet,
        split: str,
        rows: NDArray[np.int64],
        group_of: GroupOf,
        cells_of: CellGroupsOf | None,
    ) -> _Batch:
        """Windows ``rows`` of ``ds`` (all of layout ``ls``)."""
        batch = ds.collate([ds[int(r)] for r in rows])
        runs = ls.windows[split].index[ds.items[rows, 1], 0]
        last = batch["history"][:, -1].numpy() > 0
        groups = []
        for r in np.unique(runs):
            sel = runs == r
            for g in group_of(ls, ls.runs[split][int(r)].n_workers):
                groups.append((g, sel, {} if cells_of is None else cells_of(ls, g, last[sel])))
        target = batch["target"][:, :, ls.graph.cells].numpy()
        return cls(batch["history"], target, groups)

    def add_to(self, acc: _Accumulators, name: str, pred: NDArray[np.floating]) -> None:
        """Predictor ``name``'s beliefs ``[B, P', N]`` (P' <= P) into every group."""
        target = self.target[:, : pred.shape[1]]
        for g, sel, cells in self.groups:
            acc.add(g, name, pred[sel], target[sel])
            for c, keep in cells.items():
                acc.add(f"{g}{CELLS_SEP}{c}", name, pred[sel], target[sel], keep)
