"""The forecasters: PyG conformance of the graph convolution, batch independence, edge-weight
modes, checkpoints, and learning a pattern persistence cannot follow."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import torch
from torch_geometric.nn import GCNConv

from heatfleet.errors import InputError
from heatfleet.forecast.graph import grid_graph
from heatfleet.forecast.models import (
    INIT_EDGE_WEIGHT,
    CNNForecaster,
    LayoutTensors,
    StaticGCNConv,
    STGNNForecaster,
    build_model,
    normalized_adjacency,
    scores,
)
from heatfleet.forecast.module import (
    ForecastModule,
    NonFiniteLossError,
    load_checkpoint,
    save_checkpoint,
)
from heatfleet.forecast.predict import Forecaster
from heatfleet.grid import GridSpec


def layout(keep: np.ndarray, n_features: int = 2, seed: int = 0, key: str = "toy") -> LayoutTensors:
    rng = np.random.default_rng(seed)
    ctx = (rng.random((keep.size, n_features)) < 0.3).astype(np.float32)
    return LayoutTensors.build(key, grid_graph(keep), ctx)


@pytest.mark.parametrize(("f_in", "f_out"), [(3, 16), (16, 4)])
def test_static_gcn_equals_pyg_gcnconv(f_in: int, f_out: int) -> None:
    torch.manual_seed(0)
    rng = np.random.default_rng(1)
    lt = layout(rng.random((6, 7)) < 0.7)
    w = torch.rand(lt.edge_index.shape[1])
    ref = GCNConv(f_in, f_out, add_self_loops=False)
    torch.nn.init.normal_(ref.bias)
    mine = StaticGCNConv(f_in, f_out)
    mine.lin.weight.data.copy_(ref.lin.weight.data)
    mine.bias.data.copy_(ref.bias.data)
    x = torch.randn(5, lt.cells.numel(), f_in)  # [batch, N, F]
    expected = ref(x, lt.edge_index, w)
    got = mine(x.transpose(0, 1), normalized_adjacency(lt, w)).transpose(0, 1)
    assert torch.allclose(got, expected, atol=1e-5)


@pytest.mark.parametrize("mode", ["learnable", "none", "transferable"])
def test_stgnn_batches_are_independent_and_zero_off_graph(mode: str) -> None:
    torch.manual_seed(0)
    keep = np.random.default_rng(2).random((5, 6)) < 0.6
    lt = layout(keep)
    g = grid_graph(keep)
    model = STGNNForecaster(4, 3, 2, 8, mode, g.n_nodes, g.n_edges).eval()
    model.edges.bind(lt)
    hist = (torch.rand(3, 6, 30) < 0.3).float()
    out = model(hist, lt)
    assert out.shape == (3, 3, 30)
    assert torch.all(out[:, :, ~torch.as_tensor(keep.ravel())] == 0)
    alone = model(hist[1:2], lt)
    assert torch.allclose(out[1:2], alone, atol=1e-5)
    # only the last q = 4 frames matter
    hist2 = hist.clone()
    hist2[:, :2] = 1 - hist2[:, :2]
    assert torch.allclose(model(hist2, lt), out, atol=1e-6)


def test_edge_weight_modes() -> None:
    keep = np.ones((4, 4), dtype=bool)
    lt = layout(keep)
    g = grid_graph(keep)
    learn = STGNNForecaster(2, 2, 2, 4, "learnable", g.n_nodes, g.n_edges)
    learn.edges.bind(lt)
    assert torch.allclose(learn.edges(lt), torch.full((g.n_edges,), INIT_EDGE_WEIGHT))
    learn.edges.weight.data[:3] = -1.0
    assert learn.edges(lt).min() == 0  # ReLU before use
    other = layout(np.ones((4, 5), dtype=bool), key="other")
    with pytest.raises(ValueError, match="belong to one graph"):
        learn.edges(other)
    learn.edges.on_unseen_graph = "mean"
    w = learn.edges(other)
    assert w.shape == (other.edge_index.shape[1],) and torch.allclose(w, learn.edges(lt).mean())
    assert STGNNForecaster(2, 2, 2, 4, "none").edges(lt) is None
    transfer = STGNNForecaster(2, 2, 2, 4, "transferable")
    assert torch.allclose(transfer.edges(other), torch.full((other.edge_index.shape[1],), 0.125))
    # conditioned on the cells' features: perturbing the network changes weights by context
    torch.nn.init.normal_(transfer.edges.condition[-1].weight)
    w = transfer.edges(lt)
    assert w.min() >= 0 and w.std() > 0
    with pytest.raises(ValueError, match="edge mode"):
        STGNNForecaster(2, 2, 2, 4, "sometimes")  # type: ignore[arg-type]


def test_cnn_runs_on_any_grid() -> None:
    model = CNNForecaster(3, 5, 2).eval()
    for shape in ((6, 7), (11, 4)):
        lt = layout(np.ones(shape, dtype=bool))
        out = model(torch.zeros(2, 4, shape[0] * shape[1]), lt)
        assert out.shape == (2, 5, shape[0] * shape[1])
        assert model.forward_nodes(torch.zeros(1, 4, out.shape[2]), lt).shape == (
            1,
            5,
            out.shape[2],
        )
    assert torch.equal(scores(torch.tensor([-0.5, 0.3, 1.7])), torch.tensor([0.0, 0.3, 1.0]))


def test_rollout_cnn_feeds_back_its_own_beliefs() -> None:
    torch.manual_seed(0)
    lt = layout(np.ones((7, 9), dtype=bool), n_features=2)
    model = CNNForecaster(3, 4, 2, 0.0, "rollout").eval()
    history = (torch.rand(2, 5, 63) < 0.3).float()
    with torch.no_grad():
        out = model(history, lt)
        assert out.shape == (2, 4, 63) and model.fit_horizon == 1
        window, steps = history[:, -3:], []
        for _ in range(4):  # one network pass per second, on its own clamped beliefs
            raw = model.forward_fit(window, lt)
            steps.append(raw)
            window = torch.cat([window[:, 1:], scores(raw)], dim=1)
        assert torch.allclose(out, torch.cat(steps, dim=1), atol=1e-6)
        direct = CNNForecaster(3, 4, 2, 0.0, "direct").eval()
        assert direct.fit_horizon == 4 and direct.reach == direct.step_reach
    with pytest.raises(ValueError, match="scheme"):
        CNNForecaster(3, 4, 2, 0.0, "sideways")  # type: ignore[arg-type]


def test_rollout_cnn_reach_grows_with_the_horizon() -> None:
    torch.manual_seed(1)
    model = CNNForecaster(2, 2, 0, 0.0, "rollout").eval()
    ny = nx = 2 * model.reach + 4
    history = (torch.rand(1, 2, ny * nx) < 0.3).float()
    whole = model(history, layout(np.ones((ny, nx), dtype=bool), 0)).reshape(2, ny, nx)
    box = slice(model.reach, model.reach + 4)

    def interior(margin: int) -> torch.Tensor:
        lo, hi = model.reach - margin, model.reach + 4 + margin
        crop = history.reshape(1, 2, ny, nx)[..., lo:hi, lo:hi].reshape(1, 2, -1)
        lt = layout(np.ones((hi - lo, hi - lo), dtype=bool), 0)
        out = model(crop, lt).reshape(2, hi - lo, hi - lo)
        return out[:, margin : margin + 4, margin : margin + 4]

    with torch.no_grad():
        assert model.reach == 2 * model.step_reach
        assert torch.allclose(interior(model.reach), whole[:, box, box], atol=1e-6)
        # one step's reach is not enough for the second second
        short = interior(model.step_reach)
        assert torch.allclose(short[0], whole[0, box, box], atol=1e-6)
        assert not torch.allclose(short[1], whole[1, box, box], atol=1e-6)


def walker_batch(
    n: int, q: int, p: int, rng: np.random.Generator
) -> tuple[torch.Tensor, torch.Tensor]:
    """Walkers stepping one cell right per second along rows of an 8-cell ring."""
    frames = np.zeros((n, q + p, 3, 8), dtype=np.float32)
    for b in range(n):
        row, start = rng.integers(0, 3), rng.integers(0, 8)
        for t in range(q + p):
            frames[b, t, row, (start + t) % 8] = 1
    x = torch.from_numpy(frames.reshape(n, q + p, 24))
    return x[:, :q], x[:, q:]


@pytest.mark.parametrize(
    ("kind", "scheme", "factor"),
    [("cnn", "direct", 0.25), ("cnn", "rollout", 0.25), ("stgnn", None, 0.4)],
)
def test_models_learn_motion_that_persistence_misses(
    kind: str, scheme: str | None, factor: float
) -> None:
    """The median over three training seeds (one run's float path differs between CPUs, and a
    single seed of the rolled-out CNN lands anywhere in 0.09–0.28 of persistence's error)."""
    ratios = [_motion_vs_persistence(kind, scheme, seed) for seed in range(3)]
    assert float(np.median(ratios)) < factor, ratios


def _motion_vs_persistence(kind: str, scheme: str | None, seed: int) -> float:
    """A model's MSE over persistence's on walkers after 400 steps of training."""
    torch.manual_seed(seed)
    rng = np.random.default_rng(seed)
    q, p = 3, 2
    lt = layout(np.ones((3, 8), dtype=bool), n_features=0)
    spec = {"kind": kind, "q": q, "p": p, "n_features": 0, "dropout": 0.0, "scheme": scheme}
    # unweighted: the GCN is isotropic, the direction of motion comes from the GRU over time
    spec.update(hidden=16, edge_mode="none")
    module = ForecastModule(spec, [lt], lr=0.01, weight_decay=0.0)
    opt = module.configure_optimizers()
    for _ in range(400):
        h, t = walker_batch(16, q, p, rng)
        loss = module.loss({"layout": 0, "history": h, "target": t})
        opt.zero_grad()
        loss.backward()
        opt.step()
    h, t = walker_batch(64, q, p, rng)
    with torch.no_grad():
        mse = torch.mean((scores(module.model(h, lt)) - t) ** 2).item()
    persistence = torch.mean((h[:, -1:].expand_as(t) - t) ** 2).item()
    return mse / persistence


def test_nan_loss_stops_training() -> None:
    lt = layout(np.ones((2, 3), dtype=bool), n_features=0)
    spec = {"kind": "cnn", "q": 2, "p": 1, "n_features": 0}
    module = ForecastModule(spec, [lt], lr=0.01, weight_decay=0.0)
    bad = {
        "layout": 0,
        "history": torch.full((1, 2, 6), float("nan")),
        "target": torch.zeros(1, 1, 6),
    }
    with pytest.raises(NonFiniteLossError, match="no checkpoint"):
        module.training_step(bad, 0)


def test_checkpoint_round_trip_weights_only(tmp_path: Path) -> None:
    torch.manual_seed(0)
    keep = np.random.default_rng(3).random((4, 5)) < 0.8
    g = grid_graph(keep)
    lt = layout(keep, n_features=1)
    spec = {"kind": "stgnn", "q": 2, "p": 3, "n_features": 1, "hidden": 4}
    spec.update(edge_mode="learnable", n_nodes=g.n_nodes, n_edges=g.n_edges)
    model = build_model(spec).eval()
    model.edges.bind(lt)
    grid = GridSpec(0.0, 0.0, 1.0, 5, 4)
    info = {"features": ["wall"], "cell_m": 1.0, "layout": "toy", "grid": grid.to_dict()}
    save_checkpoint(tmp_path / "m.pt", model, spec, info)
    payload = torch.load(tmp_path / "m.pt", weights_only=True)
    assert payload["format"] == "heatfleet-forecaster/1"
    loaded, spec2, _ = load_checkpoint(tmp_path / "m.pt")
    assert spec2 == spec
    hist = (torch.rand(2, 2, 20) < 0.4).float()
    assert torch.equal(loaded(hist, lt), model(hist, lt))
    # the predict API rebuilds the node set from the checkpoint
    fc = Forecaster(tmp_path / "m.pt", grid)
    out = fc.predict(hist[0].numpy().reshape(2, 4, 5))
    assert out.shape == (3, 4, 5) and out.min() >= 0 and out.max() <= 1
    with pytest.raises(InputError, match="belong to layout 'toy'"):
        Forecaster(tmp_path / "m.pt", GridSpec(0.0, 0.0, 1.0, 6, 4))
    with pytest.raises(InputError, match="0.5 m"):
        Forecaster(tmp_path / "m.pt", GridSpec(0.0, 0.0, 0.5, 5, 4))
    with pytest.raises(ValueError, match="history must be"):
        fc.predict(np.zeros((1, 4, 5)))
    (tmp_path / "junk.pt").write_bytes(b"not a checkpoint")
    with pytest.raises(InputError, match="junk.pt"):
        load_checkpoint(tmp_path / "junk.pt")
    torch.save({"format": "heatfleet-forecaster/1", "spec": {**spec, "hidden": 8}, "info": info,
                "state_dict": payload["state_dict"]}, tmp_path / "other.pt")  # fmt: skip
    with pytest.raises(InputError, match="do not fit"):
        load_checkpoint(tmp_path / "other.pt")


def test_cnn_crop_loss_matches_the_whole_grid_and_crops_smaller() -> None:
    torch.manual_seed(0)
    keep = np.random.default_rng(5).random((6, 9)) < 0.7
    lt = layout(keep, n_features=2)
    spec = {"kind": "cnn", "q": 2, "p": 3, "n_features": 2, "dropout": 0.0}
    batch = {
        "layout": 0,
        "history": (torch.rand(4, 2, 54) < 0.3).float(),
        "target": (torch.rand(4, 3, 54) < 0.3).float(),
    }
    whole = ForecastModule(spec, [lt], 0.01, 0.0)
    cropped = ForecastModule(spec, [lt], 0.01, 0.0, crop=20)  # larger than the grid
    cropped.model.load_state_dict(whole.model.state_dict())
    assert torch.allclose(whole.loss(batch), cropped.loss(batch), atol=1e-6)
    small = ForecastModule(spec, [lt], 0.01, 0.0, crop=4)
    loss = small.loss(batch)
    assert loss.ndim == 0 and torch.isfinite(loss)
    loss.backward()
    small.eval()  # evaluation always sees the whole grid
    assert torch.allclose(small.loss(batch), torch.mean(
        (small.model.forward_nodes(batch["history"], lt) - batch["target"][:, :, lt.cells]) ** 2
    ))  # fmt: skip


def test_checkpoints_are_byte_identical(tmp_path: Path) -> None:
    torch.manual_seed(0)
    spec = {"kind": "cnn", "q": 2, "p": 1, "n_features": 0}
    model = build_model(spec)
    for name in ("a.pt", "b.pt"):  # the file name must not leak into the bytes
        save_checkpoint(tmp_path / name, model, spec, {"features": [], "cell_m": 1.0})
    assert (tmp_path / "a.pt").read_bytes() == (tmp_path / "b.pt").read_bytes()


def test_a_checkpoint_weights_only_refuses_is_one_line_naming_the_file(tmp_path) -> None:  # type: ignore[no-untyped-def]
    from heatfleet.errors import InputError
    from heatfleet.forecast.module import load_checkpoint

    path = tmp_path / "evil.pt"
    torch.save({"x": torch.nn.Linear(1, 1)}, path)  # a module object: weights_only refuses it
    with pytest.raises(InputError) as err:
        load_checkpoint(path)
    text = str(err.value)
    assert text.startswith(str(path)) and "\n" not in text and "Linear" in text
    (tmp_path / "junk.pt").write_text("not a checkpoint")
    with pytest.raises(InputError, match="junk.pt: not a heatfleet forecaster checkpoint"):
        load_checkpoint(tmp_path / "junk.pt")


def test_transferable_edge_weight_gradients_are_bitwise_reproducible() -> None:
    """With several threads the gradient of the per-direction base weights must not depend on
    the order in which threads add up ~20 000 edges (an indexed gather's backward adds them
    atomically and differed run to run; the one-hot product reduces in a fixed order)."""
    from heatfleet.forecast.models import EdgeWeights, LayoutTensors

    graph = grid_graph(np.ones((70, 70), dtype=bool))
    rng = np.random.default_rng(0)
    layout = LayoutTensors.build("big", graph, rng.random((70 * 70, 3)).astype(np.float32))
    assert layout.edge_index.shape[1] > 20_000
    torch.manual_seed(0)
    edges = EdgeWeights("transferable", n_features=3)
    upstream = torch.randn(layout.edge_index.shape[1])
    previous = torch.get_num_threads()
    torch.set_num_threads(4)  # more threads than cores: the most interleaving
    try:
        grads = []
        for _ in range(12):
            edges.zero_grad()
            (edges(layout) * upstream).sum().backward()
            grads.append(edges.base.grad.clone())
    finally:
        torch.set_num_threads(previous)
    assert all(torch.equal(g, grads[0]) for g in grads)
