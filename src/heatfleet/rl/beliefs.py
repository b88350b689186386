"""Forecast layers for the path follower: where workers will be ``h`` seconds ahead.

:class:`OracleBeliefs` reads the recording's own future frames (STAR step 10b: the upper bound
of what a forecaster can give); :class:`LearnedBeliefs` asks a trained forecaster
(:class:`heatfleet.forecast.predict.Forecaster`) on the last ``q`` frames, as a deployed robot
would; :class:`CachedBeliefs` reads the same forecaster's beliefs precomputed for every second
of a recording (stage ``beliefs``, :func:`precompute`): workers do not react to the robot, so a
recording's beliefs depend on the recording alone. All return occupancy in [0, 1] per cell,
flat ``[H, ny*nx]``.

The cache (:func:`cache_path`): ``<dir>/<layout>/<run>.npy``, uint8 ``[T, H, ny, nx]``, the
belief at second ``t`` for ``t + h`` times :data:`SCALE`, rounded; ``<dir>/meta.json`` names the
forecaster, its ``q`` and the horizons. Seconds before the recording's first are taken as
empty frames (the first ``q - 1`` seconds' beliefs; no episode starts that early).
"""

from __future__ import annotations

import json
from collections import OrderedDict
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any, Protocol

import numpy as np
from numpy.typing import NDArray

from heatfleet.config import RLEnvConfig
from heatfleet.rl.scenario import PlanningLayout, RunFrames

if TYPE_CHECKING:  # the forecaster (torch_geometric) loads only when learned beliefs are asked
    from heatfleet.forecast.predict import Box, Forecaster

SCALE = 255
"""A cached belief ``b`` is stored as ``round(b · SCALE)`` in a uint8."""
META_FILE = "meta.json"
"""The cache's description, beside the runs' arrays."""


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
        n = len(self.horizons)
        if box is None:
            out = model.predict(history, self.horizons).reshape(n, -1).astype(np.float32)
        else:
            j0, j1, i0, i1 = box
            full = np.zeros((n, *model.grid.shape), dtype=np.float32)
            full[:, j0:j1, i0:i1] = model.predict_box(history, box, self.horizons)
            out = full.reshape(n, -1)
        self._cache[key] = out
        if len(self._cache) > KEPT:
            self._cache.popitem(last=False)
        return out


def make_beliefs(
    cfg: RLEnvConfig,
    runs: Sequence[RunFrames],
    layouts: dict[str, PlanningLayout],
    forecaster_dir: Path,
    beliefs_dir: Path | None = None,
) -> Beliefs | None:
    """The forecast layers ``cfg.forecast`` asks for over ``runs`` (None for ``none``). Learned
    layers come from the beliefs cache ``beliefs_dir`` when given (:class:`CachedBeliefs`), else
    from the forecaster ``forecaster_dir/<cfg.forecaster>.pt`` live (:class:`LearnedBeliefs`).

    Raises:
        InputError: naming the checkpoint or the cache when it is missing.
    """
    if cfg.forecast == "none":
        return None
    if cfg.forecast == "oracle":
        return OracleBeliefs(runs, cfg.horizons)
    if beliefs_dir is not None:
        return CachedBeliefs(runs, beliefs_dir, cfg.forecaster, cfg.horizons)
    checkpoint = forecaster_dir / f"{cfg.forecaster}.pt"
    if not checkpoint.is_file():
        from heatfleet.errors import InputError

        raise InputError(
            checkpoint, "missing: rl.env.forecast is learned (run `dvc repro forecaster`)"
        )
    return LearnedBeliefs(runs, layouts, checkpoint, cfg.horizons)


def cache_path(beliefs_dir: Path, run_name: str) -> Path:
    """Where the cache keeps run ``run_name``'s beliefs (``<layout>/<run>`` names a
    :class:`~heatfleet.rl.scenario.RunFrames`)."""
    return beliefs_dir / f"{run_name}.npy"


