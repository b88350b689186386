"""Fit one configured forecaster with Lightning on the layouts it may learn from; log a saved
one as an MLflow model."""

from __future__ import annotations

import json
import shutil
import tempfile
import time
from collections.abc import Sequence, Sized
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import lightning as L
import numpy as np
from lightning.pytorch.loggers import Logger

from heatfleet.config import ForecastConfig, ForecastModelConfig
from heatfleet.errors import ConfigError
from heatfleet.forecast.data import ForecastDataModule, LayoutSet
from heatfleet.forecast.models import ForecastModel, STGNNForecaster
from heatfleet.forecast.module import ForecastModule
from heatfleet.grid import GridSpec
from heatfleet.tracking import log_pyfunc_model, requirements

MODEL_FILES = ("checkpoint.pt", "grid.json", "objects.parquet", "nodes.npy")
"""A logged forecaster's data: the checkpoint and the layout it predicts on (its grid, static
objects for the contextual features, the cells it predicts)."""


class EpochTimer(L.Callback):
    """Records the wall time of every training epoch (s)."""

    def __init__(self) -> None:
        self.epoch_s: list[float] = []
        self._start = 0.0

    def on_train_epoch_start(self, trainer: L.Trainer, pl_module: L.LightningModule) -> None:
        self._start = time.perf_counter()

    def on_train_epoch_end(self, trainer: L.Trainer, pl_module: L.LightningModule) -> None:
        self.epoch_s.append(time.perf_counter() - self._start)


class BestWeights(L.Callback):
    """Keeps a copy of the weights of the epoch with the lowest validation loss (``val_loss``)
    and the loss of every validated epoch; :meth:`restore` puts the best back into the model.
    Without validation data it keeps nothing and the last epoch's weights stay."""

    def __init__(self) -> None:
        self.val_loss: list[float] = []
        self.best_epoch: int | None = None
        self._best: dict[str, Any] | None = None

    def on_validation_epoch_end(self, trainer: L.Trainer, pl_module: L.LightningModule) -> None:
        if trainer.sanity_checking or "val_loss" not in trainer.callback_metrics:
            return
        loss = float(trainer.callback_metrics["val_loss"])
        self.val_loss.append(loss)
        if self._best is None or loss < min(self.val_loss[:-1]):
            self.best_epoch = trainer.current_epoch
            self._best = {k: v.detach().clone() for k, v in pl_module.state_dict().items()}

    def restore(self, pl_module: L.LightningModule) -> None:
        """Load the best epoch's weights into ``pl_module`` (no-op without validation)."""
        if self._best is not None:
            pl_module.load_state_dict(self._best)


@dataclass
class Fitted:
    """A trained model and what describes it."""

    name: str
    model: ForecastModel
    spec: dict[str, Any]
    layouts: list[str]
    epoch_s: list[float] = field(default_factory=list)
    train_windows: int = 0
    val_loss: list[float] = field(default_factory=list)
    """The validation loss after each epoch (empty without validation runs)."""
    best_epoch: int | None = None
    """The epoch (from 0) whose weights the model has: the lowest validation loss."""

    @property
    def per_edge(self) -> bool:
        """Whether its edge weights belong to one layout's graph."""
        return self.spec.get("edge_mode") == "learnable"


def training_layouts(
    name: str, mcfg: ForecastModelConfig, fcfg: ForecastConfig, layouts: Sequence[LayoutSet]
) -> list[LayoutSet]:
    """The layouts model ``name`` learns from (``graph``: only ``forecast.graph_layout``)."""
    chosen = [
        ls
        for ls in layouts
        if "train" in ls.windows and (mcfg.layouts == "seen" or ls.key == fcfg.graph_layout)
    ]
    if not chosen:
        what = f"layout {fcfg.graph_layout!r}" if mcfg.layouts == "graph" else "any layout"
        raise ConfigError(
            f"forecast.models.{name}: no training runs on {what} (check forecast.graph_layout, "
            "split.train_seeds, split.test_layouts and forecast.workers against the simulated runs)"
        )
    return chosen


def model_spec(mcfg: ForecastModelConfig, fcfg: ForecastConfig, first: LayoutSet) -> dict[str, Any]:
    """The spec :func:`~heatfleet.forecast.models.build_model` takes."""
    spec: dict[str, Any] = {
        "kind": mcfg.kind,
        "q": mcfg.q,
        "p": fcfg.p,
        "n_features": len(fcfg.features),
    }
    if mcfg.q > fcfg.q:
        raise ConfigError(f"a model's q ({mcfg.q}) must be <= forecast.q ({fcfg.q})")
    if mcfg.kind == "cnn":
        spec.update(dropout=mcfg.dropout, scheme=mcfg.scheme)
    else:
        spec.update(hidden=mcfg.hidden, edge_mode=mcfg.edge_mode)
        if mcfg.edge_mode == "learnable":
            spec.update(n_nodes=first.graph.n_nodes, n_edges=first.graph.n_edges)
    return spec


