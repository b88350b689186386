"""STAR's forecasting tables (§4.2.4, §4.3.5, §4.3.7) beside ours, as Markdown.

STAR's figures come from its own simulations; ours from heatfleet's. Every table labels
the two columns so nobody reads them as one experiment.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

STAR_TABLE1 = {  # workers -> threshold -> (avg RMSE, accuracy, recall, precision)
    50: {0.2: (0.566, 0.599, 0.896, 0.077), 0.3: (0.333, 0.867, 0.650, 0.125),
         0.4: (0.239, 0.926, 0.468, 0.170), 0.5: (0.184, 0.957, 0.338, 0.221),
         0.6: (0.124, 0.984, 0.261, 0.742), 0.7: (0.123, 0.984, 0.246, 0.744)},
    100: {0.2: (0.576, 0.583, 0.919, 0.130), 0.3: (0.367, 0.839, 0.774, 0.206),
          0.4: (0.245, 0.924, 0.654, 0.314), 0.5: (0.198, 0.952, 0.525, 0.418),
          0.6: (0.147, 0.978, 0.476, 0.855), 0.7: (0.153, 0.976, 0.414, 0.856)},
}  # fmt: skip
STAR_TABLE23 = {  # workers -> second -> (RMSE, accuracy, recall, precision)
    50: {1: (0.080, 0.989, 0.856, 0.648), 15: (0.385, 0.809, 0.830, 0.077),
         30: (0.613, 0.584, 0.957, 0.041), 60: (0.842, 0.267, 1.0, 0.026)},
    100: {1: (0.123, 0.974, 0.803, 0.747), 15: (0.385, 0.809, 0.837, 0.147),
          30: (0.614, 0.581, 0.919, 0.073), 60: (0.865, 0.227, 0.997, 0.054)},
}  # fmt: skip
STAR_TABLE4 = {  # variant -> threshold -> (balanced accuracy, recall, precision, F2)
    "learnable": {0.0: (0.707, 0.982, 0.156, 0.474), 0.05: (0.832, 0.903, 0.290, 0.630),
                  0.10: (0.858, 0.805, 0.484, 0.711), 0.15: (0.855, 0.762, 0.603, 0.723),
                  0.25: (0.842, 0.708, 0.753, 0.716), 0.60: (0.805, 0.616, 0.913, 0.658)},
    "unweighted": {0.0: (0.618, 0.982, 0.120, 0.404), 0.05: (0.807, 0.885, 0.254, 0.591),
                   0.10: (0.842, 0.780, 0.456, 0.683), 0.15: (0.839, 0.729, 0.603, 0.700),
                   0.25: (0.825, 0.673, 0.761, 0.689), 0.60: (0.791, 0.588, 0.912, 0.633)},
}  # fmt: skip
STAR_TABLE4_MSE = {"learnable": 0.4095, "unweighted": 0.4501}
STAR_TABLE5 = {  # feature set -> MSE
    ("workbench", "coffee", "wall"): 0.4095, ("workbench", "wall"): 0.4132,
    ("workbench", "coffee"): 0.4128, ("coffee", "wall"): 0.4145, ("workbench",): 0.4164,
    ("coffee",): 0.4177, ("wall",): 0.4149, (): 0.4219,
}  # fmt: skip
STAR_TABLE6 = {  # feature set -> metric -> values at 0.00, 0.05, 0.10, 0.15, 0.25, 0.60
    ("workbench", "coffee", "wall"): {
        "balanced_accuracy": (0.774, 0.878, 0.898, 0.896, 0.887, 0.843),
        "precision": (0.199, 0.383, 0.563, 0.665, 0.779, 0.924),
        "recall": (0.979, 0.913, 0.867, 0.836, 0.797, 0.692)},
    ("workbench", "wall"): {"balanced_accuracy": (0.709, 0.869, 0.891, 0.890, 0.880, 0.837),
                            "precision": (0.155, 0.347, 0.531, 0.647, 0.776, 0.927),
                            "recall": (0.987, 0.923, 0.862, 0.827, 0.783, 0.679)},
    ("wall",): {"balanced_accuracy": (0.715, 0.858, 0.882, 0.881, 0.869, 0.827),
                "precision": (0.160, 0.325, 0.501, 0.620, 0.766, 0.926),
                "recall": (0.986, 0.920, 0.853, 0.814, 0.763, 0.660)},
    (): {"balanced_accuracy": (0.700, 0.857, 0.882, 0.882, 0.870, 0.827),
         "precision": (0.151, 0.323, 0.495, 0.615, 0.765, 0.928),
         "recall": (0.983, 0.918, 0.855, 0.817, 0.768, 0.659)},
}  # fmt: skip
STGNN_THRESHOLDS = (0.0, 0.05, 0.10, 0.15, 0.25, 0.60)
TABLE23_THRESHOLD = 0.5
"""STAR does not say at which threshold Tables 2–3 classify; we use 0.5."""

Metrics = Mapping[str, Any]
"""One predictor's output of :func:`heatfleet.forecast.metrics.MetricAccumulator.result`."""


