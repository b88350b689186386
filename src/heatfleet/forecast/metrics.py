"""STAR's forecasting metrics (§4.3.3): regression and thresholded classification.

Predictions are occupancy scores in [0, 1] (or counts), targets occupancy (count > 0). A cell
is *predicted occupied* when its score exceeds the threshold (``>``, so threshold 0.00 means
"any belief at all", as in STAR's Table 6). Cells outside ``mask`` (nodes STAR omits:
never occupied in training) are excluded from every figure.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

SEED_THRESHOLDS = (0.0, 0.05, 0.10, 0.15, 0.25, 0.60)
"""The thresholds of STAR's Tables 4–6."""
CNN_THRESHOLDS = (0.2, 0.3, 0.4, 0.5, 0.6, 0.7)
"""The thresholds of STAR's Table 1."""
ALL_THRESHOLDS = tuple(sorted(set(SEED_THRESHOLDS) | set(CNN_THRESHOLDS)))
"""Every threshold STAR reports (0.00–0.70)."""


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


class MetricAccumulator:
    """Streams windows into the figures of :func:`evaluate` (sums of squared errors and
    confusion counts per horizon and threshold), so a test set never has to fit in memory.

    Args:
        horizon: P.
        thresholds: classification thresholds.
        mean_s: the ``mean_*`` figures average the first ``mean_s`` horizons (default all P).
    """

    def __init__(
        self, horizon: int, thresholds: Sequence[float] = SEED_THRESHOLDS, mean_s: int | None = None
    ) -> None:
        if mean_s is not None and not 1 <= mean_s <= horizon:
            raise ValueError(f"mean_s must lie in 1..{horizon}, got {mean_s}")
        self.horizon = horizon
        self.mean_s = horizon if mean_s is None else mean_s
        self.thresholds = tuple(float(t) for t in thresholds)
        self.sse = np.zeros(horizon)
        self.n = np.zeros(horizon, dtype=np.int64)
        # counts[t, h] = (tp, fp, tn, fn)
        self.counts = np.zeros((len(self.thresholds), horizon, 4), dtype=np.int64)
        self._order = np.argsort(self.thresholds, kind="stable")
        self._sorted = np.asarray(self.thresholds)[self._order]

    def add(
        self,
        pred: NDArray[np.floating],
        target: NDArray[np.floating],
        keep: NDArray[np.bool_] | None = None,
    ) -> None:
        """Add scores and counts (or occupancy) ``[N, P, C]`` of the kept cells (``keep
        [N, C]``: the cells each window counts, at every horizon; default all).

        One pass for all thresholds: each score's bin is the number of thresholds below it,
        so "score > threshold k" is "bin > k", and the confusion counts of every threshold are
        cumulative sums of two histograms per horizon (occupied cells, all cells).
        """
        pred = np.asarray(pred)
        if pred.dtype != np.float32:
            pred = pred.astype(np.float64)
        occ = np.asarray(target) > 0
        if pred.shape != occ.shape or pred.ndim != 3 or pred.shape[1] != self.horizon:
            raise ValueError(
                f"pred and target must both be [N, {self.horizon}, C], "
                f"got {pred.shape} and {occ.shape}"
            )
        if keep is not None:
            if keep.shape != (pred.shape[0], pred.shape[2]):
                raise ValueError(f"keep must be [N, C] = {pred.shape[::2]}, got {keep.shape}")
            rows, cells = np.nonzero(keep)  # the kept (window, cell) pairs, as [P, K] slices
            pred = pred[rows, :, cells].T[None]
            occ = occ[rows, :, cells].T[None]
        diff = pred - occ
        self.sse += np.einsum("nhc,nhc->h", diff, diff, dtype=np.float64)
        self.n += pred.shape[0] * pred.shape[2]
        k = len(self._sorted)
        size = (k + 1) * self.horizon
        key = np.searchsorted(_below(self._sorted, pred.dtype), pred, side="left")
        key += (k + 1) * np.arange(self.horizon)[None, :, None]
        hist_all = np.bincount(key.ravel(), minlength=size).reshape(self.horizon, k + 1)
        hist_pos = np.bincount(key[occ], minlength=size).reshape(self.horizon, k + 1)
        above_all = hist_all[:, ::-1].cumsum(axis=1)[:, ::-1]  # [:, j] = count of bins >= j
        above_pos = hist_pos[:, ::-1].cumsum(axis=1)[:, ::-1]
        n_cells = hist_all.sum(axis=1)
        n_pos = hist_pos.sum(axis=1)
        for j, idx in enumerate(self._order):
            tp = above_pos[:, j + 1]
            fp = above_all[:, j + 1] - tp
            fn = n_pos - tp
            self.counts[idx, :, 0] += tp
            self.counts[idx, :, 1] += fp
            self.counts[idx, :, 2] += n_cells - tp - fp - fn
            self.counts[idx, :, 3] += fn

    def result(self) -> dict[str, object]:
        """The figures so far, laid out as :func:`evaluate` returns them."""
        if not self.n.all():
            raise ValueError("no windows were added")
        mse = self.sse / self.n
        m = self.mean_s
        out: dict[str, object] = {
            "mse": mse.tolist(),
            "rmse": np.sqrt(mse).tolist(),
            "mean_s": m,
            "mean_mse": float(mse[:m].mean()),
            "mean_rmse": float(np.sqrt(mse[:m]).mean()),
        }
        by: dict[str, dict[str, object]] = {}
        for k, th in enumerate(self.thresholds):
            per = [
                classification(*(int(v) for v in self.counts[k, h])) for h in range(self.horizon)
            ]
            entry: dict[str, object] = {}
            for name in per[0]:
                values = np.array([m[name] for m in per])
                entry[name] = values.tolist()
                head = values[:m]
                entry[f"mean_{name}"] = (
                    float(np.nanmean(head)) if np.isfinite(head).any() else float("nan")
                )
            by[f"{th:.2f}"] = entry
        out["by_threshold"] = by
        return out


def _below(thresholds: NDArray[np.float64], dtype: np.dtype) -> NDArray[np.floating]:
    """``thresholds`` in ``dtype``, each rounded down, so that for scores of that dtype
    ``score > rounded`` holds exactly when ``score > threshold`` (float32 scores are binned
    without a float64 copy)."""
    t = thresholds.astype(dtype)
    return np.where(t.astype(np.float64) > thresholds, np.nextafter(t, dtype.type(-1)), t)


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
    target = np.asarray(target)
    if pred.shape != target.shape or pred.ndim != 3:
        raise ValueError(
            f"pred and target must both be [N, P, C], got {pred.shape} and {target.shape}"
        )
    if mask is not None:
        mask = np.asarray(mask, dtype=bool)
        if mask.shape != (pred.shape[2],):
            raise ValueError(f"mask must be [C] = [{pred.shape[2]}], got {mask.shape}")
        pred, target = pred[:, :, mask], target[:, :, mask]
    acc = MetricAccumulator(pred.shape[1], thresholds)
    acc.add(pred, target)
    return acc.result()
