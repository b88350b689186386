"""The seed's forecasting metrics (§4.3.3): regression and thresholded classification.

Predictions are occupancy scores in [0, 1] (or counts), targets occupancy (count > 0). A cell
is *predicted occupied* when its score exceeds the threshold (``>``, so threshold 0.00 means
"any belief at all", as in the seed's Table 6). Cells outside ``mask`` (nodes the seed omits:
never occupied in training) are excluded from every figure.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

SEED_THRESHOLDS = (0.0, 0.05, 0.10, 0.15, 0.25, 0.60)
"""The thresholds of the seed's Tables 4–6."""
CNN_THRESHOLDS = (0.2, 0.3, 0.4, 0.5, 0.6, 0.7)
"""The thresholds of the seed's Table 1."""


def confusion(
    pred: NDArray[np.floating], target: NDArray[np.bool_], threshold: float
) -> tuple[int, int, int, int]:
    """``(tp, fp, tn, fn)`` of scores against occupancy at one threshold."""
    p = np.asarray(pred) > threshold
    t = np.asarray(target, dtype=bool)
    tp = int(np.count_nonzero(p & t))
    fp = int(np.count_nonzero(p & ~t))
    fn = int(np.count_nonzero(~p & t))
    tn = int(p.size - tp - fp - fn)
    return tp, fp, tn, fn


def classification(tp: int, fp: int, tn: int, fn: int) -> dict[str, float]:
    """Accuracy, balanced accuracy, precision, recall and F2 (recall weighted 4×) of counts;
    a ratio with an empty denominator is NaN (undefined), never a made-up 0 or 1."""

    def ratio(a: float, b: float) -> float:
        return a / b if b else float("nan")

    recall = ratio(tp, tp + fn)
    specificity = ratio(tn, tn + fp)
    precision = ratio(tp, tp + fp)
    f2 = ratio(5 * tp, 5 * tp + 4 * fn + fp)
    return {
        "accuracy": ratio(tp + tn, tp + tn + fp + fn),
        "balanced_accuracy": (recall + specificity) / 2,
        "precision": precision,
        "recall": recall,
        "f2": f2,
    }


def evaluate(
    pred: NDArray[np.floating],
    target: NDArray[np.floating],
    mask: NDArray[np.bool_] | None = None,
    thresholds: Sequence[float] = SEED_THRESHOLDS,
) -> dict[str, object]:
    """Per-horizon and averaged metrics.

    Args:
        pred: scores ``[N, P, C]`` (N windows, P horizons, C cells).
        target: counts or occupancy ``[N, P, C]`` (occupied where > 0).
        mask: cells kept ``[C]`` (default all).
        thresholds: classification thresholds.

    Returns:
        ``{"mse": [P], "rmse": [P], "mean_mse", "mean_rmse", "by_threshold": {t: {metric: [P],
        "mean_<metric>": float}}}``; the mean of a classification metric is over horizons.
    """
    pred = np.asarray(pred, dtype=np.float64)
    occ = np.asarray(target) > 0
    if pred.shape != occ.shape or pred.ndim != 3:
        raise ValueError(
            f"pred and target must both be [N, P, C], got {pred.shape} and {occ.shape}"
        )
    if mask is not None:
        mask = np.asarray(mask, dtype=bool)
        if mask.shape != (pred.shape[2],):
            raise ValueError(f"mask must be [C] = [{pred.shape[2]}], got {mask.shape}")
        pred, occ = pred[:, :, mask], occ[:, :, mask]
    err = (pred - occ) ** 2
    mse = err.mean(axis=(0, 2))
    out: dict[str, object] = {
        "mse": mse.tolist(),
        "rmse": np.sqrt(mse).tolist(),
        "mean_mse": float(mse.mean()),
        "mean_rmse": float(np.sqrt(mse).mean()),
    }
    by: dict[str, dict[str, object]] = {}
    for th in thresholds:
        per = [classification(*confusion(pred[:, h], occ[:, h], th)) for h in range(pred.shape[1])]
        entry: dict[str, object] = {}
        for name in per[0]:
            values = np.array([m[name] for m in per])
            entry[name] = values.tolist()
            entry[f"mean_{name}"] = (
                float(np.nanmean(values)) if np.isfinite(values).any() else float("nan")
            )
        by[f"{th:.2f}"] = entry
    out["by_threshold"] = by
    return out
