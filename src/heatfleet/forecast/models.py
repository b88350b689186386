"""The forecasters: STAR's CNN (§4.2) and the A3T-GCN STGNN (§4.3) with three kinds of
edge weights.

Both map a layout's occupancy history ``[B, Q, C]`` (C cells in flat grid order) to raw scores
``[B, P, C]`` for the next P seconds; :func:`scores` clamps them to the belief in [0, 1] that
the metrics threshold (STAR trains on MSE against 0/1 occupancy and reads its regression
output as a belief, so 0.00 is a meaningful threshold: exactly-zero cells stay unoccupied).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Literal

import numpy as np
import torch
from torch import Tensor, nn
from torch_geometric.nn.conv.gcn_conv import gcn_norm

from heatfleet.forecast.graph import N_DIRECTIONS, GridGraph

EdgeMode = Literal["learnable", "none", "transferable"]
"""``learnable``: one weight per directed edge of one layout's graph (as STAR);
``none``: the unweighted graph (STAR Table 4); ``transferable``: weights shared per direction
and conditioned on the contextual features of the two cells, so they exist on any layout."""

INIT_EDGE_WEIGHT = 1.0 / 8.0
"""STAR initialises every edge weight to 1/8 (8 = the mean number of edges per node)."""


@dataclass
class LayoutTensors:
    """What a model needs of one layout, as tensors.

    Attributes:
        key: layout id.
        shape: grid ``(ny, nx)``.
        context: ``[C, F]`` contextual features (float32).
        cells: ``[N]`` flat cell of each graph node (int64).
        edge_index: ``[2, E]`` (int64).
        direction: ``[E]`` direction codes (int64).

    The nodes are also the cells that losses and metrics use (STAR's omitted nodes are
    left out of both).
    """

    key: str
    shape: tuple[int, int]
    context: Tensor
    cells: Tensor
    edge_index: Tensor
    direction: Tensor

    @classmethod
    def build(cls, key: str, graph: GridGraph, context: np.ndarray) -> LayoutTensors:
        """From numpy arrays (see :mod:`heatfleet.forecast.graph`)."""
        return cls(
            key,
            graph.shape,
            torch.as_tensor(np.asarray(context, dtype=np.float32)),
            torch.as_tensor(graph.cells),
            torch.as_tensor(graph.edge_index),
            torch.as_tensor(graph.direction),
        )

    def to(self, device: torch.device | str) -> LayoutTensors:
        """A copy on ``device``."""
        return LayoutTensors(
            self.key,
            self.shape,
            *(t.to(device) for t in (self.context, self.cells, self.edge_index, self.direction)),
        )


def scores(raw: Tensor) -> Tensor:
    """Beliefs in [0, 1] from raw outputs (any shape)."""
    return raw.clamp(0.0, 1.0)


CNNScheme = Literal["direct", "rollout"]
"""``direct``: one multi-horizon head predicts all P seconds at once; ``rollout``: STAR's
scheme, a one-step model ("the next second") rolled out over the horizon, each step reading
its own previous beliefs as the newest frames of its window."""


class CNNForecaster(nn.Module):
    """STAR's CNN (§4.2.2) as a fully convolutional map from the grid to P horizons.

    Three convolutions of 128, 64 and 32 channels with kernels 5, 2 and 1, each followed by ReLU
    and a 3×3 max-pooling of stride 1 (the grid keeps its size: every cell gets a prediction),
    dropout, then a 1×1 head. Input channels are the last Q occupancy frames and the F
    contextual features. With ``scheme="direct"`` the head predicts all P seconds at once; with
    ``"rollout"`` it predicts the next second and :meth:`forward` feeds that belief (clamped to
    [0, 1]) back as the newest frame, P times. It has no per-layout parameters, so it runs on
    any grid.
    """

    def __init__(
        self, q: int, p: int, n_features: int, dropout: float = 0.2, scheme: CNNScheme = "direct"
    ) -> None:
        super().__init__()
        if scheme not in ("direct", "rollout"):
            raise ValueError(f"CNN scheme must be direct or rollout, got {scheme!r}")
        self.q, self.p, self.n_features, self.scheme = q, p, n_features, scheme
        layers: list[nn.Module] = []
        c_in = q + n_features
        for c_out, k in ((128, 5), (64, 2), (32, 1)):
            before = (k - 1) // 2  # "same" size; an even kernel pads one more after
            layers += [
                nn.ZeroPad2d((before, k - 1 - before, before, k - 1 - before)),
                nn.Conv2d(c_in, c_out, k),
                nn.ReLU(),
                nn.MaxPool2d(3, stride=1, padding=1),
            ]
            c_in = c_out
        layers += [nn.Dropout(dropout), nn.Conv2d(c_in, p if scheme == "direct" else 1, 1)]
        self.net = nn.Sequential(*layers)

    @property
    def step_reach(self) -> int:
        """Cells one application of the network reads on each side (its receptive field's
        radius): each convolution's farthest tap plus each pooling's."""
        out = 0
        for layer in self.net:
            if isinstance(layer, nn.Conv2d):
                k = layer.kernel_size[0]
                out += k - 1 - (k - 1) // 2  # the padded side of an even kernel reaches farther
            elif isinstance(layer, nn.MaxPool2d):
                out += int(layer.padding)  # type: ignore[arg-type]  # __init__ pads its pools by an int
        return out

    @property
    def reach(self) -> int:
        """Cells a forecast reads on each side, so a crop with this margin predicts its
        interior as the whole grid does: one step's reach, P times for a rollout (each step
        reads the beliefs of the one before)."""
        return self.step_reach * (self.p if self.scheme == "rollout" else 1)

    @property
    def fit_horizon(self) -> int:
        """Horizons the training loss covers: all P (direct) or the next second (rollout)."""
        return self.p if self.scheme == "direct" else 1

    def forward_fit(self, history: Tensor, layout: LayoutTensors) -> Tensor:
        """Raw scores ``[B, fit_horizon, N]`` of the node cells that training fits (one
        application of the network: no rollout)."""
        return self._once(history, layout)[:, :, layout.cells]

    def forward_nodes(self, history: Tensor, layout: LayoutTensors) -> Tensor:
        """Raw scores ``[B, P, N]`` of the layout's node cells."""
        return self(history, layout)[:, :, layout.cells]

    def forward(self, history: Tensor, layout: LayoutTensors) -> Tensor:
        """Raw scores ``[B, P, C]`` from occupancy ``history [B, Q', C]`` (Q' >= Q)."""
        if self.scheme == "direct":
            return self._once(history, layout)
        window = history[:, -self.q :]
        steps = []
        for _ in range(self.p):
            raw = self._once(window, layout)  # [B, 1, C]
            steps.append(raw)
            window = torch.cat([window[:, 1:], scores(raw)], dim=1)
        return torch.cat(steps, dim=1)

    def _once(self, history: Tensor, layout: LayoutTensors) -> Tensor:
        """The network once: ``[B, P or 1, C]`` from the last Q frames of ``[B, Q', C]``."""
        b, _, c = history.shape
        ny, nx = layout.shape
        x = history[:, -self.q :].reshape(b, self.q, ny, nx)
        if self.n_features:
            ctx = layout.context.T.reshape(1, self.n_features, ny, nx).expand(b, -1, -1, -1)
            x = torch.cat([x, ctx], dim=1)
        return self.net(x).reshape(b, -1, c)


