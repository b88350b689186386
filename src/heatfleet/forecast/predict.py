"""Forecasts from a saved checkpoint: the API the RL environment and ``heatfleet forecast
predict`` call on a heatmap history."""

from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import torch
from numpy.typing import NDArray

from heatfleet.errors import InputError
from heatfleet.forecast.calibration import CalibrationMap
from heatfleet.forecast.features import context_features, reachable_cells
from heatfleet.forecast.graph import grid_graph
from heatfleet.forecast.inference import CNNEngine, build_engine
from heatfleet.forecast.models import LayoutTensors, STGNNForecaster, scores
from heatfleet.forecast.module import load_checkpoint
from heatfleet.grid import GridSpec
from heatfleet.heatmap.frame import CellObjects, HeatmapMeta
from heatfleet.heatmap.parquet import OBJECTS_FILE, WALKABLE_FILE, HeatmapFile, read_objects

Box = tuple[int, int, int, int]
"""Grid rows ``j0:j1`` and columns ``i0:i1`` as ``(j0, j1, i0, i1)``."""
CROPS_KEPT = 4096
"""Crop graphs a :class:`Forecaster` keeps (a robot's window repeats as it drives)."""


class Forecaster:
    """A trained forecaster bound to one grid.

    Args:
        checkpoint: a ``models/forecaster/<name>.pt`` file.
        grid: the grid histories come on (its cell must be the training cell size).
        objects: the layout's static objects, for the contextual features (None: zeros, as
            for a scene without a layout).
        nodes: ``[ny, nx]`` cells to predict (default every cell; a model whose edge weights
            belong to one layout uses that layout's nodes and ignores this).
        calibrated: pass the beliefs of the cells it predicts (an STGNN's nodes, a CNN's every
            cell) through the checkpoint's calibration map when it has one (fitted on
            validation runs, :mod:`heatfleet.forecast.calibration`); False: raw beliefs.

    Raises:
        InputError: naming the checkpoint when the grid does not fit it (another cell size, or
            another layout's grid for a per-edge STGNN), or its calibration map is malformed.
    """

    def __init__(
        self,
        checkpoint: str | Path,
        grid: GridSpec,
        objects: CellObjects | None = None,
        nodes: NDArray[np.bool_] | None = None,
        calibrated: bool = True,
    ) -> None:
        self.model, self.spec, self.info = load_checkpoint(checkpoint)
        self.grid = grid
        self.calibration = _calibration(checkpoint, self.info) if calibrated else None
        if abs(float(self.info["cell_m"]) - grid.cell) > 1e-9:
            raise InputError(
                checkpoint,
                f"trained on {self.info['cell_m']} m cells, the grid has {grid.cell} m "
                "(coarsen the heatmaps with heatfleet.forecast.features.coarsen_occupancy)",
            )
        if self.spec.get("edge_mode") == "learnable":
            own = GridSpec.from_dict(self.info["grid"])
            if own != grid:
                raise InputError(
                    checkpoint,
                    f"its edge weights belong to layout {self.info.get('layout')!r} on grid "
                    f"{own}; got grid {grid} (use a transferable or CNN checkpoint)",
                )
            assert isinstance(self.model, STGNNForecaster)  # edge modes are the STGNN's
            keep = np.zeros(grid.n_cells, dtype=bool)
            keep[self.model.edges.graph_cells.numpy()] = True
            nodes = keep.reshape(grid.shape)
        elif nodes is None:
            nodes = np.ones(grid.shape, dtype=bool)
        self._nodes = np.asarray(nodes, dtype=bool)
        stgnn = isinstance(self.model, STGNNForecaster)
        self._predicted = self._nodes if stgnn else np.ones(grid.shape, dtype=bool)
        self._context = context_features(objects, grid.n_cells, self.info["features"])
        self._per_edge = self.spec.get("edge_mode") == "learnable"
        self.layout = LayoutTensors.build("predict", grid_graph(self._nodes), self._context)
        self._engine = build_engine(self.model, self.layout)
        self._crops: dict[Box, LayoutTensors] = {}

    @property
    def q(self) -> int:
        """History length (s) the model reads."""
        return int(self.spec["q"])

    @property
    def p(self) -> int:
        """Horizon (s) it predicts."""
        return int(self.spec["p"])

    def predict(
        self,
        history: NDArray[np.integer] | NDArray[np.floating],
        horizons: Sequence[int] | None = None,
    ) -> NDArray[np.float32]:
        """Beliefs ``[P, ny, nx]`` in [0, 1] for the next P seconds from the last ``q`` (or
        more) frames ``[T, ny, nx]`` of counts or occupancy (oldest first); with ``horizons``
        (seconds ahead, each in 1..P), ``[len(horizons), ny, nx]`` at those only (the same
        values; only they are calibrated)."""
        return self.predict_many(self._checked(history)[None], horizons)[0]

    def predict_many(
        self,
        histories: NDArray[np.integer] | NDArray[np.floating],
        horizons: Sequence[int] | None = None,
    ) -> NDArray[np.float32]:
        """:meth:`predict` for ``B`` histories at once, in one engine call.

        Shapes:
            histories: ``[B, T >= q, ny, nx]``.
            return: ``[B, P, ny, nx]``, or ``[B, len(horizons), ny, nx]``.
        """
        h = np.asarray(histories)
        if h.ndim != 4:
            raise ValueError(
                f"histories must be [B, T >= {self.q}, {self.grid.ny}, {self.grid.nx}], got "
                f"{h.shape}"
            )
        for one in h:
            self._checked(one)
        rows = self._rows(horizons)
        occ = (h[:, -self.q :] > 0).astype(np.float32).reshape(h.shape[0], self.q, -1)
        out = self._engine(torch.from_numpy(occ)).numpy()
        if horizons is not None:
            out = out[:, rows]
        out = self._calibrated(out, self._predicted.ravel(), rows)
        return out.reshape(h.shape[0], len(rows), *self.grid.shape)

    def predict_box(
        self,
        history: NDArray[np.integer] | NDArray[np.floating],
        box: Box,
        horizons: Sequence[int] | None = None,
    ) -> NDArray[np.float32]:
        """Beliefs ``[P, j1 - j0, i1 - i0]`` (or ``[len(horizons), …]``, as :meth:`predict`)
        on the cells ``box = (j0, j1, i0, i1)`` (rows ``j0:j1``, columns ``i0:i1``) only: the
        model runs on the box grown by its receptive field (``model.reach`` cells a side),
        which gives the box what :meth:`predict` gives it up to float rounding, at a fraction
        of the cost when the box is small (a robot's window). A per-edge STGNN, whose weights
        belong to the whole graph, runs on the whole grid."""
        h = self._checked(history)
        j0, j1, i0, i1 = box
        if not (0 <= j0 < j1 <= self.grid.ny and 0 <= i0 < i1 <= self.grid.nx):
            raise ValueError(f"box {box} is not inside the grid {self.grid.shape}")
        if self._per_edge:
            return self.predict(h, horizons)[:, j0:j1, i0:i1]
        rows = self._rows(horizons)
        m = int(self.model.reach)
        ny, nx = self.grid.shape
        crop = (max(j0 - m, 0), min(j1 + m, ny), max(i0 - m, 0), min(i1 + m, nx))
        cj0, cj1, ci0, ci1 = crop
        if not self._nodes[cj0:cj1, ci0:ci1].any():  # no node near: nothing is predicted there
            return np.zeros((len(rows), j1 - j0, i1 - i0), dtype=np.float32)
        x = self._occupancy(h[:, cj0:cj1, ci0:ci1])
        if isinstance(self._engine, CNNEngine):  # no per-crop state: the grid's is cut
            out = self._engine.window(x, crop)[0].numpy()
        else:  # an STGNN engine's precomputation costs a crop what it saves there
            with torch.inference_mode():
                out = scores(self.model(x, self._crop_layout(crop))).numpy()[0]
        if horizons is not None:
            out = out[rows]
        out = self._calibrated(out, self._predicted[cj0:cj1, ci0:ci1].ravel(), rows)
        out = out.reshape(len(rows), cj1 - cj0, ci1 - ci0)
        return out[:, j0 - cj0 : j1 - cj0, i0 - ci0 : i1 - ci0]

    def _rows(self, horizons: Sequence[int] | None) -> list[int]:
        """The output rows of ``horizons`` (seconds ahead; None: all P), or a ValueError."""
        if horizons is None:
            return list(range(self.p))
        rows = [int(h) - 1 for h in horizons]
        if not rows or min(rows) < 0 or max(rows) >= self.p:
            raise ValueError(f"horizons must be seconds in 1..{self.p}, got {list(horizons)}")
        return rows

    def _calibrated(
        self, beliefs: NDArray[np.float32], nodes: NDArray[np.bool_], rows: Sequence[int]
    ) -> NDArray[Any]:
        """``beliefs [..., R, cells]`` of the horizon ``rows`` with those of the ``predicted``
        cells through the calibration map (an STGNN predicts nothing off its nodes: those
        stay 0)."""
        if self.calibration is None:
            return beliefs
        out = beliefs.copy()
        out[..., nodes] = self.calibration.apply(beliefs[..., nodes], rows)
        return out

    def _checked(self, history: NDArray[np.integer] | NDArray[np.floating]) -> NDArray[Any]:
        """``history`` as an array, or a one-line ``ValueError``: the wrong shape, or a NaN or
        infinity among the frames the model reads (they would silently count as empty)."""
        h = np.asarray(history)
        if h.ndim != 3 or h.shape[1:] != self.grid.shape or h.shape[0] < self.q:
            raise ValueError(
                f"history must be [T >= {self.q}, {self.grid.ny}, {self.grid.nx}], got {h.shape}"
            )
        bad = ~np.isfinite(h[-self.q :]) if h.dtype.kind == "f" else None
        if bad is not None and bad.any():
            t, j, i = (int(v) for v in np.argwhere(bad)[0])
            n = int(bad.sum())
            raise ValueError(
                f"history has {n} non-finite value{'s' * (n > 1)} (first at frame "
                f"{h.shape[0] - self.q + t}, cell ({j}, {i})); expected counts or occupancy"
            )
        return h

    def _occupancy(self, h: NDArray[Any]) -> torch.Tensor:
        """Model input ``[1, q, cells]`` (occupancy 0/1) from frames ``h [T, ...]``."""
        return torch.from_numpy((h[-self.q :] > 0).astype(np.float32).reshape(1, self.q, -1))

    def _crop_layout(self, crop: Box) -> LayoutTensors:
        """The tensors of the grid cut to ``crop`` (its nodes' graph and their features),
        kept for the crops asked for again (at most :data:`CROPS_KEPT`)."""
        if crop not in self._crops:
            if len(self._crops) >= CROPS_KEPT:
                self._crops.pop(next(iter(self._crops)))
            j0, j1, i0, i1 = crop
            ny, nx = self.grid.shape
            f = self._context.shape[1]
            context = self._context.reshape(ny, nx, f)[j0:j1, i0:i1].reshape(-1, f)
            graph = grid_graph(self._nodes[j0:j1, i0:i1])
            self._crops[crop] = LayoutTensors.build("crop", graph, context)
        return self._crops[crop]


