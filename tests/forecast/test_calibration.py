"""Calibration of beliefs: reliability against hand-computed errors, the isotonic map, PAV against
a brute-force isotonic regression, streaming, keep masks, the map's dict and the figure."""

from __future__ import annotations

import json
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest

from heatfleet.forecast.calibration import (
    FIT_BINS,
    CalibrationMap,
    ReliabilityAccumulator,
    belief_bins,
    fit_isotonic,
    kept_curves,
    pav,
)
from heatfleet.forecast.figures import plot_reliability

Truth = Callable[[np.ndarray], np.ndarray]
SQUARE: tuple[Truth, Truth] = (np.square, np.sqrt)
"""True occupied frequency given the belief at horizons 1 and 2 (over- and under-confident)."""


def _sample(seed: int, truth: tuple[Truth, ...], n: int = 800, c: int = 250):
    """Beliefs ``[n, P, c]`` uniform on (0, 1) with every 5th cell exactly 0 (never occupied),
    and occupancy drawn with frequency ``truth[h](belief)`` at horizon h."""
    rng = np.random.default_rng(seed)
    pred = rng.random((n, len(truth), c))
    pred[:, :, ::5] = 0.0
    freq = np.stack([f(pred[:, h]) for h, f in enumerate(truth)], axis=1)
    return pred, rng.random(pred.shape) < freq


def _ece(pred: np.ndarray, target: np.ndarray) -> list[float]:
    acc = ReliabilityAccumulator(pred.shape[1])
    acc.add(pred, target)
    return acc.result()["ece"]


def test_bins_put_exact_zeros_alone_and_one_in_the_last_bin() -> None:
    pred = np.array([0.0, 1e-12, 0.049, 0.05, 0.5, 0.999, 1.0])
    assert belief_bins(pred, 20).tolist() == [0, 1, 1, 2, 11, 20, 20]


def test_hand_computed_reliability() -> None:
    # belief 0.1 on 10 cells, 1 occupied (calibrated); 0.5 on 4, 3 occupied (gap 0.25);
    # 0 on 6, none occupied: ECE = 4 * 0.25 / 20, MCE = 0.25
    pred = np.array([0.1] * 10 + [0.5] * 4 + [0.0] * 6)[None, None, :]
    target = np.array([1] + [0] * 9 + [2, 1, 1, 0] + [0] * 6)[None, None, :]
    acc = ReliabilityAccumulator(1)
    acc.add(pred, target)
    res = acc.result()
    assert res["ece"] == pytest.approx([0.05]) and res["mce"] == pytest.approx([0.25])
    curve = res["curves"][0]
    assert curve["mean_belief"] == pytest.approx([0.0, 0.1, 0.5])
    assert curve["frequency"] == pytest.approx([0.0, 0.1, 0.75])
    assert curve["count"] == [6, 10, 4]
    json.dumps(res, allow_nan=False)  # the 18 empty bins are left out: valid JSON


def test_calibrated_beliefs_have_ece_near_zero() -> None:
    pred, target = _sample(0, (lambda p: p, lambda p: p))
    acc = ReliabilityAccumulator(2)
    acc.add(pred, target)
    res = acc.result()
    assert max(res["ece"]) < 0.005  # sampling error alone: about 0.003
    assert res["curves"][0]["mean_belief"][0] == 0.0 and res["curves"][0]["frequency"][0] == 0.0


def test_known_miscalibration_gives_the_hand_computed_ece_and_isotonic_removes_it() -> None:
    # every bin's gap has one sign, so ECE = share of positive beliefs * E|p - f(p)|
    # = 0.8 * (1/2 - 1/3) for f = p² and 0.8 * (2/3 - 1/2) for f = √p
    pred, target = _sample(1, SQUARE)
    acc = ReliabilityAccumulator(2)
    acc.add(pred, target)
    res = acc.result()
    assert res["ece"] == pytest.approx([0.8 / 6, 0.8 / 6], abs=0.004)
    # f = p²: the largest gap is in [0.45, 0.5): 0.475 - (0.5³ - 0.45³) / 0.15
    assert res["mce"][0] == pytest.approx(0.475 - (0.5**3 - 0.45**3) / 0.15, abs=0.015)

    stats = ReliabilityAccumulator(2, FIT_BINS)
    stats.add(pred, target)
    cmap = fit_isotonic(stats)
    for h in range(2):  # the knots are the PAV fit of the bins, less those inside flat runs
        seen = stats.count[h] > 0
        n = stats.count[h, seen]
        full = pav(stats.occupied[h, seen] / n, n)
        assert cmap.beliefs[h].size < full.size
        grid = np.linspace(0.0, 1.0, 2001)
        expected = np.interp(grid, stats.belief_sum[h, seen] / n, full)
        assert np.allclose(np.interp(grid, cmap.beliefs[h], cmap.calibrated[h]), expected)
    fresh, fresh_target = _sample(2, SQUARE)
    assert max(_ece(cmap.apply(fresh), fresh_target)) < 0.01
    x = np.linspace(0.1, 0.9, 9)
    mapped = cmap.apply(np.stack([x, x])[None])[0]
    assert np.abs(mapped[0] - x**2).max() < 0.04  # one map per horizon: p² here, √p there
    assert np.abs(mapped[1] - np.sqrt(x)).max() < 0.04
    assert cmap.apply(np.zeros((1, 2, 1))).ravel().tolist() == [0.0, 0.0]  # zeros: never occupied


