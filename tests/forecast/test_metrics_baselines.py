"""Forecast metrics against hand-computed values; baselines; windows over runs."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from heatfleet.errors import HeatmapFormatError
from heatfleet.forecast.baselines import history_mean, layout_average, persistence
from heatfleet.forecast.metrics import MetricAccumulator, classification, confusion, evaluate
from heatfleet.forecast.windows import Windows, dense_frames
from heatfleet.grid import GridSpec
from heatfleet.heatmap.frame import HeatmapMeta
from heatfleet.heatmap.parquet import write_heatmaps
from tests.conftest import random_run


def test_confusion_and_classification_by_hand() -> None:
    pred = np.array([0.9, 0.2, 0.6, 0.0, 0.1])
    target = np.array([True, True, False, False, False])
    assert confusion(pred, target, 0.5) == (1, 1, 2, 1)
    m = classification(1, 1, 2, 1)
    assert m["accuracy"] == pytest.approx(3 / 5)
    assert m["recall"] == pytest.approx(1 / 2) and m["precision"] == pytest.approx(1 / 2)
    assert m["balanced_accuracy"] == pytest.approx((1 / 2 + 2 / 3) / 2)
    assert m["f2"] == pytest.approx(5 * 1 / (5 * 1 + 4 * 1 + 1))
    # threshold 0.00 counts any belief as occupied; the zero score stays unoccupied
    assert confusion(pred, target, 0.0) == (2, 2, 1, 0)
    assert math.isnan(classification(0, 0, 5, 0)["recall"])  # undefined, not invented


def test_evaluate_shapes_masks_and_perfect_scores() -> None:
    rng = np.random.default_rng(0)
    target = (rng.random((6, 3, 10)) < 0.3).astype(np.uint8)
    perfect = evaluate(target.astype(float), target)
    assert perfect["mse"] == [0.0, 0.0, 0.0]
    assert perfect["by_threshold"]["0.10"]["mean_balanced_accuracy"] == pytest.approx(1.0)
    mask = np.ones(10, dtype=bool)
    mask[0] = False
    noisy = target.astype(float)
    noisy[:, :, 0] = 1 - noisy[:, :, 0]  # all wrong on the masked-out cell
    assert evaluate(noisy, target, mask)["mean_mse"] == 0.0
    assert evaluate(noisy, target)["mean_mse"] > 0.0
    with pytest.raises(ValueError, match=r"\[N, P, C\]"):
        evaluate(noisy[0], target[0])


def test_baselines() -> None:
    hist = np.zeros((2, 4, 3))
    hist[0, -1, 1] = 2
    hist[0, :2, 2] = 1
    p = persistence(hist, 5)
    assert p.shape == (2, 5, 3) and p[0, 4].tolist() == [0, 1, 0]
    m = history_mean(hist, 2)
    assert m[0, 1].tolist() == [0, 0.25, 0.5]
    avg = layout_average(hist, 3, np.array([0.1, 0.2, 0.3]))
    assert avg.shape == (2, 3, 3) and avg[1, 2].tolist() == [0.1, 0.2, 0.3]
    with pytest.raises(ValueError, match="cells"):
        layout_average(hist, 3, np.zeros(4))


def test_persistence_is_perfect_on_a_still_scene() -> None:
    frames = np.zeros((20, 4), dtype=np.uint8)
    frames[:, 2] = 1
    windows = np.stack([frames[t - 3 : t] for t in range(3, 15)])
    targets = np.stack([frames[t : t + 5] for t in range(3, 15)])
    res = evaluate(persistence(windows, 5), targets)
    assert res["mean_mse"] == 0.0


def test_windows_over_runs(tmp_path: Path) -> None:
    paths = []
    for seed in (1, 2):
        meta, frames = random_run(n_frames=30, seed=seed)
        write_heatmaps(tmp_path / f"{seed}.parquet", meta, frames)
        paths.append(tmp_path / f"{seed}.parquet")
    w = Windows.from_runs(paths, q=5, p=10, stride=2)
    assert len(w) == 2 * len(range(5, 21, 2))
    hist, targ = w.batch(np.array([0, len(w) - 1]))
    assert hist.shape == (2, 5, 35) and targ.shape == (2, 10, 35) and hist.dtype == np.uint8
    _, frames = random_run(n_frames=30, seed=2)
    _, t = w.index[-1]
    assert np.array_equal(targ[1], frames.reshape(30, -1)[t : t + 10])
    assert w.never_occupied().dtype == bool
    grid, cached = dense_frames(paths[0], tmp_path / "cache.npy")
    assert grid == w.grid
    assert isinstance(cached, np.memmap) and np.array_equal(np.asarray(cached), w.runs[0])


def test_windows_refuse_mixed_grids_and_short_runs(tmp_path: Path) -> None:
    meta, frames = random_run(n_frames=30)
    write_heatmaps(tmp_path / "a.parquet", meta, frames)
    other = HeatmapMeta(GridSpec(0, 0, 1, 3, 3), "b", "toy", duration_s=30)
    write_heatmaps(tmp_path / "b.parquet", other, np.zeros((30, 3, 3), np.uint8))
    with pytest.raises(HeatmapFormatError, match="one dataset needs one grid"):
        Windows.from_runs([tmp_path / "a.parquet", tmp_path / "b.parquet"], q=5, p=10)
    with pytest.raises(HeatmapFormatError, match="too few for q \\+ p = 45"):
        Windows.from_runs([tmp_path / "a.parquet"], q=5, p=40)


def test_streaming_accumulator_equals_one_shot_evaluation() -> None:
    rng = np.random.default_rng(4)
    pred = rng.random((9, 4, 12))
    target = (rng.random((9, 4, 12)) < 0.25) * rng.integers(1, 3, (9, 4, 12))
    whole = evaluate(pred, target, thresholds=(0.0, 0.3, 0.6))
    acc = MetricAccumulator(4, (0.0, 0.3, 0.6))
    for chunk in (slice(0, 2), slice(2, 7), slice(7, 9)):
        acc.add(pred[chunk], target[chunk])
    streamed = acc.result()
    assert streamed["mse"] == pytest.approx(whole["mse"])
    for th in ("0.00", "0.30", "0.60"):
        for k, v in whole["by_threshold"][th].items():
            assert streamed["by_threshold"][th][k] == pytest.approx(v, nan_ok=True)
    with pytest.raises(ValueError, match="no windows"):
        MetricAccumulator(4).result()


def test_accumulator_counts_equal_direct_confusion_at_ties_and_unsorted_thresholds() -> None:
    rng = np.random.default_rng(7)
    pred = rng.choice([0.0, 0.05, 0.1, 0.2, 0.5, 1.0], size=(5, 3, 40))  # scores on thresholds
    target = rng.random((5, 3, 40)) < 0.3
    thresholds = (0.5, 0.0, 0.1, 0.05)
    acc = MetricAccumulator(3, thresholds)
    acc.add(pred, target)
    for k, th in enumerate(thresholds):
        for h in range(3):
            assert tuple(acc.counts[k, h]) == confusion(pred[:, h], target[:, h], th)


def test_kept_cells_count_as_if_only_they_were_given_and_means_cover_mean_s() -> None:
    rng = np.random.default_rng(11)
    pred = rng.random((5, 6, 30))
    target = rng.random((5, 6, 30)) < 0.3
    keep = rng.random((5, 30)) < 0.4
    masked = MetricAccumulator(6, (0.1, 0.5), mean_s=4)
    masked.add(pred, target, keep)
    each = MetricAccumulator(6, (0.1, 0.5), mean_s=4)
    for w in range(5):  # the kept cells of each window on their own
        each.add(pred[w : w + 1][:, :, keep[w]], target[w : w + 1][:, :, keep[w]])
    a, b = masked.result(), each.result()
    assert a["mse"] == pytest.approx(b["mse"]) and np.array_equal(masked.counts, each.counts)
    assert a["mean_s"] == 4 and a["mean_mse"] == pytest.approx(np.mean(a["mse"][:4]))
    recall = a["by_threshold"]["0.10"]["recall"]
    assert a["by_threshold"]["0.10"]["mean_recall"] == pytest.approx(np.mean(recall[:4]))
    with pytest.raises(ValueError, match="keep must be"):
        masked.add(pred, target, keep[:, :10])
    with pytest.raises(ValueError, match="mean_s"):
        MetricAccumulator(6, mean_s=7)


def test_float32_scores_count_as_their_float64_values_at_every_threshold() -> None:
    rng = np.random.default_rng(3)
    thresholds = (0.0, 0.05, 0.1, 0.15, 0.3, 0.7)
    edge = np.array(thresholds, dtype=np.float32)  # scores on (float32-rounded) thresholds
    pred = np.concatenate([rng.random(200, dtype=np.float32), edge, np.nextafter(edge, 1)])
    pred = np.tile(pred, (2, 1)).reshape(2, 1, -1)
    target = rng.random(pred.shape) < 0.3
    single, double = MetricAccumulator(1, thresholds), MetricAccumulator(1, thresholds)
    single.add(pred, target)
    double.add(pred.astype(np.float64), target)
    assert np.array_equal(single.counts, double.counts)
    assert single.result()["mse"] == pytest.approx(double.result()["mse"], rel=1e-6)