class EdgeWeights(nn.Module):
    """Edge weights of the STGNN's graph convolutions, made non-negative by a ReLU (STAR §4.3.2).

    Args:
        mode: see :data:`EdgeMode`.
        n_nodes, n_edges: size of the one graph a ``learnable`` model belongs to; its node cells
            are a buffer (``graph_cells``, set by :meth:`bind`), so a checkpoint names its graph.
        n_features: F, the contextual features a ``transferable`` model conditions on.
        hidden: width of the ``transferable`` conditioning network.

    Attributes:
        on_unseen_graph: ``error`` (default) or ``mean``: a ``learnable`` model asked to run on
            another graph raises, or uses the mean of its learned weights on every edge (the
            best it can do there; used to compare it with the transferable variant).
    """

    graph_cells: Tensor
    """``learnable``: the node cells of the graph the weights belong to (a buffer)."""

    def __init__(
        self,
        mode: EdgeMode,
        n_nodes: int = 0,
        n_edges: int = 0,
        n_features: int = 0,
        hidden: int = 16,
    ) -> None:
        super().__init__()
        self.mode = mode
        self.on_unseen_graph: Literal["error", "mean"] = "error"
        if mode == "learnable":
            if n_edges < 1 or n_nodes < 1:
                raise ValueError("learnable edge weights need the graph's node and edge counts")
            self.weight = nn.Parameter(torch.full((n_edges,), INIT_EDGE_WEIGHT))
            self.register_buffer("graph_cells", torch.zeros(n_nodes, dtype=torch.int64))
        elif mode == "transferable":
            self.base = nn.Parameter(torch.full((N_DIRECTIONS,), INIT_EDGE_WEIGHT))
            self.condition = nn.Sequential(
                nn.Linear(2 * n_features, hidden), nn.Tanh(), nn.Linear(hidden, N_DIRECTIONS)
            )
            last = self.condition[-1]
            assert isinstance(last, nn.Linear)
            nn.init.zeros_(last.weight)  # starts at 1/8 on every edge, like STAR's
            nn.init.zeros_(last.bias)
        elif mode != "none":
            raise ValueError(f"edge mode must be learnable, none or transferable, got {mode!r}")

    def bind(self, layout: LayoutTensors) -> None:
        """Tie ``learnable`` weights to ``layout``'s graph (before training)."""
        if self.mode == "learnable":
            self.graph_cells.copy_(layout.cells)

    def is_own_graph(self, layout: LayoutTensors) -> bool:
        """Whether ``layout``'s graph is the one the ``learnable`` weights belong to."""
        return bool(
            layout.edge_index.shape[1] == self.weight.numel()
            and torch.equal(layout.cells.to(self.graph_cells.device), self.graph_cells)
        )

    def forward(self, layout: LayoutTensors) -> Tensor | None:
        """``[E]`` weights for the layout's graph, or None (unweighted)."""
        if self.mode == "none":
            return None
        if self.mode == "learnable":
            if self.is_own_graph(layout):
                return torch.relu(self.weight)
            if self.on_unseen_graph == "mean":
                mean = torch.relu(self.weight).mean()
                return mean.expand(layout.edge_index.shape[1])
            raise ValueError(
                f"this STGNN's per-edge weights belong to one graph of {self.weight.numel()} "
                f"edges; layout {layout.key!r}'s graph ({layout.edge_index.shape[1]} edges) is "
                "another one (use edge mode 'transferable' for unseen layouts)"
            )
        ctx = layout.context[layout.cells]
        src, dst = layout.edge_index
        pair = torch.cat([ctx[src], ctx[dst]], dim=1)
        delta = self.condition(pair).gather(1, layout.direction[:, None])[:, 0]
        onehot = torch.nn.functional.one_hot(layout.direction, self.base.numel())
        return torch.relu(onehot.to(self.base.dtype) @ self.base + delta)