def fmt(value: float | None, digits: int = 3) -> str:
    """``digits`` decimals; ``–`` for a missing or undefined figure."""
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return "–"
    return f"{value:.{digits}f}"


def _th(m: Metrics, th: float) -> Mapping[str, Any]:
    return m["by_threshold"][f"{th:.2f}"]


def _mean_over(values: Sequence[float], horizons: int | None = None) -> float:
    arr = np.asarray(values[:horizons] if horizons else values, dtype=float)
    return float(np.nanmean(arr)) if np.isfinite(arr).any() else float("nan")


def _binarised_rmse(m: Metrics, th: float) -> float:
    """Mean over horizons of the RMSE of the thresholded prediction (``sqrt(1 - accuracy)``),
    which is what STAR's Table 1 reports (its RMSE changes with the threshold)."""
    acc = np.asarray(_th(m, th)["accuracy"], dtype=float)
    return float(np.nanmean(np.sqrt(1.0 - acc)))


def table1(ours: Mapping[int, Mapping[str, Metrics | None]]) -> str:
    """The CNN over all horizons per threshold, by worker count (STAR Table 1); ``ours``:
    ``{workers: {column label (a CNN scheme): metrics}}``, means over every horizon."""
    labels = list(next(iter(ours.values()), {}))
    lines = [
        f"| workers | threshold | avg RMSE (STAR / {' / '.join(labels)}) | avg accuracy "
        "| avg recall | avg precision |",
        "|---|---|---|---|---|---|",
    ]
    for w, rows in STAR_TABLE1.items():
        for th, star in rows.items():
            columns = [_table1_figures(ours.get(w, {}).get(label), th) for label in labels]
            cells = " | ".join(
                " / ".join(fmt(v) for v in (s, *(c[k] for c in columns)))
                for k, s in enumerate(star)
            )
            lines.append(f"| {w} | {th:.1f} | {cells} |")
    return "\n".join(lines)


def _table1_figures(m: Metrics | None, th: float) -> tuple[float | None, ...]:
    """Table 1's binarised RMSE, accuracy, recall and precision, means over all horizons."""
    if m is None:
        return (None,) * 4
    t = _th(m, th)
    return (
        _binarised_rmse(m, th),
        *(_mean_over(t[k]) for k in ("accuracy", "recall", "precision")),
    )


TABLE23_SECONDS = (1, 5, 10, 15, 20, 30, 40, 60)
"""The rows of Tables 2–3: STAR's 1, 15, 30 and 60 s and the horizons between."""


