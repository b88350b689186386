"""Calibration of beliefs: how well a belief matches the share of cells that turn out occupied,
and an isotonic map, fitted on validation windows, that makes beliefs match it.

A belief ``b`` is calibrated when, of the cells given ``b``, a share ``b`` is occupied. Beliefs
are grouped into bins: exactly-zero beliefs (the clamp of ``models.scores`` makes many, and
they are meaningful) in a bin of their own, the others in equal-width bins over (0, 1].
:class:`ReliabilityAccumulator` streams windows into per-horizon bin sums;
:meth:`~ReliabilityAccumulator.result` gives the expected and maximum calibration error and
the reliability curve. :func:`fit_isotonic` fits a :class:`CalibrationMap` on an accumulator
of validation windows with :data:`FIT_BINS` bins::

    stats = ReliabilityAccumulator(horizon, FIT_BINS)
    for pred, target in validation_windows:
        stats.add(pred, target)
    cmap = fit_isotonic(stats)  # cmap.to_dict() goes into JSON or a checkpoint's info
    calibrated = cmap.apply(beliefs)
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

N_BINS = 20
"""Equal-width bins over (0, 1] that reliability is measured in (exact zeros have their own)."""
FIT_BINS = 1000
"""The finer bins a calibration map is fitted on (its knots are their mean beliefs)."""
CURVE_SECONDS = (1, 10, 40)
"""The horizons whose reliability curves reports keep (:func:`kept_curves`)."""
METHOD = "isotonic"
"""The ``method`` a calibration map's dict names."""


def belief_bins(pred: NDArray[np.floating], n_bins: int) -> NDArray[np.intp]:
    """Bin of each belief (same shape as ``pred``): 0 for exactly 0, ``k`` in 1…``n_bins`` for
    ``[(k-1)/n_bins, k/n_bins)`` (less the 0), 1 in the last bin."""
    positive = np.minimum((pred * n_bins).astype(np.intp), n_bins - 1) + 1
    return np.where(pred > 0, positive, 0)


def _check(pred: ArrayLike, target: ArrayLike, horizon: int) -> tuple[NDArray, NDArray]:
    """``pred`` as float64 and ``target > 0``, both ``[N, horizon, C]``, beliefs in [0, 1]."""
    p = np.asarray(pred, dtype=np.float64)
    occ = np.asarray(target) > 0
    if p.shape != occ.shape or p.ndim != 3 or p.shape[1] != horizon:
        raise ValueError(
            f"pred and target must both be [N, {horizon}, C], got {p.shape} and {occ.shape}"
        )
    if p.size and not (p.min() >= 0.0 and p.max() <= 1.0):  # NaN fails both
        raise ValueError("beliefs must lie in [0, 1] (clamp raw outputs with models.scores)")
    return p, occ


def _keep_mask(keep: ArrayLike, shape: tuple[int, ...]) -> NDArray[np.bool_]:
    """The boolean ``[N, P, C]`` of ``keep [N, C]`` (the same cells at every horizon)."""
    k = np.asarray(keep)
    if k.dtype != np.bool_ or k.shape != (shape[0], shape[2]):
        raise ValueError(f"keep must be bool [N, C] = [{shape[0]}, {shape[2]}], got {k.shape}")
    return np.broadcast_to(k[:, None, :], shape)


def _curve(
    count: NDArray[np.int64], belief_sum: NDArray[np.float64], occupied: NDArray[np.int64]
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.int64]]:
    """``(mean belief, observed frequency, count)`` of one horizon's non-empty bins."""
    seen = count > 0
    return belief_sum[seen] / count[seen], occupied[seen] / count[seen], count[seen]


