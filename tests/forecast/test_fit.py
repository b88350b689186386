"""Training to the best weights: validation-based selection, early stopping, the schedule."""

from __future__ import annotations

from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest
import torch
from torch import nn

from heatfleet.config import compose, validate
from heatfleet.forecast.data import ForecastDataModule, build_layout_sets
from heatfleet.forecast.module import COSINE_FLOOR, ForecastModule
from heatfleet.forecast.train import BestWeights, fit
from heatfleet.heatmap.runs import find_runs
from tests.conftest import REPO
from tests.forecast.test_data import make_world, rule_of


def _trainer(epoch: int, loss: float | None, sanity: bool = False) -> SimpleNamespace:
    metrics = {} if loss is None else {"val_loss": torch.tensor(loss)}
    return SimpleNamespace(sanity_checking=sanity, callback_metrics=metrics, current_epoch=epoch)


def test_best_weights_keep_the_lowest_validation_loss_and_restore_it() -> None:
    net = nn.Linear(2, 1)
    best = BestWeights()
    best.on_validation_epoch_end(_trainer(0, 9.0, sanity=True), net)  # type: ignore[arg-type]
    assert best.val_loss == [] and best.best_epoch is None
    weights = {}
    for epoch, loss in enumerate((3.0, 2.0, 2.5, 2.0)):  # a tie does not replace the best
        with torch.no_grad():
            net.weight.fill_(float(epoch))
        weights[epoch] = net.weight.clone()
        best.on_validation_epoch_end(_trainer(epoch, loss), net)  # type: ignore[arg-type]
    assert best.val_loss == [3.0, 2.0, 2.5, 2.0] and best.best_epoch == 1
    best.restore(net)  # type: ignore[arg-type]
    assert torch.equal(net.weight, weights[1])
    untouched = nn.Linear(2, 1)
    before = untouched.weight.clone()
    BestWeights().restore(untouched)  # type: ignore[arg-type]  # no validation: last weights stay
    assert torch.equal(untouched.weight, before)


def test_cosine_schedule_ends_at_its_floor() -> None:
    spec = {"kind": "cnn", "q": 2, "p": 1, "n_features": 0}
    module = ForecastModule(spec, [], lr=0.1, weight_decay=0.0, schedule="cosine")
    module.trainer = SimpleNamespace(estimated_stepping_batches=10)  # type: ignore[assignment]
    conf = module.configure_optimizers()
    opt, sched = conf["optimizer"], conf["lr_scheduler"]["scheduler"]
    rates = []
    for _ in range(10):
        opt.step()
        sched.step()
        rates.append(opt.param_groups[0]["lr"])
    assert rates == sorted(rates, reverse=True)
    assert rates[-1] == pytest.approx(0.1 * COSINE_FLOOR)
    with pytest.raises(ValueError, match="schedule"):
        ForecastModule(spec, [], lr=0.1, weight_decay=0.0, schedule="step")


def _forecast_config(tmp_path: Path, overrides: list[str]):  # type: ignore[no-untyped-def]
    cfg = validate(
        compose(
            [
                "forecast.q=3",
                "forecast.p=4",
                "forecast.summary_s=4",
                "forecast.batch_size=4",
                "forecast.features=[wall]",
                *overrides,
            ],
            REPO,
        )
    )
    return cfg.forecast


def _val_loss(module: ForecastModule, data: ForecastDataModule) -> float:
    module.eval()
    losses, sizes = [], []
    with torch.no_grad():
        for batch in data.val_dataloader():
            losses.append(float(module.loss(batch)))
            sizes.append(len(batch["history"]))
    return float(np.average(losses, weights=sizes))


@pytest.mark.parametrize("patience", [None, 1])
def test_fit_keeps_the_best_validated_epoch_and_stops_without_progress(
    tmp_path: Path, patience: int | None
) -> None:
    world = make_world(tmp_path)
    sets = build_layout_sets(
        find_runs(world / "sim"), rule_of(), world / "layouts", ["wall"], 3, 4,
        {"train": 1, "val": 2, "test": 4},
    )  # fmt: skip
    name = "stgnn_transfer"
    f = _forecast_config(
        tmp_path,
        [
            f"forecast.models.{name}.epochs=6",
            f"forecast.models.{name}.lr=1.0",  # large: the validation loss wanders
            f"forecast.models.{name}.patience={'null' if patience is None else patience}",
            f"forecast.models.{name}.every=1",
            f"forecast.models.{name}.hidden=4",
            f"forecast.models.{name}.q=3",
        ],
    )
    fm = fit(name, f, sets, seed=0)
    assert len(fm.val_loss) == len(fm.epoch_s) >= 1
    assert fm.best_epoch == int(np.argmin(fm.val_loss))
    if patience is None:
        assert len(fm.epoch_s) == 6 and fm.best_epoch < 5  # the last epoch is not the best
    else:  # it stops once `patience` epochs bring nothing better, and not before
        stale = len(fm.val_loss) - 1 - fm.best_epoch
        assert stale == patience or len(fm.epoch_s) == 6
    # the returned weights are the best epoch's: their validation loss is the lowest one
    module = ForecastModule(fm.spec, [ls.tensors() for ls in sets], 1.0, 0.0)
    module.model.load_state_dict(fm.model.state_dict())
    data = ForecastDataModule(sets, f.batch_size, 0, f.target, 1)
    assert _val_loss(module, data) == pytest.approx(min(fm.val_loss), rel=1e-4)
