"""Forecast layers for the path follower: where workers will be ``h`` seconds ahead.

:class:`OracleBeliefs` reads the recording's own future frames (STAR step 10b: the upper bound
of what a forecaster can give); :class:`LearnedBeliefs` asks a trained forecaster
(:class:`heatfleet.forecast.predict.Forecaster`) on the last ``q`` frames, as a deployed robot
would. Both return occupancy in [0, 1] per cell, flat ``[H, ny*nx]``.
"""

from __future__ import annotations

from collections import OrderedDict
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Protocol

import numpy as np
from numpy.typing import NDArray

from heatfleet.config import RLEnvConfig
from heatfleet.rl.scenario import PlanningLayout, RunFrames

if TYPE_CHECKING:  # the forecaster (torch_geometric) loads only when learned beliefs are asked
    from heatfleet.forecast.predict import Box


class Beliefs(Protocol):
    """Forecast occupancy at the configured horizons."""

    horizons: tuple[int, ...]
    history_s: int
    """Seconds of recording an episode needs before its first step."""

    def at(self, run: int, t: int, box: Box | None = None) -> NDArray[np.float32]:
        """Occupancy beliefs ``[H, ny*nx]`` for seconds ``t + h`` of run ``run``; with a
        ``box`` (grid rows and columns, see :data:`heatfleet.forecast.predict.Box`) only the
        box's cells are meaningful (a forecaster may compute no others)."""
        ...


class OracleBeliefs:
    """The recording's frames ``t + h``: perfect forecasts."""

    def __init__(self, runs: Sequence[RunFrames], horizons: Sequence[int]) -> None:
        self.runs = runs
        self.horizons = tuple(int(h) for h in horizons)
        self.history_s = 0

    def at(self, run: int, t: int, box: Box | None = None) -> NDArray[np.float32]:
        """Occupancy ``[H, ny*nx]`` (1 where a worker is) at ``t + h`` (every cell, box or
        not)."""
        frames = self.runs[run].frames
        rows = np.minimum(t + np.asarray(self.horizons), frames.shape[0] - 1)
        return (frames[rows].reshape(len(rows), -1) > 0).astype(np.float32)


KEPT = 4096
"""Forecasts a :class:`LearnedBeliefs` keeps (an episode asks each second once per policy)."""


class LearnedBeliefs:
    """A trained forecaster's beliefs from the last ``q`` seconds, cached per (run, second,
    box) for the last :data:`KEPT` asked (a box: only its cells are forecast, see
    :meth:`heatfleet.forecast.predict.Forecaster.predict_box`).

    Args:
        runs: the runs replayed.
        layouts: their layouts by id (grid and objects for the forecaster's features).
        checkpoint: a ``models/forecaster/<name>.pt`` that runs on these layouts (CNN or
            transferable STGNN for layouts it has not seen).
        horizons: seconds ahead, each at most the model's horizon ``p``.
    """

    def __init__(
        self,
        runs: Sequence[RunFrames],
        layouts: dict[str, PlanningLayout],
        checkpoint: str | Path,
        horizons: Sequence[int],
    ) -> None:
        from heatfleet.errors import InputError
        from heatfleet.forecast.predict import Forecaster

        self.runs = runs
        self.horizons = tuple(int(h) for h in horizons)
        self._models = {
            key: Forecaster(checkpoint, lay.grid, lay.objects, ~lay.blocked)
            for key, lay in layouts.items()
            if any(r.layout_id == key for r in runs)
        }
        first = next(iter(self._models.values()))
        if max(self.horizons) > first.p:
            raise InputError(
                checkpoint, f"predicts {first.p} s ahead, rl.env.horizons asks {self.horizons}"
            )
        self.history_s = first.q
        self._cache: OrderedDict[tuple[int, int, Box | None], NDArray[np.float32]] = OrderedDict()

    def at(self, run: int, t: int, box: Box | None = None) -> NDArray[np.float32]:
        """Beliefs ``[H, ny*nx]`` at ``t + h`` from frames ``t - q + 1 .. t`` (zero outside
        ``box`` when one is given)."""
        key = (run, t, box)
        if key in self._cache:
            self._cache.move_to_end(key)
            return self._cache[key]
        r = self.runs[run]
        model = self._models[r.layout_id]
        history = r.frames[max(0, t - model.q + 1) : t + 1]
        rows = np.asarray(self.horizons) - 1
        if box is None:
            out = model.predict(history)[rows].reshape(len(rows), -1).astype(np.float32)
        else:
            j0, j1, i0, i1 = box
            full = np.zeros((len(rows), *model.grid.shape), dtype=np.float32)
            full[:, j0:j1, i0:i1] = model.predict_box(history, box)[rows]
            out = full.reshape(len(rows), -1)
        self._cache[key] = out
        if len(self._cache) > KEPT:
            self._cache.popitem(last=False)
        return out


def make_beliefs(
    cfg: RLEnvConfig,
    runs: Sequence[RunFrames],
    layouts: dict[str, PlanningLayout],
    forecaster_dir: Path,
) -> Beliefs | None:
    """The forecast layers ``cfg.forecast`` asks for over ``runs`` (None for ``none``); a
    learned forecaster is ``forecaster_dir/<cfg.forecaster>.pt``.

    Raises:
        InputError: naming the checkpoint when it is missing.
    """
    if cfg.forecast == "none":
        return None
    if cfg.forecast == "oracle":
        return OracleBeliefs(runs, cfg.horizons)
    checkpoint = forecaster_dir / f"{cfg.forecaster}.pt"
    if not checkpoint.is_file():
        from heatfleet.errors import InputError

        raise InputError(
            checkpoint, "missing: rl.env.forecast is learned (run `dvc repro forecaster`)"
        )
    return LearnedBeliefs(runs, layouts, checkpoint, cfg.horizons)