def normalized_adjacency(layout: LayoutTensors, weight: Tensor | None) -> Tensor:
    """GCN's symmetric normalisation ``D^-1/2 (A ∘ w) D^-1/2`` as a sparse ``[N, N]`` matrix
    (row = target node), by PyG's ``gcn_norm`` (the graph already holds its self-loops)."""
    n = layout.cells.numel()
    index, value = gcn_norm(layout.edge_index, weight, n, add_self_loops=False)
    return torch.sparse_coo_tensor(index.flip(0), value, (n, n), check_invariants=False).coalesce()


class StaticGCNConv(nn.Module):
    """Kipf & Welling's graph convolution ``Â X W + b`` on a static graph, for a whole batch.

    Equal to PyG's ``GCNConv(add_self_loops=False)`` with ``edge_weight`` (a test checks it),
    but built for a static graph with a temporal signal: node-major features ``[N, M, F]`` (M =
    batch × frames) go through one sparse product, ``Â`` is normalised once per forward and
    shared by both layers and all frames, and a layer that widens its features propagates
    before it transforms (``Â(XW) = (ÂX)W``), which is what makes CPU training affordable.
    """

    def __init__(self, in_channels: int, out_channels: int) -> None:
        super().__init__()
        self.lin = nn.Linear(in_channels, out_channels, bias=False)
        self.bias = nn.Parameter(torch.zeros(out_channels))
        nn.init.xavier_uniform_(self.lin.weight)  # as PyG's GCNConv (glorot)

    def forward(self, x: Tensor, adjacency: Tensor) -> Tensor:
        """``[N, M, F_out]`` from ``x [N, M, F_in]`` and a sparse ``[N, N]`` ``Â``."""
        n, m, f = x.shape
        if f < self.lin.out_features:
            y = torch.sparse.mm(adjacency, x.reshape(n, m * f)).reshape(n, m, f)
            return self.lin(y) + self.bias
        y = self.lin(x)
        return torch.sparse.mm(adjacency, y.reshape(n, -1)).reshape(n, m, -1) + self.bias