def precompute(
    model: Forecaster, frames: NDArray[np.integer], horizons: Sequence[int], batch: int = 32
) -> NDArray[np.uint8]:
    """The beliefs ``model`` gives at every second of a recording, as the cache stores them.

    Shapes:
        frames: ``[T, ny, nx]`` counts or occupancy.
        return: ``[T, H, ny, nx]`` uint8, ``round(belief · SCALE)`` at second ``t`` for
        ``t + h`` (:data:`SCALE`), the seconds before the first taken as empty.
    """
    q, t_n = model.q, frames.shape[0]
    padded = np.concatenate([np.zeros((q - 1, *frames.shape[1:]), frames.dtype), frames])
    out = np.empty((t_n, len(horizons), *frames.shape[1:]), dtype=np.uint8)
    for t0 in range(0, t_n, batch):
        t1 = min(t0 + batch, t_n)
        histories = np.stack([padded[t : t + q] for t in range(t0, t1)])
        beliefs = model.predict_many(histories, horizons)
        out[t0:t1] = np.rint(np.clip(beliefs, 0.0, 1.0) * SCALE).astype(np.uint8)
    return out


def read_meta(beliefs_dir: Path) -> dict[str, Any]:
    """The cache's ``meta.json``.

    Raises:
        InputError: naming the file when it is missing or not a cache description.
    """
    from heatfleet.errors import InputError

    path = beliefs_dir / META_FILE
    if not path.is_file():
        raise InputError(path, "missing: rl.env.forecast is learned (run `dvc repro beliefs`)")
    meta = json.loads(path.read_text())
    missing = [k for k in ("forecaster", "q", "horizons") if k not in meta]
    if missing:
        raise InputError(path, f"lacks {', '.join(missing)}: not a beliefs cache")
    return dict(meta)


class CachedBeliefs:
    """The beliefs stage's forecasts, memory-mapped: as fast as the oracle's.

    Args:
        runs: the runs replayed (each must be in the cache; a run without workers, as the
            curriculum's first stage, gets the layout's empty-history forecast).
        beliefs_dir: the cache (``data/beliefs``).
        forecaster: the checkpoint name the cache must hold (``rl.env.forecaster``).
        horizons: seconds ahead, each among the cache's.

    Raises:
        InputError: naming the cache or a run's file when it holds another forecaster or
            other horizons, a run is missing, or its shape is not the run's.
    """

    def __init__(
        self,
        runs: Sequence[RunFrames],
        beliefs_dir: Path,
        forecaster: str,
        horizons: Sequence[int],
    ) -> None:
        from heatfleet.errors import InputError

        meta = read_meta(beliefs_dir)
        if meta["forecaster"] != forecaster:
            raise InputError(
                beliefs_dir / META_FILE,
                f"holds {meta['forecaster']!r}'s beliefs, rl.env.forecaster is {forecaster!r}",
            )
        stored = [int(h) for h in meta["horizons"]]
        absent = [h for h in horizons if h not in stored]
        if absent:
            raise InputError(
                beliefs_dir / META_FILE, f"horizons {stored}; rl.env.horizons asks {absent} too"
            )
        self.horizons = tuple(int(h) for h in horizons)
        self.history_s = int(meta["q"])
        self._rows = [stored.index(h) for h in self.horizons]
        self._arrays = [_cached_run(beliefs_dir, r, len(stored)) for r in runs]

    def at(self, run: int, t: int, box: Box | None = None) -> NDArray[np.float32]:
        """Beliefs ``[H, ny*nx]`` at ``t + h`` (every cell, box or not)."""
        a = self._arrays[run]
        stored = a[t, self._rows] if a.ndim == 4 else a[self._rows]
        out: NDArray[np.float32] = stored.reshape(len(self._rows), -1) * np.float32(1 / SCALE)
        return out


def _cached_run(beliefs_dir: Path, run: RunFrames, n_horizons: int) -> NDArray[np.uint8]:
    """Run ``run``'s cached array, memory-mapped (``[H, ny, nx]``, the empty-history forecast
    of its layout, for a run without workers)."""
    from heatfleet.errors import InputError

    name = f"{run.layout_id}/empty" if run.n_workers == 0 else run.name
    path = cache_path(beliefs_dir, name)
    if not path.is_file():
        raise InputError(path, f"missing: run {run.name!r} is not in the beliefs cache")
    a = np.load(path, mmap_mode="r")
    want = (n_horizons, *run.frames.shape[1:])
    if run.n_workers > 0:
        want = (run.frames.shape[0], *want)
    if a.shape != want or a.dtype != np.uint8:
        raise InputError(path, f"holds {a.dtype} {a.shape}, expected uint8 {want}")
    return a
