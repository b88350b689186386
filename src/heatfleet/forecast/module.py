"""Training: the Lightning module around a forecaster, and checkpoints that load with
``torch.load(weights_only=True)``.

A checkpoint is a plain dict (tensors, strings, numbers, lists): the model ``spec``
(:func:`~heatfleet.forecast.models.build_model`), its ``state_dict``, the contextual
``features`` it reads, the grid ``cell_m`` it was trained at and, for a model whose edge
weights belong to one layout's graph, that layout's id and grid.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import lightning as L
import torch
from torch import Tensor, nn

from heatfleet.errors import InputError
from heatfleet.forecast.models import ForecastModel, LayoutTensors, build_model
from heatfleet.io import read_torch_weights, write_torch_atomic

CHECKPOINT_FORMAT = "heatfleet-forecaster/1"
SCHEDULES = ("constant", "cosine")
"""Learning-rate schedules of :class:`ForecastModule`."""
COSINE_FLOOR = 0.01
"""The cosine schedule's last rate, as a share of the first."""


class NonFiniteLossError(FloatingPointError):
    """Training produced a NaN or infinite loss; it stops and no checkpoint is written."""


class ForecastModule(L.LightningModule):
    """MSE on the layout's node cells (STAR's loss), Adam with L2 (``weight_decay``).

    Args:
        spec: the model spec.
        layouts: model inputs of the layouts the data module's ``layout`` indices refer to.
        lr: the learning rate.
        weight_decay: the L2 penalty, decoupled from the gradient (AdamW).
        crop: train a CNN on random ``crop × crop`` windows of the grid (one per batch, seeded)
            instead of the whole grid; it is fully convolutional, so it still predicts whole
            grids, and each step costs a fraction (None: whole grids).
        seed: seed of the crop positions.
        schedule: the learning rate over training (:data:`SCHEDULES`).
    """

    def __init__(
        self,
        spec: dict[str, Any],
        layouts: list[LayoutTensors],
        lr: float,
        weight_decay: float,
        crop: int | None = None,
        seed: int = 0,
        schedule: str = "constant",
    ) -> None:
        super().__init__()
        if schedule not in SCHEDULES:
            raise ValueError(f"schedule must be one of {SCHEDULES}, got {schedule!r}")
        self.schedule = schedule
        self.spec = dict(spec)
        self.model: ForecastModel = build_model(self.spec)
        self.layouts = layouts
        self.lr, self.weight_decay = lr, weight_decay
        self.crop = crop if spec["kind"] == "cnn" else None
        self._rng = torch.Generator().manual_seed(seed)
        self._on_device: dict[int, LayoutTensors] = {}

    def layout(self, i: int) -> LayoutTensors:
        """Layout ``i`` on the module's device."""
        if i not in self._on_device or self._on_device[i].cells.device != self.device:
            self._on_device[i] = self.layouts[i].to(self.device)
        return self._on_device[i]

    def loss(self, batch: dict[str, Any]) -> Tensor:
        """Mean squared error over the batch's node cells and the horizons the model fits (all
        P, or the next second for a rolled-out CNN: STAR's one-step training)."""
        lt = self.layout(batch["layout"])
        if self.crop is not None and self.training:
            return self._crop_loss(batch, lt)
        raw = self.model.forward_fit(batch["history"], lt)
        target = batch["target"][:, : self.model.fit_horizon, lt.cells]
        return torch.mean((raw - target) ** 2)

    def _crop_loss(self, batch: dict[str, Any], lt: LayoutTensors) -> Tensor:
        assert self.crop is not None
        ny, nx = lt.shape
        cy, cx = min(self.crop, ny), min(self.crop, nx)
        j0 = int(torch.randint(0, ny - cy + 1, (1,), generator=self._rng))
        i0 = int(torch.randint(0, nx - cx + 1, (1,), generator=self._rng))

        def cut(x: Tensor) -> Tensor:
            grid = x.reshape(*x.shape[:-1], ny, nx)[..., j0 : j0 + cy, i0 : i0 + cx]
            return grid.reshape(*x.shape[:-1], cy * cx)

        nodes = torch.zeros(ny * nx, dtype=torch.bool, device=lt.cells.device)
        nodes[lt.cells] = True
        keep = cut(nodes)
        window = LayoutTensors(
            lt.key, (cy, cx), cut(lt.context.T).T, keep.nonzero()[:, 0], lt.edge_index[:, :0],
            lt.direction[:0],
        )  # fmt: skip
        if not window.cells.numel():  # no node in the crop: nothing to fit (a zero loss)
            return self.model.forward_fit(cut(batch["history"]), window).sum() * 0.0
        raw = self.model.forward_fit(cut(batch["history"]), window)
        target = cut(batch["target"][:, : self.model.fit_horizon])[:, :, window.cells]
        return torch.mean((raw - target) ** 2)

    def training_step(self, batch: dict[str, Any], batch_idx: int) -> Tensor:
        loss = self.loss(batch)
        if not torch.isfinite(loss):
            raise NonFiniteLossError(
                f"training loss is {loss.item()} at epoch {self.current_epoch}, batch "
                f"{batch_idx} (lr {self.lr}, weight_decay {self.weight_decay}); training "
                "stopped and no checkpoint was written: lower the learning rate"
            )
        self.log("train_loss", loss, on_step=True, on_epoch=True, batch_size=len(batch["history"]))
        return loss

    def validation_step(self, batch: dict[str, Any], batch_idx: int) -> None:
        self.log("val_loss", self.loss(batch), on_epoch=True, batch_size=len(batch["history"]))

    def configure_optimizers(self) -> Any:
        """AdamW; with the ``cosine`` schedule its rate falls per step along a half cosine to
        :data:`COSINE_FLOOR` of ``lr`` at the last step of the last epoch."""
        opt = torch.optim.AdamW(self.model.parameters(), lr=self.lr, weight_decay=self.weight_decay)
        if self.schedule == "constant":
            return opt
        steps = max(int(self.trainer.estimated_stepping_batches), 1)
        cosine = torch.optim.lr_scheduler.CosineAnnealingLR(
            opt, T_max=steps, eta_min=self.lr * COSINE_FLOOR
        )
        return {"optimizer": opt, "lr_scheduler": {"scheduler": cosine, "interval": "step"}}