class ReliabilityAccumulator:
    """Streams windows into per-horizon, per-bin sums, so a data set never has to fit in memory.

    Args:
        horizon: P.
        n_bins: equal-width bins over (0, 1]; exact zeros are bin 0 (see :func:`belief_bins`).

    Attributes:
        count: ``[P, n_bins + 1]`` cells per horizon and bin.
        belief_sum: ``[P, n_bins + 1]`` sum of their beliefs.
        occupied: ``[P, n_bins + 1]`` how many of them were occupied.
    """

    def __init__(self, horizon: int, n_bins: int = N_BINS) -> None:
        if horizon < 1 or n_bins < 1:
            raise ValueError(f"horizon and n_bins must be >= 1, got {horizon} and {n_bins}")
        self.horizon, self.n_bins = horizon, n_bins
        self.count = np.zeros((horizon, n_bins + 1), dtype=np.int64)
        self.belief_sum = np.zeros((horizon, n_bins + 1))
        self.occupied = np.zeros((horizon, n_bins + 1), dtype=np.int64)

    def add(
        self,
        pred: ArrayLike,
        target: ArrayLike,
        keep: ArrayLike | None = None,
    ) -> None:
        """Add beliefs ``pred [N, P, C]`` in [0, 1] against counts or occupancy ``target
        [N, P, C]`` (occupied where > 0), counting only the cells where ``keep [N, C]`` (bool,
        per window, default all) is True."""
        p, occ = _check(pred, target, self.horizon)
        key = belief_bins(p, self.n_bins) + (self.n_bins + 1) * np.arange(self.horizon)[:, None]
        if keep is not None:
            sel = _keep_mask(keep, p.shape)
            key, p, occ = key[sel], p[sel], occ[sel]
        size, shape = self.count.size, self.count.shape
        self.count += np.bincount(key.ravel(), minlength=size).reshape(shape)
        self.belief_sum += np.bincount(key.ravel(), p.ravel(), minlength=size).reshape(shape)
        self.occupied += np.bincount(key[occ], minlength=size).reshape(shape)

    def result(self) -> dict[str, Any]:
        """The calibration so far, JSON-ready (empty bins are left out of the curves).

        Returns:
            ``{"ece": [P], "mce": [P], "mean_ece": float, "mean_mce": float, "curves": [P] of
            {"mean_belief": [K], "frequency": [K], "count": [K]}}``: the expected calibration
            error (count-weighted mean of ``|mean belief - observed frequency|`` over bins), the
            maximum one over non-empty bins, and per horizon the reliability curve of its K
            non-empty bins in belief order (the zero bin first, at mean belief 0).
        """
        if not self.count[0].any():
            raise ValueError("no cells were added")
        ece, mce, curves = [], [], []
        for h in range(self.horizon):
            mean, freq, count = _curve(self.count[h], self.belief_sum[h], self.occupied[h])
            gap = np.abs(mean - freq)
            ece.append(float((gap * count).sum() / count.sum()))
            mce.append(float(gap.max()))
            curves.append(
                {"mean_belief": mean.tolist(), "frequency": freq.tolist(), "count": count.tolist()}
            )
        return {
            "ece": ece,
            "mce": mce,
            "mean_ece": float(np.mean(ece)),
            "mean_mce": float(np.mean(mce)),
            "curves": curves,
        }


def kept_curves(
    result: Mapping[str, Any], seconds: Sequence[int] = CURVE_SECONDS
) -> dict[str, Any]:
    """A :meth:`ReliabilityAccumulator.result` with its curves only at ``seconds`` (those within
    its horizon), keyed by the second as a string: small enough for a report."""
    curves = result["curves"]
    kept = {str(s): curves[s - 1] for s in seconds if 1 <= s <= len(curves)}
    return {**result, "curves": kept}


def pav(y: ArrayLike, w: ArrayLike) -> NDArray[np.float64]:
    """Weighted isotonic regression by pool-adjacent-violators: the non-decreasing ``[K]`` that
    minimises ``sum(w * (fit - y) ** 2)`` for values ``y [K]`` and weights ``w [K]`` > 0."""
    yv, wv = np.asarray(y, dtype=np.float64), np.asarray(w, dtype=np.float64)
    if yv.shape != wv.shape or yv.ndim != 1 or not (wv > 0).all():
        raise ValueError(f"y and w must both be [K] with w > 0, got {yv.shape} and {wv.shape}")
    sums: list[float] = []  # per block: sum of w * y, sum of w, number of values
    weights: list[float] = []
    sizes: list[int] = []
    for yi, wi in zip(yv.tolist(), wv.tolist(), strict=True):
        s, v, n = yi * wi, wi, 1
        while sums and sums[-1] / weights[-1] > s / v:  # the block before is higher: pool
            s, v, n = s + sums.pop(), v + weights.pop(), n + sizes.pop()
        sums.append(s)
        weights.append(v)
        sizes.append(n)
    return np.repeat(np.divide(sums, weights), sizes)


def _row(d: Mapping[str, Any], key: str, h: int) -> NDArray[np.float64]:
    """``d[key][h]`` as a finite ``[K]`` (K >= 1) in [0, 1], or a ValueError naming it."""
    try:
        row = np.asarray(d[key][h], dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"calibration map: {key!r}[{h}] is not a list of numbers") from exc
    if row.ndim != 1 or row.size == 0:
        raise ValueError(f"calibration map: {key!r}[{h}] must be a non-empty list of numbers")
    if not (row.min() >= 0.0 and row.max() <= 1.0):
        raise ValueError(f"calibration map: {key!r}[{h}] has values outside [0, 1]")
    return row