def table23(ours: Mapping[str, Metrics | None], workers: int) -> str:
    """The CNN at single horizons (STAR Tables 2 and 3); ``ours``: ``{column label: metrics}``
    (a row past a model's horizon shows –)."""
    labels = list(ours)
    lines = [
        f"| second | RMSE (STAR / {' / '.join(labels)}) | accuracy | recall | precision |",
        "|---|---|---|---|---|",
    ]
    for s in TABLE23_SECONDS:
        star = STAR_TABLE23[workers].get(s, (None,) * 4)
        columns = [_table23_figures(ours[label], s) for label in labels]
        cells = " | ".join(
            " / ".join(fmt(v) for v in (a, *(c[k] for c in columns))) for k, a in enumerate(star)
        )
        lines.append(f"| {s} | {cells} |")
    return "\n".join(lines)


def _table23_figures(m: Metrics | None, s: int) -> tuple[float | None, ...]:
    """RMSE, accuracy, recall and precision at second ``s`` (threshold
    :data:`TABLE23_THRESHOLD`)."""
    if m is None or s > len(m["mse"]):
        return (None,) * 4
    t = _th(m, TABLE23_THRESHOLD)
    return (m["rmse"][s - 1], t["accuracy"][s - 1], t["recall"][s - 1], t["precision"][s - 1])


def table4(learnable: Metrics | None, unweighted: Metrics | None) -> str:
    """Learnable against unweighted edges, means over all horizons (STAR Table 4)."""
    lines = [
        "| variant | threshold | balanced accuracy (STAR / ours) | recall | precision | F2 |",
        "|---|---|---|---|---|---|",
    ]
    for variant, m in (("learnable", learnable), ("unweighted", unweighted)):
        for th, star in STAR_TABLE4[variant].items():
            keys = ("mean_balanced_accuracy", "mean_recall", "mean_precision", "mean_f2")
            mine = (None,) * 4 if m is None else tuple(_th(m, th)[k] for k in keys)
            cells = " | ".join(f"{fmt(a)} / {fmt(b)}" for a, b in zip(star, mine, strict=True))
            lines.append(f"| {variant} | {th:.2f} | {cells} |")
        ours_mse = None if m is None else m["mean_mse"]
        lines.append(
            f"| {variant} | MSE | {fmt(STAR_TABLE4_MSE[variant], 4)} / {fmt(ours_mse, 4)} | | | |"
        )
    return "\n".join(lines)


def feature_key(features: Sequence[str]) -> tuple[str, ...]:
    """STAR's spelling of a feature set (the rows of Tables 5 and 6)."""
    return tuple(f for f in ("workbench", "coffee", "wall") if f in features)


def table5(ours: Mapping[tuple[str, ...], Metrics]) -> str:
    """MSE by contextual feature set (STAR Table 5); ``ours`` keyed by feature tuples."""
    lines = ["| contextual features | MSE (STAR / ours) |", "|---|---|"]
    for key, star in STAR_TABLE5.items():
        m = ours.get(key)
        label = " + ".join(f.capitalize() for f in key) or "None"
        ours_mse = None if m is None else m["mean_mse"]
        lines.append(f"| {label} | {fmt(star, 4)} / {fmt(ours_mse, 4)} |")
    return "\n".join(lines)


def table6(ours: Mapping[tuple[str, ...], Metrics], horizons: int = 10) -> str:
    """Classification over the first ``horizons`` seconds by feature set (STAR Table 6)."""
    head = " | ".join(f"{t:.2f}" for t in STGNN_THRESHOLDS)
    lines = [f"| features | metric (STAR / ours) | {head} |", "|---|---|" + "---|" * 6]
    keys = sorted(set(STAR_TABLE6) | set(ours), key=lambda k: (-len(k), k))
    for key in keys:
        label = " + ".join(f.capitalize() for f in key) or "None"
        star = STAR_TABLE6.get(key)
        m = ours.get(key)
        for metric in ("balanced_accuracy", "precision", "recall"):
            cells = []
            for k, th in enumerate(STGNN_THRESHOLDS):
                s = None if star is None else star[metric][k]
                o = None if m is None else _mean_over(_th(m, th)[metric], horizons)
                cells.append(f"{fmt(s)} / {fmt(o)}")
            lines.append(f"| {label} | {metric.replace('_', ' ')} | {' | '.join(cells)} |")
    return "\n".join(lines)