def _calibration(checkpoint: str | Path, info: dict[str, Any]) -> CalibrationMap | None:
    """The checkpoint's calibration map (None when it has none)."""
    if "calibration" not in info:
        return None
    try:
        return CalibrationMap.from_dict(info["calibration"])
    except ValueError as exc:
        raise InputError(checkpoint, str(exc)) from None


@dataclass(frozen=True)
class RunForecast:
    """A forecast at one second of a recorded run, beside what happened.

    Attributes:
        beliefs: ``[P, ny, nx]`` occupancy beliefs for the next P seconds.
        truth: ``[P, ny, nx]`` the occupancy recorded then (0 past the run's end).
        q: seconds of history the forecaster read.
        latency_s: how long the forecast took.
        meta: the run's metadata.
        objects: the layout's static objects (None without a layout folder).
    """

    beliefs: NDArray[np.float32]
    truth: NDArray[np.float32]
    q: int
    latency_s: float
    meta: HeatmapMeta
    objects: CellObjects | None


def forecast_run(
    checkpoint: str | Path, run: str | Path, t: int, layout_dir: Path | None = None
) -> RunForecast:
    """Forecast the seconds from ``t`` on of a recorded run (``heatmaps.parquet``) from those
    before, with the layout folder's objects and reachable cells (``data/layouts/<id>``) when
    given.

    Raises:
        InputError: naming the run when ``t`` leaves too little history, or the checkpoint
            when the run's grid does not fit it.
    """
    f = HeatmapFile(run)
    objects = nodes = None
    if layout_dir is not None:
        objects = read_objects(layout_dir / OBJECTS_FILE)
        nodes = reachable_cells(np.load(layout_dir / WALKABLE_FILE))
    model = Forecaster(checkpoint, f.meta.grid, objects, nodes)
    if not model.q <= t <= f.meta.n_frames:
        raise InputError(run, f"--t must lie in {model.q}..{f.meta.n_frames}, got {t}")
    history = f.to_dense(t - model.q, t)
    start = time.perf_counter()
    beliefs = model.predict(history)
    latency = time.perf_counter() - start
    recorded = f.to_dense(t, min(t + model.p, f.meta.n_frames))
    truth = np.zeros_like(beliefs)
    truth[: recorded.shape[0]] = recorded > 0
    return RunForecast(beliefs, truth, model.q, latency, f.meta, objects)