class STGNNForecaster(nn.Module):
    """A3T-GCN (Bai et al., STAR §4.3.2): a 2-layer GCN per frame, a GRU over the Q frames,
    attention over the Q hidden states, a linear head predicting all P seconds at once.

    The graph is static, so one batch runs every sample through the same normalised adjacency
    (no per-sample graph objects; see :class:`StaticGCNConv`). Node input features: occupancy
    and the F contextual features.
    """

    def __init__(
        self,
        q: int,
        p: int,
        n_features: int,
        hidden: int,
        edge_mode: EdgeMode,
        n_nodes: int = 0,
        n_edges: int = 0,
    ) -> None:
        super().__init__()
        self.q, self.p, self.n_features, self.hidden = q, p, n_features, hidden
        self.edges = EdgeWeights(edge_mode, n_nodes, n_edges, n_features)
        self.gcn1 = StaticGCNConv(1 + n_features, hidden)
        self.gcn2 = StaticGCNConv(hidden, hidden)
        self.gru = nn.GRUCell(hidden, hidden)
        self.attn = nn.Sequential(nn.Linear(hidden, hidden), nn.Tanh(), nn.Linear(hidden, 1))
        self.head = nn.Linear(hidden, p)

    reach = 3
    """Cells a prediction reads on each side: two graph convolutions of the 8-neighbour grid,
    plus one for the degrees their normalisation divides by (the GRU and attention are per
    node)."""

    @property
    def fit_horizon(self) -> int:
        """Horizons the training loss covers: all P."""
        return self.p

    def forward_fit(self, history: Tensor, layout: LayoutTensors) -> Tensor:
        """Raw scores ``[B, P, N]`` that training fits (:meth:`forward_nodes`)."""
        return self.forward_nodes(history, layout)

    def forward_nodes(self, history: Tensor, layout: LayoutTensors) -> Tensor:
        """Raw scores ``[B, P, N]`` of the graph's nodes from ``history [B, Q', C]``."""
        b = history.shape[0]
        q, n, h_dim = self.q, layout.cells.numel(), self.hidden
        x = history[:, -q:, layout.cells].permute(2, 0, 1).unsqueeze(-1)  # [N, B, Q, 1]
        if self.n_features:
            ctx = layout.context[layout.cells][:, None, None, :].expand(n, b, q, self.n_features)
            x = torch.cat([x, ctx], dim=-1)
        adjacency = normalized_adjacency(layout, self.edges(layout))
        g = torch.relu(self.gcn1(x.reshape(n, b * q, -1), adjacency))
        g = torch.relu(self.gcn2(g, adjacency)).reshape(n * b, q, h_dim)
        h = g.new_zeros(n * b, h_dim)
        states = []
        for t in range(q):
            h = self.gru(g[:, t], h)
            states.append(h)
        hs = torch.stack(states, dim=1)  # [N·B, Q, H]
        alpha = torch.softmax(self.attn(hs), dim=1)
        out = self.head((alpha * hs).sum(dim=1))  # [N·B, P]
        return out.reshape(n, b, self.p).permute(1, 2, 0)

    def forward(self, history: Tensor, layout: LayoutTensors) -> Tensor:
        """Raw scores ``[B, P, C]`` (zero on cells that are not nodes) from ``[B, Q', C]``."""
        out = self.forward_nodes(history, layout)
        full = out.new_zeros(history.shape[0], self.p, history.shape[2])
        full[:, :, layout.cells] = out
        return full


ForecastModel = CNNForecaster | STGNNForecaster
"""A model :func:`build_model` makes."""


def build_model(spec: dict[str, Any]) -> ForecastModel:
    """A model from its spec (the ``hparams`` a checkpoint stores).

    ``spec`` keys: ``kind`` (``cnn`` | ``stgnn``), ``q``, ``p``, ``n_features``; for the CNN
    ``dropout`` and ``scheme`` (:data:`CNNScheme`, default ``direct``); for the STGNN
    ``hidden``, ``edge_mode``, ``n_nodes`` and ``n_edges``.
    """
    kind = spec.get("kind")
    if kind == "cnn":
        return CNNForecaster(
            spec["q"],
            spec["p"],
            spec["n_features"],
            spec.get("dropout", 0.2),
            spec.get("scheme", "direct"),
        )
    if kind == "stgnn":
        return STGNNForecaster(
            spec["q"],
            spec["p"],
            spec["n_features"],
            spec["hidden"],
            spec["edge_mode"],
            spec.get("n_nodes", 0),
            spec.get("n_edges", 0),
        )
    raise ValueError(f"model kind must be cnn or stgnn, got {kind!r}")