class CalibrationMap:
    """A monotone non-decreasing map [0, 1] → [0, 1] per horizon, piecewise linear between
    knots and constant beyond the first and last.

    Args:
        beliefs: per horizon P, knots ``[K_h]`` strictly increasing in [0, 1].
        calibrated: per horizon, the calibrated beliefs ``[K_h]`` at the knots, non-decreasing
            in [0, 1].
    """

    def __init__(
        self, beliefs: Sequence[Sequence[float]], calibrated: Sequence[Sequence[float]]
    ) -> None:
        d = {"beliefs": beliefs, "calibrated": calibrated}
        if len(beliefs) == 0 or len(calibrated) != len(beliefs):
            raise ValueError(
                f"calibration map: 'calibrated' must list as many horizons as 'beliefs' (>= 1), "
                f"got {len(calibrated)} and {len(beliefs)}"
            )
        self.beliefs = [_row(d, "beliefs", h) for h in range(len(beliefs))]
        self.calibrated = [_row(d, "calibrated", h) for h in range(len(beliefs))]
        for h, (x, y) in enumerate(zip(self.beliefs, self.calibrated, strict=True)):
            if y.shape != x.shape:
                raise ValueError(f"calibration map: 'calibrated'[{h}] differs from 'beliefs'[{h}]")
            if (np.diff(x) <= 0).any():
                raise ValueError(f"calibration map: 'beliefs'[{h}] is not strictly increasing")
            if (np.diff(y) < 0).any():
                raise ValueError(f"calibration map: 'calibrated'[{h}] is not non-decreasing")

    @property
    def horizon(self) -> int:
        """P, the horizons the map calibrates."""
        return len(self.beliefs)

    def apply(
        self, beliefs: ArrayLike, rows: Sequence[int] | None = None
    ) -> NDArray[np.floating]:
        """Calibrated beliefs, shaped as ``beliefs [..., P, C]`` (float32 stays float32), or,
        with ``rows`` (horizon indices, 0 for 1 s ahead), ``beliefs [..., len(rows), C]`` of
        those horizons only, each through its own map."""
        b = np.asarray(beliefs)
        which = list(range(self.horizon)) if rows is None else [int(h) for h in rows]
        if b.ndim < 2 or b.shape[-2] != len(which):
            raise ValueError(f"beliefs must be [..., {len(which)}, C], got {b.shape}")
        if which and not (0 <= min(which) and max(which) < self.horizon):
            raise ValueError(f"rows must be horizon indices in 0..{self.horizon - 1}: {which}")
        out = np.empty(b.shape, dtype=np.result_type(b.dtype, np.float32))
        for k, h in enumerate(which):
            out[..., k, :] = np.interp(b[..., k, :], self.beliefs[h], self.calibrated[h])
        return out

    def to_dict(self) -> dict[str, Any]:
        """``{"method": "isotonic", "beliefs": [P][K_h], "calibrated": [P][K_h]}`` (lists of
        floats, for JSON and a checkpoint's ``info``)."""
        return {
            "method": METHOD,
            "beliefs": [x.tolist() for x in self.beliefs],
            "calibrated": [y.tolist() for y in self.calibrated],
        }

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> CalibrationMap:
        """The map of :meth:`to_dict`'s dict; a malformed one raises a ValueError naming the key."""
        for key in ("method", "beliefs", "calibrated"):
            if key not in d:
                raise ValueError(f"calibration map: missing key {key!r}")
        if d["method"] != METHOD:
            raise ValueError(f"calibration map: 'method' must be {METHOD!r}, got {d['method']!r}")
        for key in ("beliefs", "calibrated"):
            if not isinstance(d[key], Sequence) or isinstance(d[key], str):
                raise ValueError(f"calibration map: {key!r} must be a list per horizon")
        return cls(d["beliefs"], d["calibrated"])


def _knots(
    count: NDArray[np.int64], belief_sum: NDArray[np.float64], occupied: NDArray[np.int64]
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Isotonic knots of one horizon's bins: their mean beliefs and PAV-fitted frequencies, less
    the knots inside a run of equal values (interpolating between the run's ends is as flat)."""
    mean, freq, n = _curve(count, belief_sum, occupied)
    if mean.size == 0:
        raise ValueError("no cells to fit a calibration map on")
    fit = np.clip(pav(freq, n), 0.0, 1.0)
    inner = np.zeros(fit.size, dtype=bool)
    inner[1:-1] = (fit[1:-1] == fit[:-2]) & (fit[1:-1] == fit[2:])
    return mean[~inner], fit[~inner]


def fit_isotonic(stats: ReliabilityAccumulator) -> CalibrationMap:
    """The isotonic calibration map of validation windows, one per horizon.

    Per horizon, the bins' observed frequencies (weighted by their counts) are fitted by
    :func:`pav` against their mean beliefs, so the map is the least-squares non-decreasing one
    (constant within a bin: fit on :data:`FIT_BINS` bins). Exact zeros are a point of their own
    at belief 0, so 0 ↦ the share of zero-belief cells that were occupied, unless that share
    exceeds the next bins' (then PAV pools them, to stay monotone). Below the lowest and above
    the highest bin seen, the map is constant.
    """
    knots = [
        _knots(stats.count[h], stats.belief_sum[h], stats.occupied[h]) for h in range(stats.horizon)
    ]
    return CalibrationMap([x.tolist() for x, _ in knots], [y.tolist() for _, y in knots])
