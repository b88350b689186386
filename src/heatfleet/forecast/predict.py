"""Forecasts from a saved checkpoint: the API the RL environment and ``heatfleet forecast
predict`` call on a heatmap history."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import torch
from numpy.typing import NDArray

from heatfleet.errors import InputError
from heatfleet.forecast.features import context_features
from heatfleet.forecast.graph import grid_graph
from heatfleet.forecast.models import LayoutTensors, scores
from heatfleet.forecast.module import load_checkpoint
from heatfleet.grid import GridSpec
from heatfleet.heatmap.frame import CellObjects


class Forecaster:
    """A trained forecaster bound to one grid.

    Args:
        checkpoint: a ``models/forecaster/<name>.pt`` file.
        grid: the grid histories come on (its cell must be the training cell size).
        objects: the layout's static objects, for the contextual features (None: zeros, as
            for a scene without a layout).
        nodes: ``[ny, nx]`` cells to predict (default every cell; a model whose edge weights
            belong to one layout uses that layout's nodes and ignores this).

    Raises:
        InputError: naming the checkpoint when the grid does not fit it (another cell size, or
            another layout's grid for a per-edge STGNN).
    """

    def __init__(
        self,
        checkpoint: str | Path,
        grid: GridSpec,
        objects: CellObjects | None = None,
        nodes: NDArray[np.bool_] | None = None,
    ) -> None:
        self.model, self.spec, self.info = load_checkpoint(checkpoint)
        self.grid = grid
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
            keep = np.zeros(grid.n_cells, dtype=bool)
            keep[self.model.edges.graph_cells.numpy()] = True
            nodes = keep.reshape(grid.shape)
        elif nodes is None:
            nodes = np.ones(grid.shape, dtype=bool)
        context = context_features(objects, grid.n_cells, self.info["features"])
        self.layout = LayoutTensors.build("predict", grid_graph(np.asarray(nodes)), context)

    @property
    def q(self) -> int:
        """History length (s) the model reads."""
        return int(self.spec["q"])

    @property
    def p(self) -> int:
        """Horizon (s) it predicts."""
        return int(self.spec["p"])

    def predict(self, history: NDArray[np.integer] | NDArray[np.floating]) -> NDArray[np.float32]:
        """Beliefs ``[P, ny, nx]`` in [0, 1] for the next P seconds from the last ``q`` (or
        more) frames ``[T, ny, nx]`` of counts or occupancy (oldest first)."""
        h = np.asarray(history)
        if h.ndim != 3 or h.shape[1:] != self.grid.shape or h.shape[0] < self.q:
            raise ValueError(
                f"history must be [T >= {self.q}, {self.grid.ny}, {self.grid.nx}], got {h.shape}"
            )
        x = torch.from_numpy((h[-self.q :] > 0).astype(np.float32).reshape(1, self.q, -1))
        with torch.inference_mode():
            out = scores(self.model(x, self.layout))
        return out.numpy()[0].reshape(self.p, *self.grid.shape)
