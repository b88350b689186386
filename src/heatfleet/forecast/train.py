"""Fit one configured forecaster with Lightning on the layouts it may learn from."""

from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import lightning as L
from lightning.pytorch.loggers import Logger
from torch import nn

from heatfleet.config import ForecastConfig, ForecastModelConfig
from heatfleet.errors import ConfigError
from heatfleet.forecast.data import ForecastDataModule, LayoutSet
from heatfleet.forecast.module import ForecastModule


class EpochTimer(L.Callback):
    """Records the wall time of every training epoch (s)."""

    def __init__(self) -> None:
        self.epoch_s: list[float] = []
        self._start = 0.0

    def on_train_epoch_start(self, trainer: L.Trainer, pl_module: L.LightningModule) -> None:
        self._start = time.perf_counter()

    def on_train_epoch_end(self, trainer: L.Trainer, pl_module: L.LightningModule) -> None:
        self.epoch_s.append(time.perf_counter() - self._start)


@dataclass
class Fitted:
    """A trained model and what describes it."""

    name: str
    model: nn.Module
    spec: dict[str, Any]
    layouts: list[str]
    epoch_s: list[float] = field(default_factory=list)
    train_windows: int = 0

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
        spec["dropout"] = mcfg.dropout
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
    """Train ``forecast.models[name]`` on its training layouts (validation on their val runs)."""
    mcfg = fcfg.models[name]
    chosen = training_layouts(name, mcfg, fcfg, layouts)
    L.seed_everything(seed, workers=True, verbose=False)
    spec = model_spec(mcfg, fcfg, chosen[0])
    tensors = [ls.tensors() for ls in chosen]
    module = ForecastModule(spec, tensors, mcfg.lr, mcfg.weight_decay, mcfg.crop, seed)
    if spec.get("edge_mode") == "learnable":
        module.model.edges.bind(tensors[0])
    data = ForecastDataModule(chosen, fcfg.batch_size, seed, fcfg.target, mcfg.every)
    timer = EpochTimer()
    trainer = L.Trainer(
        max_epochs=mcfg.epochs,
        accelerator=fcfg.accelerator,
        devices=fcfg.devices,
        logger=logger if logger is not None else False,
        enable_checkpointing=False,
        enable_model_summary=False,
        callbacks=[timer],
        log_every_n_steps=5,
    )
    train = data.train_dataloader()
    val = data.val_dataloader() if data.has("val") else None
    trainer.fit(module, train_dataloaders=train, val_dataloaders=val)
    model = module.model.cpu().eval()
    return Fitted(name, model, spec, [ls.key for ls in chosen], timer.epoch_s, len(train.dataset))
