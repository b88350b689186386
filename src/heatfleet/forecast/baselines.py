"""Forecasting baselines, evaluated by the same code as the learned models (STAR §4).

All take the history ``[N, Q, C]`` (occupancy or counts of the last Q frames) and return scores
``[N, P, C]`` in [0, 1] for the next P frames.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray


def persistence(history: NDArray[np.floating], horizon: int) -> NDArray[np.float64]:
    """The last frame's occupancy, for every horizon."""
    last = (np.asarray(history)[:, -1] > 0).astype(np.float64)
    return np.repeat(last[:, None, :], horizon, axis=1)


def history_mean(history: NDArray[np.floating], horizon: int) -> NDArray[np.float64]:
    """The share of the Q past frames in which each cell was occupied, for every horizon."""
    mean = (np.asarray(history) > 0).mean(axis=1)
    return np.repeat(mean[:, None, :], horizon, axis=1)


def layout_average(
    history: NDArray[np.floating], horizon: int, occupancy: NDArray[np.floating]
) -> NDArray[np.float64]:
    """The layout's average occupancy probability ``[C]`` (from training runs), everywhere."""
    occ = np.asarray(occupancy, dtype=np.float64).reshape(-1)
    n = np.asarray(history).shape[0]
    if occ.size != np.asarray(history).shape[2]:
        raise ValueError(
            f"average has {occ.size} cells, the history {np.asarray(history).shape[2]}"
        )
    return np.broadcast_to(occ, (n, horizon, occ.size)).copy()