def _isotonic_brute_force(y: np.ndarray, w: np.ndarray) -> np.ndarray:
    """The min–max formula: fit_i = max over j <= i of min over k >= i of mean(y[j..k])."""

    def mean(a: int, b: int) -> float:
        return float(w[a : b + 1] @ y[a : b + 1] / w[a : b + 1].sum())

    k = y.size
    return np.array(
        [max(min(mean(a, b) for b in range(i, k)) for a in range(i + 1)) for i in range(k)]
    )


def test_pav_equals_the_hand_computed_and_brute_force_isotonic_fits() -> None:
    # 3, 2, 2 (weight 2) violate: pooled to (3 + 2 + 2 * 2) / 4
    fit = pav([1.0, 3.0, 2.0, 2.0, 5.0], [1.0, 1.0, 1.0, 2.0, 1.0])
    assert fit.tolist() == pytest.approx([1.0, 2.25, 2.25, 2.25, 5.0])
    rng = np.random.default_rng(3)
    for _ in range(30):
        y, w = rng.random(8), rng.integers(1, 5, 8).astype(float)
        fit = pav(y, w)
        assert (np.diff(fit) >= -1e-12).all()
        assert fit == pytest.approx(_isotonic_brute_force(y, w))
    assert pav([0.1, 0.2, 0.7], [1.0, 1.0, 1.0]).tolist() == [0.1, 0.2, 0.7]
    with pytest.raises(ValueError, match="w > 0"):
        pav([0.1, 0.2], [1.0, 0.0])


def test_exact_zeros_keep_their_frequency_unless_that_breaks_monotony() -> None:
    def fitted(zero_occupied: int) -> CalibrationMap:
        # 10 zero beliefs, `zero_occupied` of them occupied; 10 at 0.2 with 2 occupied
        pred = np.array([0.0] * 10 + [0.2] * 10)[None, None, :]
        target = np.zeros_like(pred)
        target[..., :zero_occupied] = 1
        target[..., 10:12] = 1
        stats = ReliabilityAccumulator(1, FIT_BINS)
        stats.add(pred, target)
        return fit_isotonic(stats)

    low = fitted(1)
    assert low.beliefs[0].tolist() == pytest.approx([0.0, 0.2])
    assert low.calibrated[0].tolist() == pytest.approx([0.1, 0.2])
    assert low.apply(np.array([[[0.0, 0.1, 0.2, 0.9]]])).ravel() == pytest.approx(
        [0.1, 0.15, 0.2, 0.2]
    )
    high = fitted(6)  # 0.6 at 0 > 0.2 at 0.2: pooled to 0.4 at both (a flat map)
    assert high.apply(np.array([[[0.0, 0.1, 0.2, 0.9]]])).ravel() == pytest.approx([0.4] * 4)


def test_streaming_in_chunks_equals_one_add() -> None:
    pred, target = _sample(4, SQUARE, n=30, c=40)
    whole, streamed = ReliabilityAccumulator(2), ReliabilityAccumulator(2)
    whole.add(pred, target)
    for chunk in (slice(0, 7), slice(7, 8), slice(8, 30)):
        streamed.add(pred[chunk], target[chunk])
    assert np.array_equal(streamed.count, whole.count)
    assert np.array_equal(streamed.occupied, whole.occupied)
    assert np.allclose(streamed.belief_sum, whole.belief_sum)
    assert streamed.result()["ece"] == pytest.approx(whole.result()["ece"])


def test_keep_masks_drop_exactly_the_masked_cells() -> None:
    pred, target = _sample(5, SQUARE, n=6, c=40)
    keep = np.random.default_rng(6).random((6, 40)) < 0.5
    masked, direct = ReliabilityAccumulator(2), ReliabilityAccumulator(2)
    masked.add(pred, target, keep)
    for i in range(6):
        direct.add(pred[i : i + 1][:, :, keep[i]], target[i : i + 1][:, :, keep[i]])
    assert np.array_equal(masked.count, direct.count)
    assert np.array_equal(masked.occupied, direct.occupied)
    assert np.allclose(masked.belief_sum, direct.belief_sum)
    assert masked.count.sum(axis=1).tolist() == [int(keep.sum())] * 2
    with pytest.raises(ValueError, match="keep must be bool"):
        masked.add(pred, target, keep[:, :10])


