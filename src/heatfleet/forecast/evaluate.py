"""Evaluate learned models and baselines on the same test windows with the same code.

Every predictor maps a batch (occupancy history ``[B, Q, C]`` of one layout) to beliefs
``[B, P, N]`` on that layout's node cells, or None when it cannot run there (the layout
average on a layout without training runs). Metrics are accumulated per group of windows.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

import numpy as np
import torch
from numpy.typing import NDArray
from tqdm import tqdm

from heatfleet.forecast import baselines
from heatfleet.forecast.data import LayoutSet, WindowDataset
from heatfleet.forecast.metrics import ALL_THRESHOLDS, MetricAccumulator
from heatfleet.forecast.models import ForecastModel, LayoutTensors, scores

Predictor = Callable[[torch.Tensor, int], NDArray[np.floating] | None]
"""``(history [B, Q, C], layout index) -> beliefs [B, P, N]`` or None."""
GroupOf = Callable[[LayoutSet, int], Sequence[str]]
"""``(layout, n_workers of the window's run) -> group names`` the window counts in."""
PERSISTENCE = "persistence"
"""The baseline every learned model is measured against (the last frame, held)."""
BASELINE_PREDICTORS = (PERSISTENCE, "history_mean", "layout_average")
"""The baselines' names (:func:`baseline_predictors`), every other predictor being a model."""


def model_predictor(model: ForecastModel, layouts: Sequence[LayoutTensors]) -> Predictor:
    """A predictor of a trained model (eval mode, no gradients)."""
    model.eval()

    def predict(history: torch.Tensor, i: int) -> NDArray[np.floating]:
        with torch.inference_mode():
            return scores(model.forward_nodes(history, layouts[i])).numpy()

    return predict


def baseline_predictors(layouts: Sequence[LayoutSet], horizon: int) -> dict[str, Predictor]:
    """Persistence, the history mean and the layout's average over its training runs."""
    averages = [
        train_occupancy(ls)[ls.graph.cells] if "train" in ls.windows else None for ls in layouts
    ]

    def nodes(history: torch.Tensor, i: int) -> NDArray[np.floating]:
        return history[:, :, layouts[i].graph.cells].numpy()

    def average(history: torch.Tensor, i: int) -> NDArray[np.floating] | None:
        avg = averages[i]
        return None if avg is None else baselines.layout_average(nodes(history, i), horizon, avg)

    predictors: tuple[Predictor, ...] = (
        lambda h, i: baselines.persistence(nodes(h, i), horizon),
        lambda h, i: baselines.history_mean(nodes(h, i), horizon),
        average,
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
) -> dict[str, dict[str, dict[str, Any]]]:
    """``{group: {predictor: metrics}}`` over every ``split`` window of ``layouts``.

    A predictor that returns None for a layout is left out of that layout's groups.
    """
    ds = WindowDataset(layouts, split)
    acc: dict[str, dict[str, MetricAccumulator]] = {}
    horizon = None
    for i, ls in enumerate(tqdm(layouts, desc=f"evaluate {split}", unit="layout")):
        if split not in ls.windows:
            continue
        w = ls.windows[split]
        horizon = w.p
        rows = np.flatnonzero(ds.items[:, 0] == i)
        for k in range(0, rows.size, batch_size):
            batch = ds.collate([ds[int(r)] for r in rows[k : k + batch_size]])
            target = batch["target"][:, :, ls.graph.cells].numpy()
            runs = w.index[ds.items[rows[k : k + batch_size], 1], 0]
            groups = {
                int(r): group_of(ls, ls.runs[split][int(r)].n_workers) for r in np.unique(runs)
            }
            for name, predict in predictors.items():
                pred = predict(batch["history"], i)
                if pred is None:
                    continue
                for r, names in groups.items():
                    sel = runs == r
                    for g in names:
                        acc.setdefault(g, {}).setdefault(
                            name, MetricAccumulator(horizon, thresholds)
                        ).add(pred[sel], target[sel])
    if horizon is None:
        raise ValueError(f"no {split} windows to evaluate")
    return {g: {name: a.result() for name, a in by.items()} for g, by in acc.items()}
