"""The inference engines give the plain forward's beliefs (to 1e-5) for any history, and the
algebra they rest on holds."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import torch
from torch import nn

from heatfleet.forecast.graph import grid_graph
from heatfleet.forecast.inference import (
    CNNEngine,
    PlainEngine,
    STGNNEngine,
    _pool3,
    _same_conv,
    _tanh,
    build_engine,
)
from heatfleet.forecast.models import (
    CNNForecaster,
    LayoutTensors,
    STGNNForecaster,
    build_model,
    scores,
)
from heatfleet.forecast.module import save_checkpoint
from heatfleet.forecast.predict import Forecaster
from heatfleet.grid import GridSpec

TOLERANCE = 1e-5
Q, P = 5, 6


def hall(ny: int, nx: int, seed: int, n_features: int) -> LayoutTensors:
    """A grid with blocked cells (about a quarter) and random contextual features."""
    rng = np.random.default_rng(seed)
    keep = rng.random((ny, nx)) > 0.25
    context = rng.random((ny * nx, n_features)).astype(np.float32)
    return LayoutTensors.build("hall", grid_graph(keep), context)


def factory(seed: int = 0) -> LayoutTensors:
    """STAR-factory-like: a 60×60 hall whose nodes are the cells of a few aisles and work
    areas (about a fifth of the grid, as the 2 305 of 10 000 there), three features."""
    rng = np.random.default_rng(seed)
    keep = np.zeros((60, 60), dtype=bool)
    keep[10:14, 2:58] = keep[40:43, 2:58] = keep[2:58, 28:31] = True  # aisles
    for j, i in rng.integers(4, 50, (6, 2)):
        keep[j : j + 6, i : i + 6] = True  # work areas
    context = (rng.random((3600, 3)) < 0.1).astype(np.float32)
    return LayoutTensors.build("factory", grid_graph(keep), context)


def histories(lt: LayoutTensors, seed: int) -> dict[str, torch.Tensor]:
    """Sparse (about 2 % of cells, as recorded runs), dense, empty and signed histories, each
    with a batch of 3 and one frame more than the model reads."""
    g = torch.Generator().manual_seed(seed)
    c = lt.context.shape[0]
    signed = torch.randn(3, Q + 1, c, generator=g) * (torch.rand(3, Q + 1, c, generator=g) < 0.1)
    return {
        "sparse": (torch.rand(3, Q + 1, c, generator=g) < 0.02).float(),
        "dense": torch.rand(3, Q + 1, c, generator=g),
        "empty": torch.zeros(3, Q + 1, c),
        "signed": signed,
    }


def stgnn(lt: LayoutTensors, mode: str, hidden: int, seed: int) -> STGNNForecaster:
    """A randomly initialised STGNN whose edge weights differ per edge (some exactly 0)."""
    torch.manual_seed(seed)
    f = lt.context.shape[1]
    n_nodes, n_edges = lt.cells.numel(), lt.edge_index.shape[1]
    model = STGNNForecaster(Q, P, f, hidden, mode, n_nodes, n_edges).eval()  # type: ignore[arg-type]
    model.edges.bind(lt)
    with torch.no_grad():
        if mode == "learnable":
            model.edges.weight.uniform_(-0.1, 0.5)
        elif mode == "transferable":
            model.edges.condition[-1].weight.normal_(0.0, 0.2)
        model.head.bias.fill_(0.4)  # beliefs inside (0, 1): the clamp hides no difference
    return model


def assert_same(engine_out: torch.Tensor, plain: torch.Tensor) -> None:
    assert engine_out.shape == plain.shape
    inside = (plain > 0.05) & (plain < 0.95)
    assert inside.sum() > 0.5 * (plain != 0).sum() > 0  # a wrong belief would show
    assert (engine_out - plain).abs().max().item() <= TOLERANCE


def plain_beliefs(model: nn.Module, history: torch.Tensor, lt: LayoutTensors) -> torch.Tensor:
    with torch.inference_mode():
        return scores(model(history, lt))


@pytest.mark.parametrize("mode", ["learnable", "none", "transferable"])
@pytest.mark.parametrize("hidden", [8, 48])
@pytest.mark.parametrize("n_features", [0, 2])
def test_stgnn_engine_equals_the_forward(mode: str, hidden: int, n_features: int) -> None:
    lt = hall(9, 13, seed=hidden + n_features, n_features=n_features)
    model = stgnn(lt, mode, hidden, seed=1)
    engine = build_engine(model, lt)
    assert isinstance(engine, STGNNEngine)
    for history in histories(lt, seed=2).values():
        assert_same(engine(history), plain_beliefs(model, history, lt))


@pytest.mark.parametrize("mode", ["learnable", "transferable"])
def test_stgnn_engine_on_a_factory_like_hall(mode: str) -> None:
    lt = factory()
    model = stgnn(lt, mode, 32, seed=3)
    engine = build_engine(model, lt)
    for name, history in histories(lt, seed=4).items():
        if name != "dense":  # the small halls cover it; here it would only cost time
            assert_same(engine(history), plain_beliefs(model, history, lt))


def test_one_occupied_cell_changes_only_its_two_hop_neighbourhood() -> None:
    """What lets the engine skip nodes: a node more than two graph hops (two cells in the
    8-neighbour grid) from every occupied cell keeps the empty history's forecast, bit for
    bit, in the plain forward."""
    lt = hall(9, 13, seed=5, n_features=2)
    model = stgnn(lt, "transferable", 8, seed=6)
    cells = lt.cells.numpy()
    empty = torch.zeros(1, Q, lt.context.shape[0])
    one = empty.clone()
    centre = int(cells[cells.size // 2])
    one[0, 2, centre] = 1.0
    changed = (plain_beliefs(model, one, lt) != plain_beliefs(model, empty, lt)).any(dim=1)[0]
    j, i = np.divmod(np.flatnonzero(changed.numpy()), 13)
    cj, ci = divmod(centre, 13)
    assert changed[centre] and np.maximum(abs(j - cj), abs(i - ci)).max() <= 2


def test_tanh_through_the_sigmoid_is_within_2e7() -> None:
    x = torch.linspace(-12.0, 12.0, 100_001)
    assert (_tanh(x.clone()) - torch.tanh(x)).abs().max().item() < 2e-7


def cnn(scheme: str, n_features: int) -> CNNForecaster:
    torch.manual_seed(7)
    model = CNNForecaster(3, 4, n_features, scheme=scheme).eval()  # type: ignore[arg-type]
    head = model.net[-1]
    assert isinstance(head, nn.Conv2d)
    with torch.no_grad():
        head.bias.fill_(0.4)
    return model


@pytest.mark.parametrize("scheme", ["direct", "rollout"])
@pytest.mark.parametrize("n_features", [0, 3])
def test_cnn_engine_equals_the_forward(scheme: str, n_features: int) -> None:
    lt = hall(11, 14, seed=8, n_features=n_features)
    model = cnn(scheme, n_features)
    engine = build_engine(model, lt)
    assert isinstance(engine, CNNEngine)
    for history in histories(lt, seed=9).values():
        assert_same(engine(history), plain_beliefs(model, history, lt))


def test_a_cnn_window_gives_the_whole_grids_beliefs_inside() -> None:
    lt = hall(20, 24, seed=10, n_features=3)
    model = cnn("direct", 3)
    engine = CNNEngine(model, lt)
    history = histories(lt, seed=11)["sparse"]
    whole = engine(history).reshape(3, 4, 20, 24)
    j0, j1, i0, i1 = 3, 18, 0, 20
    crop = history.reshape(3, Q + 1, 20, 24)[:, :, j0:j1, i0:i1].reshape(3, Q + 1, -1)
    part = engine.window(crop, (j0, j1, i0, i1)).reshape(3, 4, j1 - j0, i1 - i0)
    r = model.reach
    inner = part[:, :, r : j1 - j0 - r, : i1 - i0 - r]  # column 0 is the grid's own edge
    assert (inner - whole[:, :, j0 + r : j1 - r, i0 : i1 - r]).abs().max().item() <= TOLERANCE


def test_separable_pooling_and_same_convolutions_match_torch() -> None:
    torch.manual_seed(12)
    x = torch.relu(torch.randn(2, 7, 9, 5))
    pooled = nn.functional.max_pool2d(x.permute(0, 3, 1, 2), 3, 1, 1).permute(0, 2, 3, 1)
    torch.testing.assert_close(_pool3(x), pooled, rtol=0, atol=0)
    for k in (1, 2, 3, 4, 5):
        weight = torch.randn(4, 5, k, k)
        before = (k - 1) // 2
        padded = nn.functional.pad(x.permute(0, 3, 1, 2), (before, k - 1 - before) * 2)
        want = nn.functional.conv2d(padded, weight)
        torch.testing.assert_close(_same_conv(x.permute(0, 3, 1, 2), weight, None), want)


def test_other_models_run_their_own_forward() -> None:
    lt = hall(8, 8, seed=13, n_features=2)
    model = cnn("direct", 2)
    model.net[3] = nn.MaxPool2d(3, stride=1, padding=1, ceil_mode=True)  # not a block it computes
    assert not CNNEngine.fits(model)
    engine = build_engine(model, lt)
    assert isinstance(engine, PlainEngine)
    history = histories(lt, seed=14)["sparse"]
    torch.testing.assert_close(engine(history), plain_beliefs(model, history, lt))


def test_engines_refuse_what_the_forward_refuses() -> None:
    lt, other = hall(8, 9, seed=15, n_features=2), hall(8, 9, seed=16, n_features=2)
    model = stgnn(lt, "learnable", 8, seed=17)
    with pytest.raises(ValueError, match="belong to one graph"):
        build_engine(model, other)
    engine = build_engine(model, lt)
    with pytest.raises(ValueError, match="history must be"):
        engine(torch.zeros(1, Q - 1, 72))
    with pytest.raises(ValueError, match="history must be"):
        build_engine(cnn("direct", 2), lt)(torch.zeros(1, Q, 70))


@pytest.mark.parametrize(
    "spec",
    [
        {"kind": "cnn", "q": 3, "p": 4, "n_features": 0, "dropout": 0.2},
        {"kind": "stgnn", "q": 3, "p": 4, "n_features": 0, "hidden": 8, "edge_mode": "none"},
    ],
)
def test_the_forecaster_predicts_through_its_engine(tmp_path: Path, spec: dict) -> None:
    torch.manual_seed(18)
    model = build_model(spec).eval()
    save_checkpoint(tmp_path / "m.pt", model, spec, {"features": [], "cell_m": 1.0})
    grid = GridSpec(0.0, 0.0, 1.0, 16, 12)
    nodes = np.random.default_rng(19).random((12, 16)) > 0.2
    fc = Forecaster(tmp_path / "m.pt", grid, None, nodes)
    assert not isinstance(fc._engine, PlainEngine)
    history = (np.random.default_rng(20).random((4, 12, 16)) < 0.05).astype(np.int64) * 2
    x = torch.from_numpy((history[-3:] > 0).astype(np.float32).reshape(1, 3, -1))
    want = plain_beliefs(fc.model, x, fc.layout).numpy().reshape(4, 12, 16)
    np.testing.assert_allclose(fc.predict(history), want, atol=TOLERANCE, rtol=0)