def fit(
    name: str,
    fcfg: ForecastConfig,
    layouts: Sequence[LayoutSet],
    seed: int,
    logger: Logger | None = None,
) -> Fitted:
    """Train ``forecast.models[name]`` on its training layouts, validated after every epoch on
    their val runs: the model keeps the best epoch's weights (:class:`BestWeights`) and, with
    ``patience``, training stops once that many epochs bring no better validation loss."""
    mcfg = fcfg.models[name]
    chosen = training_layouts(name, mcfg, fcfg, layouts)
    L.seed_everything(seed, workers=True, verbose=False)
    spec = model_spec(mcfg, fcfg, chosen[0])
    tensors = [ls.tensors() for ls in chosen]
    module = ForecastModule(
        spec, tensors, mcfg.lr, mcfg.weight_decay, mcfg.crop, seed, mcfg.schedule
    )
    if spec.get("edge_mode") == "learnable":
        assert isinstance(module.model, STGNNForecaster)  # edge modes are the STGNN's
        module.model.edges.bind(tensors[0])
    data = ForecastDataModule(chosen, fcfg.batch_size, seed, fcfg.target, mcfg.every)
    timer, best = EpochTimer(), BestWeights()
    train = data.train_dataloader()
    val = data.val_dataloader() if data.has("val") else None
    trainer = L.Trainer(
        max_epochs=mcfg.epochs,
        accelerator=fcfg.accelerator,
        devices=fcfg.devices,
        logger=logger if logger is not None else False,
        enable_checkpointing=False,
        enable_model_summary=False,
        callbacks=[timer, best, *_stopping(mcfg.patience, val is not None)],
        log_every_n_steps=5,
    )
    trainer.fit(module, train_dataloaders=train, val_dataloaders=val)
    best.restore(module)
    model = module.model.cpu().eval()
    assert isinstance(train.dataset, Sized)  # a WindowDataset
    return Fitted(
        name, model, spec, [ls.key for ls in chosen], timer.epoch_s, len(train.dataset),
        best.val_loss, best.best_epoch,
    )  # fmt: skip


def _stopping(patience: int | None, validated: bool) -> list[L.Callback]:
    """Lightning's early stopping on ``val_loss`` when asked for and there is validation."""
    if patience is None or not validated:
        return []
    from lightning.pytorch.callbacks import EarlyStopping

    return [EarlyStopping("val_loss", patience=patience, mode="min")]


def log_forecaster_model(
    run_id: str, checkpoint: Path, spec: dict[str, Any], served: LayoutSet, objects: Path
) -> str:
    """Log a saved checkpoint to its model run as an MLflow pyfunc model on layout ``served``
    (``objects``: its ``objects.parquet``): ``predict`` takes a history ``[T >= q, ny, nx]``
    (counts or occupancy, float32, oldest first) and gives the beliefs ``[p, ny, nx]`` of
    :meth:`heatfleet.forecast.predict.Forecaster.predict` on the layout's graph nodes. Returns
    the model's URI."""
    from mlflow.models import ModelSignature
    from mlflow.types import Schema, TensorSpec

    ny, nx = served.grid.shape
    signature = ModelSignature(
        inputs=Schema([TensorSpec(np.dtype(np.float32), (-1, ny, nx))]),
        outputs=Schema([TensorSpec(np.dtype(np.float32), (int(spec["p"]), ny, nx))]),
    )
    with tempfile.TemporaryDirectory(prefix="heatfleet-model-") as tmp:
        data = Path(tmp) / "forecaster"
        data.mkdir()
        checkpoint_to, grid_to, objects_to, nodes_to = (data / name for name in MODEL_FILES)
        shutil.copyfile(checkpoint, checkpoint_to)
        grid_to.write_text(json.dumps(served.grid.to_dict()))
        shutil.copyfile(objects, objects_to)
        np.save(nodes_to, served.graph.node_mask().reshape(ny, nx))
        reqs = requirements("heatfleet", "mlflow", "torch", "torch-geometric")
        return log_pyfunc_model(run_id, __name__, data, signature, reqs)


def _load_pyfunc(data_path: str) -> Any:
    """MLflow's loader of :func:`log_forecaster_model`'s models: the
    :class:`~heatfleet.forecast.predict.Forecaster` (its ``predict`` is the model's)."""
    from heatfleet.forecast.predict import Forecaster
    from heatfleet.heatmap.parquet import read_objects

    folder = Path(data_path)
    checkpoint, grid, objects, nodes = (folder / name for name in MODEL_FILES)
    return Forecaster(
        checkpoint,
        GridSpec.from_dict(json.loads(grid.read_text())),
        read_objects(objects),
        np.load(nodes),
    )