def test_bad_inputs_raise() -> None:
    acc = ReliabilityAccumulator(2)
    with pytest.raises(ValueError, match="no cells"):
        acc.result()
    with pytest.raises(ValueError, match=r"\[N, 2, C\]"):
        acc.add(np.zeros((1, 3, 4)), np.zeros((1, 3, 4)))
    with pytest.raises(ValueError, match=r"\[0, 1\]"):
        acc.add(np.full((1, 2, 4), 1.5), np.zeros((1, 2, 4)))
    with pytest.raises(ValueError, match=r"\[0, 1\]"):
        acc.add(np.full((1, 2, 4), np.nan), np.zeros((1, 2, 4)))


def test_map_dict_round_trips_through_json_and_malformed_dicts_raise() -> None:
    pred, target = _sample(7, SQUARE, n=50, c=50)
    stats = ReliabilityAccumulator(2, FIT_BINS)
    stats.add(pred, target)
    cmap = fit_isotonic(stats)
    d = json.loads(json.dumps(cmap.to_dict(), allow_nan=False))
    again = CalibrationMap.from_dict(d)
    beliefs = pred[:5].astype(np.float32)
    out = again.apply(beliefs)
    assert out.dtype == np.float32 and out.shape == beliefs.shape
    assert np.array_equal(out, cmap.apply(beliefs))
    assert ((out >= 0) & (out <= 1)).all()

    good = {"method": "isotonic", "beliefs": [[0.0, 0.5, 1.0]], "calibrated": [[0.1, 0.2, 0.9]]}
    CalibrationMap.from_dict(good)
    bad = [
        ({"calibrated": None}, "missing key 'calibrated'"),
        ({"method": "platt"}, "'method'"),
        ({"beliefs": "0.5"}, "'beliefs' must be a list"),
        ({"calibrated": [[0.1, 0.3, 0.2]]}, r"'calibrated'\[0\] is not non-decreasing"),
        ({"beliefs": [[0.0, 0.5, 0.5]]}, r"'beliefs'\[0\] is not strictly increasing"),
        ({"calibrated": [[0.1, 0.2]]}, r"'calibrated'\[0\] differs"),
        ({"calibrated": [[0.1, 0.2, 1.2]]}, r"'calibrated'\[0\] has values outside"),
        ({"beliefs": [[-0.1, 0.5, 1.0]]}, r"'beliefs'\[0\] has values outside"),
        ({"beliefs": [["a", 0.5, 1.0]]}, r"'beliefs'\[0\] is not a list"),
        ({"calibrated": [[0.1, 0.2, 0.9], [0.1, 0.2, 0.9]]}, "as many horizons"),
        ({"beliefs": [[]], "calibrated": [[]]}, r"'beliefs'\[0\] must be a non-empty"),
    ]
    for change, message in bad:
        broken = {**good, **change}
        if change.get("calibrated", 0) is None:
            del broken["calibrated"]
        with pytest.raises(ValueError, match=message):
            CalibrationMap.from_dict(broken)
    with pytest.raises(ValueError, match=r"\[\.\.\., 2, C\]"):
        cmap.apply(np.zeros((3, 4)))


def test_reliability_figure_is_written(tmp_path: Path) -> None:
    rng = np.random.default_rng(8)
    pred = rng.random((20, 40, 30))
    acc = ReliabilityAccumulator(40)
    acc.add(pred, rng.random(pred.shape) < pred)
    out = tmp_path / "figs" / "reliability.png"
    kept = kept_curves(acc.result(), (1, 10, 40, 60))
    assert list(kept["curves"]) == ["1", "10", "40"] and len(kept["ece"]) == 40
    plot_reliability(kept["curves"], out, "calibration, test")
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and out.stat().st_size > 1000
    assert [p.name for p in out.parent.iterdir()] == ["reliability.png"]  # no temporary left


def test_a_map_applied_to_some_horizons_maps_each_by_its_own_row() -> None:
    cmap = CalibrationMap([[0.0, 1.0], [0.0, 0.5, 1.0], [0.0, 1.0]],
                          [[0.0, 0.5], [0.1, 0.2, 0.9], [0.5, 1.0]])  # fmt: skip
    b = np.random.default_rng(0).random((2, 3, 7)).astype(np.float32)
    full = cmap.apply(b)
    assert np.array_equal(cmap.apply(b[:, [2, 0]], rows=[2, 0]), full[:, [2, 0]])
    with pytest.raises(ValueError, match=r"beliefs must be \[\.\.\., 2, C\]"):
        cmap.apply(b, rows=[0, 1])
    with pytest.raises(ValueError, match="horizon indices in 0..2"):
        cmap.apply(b[:, :1], rows=[3])
