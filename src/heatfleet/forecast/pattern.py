"""The local-pattern reference: a cell's next seconds looked up from the occupied cells around
it in the last frames.

A cell's key is the occupancy of its ``(2r+1)²`` neighbourhood in each of the last ``frames``
frames (one bit per cell and frame, cells off the grid empty) and the bin of its occupancy prior
(``prior_bins`` quantiles of the training average over the cells some training run occupied).
Fitted on a layout's training runs, the table holds per key how often the cell was occupied
``h`` seconds later, for every horizon ``h``; a prediction shrinks that share towards the cell's
prior with the weight of ``shrink`` observations, so a key seen rarely (or never) says little.

The table knows where a neighbour walked from (a walker in the west cell a second ago and here
now) and nothing beyond the neighbourhood: no learning, no parameters but the key's shape, the
strongest simple reference one second ahead.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from heatfleet.config import ForecastPatternConfig
from heatfleet.grid import GridSpec


def neighbourhood_keys(occ: NDArray[np.bool_], grid: GridSpec, radius: int) -> NDArray[np.int64]:
    """The neighbourhood bits of every cell.

    Shapes:
        occ: ``[n, F, C]`` occupancy of ``F`` frames (oldest first) over ``grid``'s cells.
        return: ``[n, C]``, bit ``(f · S + dy) · S + dx`` from the top (``S = 2r + 1``) set when
        the cell at offset ``(dy - r, dx - r)`` is occupied in frame ``f``.
    """
    n, frames, _ = occ.shape
    ny, nx = grid.shape
    side = 2 * radius + 1
    pad = ((0, 0), (0, 0), (radius, radius), (radius, radius))
    g = np.pad(np.asarray(occ, dtype=bool).reshape(n, frames, ny, nx), pad)
    key = np.zeros((n, ny, nx), dtype=np.int64)
    for f in range(frames):
        for dy in range(side):
            for dx in range(side):
                key <<= 1
                key |= g[:, f, dy : dy + ny, dx : dx + nx]
    return key.reshape(n, ny * nx)


def prior_bins(prior: NDArray[np.floating], n_bins: int) -> NDArray[np.int64]:
    """``[C]`` bin of each cell's prior: 0 for cells never occupied in training, else the
    quantile bin ``1 … n_bins`` among the occupied cells' priors."""
    prior = np.asarray(prior, dtype=np.float64)
    occupied = prior[prior > 0]
    if occupied.size == 0:
        return np.zeros(prior.size, dtype=np.int64)
    edges = np.quantile(occupied, np.linspace(0.0, 1.0, n_bins + 1)[1:-1])
    return np.where(prior > 0, 1 + np.digitize(prior, edges), 0).astype(np.int64)


@dataclass(frozen=True)
class LocalPattern:
    """A fitted table (:meth:`fit`); :meth:`predict` gives beliefs for histories.

    Attributes:
        grid: the layout's grid.
        spec: the key's shape and the shrinkage.
        prior: ``[C]`` occupancy prior (the training average).
        bins: ``[C]`` prior bin per cell (:func:`prior_bins`).
        keys: ``[K]`` sorted keys seen in training.
        counts: ``[K]`` how often each key was seen.
        hits: ``[P, K]`` how often the cell was occupied ``h + 1`` seconds after the key.
    """

    grid: GridSpec
    spec: ForecastPatternConfig
    prior: NDArray[np.float64]
    bins: NDArray[np.int64]
    keys: NDArray[np.int64]
    counts: NDArray[np.float64]
    hits: NDArray[np.float64]

    @classmethod
    def fit(
        cls,
        runs: Sequence[NDArray[np.integer]],
        grid: GridSpec,
        prior: NDArray[np.floating],
        horizon: int,
        spec: ForecastPatternConfig,
    ) -> LocalPattern:
        """The table of training ``runs`` (frames ``[T_r, C]``, counts or occupancy), keyed
        every ``spec.stride`` seconds, for horizons ``1 … horizon``.

        Raises:
            ValueError: when no run is longer than ``spec.frames + horizon`` frames.
        """
        bins = prior_bins(prior, spec.prior_bins)
        tables = [_run_table(np.asarray(f) > 0, grid, bins, horizon, spec) for f in runs]
        parts = [p for p in tables if p is not None]
        if not parts:
            raise ValueError(f"no run has more than {spec.frames + horizon} frames")
        keys = np.unique(np.concatenate([k for k, _, _ in parts]))
        counts = np.zeros(keys.size)
        hits = np.zeros((horizon, keys.size))
        for k, c, h in parts:
            j = np.searchsorted(keys, k)
            counts[j] += c
            hits[:, j] += h
        prior64: NDArray[np.float64] = np.asarray(prior, dtype=np.float64)
        return cls(grid, spec, prior64, bins, keys, counts, hits)

    def key_of(self, occ: NDArray[np.bool_]) -> NDArray[np.int64]:
        """``[n, F, C]`` occupancy (the last ``spec.frames`` frames) -> ``[n, C]`` keys."""
        bits = neighbourhood_keys(occ, self.grid, self.spec.radius)
        return bits * (self.spec.prior_bins + 1) + self.bins[None, :]

    def predict(self, history: NDArray[np.number[Any]]) -> NDArray[np.float64]:
        """Beliefs ``[B, P, C]`` for histories ``[B, Q, C]`` (``Q >= spec.frames``)."""
        frames = self.spec.frames
        if history.ndim != 3 or history.shape[1] < frames or history.shape[2] != self.prior.size:
            raise ValueError(
                f"history {history.shape} must be [B, Q >= {frames}, {self.prior.size}]"
            )
        key = self.key_of(np.asarray(history)[:, -frames:] > 0)
        j = np.minimum(np.searchsorted(self.keys, key), self.keys.size - 1)
        seen = self.keys[j] == key
        counts = np.where(seen, self.counts[j], 0.0)[:, None, :]
        hits = np.where(seen[:, None, :], self.hits[:, j].transpose(1, 0, 2), 0.0)
        shrink = self.spec.shrink
        return (hits + shrink * self.prior[None, None, :]) / (counts + shrink)


def _run_table(
    occ: NDArray[np.bool_],
    grid: GridSpec,
    bins: NDArray[np.int64],
    horizon: int,
    spec: ForecastPatternConfig,
) -> tuple[NDArray[np.int64], NDArray[np.float64], NDArray[np.float64]] | None:
    """One run's ``(keys [K], counts [K], hits [P, K])``, or None when it is too short."""
    t = np.arange(spec.frames - 1, occ.shape[0] - horizon, spec.stride)
    if t.size == 0:
        return None
    window = np.stack([occ[t - spec.frames + 1 + f] for f in range(spec.frames)], axis=1)
    bits = neighbourhood_keys(window, grid, spec.radius)
    keys, inverse = np.unique(bits * (spec.prior_bins + 1) + bins[None, :], return_inverse=True)
    inverse = inverse.reshape(-1)
    counts = np.bincount(inverse, minlength=keys.size).astype(np.float64)
    hits = np.stack(
        [
            np.bincount(inverse, weights=occ[t + h].reshape(-1), minlength=keys.size)
            for h in range(1, horizon + 1)
        ]
    ).astype(np.float64)
    return keys.astype(np.int64), counts, hits