def save_checkpoint(
    path: str | Path, model: nn.Module, spec: dict[str, Any], info: dict[str, Any]
) -> None:
    """Write a checkpoint atomically (``info``: features, cell_m, layout, grid, trained_on …)."""
    state = {k: v.detach().cpu() for k, v in model.state_dict().items()}
    for name, value in state.items():
        if not torch.isfinite(value.float()).all():
            raise NonFiniteLossError(f"parameter {name} is not finite; no checkpoint written")
    payload = {
        "format": CHECKPOINT_FORMAT,
        "spec": dict(spec),
        "info": dict(info),
        "state_dict": state,
    }
    write_torch_atomic(path, payload)


def load_checkpoint(path: str | Path) -> tuple[ForecastModel, dict[str, Any], dict[str, Any]]:
    """The model (in eval mode), its spec and info from a checkpoint, loaded ``weights_only``.

    Raises:
        InputError: naming the file when it is not a heatfleet forecaster checkpoint or its
            weights do not fit its spec.
    """
    payload = read_torch_weights(path, "a heatfleet forecaster checkpoint")
    if not isinstance(payload, dict) or payload.get("format") != CHECKPOINT_FORMAT:
        raise InputError(path, f"not a {CHECKPOINT_FORMAT} checkpoint")
    spec, info = payload["spec"], payload["info"]
    try:
        model = build_model(spec)
        model.load_state_dict(payload["state_dict"])
    except (KeyError, ValueError, RuntimeError) as exc:
        raise InputError(path, f"weights do not fit the spec {spec}: {exc}") from None
    model.eval()
    return model, spec, info
