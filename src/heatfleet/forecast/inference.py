"""Fast exact inference of a trained forecaster on one fixed layout.

The RL environment and the live loop ask for a forecast every second on the same layout, so an
engine built from a model and a :class:`~heatfleet.forecast.models.LayoutTensors` computes
what does not depend on the history once and, per call, only the rest:

- :class:`STGNNEngine`: the graph normalisation, and every value the STGNN computes for a node
  whose receptive field holds no occupied cell. Layer 1 reads ``[occupancy, context]``, so
  ``Â(X W1) = Â(ctx W_ctx) + (Â occ) w_occ`` splits into a static part and a rank-one part; a
  node whose two-hop neighbourhood is empty in a frame has a static frame feature, a node whose
  first k frames are static starts its GRU from a static state after k steps, and a node static
  in all Q frames has a static forecast. Only the other ("dynamic") nodes and frames go through
  layer 2, the GRU, the attention and the head; real histories occupy about 2 % of the cells,
  which leaves about half of the nodes dynamic. The GRU's input products of all steps are one
  product, a pair's first step takes its hidden product from the static state, and ``tanh``
  is ``2 σ(2x) - 1`` (:func:`_tanh`).
- :class:`CNNEngine`: the contextual channels' share of the first convolution computed once,
  channels-last convolutions and a separable max-pooling.
- :class:`PlainEngine`: any other model, through its own forward.

An engine gives ``scores(model(history, layout))`` of the model in eval mode up to float
rounding (the tests hold it to 1e-5). It reads the model's parameters when it is built: a
model changed afterwards needs a new engine.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass
from typing import Protocol

import torch
import torch.nn.functional as F
from torch import Tensor, nn

from heatfleet.forecast.models import (
    CNNForecaster,
    ForecastModel,
    LayoutTensors,
    STGNNForecaster,
    normalized_adjacency,
    scores,
)


class Engine(Protocol):
    """Beliefs of one model on one layout."""

    def __call__(self, history: Tensor) -> Tensor:
        """Beliefs ``[B, P, C]`` in [0, 1] from occupancy ``history [B, Q', C]`` (Q' >= Q)."""
        ...


def build_engine(model: ForecastModel, layout: LayoutTensors) -> Engine:
    """The fastest exact engine for ``model`` (in eval mode) on ``layout``.

    Raises:
        ValueError: a per-edge STGNN on a graph its weights do not belong to (as its forward).
    """
    if type(model) is STGNNForecaster:
        return STGNNEngine(model, layout)
    if type(model) is CNNForecaster and CNNEngine.fits(model):
        return CNNEngine(model, layout)
    return PlainEngine(model, layout)


class PlainEngine:
    """The model's own forward, for a model no faster engine covers."""

    def __init__(self, model: nn.Module, layout: LayoutTensors) -> None:
        self.model, self.layout = model, layout

    def __call__(self, history: Tensor) -> Tensor:
        """Beliefs ``[B, P, C]`` from ``history [B, Q', C]``."""
        with torch.inference_mode():
            return scores(self.model(history, self.layout))


def _check_history(history: Tensor, q: int, n_cells: int) -> None:
    if history.ndim != 3 or history.shape[1] < q or history.shape[2] != n_cells:
        raise ValueError(f"history must be [B, Q' >= {q}, {n_cells}], got {tuple(history.shape)}")


def _tanh(x: Tensor) -> Tensor:
    """``tanh`` as ``2 σ(2x) - 1``, in place on ``x``: torch's CPU sigmoid is about 2.5×
    faster than its tanh here, and the two differ by under 2e-7."""
    return torch.sigmoid_(x.mul_(2.0)).mul_(2.0).sub_(1.0)


def _gru_gates(g: Tensor, gh_n: Tensor) -> tuple[Tensor, Tensor]:
    """The candidate state n and update gate z ``[M, H]`` of PyTorch's ``GRUCell`` (whose new
    state is ``lerp(n, h, z)``), in place on ``g``.

    Args:
        g: ``[M, 3H]``: the gates r and z before their sigmoid (``x W_ih^T + b_ih + h W_hh^T +
            b_hh``), then the input share of n (``x W_in^T + b_in``).
        gh_n: ``[M, H]`` the hidden share of n (``h W_hn^T + b_hn``).
    """
    width = gh_n.shape[1]
    rz = torch.sigmoid_(g[:, : 2 * width])
    n = _tanh(g[:, 2 * width :].addcmul_(rz[:, :width], gh_n))
    return n, rz[:, width:]


@dataclass(frozen=True)
class _StaticSTGNN:
    """What an STGNN computes for a node whose receptive field holds no occupied cell.

    Attributes:
        s1: ``[N, H]`` layer 1 before its ReLU, without the occupancy term.
        w_occ: ``[H]`` layer 1's weights of the occupancy channel.
        g1: ``[N, H]`` layer 1's output.
        pre2: ``[N, H]`` layer 2 before its ReLU.
        h: ``[Q + 1, N, H]`` the GRU's state before step t (``h[0] = 0``).
        gh: ``[Q, N, 3H]`` its hidden product at step t: ``h[t] W_hh^T`` plus ``b_hn`` (the
            biases of r and z are in the input product, :attr:`STGNNEngine.gi_bias`).
        logits: ``[Q, N]`` the attention logits of the states ``h[1:]``.
        beliefs: ``[P, C]`` the forecast of an empty history on every cell.
    """

    s1: Tensor
    w_occ: Tensor
    g1: Tensor
    pre2: Tensor
    h: Tensor
    gh: Tensor
    logits: Tensor
    beliefs: Tensor


@dataclass(frozen=True)
class _Pairs:
    """The dynamic (sample, node) pairs of one call, ordered by their first dynamic frame, and
    their GRU steps laid out step by step: step t's rows are the first ``active[t]`` pairs, at
    ``start[t]`` (every row after a pair's first dynamic frame, dynamic or not).

    Attributes:
        node, sample: ``[D]`` of each pair.
        active: ``[Q]`` pairs whose first dynamic frame is t or earlier.
        start: ``[Q + 1]`` first row of each step (``start[Q]``: all rows).
        frame_row: ``[K]`` the row of each dynamic frame.
    """

    node: Tensor
    sample: Tensor
    active: list[int]
    start: list[int]
    frame_row: Tensor

    def rows(self) -> Tensor:
        """``[start[Q]]`` the node of each row."""
        return torch.cat([self.node[:n] for n in self.active])


class STGNNEngine:
    """An :class:`~heatfleet.forecast.models.STGNNForecaster` on one layout: only the nodes
    whose receptive field holds an occupied cell run the model (see the module's doc).

    Args:
        model: the STGNN (in eval mode; its weights are read now).
        layout: the layout its histories come on.

    Raises:
        ValueError: a per-edge model on a graph its weights do not belong to.
    """

    def __init__(self, model: STGNNForecaster, layout: LayoutTensors) -> None:
        self.model = model
        self.q, self.p, self.hidden = model.q, model.p, model.hidden
        self.cells = layout.cells
        self.n_cells, self.n_nodes = layout.context.shape[0], layout.cells.numel()
        width = self.hidden
        with torch.inference_mode(), warnings.catch_warnings():
            # torch warns once per process that CSR tensors are in beta: here, not in a call
            warnings.filterwarnings("ignore", "Sparse CSR tensor support is in beta")
            adjacency = normalized_adjacency(layout, model.edges(layout)).to_sparse_csr()
            self._adjacency = adjacency  # CSR: 10× faster than COO on a few columns
            self._degree = torch.diff(adjacency.crow_indices())
            self.gi_bias = model.gru.bias_ih.clone()  # [3H]: b_ih and the r, z gates' b_hh
            self.gi_bias[: 2 * width] += model.gru.bias_hh[: 2 * width]
            self._static = self._precompute(layout)

    def _precompute(self, layout: LayoutTensors) -> _StaticSTGNN:
        """The per-layout values of :class:`_StaticSTGNN`."""
        m, a, width = self.model, self._adjacency, self.hidden
        w1 = m.gcn1.lin.weight
        s1 = a @ (layout.context[layout.cells] @ w1[:, 1:].T) + m.gcn1.bias
        g1 = torch.relu(s1)
        pre2 = a @ (g1 @ m.gcn2.lin.weight.T) + m.gcn2.bias
        gi = torch.addmm(self.gi_bias, torch.relu(pre2), m.gru.weight_ih.T)
        h, gh = [s1.new_zeros(self.n_nodes, width)], []
        for _ in range(self.q):
            gh.append(h[-1] @ m.gru.weight_hh.T)
            gh[-1][:, 2 * width :] += m.gru.bias_hh[2 * width :]
            g = gi.clone()
            g[:, : 2 * width] += gh[-1][:, : 2 * width]
            n, z = _gru_gates(g, gh[-1][:, 2 * width :])
            h.append(torch.lerp(n, h[-1], z))
        states = torch.stack(h)
        logits = self._logits(states[1:].reshape(-1, width)).reshape(self.q, -1)
        alpha = torch.softmax(logits, dim=0)
        raw = m.head((alpha[:, :, None] * states[1:]).sum(dim=0))  # [N, P]
        beliefs = raw.new_zeros(self.p, self.n_cells)
        beliefs[:, layout.cells] = scores(raw).T
        return _StaticSTGNN(s1, w1[:, 0], g1, pre2, states, torch.stack(gh), logits, beliefs)

    def _logits(self, h: Tensor) -> Tensor:
        """``[M]`` attention logits of the states ``h [M, H]``."""
        first, last = self.model.attn[0], self.model.attn[2]
        assert isinstance(first, nn.Linear) and isinstance(last, nn.Linear)
        hidden = _tanh(torch.addmm(first.bias, h, first.weight.T))
        return torch.addmm(last.bias, hidden, last.weight.T)[:, 0]

    def __call__(self, history: Tensor) -> Tensor:
        """Beliefs ``[B, P, C]`` from occupancy ``history [B, Q', C]`` (Q' >= Q)."""
        _check_history(history, self.q, self.n_cells)
        b = history.shape[0]
        with torch.inference_mode():
            out = self._static.beliefs.expand(b, -1, -1).clone()
            x = torch.index_select(history[:, -self.q :], 2, self.cells)
            x = x.reshape(b * self.q, self.n_nodes)
            occ = (self._adjacency @ x.T).T.reshape(-1)  # Â occ per frame, [B·Q·N]
            first = torch.nonzero(occ)[:, 0]  # frames whose layer-1 feature is not static
            if first.numel() == 0:
                return out
            frames = self._reached(first, occ.numel())
            pairs = self._pairs(frames, b)
            gi = self._inputs(pairs, frames, first, occ[first], occ.numel())
            states = self._recur(pairs, gi)
            raw = self.model.head(self._attend(pairs, states))  # [D, P]
            cells = torch.index_select(self.cells, 0, pairs.node)
            for i in range(b):
                mine = pairs.sample == i
                out[i].index_copy_(1, cells[mine], scores(raw[mine]).T)
        return out

    def _reached(self, first: Tensor, size: int) -> Tensor:
        """``[K]`` frames (flat ``frame·N + node``, ascending) one graph hop from the frames
        ``first`` whose layer-1 feature is not static: those whose layer-2 feature is not."""
        changed = torch.zeros(size, dtype=self._adjacency.dtype)
        changed[first] = 1.0
        reached = self._adjacency @ changed.reshape(-1, self.n_nodes).T  # [N, B·Q]
        return torch.nonzero(reached.T.reshape(-1))[:, 0]

    def _pairs(self, frames: Tensor, b: int) -> _Pairs:
        """The (sample, node) pairs of the dynamic ``frames`` and their rows."""
        n, q = self.n_nodes, self.q
        step = torch.div(frames, n, rounding_mode="floor") % q
        pair = torch.div(frames, n * q, rounding_mode="floor") * n + frames % n
        first = torch.full((b * n,), q, dtype=torch.int64)
        first.scatter_reduce_(0, pair, step, reduce="amin")
        keys = torch.nonzero(first < q)[:, 0]
        t0, order = torch.sort(first[keys], stable=True)
        keys = keys[order]
        rank = torch.empty(b * n, dtype=torch.int64)
        rank[keys] = torch.arange(keys.numel())
        active = torch.searchsorted(t0, torch.arange(q), right=True)
        start = torch.cat([active.new_zeros(1), torch.cumsum(active, 0)])
        sample = torch.div(keys, n, rounding_mode="floor")
        return _Pairs(keys % n, sample, active.tolist(), start.tolist(), start[step] + rank[pair])

    def _inputs(
        self, pairs: _Pairs, frames: Tensor, first: Tensor, occ: Tensor, size: int
    ) -> Tensor:
        """``[rows, 3H]`` the GRU's input products (with :attr:`gi_bias`) of every row.

        Args:
            pairs: the dynamic pairs.
            frames: ``[K]`` the frames whose layer-2 feature is not static.
            first: ``[K1]`` the frames whose layer-1 feature is not static.
            occ: ``[K1]`` their ``Â occ``.
            size: B·Q·N, the frames.
        """
        m, s, n = self.model, self._static, self.n_nodes
        node = first % n
        g1 = torch.addcmul(torch.index_select(s.s1, 0, node), occ[:, None], s.w_occ)
        delta = (torch.relu_(g1) - torch.index_select(s.g1, 0, node)) @ m.gcn2.lin.weight.T
        pre2 = torch.index_select(s.pre2, 0, pairs.rows())
        pre2.index_add_(0, pairs.frame_row, self._spread(frames, first, size) @ delta)
        return torch.addmm(self.gi_bias, torch.relu_(pre2), m.gru.weight_ih.T)

    def _spread(self, frames: Tensor, first: Tensor, size: int) -> Tensor:
        """The sparse ``[K, K1]`` block of ``Â`` from the frames ``first [K1]`` whose layer-1
        feature is not static to the ``frames [K]`` one hop from them (of the ``size``
        frames)."""
        n, a = self.n_nodes, self._adjacency
        position = torch.full((size,), -1, dtype=torch.int64)
        position[first] = torch.arange(first.numel())
        node, base = frames % n, frames - frames % n
        count = torch.index_select(self._degree, 0, node)
        row = torch.repeat_interleave(torch.arange(frames.numel()), count)
        offset = torch.index_select(a.crow_indices(), 0, node) - (torch.cumsum(count, 0) - count)
        entry = torch.arange(row.numel()) + torch.index_select(offset, 0, row)  # rows' edges
        neighbour = torch.index_select(base, 0, row) + torch.index_select(a.col_indices(), 0, entry)
        col = torch.index_select(position, 0, neighbour)
        keep = col >= 0
        crow = torch.zeros(frames.numel() + 1, dtype=torch.int64)
        crow[1:] = torch.cumsum(torch.bincount(row[keep], minlength=frames.numel()), 0)
        shape = (frames.numel(), first.numel())
        values = a.values()[entry[keep]]
        return torch.sparse_csr_tensor(crow, col[keep], values, shape, check_invariants=False)

    def _recur(self, pairs: _Pairs, gi: Tensor) -> Tensor:
        """``[rows, H]`` the GRU states of every row (a pair joins at its first dynamic frame,
        from the static state before it), from their input products ``gi`` (consumed)."""
        weight, bias, s, width = (
            self.model.gru.weight_hh,
            self.model.gru.bias_hh,
            self._static,
            self.hidden,
        )
        states = gi.new_empty(gi.shape[0], width)
        for t in range(self.q):
            old, now, at = (pairs.active[t - 1] if t else 0), pairs.active[t], pairs.start[t]
            g, out = gi[at : at + now], states[at : at + now]
            h = states[pairs.start[t - 1] : pairs.start[t - 1] + old] if t else states[:0]
            fresh = pairs.node[old:now]
            gh = torch.index_select(s.gh[t], 0, fresh)
            gh_n = torch.empty(now, width)
            torch.addmm(bias[2 * width :], h, weight[2 * width :].T, out=gh_n[:old])
            gh_n[old:] = gh[:, 2 * width :]
            g[:old, : 2 * width].addmm_(h, weight[: 2 * width].T)
            g[old:, : 2 * width] += gh[:, : 2 * width]
            n, z = _gru_gates(g, gh_n)
            torch.lerp(n[:old], h, z[:old], out=out[:old])
            torch.lerp(n[old:], torch.index_select(s.h[t], 0, fresh), z[old:], out=out[old:])
        return states

    def _attend(self, pairs: _Pairs, states: Tensor) -> Tensor:
        """``[D, H]`` the attention-weighted sum of each dynamic pair's Q states (static
        before its first dynamic frame) from the ``states`` of its rows."""
        s = self._static
        logits = torch.index_select(s.logits, 1, pairs.node).T.contiguous()  # [D, Q]
        dynamic = self._logits(states)
        for t, now in enumerate(pairs.active):
            logits[:now, t] = dynamic[pairs.start[t] : pairs.start[t] + now]
        alpha = torch.softmax(logits, dim=1)
        out = torch.zeros(pairs.node.numel(), self.hidden)
        for t, now in enumerate(pairs.active):
            out[:now].addcmul_(alpha[:now, t, None], states[pairs.start[t] : pairs.start[t] + now])
            later = torch.index_select(s.h[t + 1], 0, pairs.node[now:])
            out[now:].addcmul_(alpha[now:, t, None], later)
        return out


class CNNEngine:
    """A :class:`~heatfleet.forecast.models.CNNForecaster` on one grid, channels-last.

    The contextual channels' share of the first convolution (with its bias) is computed once,
    so each call convolves only the Q occupancy channels there. The k×k convolutions run on
    channels-last tensors (oneDNN's fast path), the 1×1 ones as matrix products, and a 3×3
    max-pooling of stride 1 after a ReLU as two separable passes of pairwise maxima (its -inf
    padding acts as zeros on values >= 0): torch's own pooling is the slowest layer of the
    CNN on a channels-last grid, and a layer of the plain forward that costs as much as a
    convolution on a contiguous one. A rolled-out CNN (``scheme="rollout"``) applies the
    network P times, feeding back its beliefs, as its forward does.

    Args:
        model: the CNN (in eval mode: dropout is the identity); see :meth:`fits`.
        layout: the grid its histories come on.
    """

    def __init__(self, model: CNNForecaster, layout: LayoutTensors) -> None:
        self.model = model
        self.q, self.p, self.shape = model.q, model.p, layout.shape
        self.n_cells = layout.context.shape[0]
        convs = [layer for layer in model.net if isinstance(layer, nn.Conv2d)]
        *self._convs, self._head = convs
        with torch.inference_mode():
            self._weights = [
                c.weight.contiguous(memory_format=torch.channels_last) for c in self._convs
            ]
            self._context = self._context_share(layout)

    @staticmethod
    def fits(model: CNNForecaster) -> bool:
        """Whether ``model.net`` is the layer pattern this engine computes: blocks of "same"
        zero padding, a square convolution, ReLU and 3×3 max-pooling of stride 1, then
        dropout and a 1×1 head."""
        *blocks, dropout, head = list(model.net)
        if len(blocks) % 4 or not isinstance(dropout, nn.Dropout) or not _is_1x1(head):
            return False
        return all(_is_block(*blocks[i : i + 4]) for i in range(0, len(blocks), 4))

    def _context_share(self, layout: LayoutTensors) -> Tensor:
        """``[1, ny, nx, C1]`` the first convolution of the contextual channels, plus its bias."""
        ny, nx = self.shape
        conv = self._convs[0]
        if not self.model.n_features:
            return _bias(conv).expand(1, ny, nx, -1).clone()
        ctx = layout.context.T.reshape(1, -1, ny, nx)
        return _same_conv(ctx, conv.weight[:, self.q :], conv.bias)[0].permute(1, 2, 0)[None]

    def __call__(self, history: Tensor) -> Tensor:
        """Beliefs ``[B, P, C]`` from occupancy ``history [B, Q', C]`` (Q' >= Q)."""
        return self.window(history, (0, self.shape[0], 0, self.shape[1]))

    def window(self, history: Tensor, crop: tuple[int, int, int, int]) -> Tensor:
        """Beliefs ``[B, P, cells]`` of the grid's rows ``j0:j1`` and columns ``i0:i1``
        (``crop = (j0, j1, i0, i1)``) from their ``history [B, Q', cells]``, the crop convolved
        on its own: the whole grid's beliefs on its cells ``model.reach`` or more cells from
        an edge that cuts the grid (its contextual share is the whole grid's)."""
        j0, j1, i0, i1 = crop
        _check_history(history, self.q, (j1 - j0) * (i1 - i0))
        context = self._context[:, j0:j1, i0:i1]
        with torch.inference_mode():
            window = history[:, -self.q :]
            if self.model.scheme == "direct":
                return scores(self._net(window, context))
            steps = []
            for _ in range(self.p):
                raw = self._net(window, context)  # [B, 1, cells]
                steps.append(raw)
                window = torch.cat([window[:, 1:], scores(raw)], dim=1)
            return scores(torch.cat(steps, dim=1))

    def _net(self, frames: Tensor, context: Tensor) -> Tensor:
        """Raw scores ``[B, P or 1, ny·nx]`` of occupancy frames ``[B, Q, ny·nx]`` on a grid
        whose first convolution's contextual share is ``context [1, ny, nx, C1]``."""
        b, ny, nx = frames.shape[0], context.shape[1], context.shape[2]
        occ = frames.reshape(b, self.q, ny, nx).contiguous(memory_format=torch.channels_last)
        first = self._weights[0][:, : self.q]
        x = _same_conv(occ, first, None).permute(0, 2, 3, 1).add_(context)  # [B, ny, nx, C1]
        x = _pool3(torch.relu_(x))
        for conv, weight in zip(self._convs[1:], self._weights[1:], strict=True):
            y = _same_conv(x.permute(0, 3, 1, 2), weight, conv.bias)
            x = _pool3(torch.relu_(y.permute(0, 2, 3, 1)))
        w = self._head.weight[:, :, 0, 0].expand(b, -1, -1)  # [B, P, C3]
        cells = x.reshape(b, ny * nx, -1).transpose(1, 2)  # [B, C3, ny·nx]
        return torch.baddbmm(_bias(self._head)[None, :, None], w, cells)


def _bias(conv: nn.Conv2d) -> Tensor:
    """``[C_out]`` a convolution's bias (zeros without one)."""
    return conv.weight.new_zeros(conv.out_channels) if conv.bias is None else conv.bias


def _is_1x1(layer: nn.Module) -> bool:
    return isinstance(layer, nn.Conv2d) and layer.kernel_size == (1, 1) and layer.groups == 1


def _is_block(pad: nn.Module, conv: nn.Module, relu: nn.Module, pool: nn.Module) -> bool:
    """Whether four layers are "same" zero padding, a square convolution of stride 1, ReLU and
    a 3×3 max-pooling of stride 1 and padding 1."""
    if not (
        isinstance(pad, nn.ZeroPad2d)
        and isinstance(conv, nn.Conv2d)
        and isinstance(relu, nn.ReLU)
        and isinstance(pool, nn.MaxPool2d)
    ):
        return False
    k = conv.kernel_size[0]
    before = (k - 1) // 2
    shape = (conv.kernel_size, conv.stride, conv.padding, conv.dilation, conv.groups)
    window = (pool.kernel_size, pool.stride, pool.padding, pool.dilation, pool.ceil_mode)
    return (
        tuple(pad.padding) == (before, k - 1 - before) * 2
        and shape == ((k, k), (1, 1), (0, 0), (1, 1), 1)
        and window == (3, 1, 1, 1, False)
    )


def _same_conv(x: Tensor, weight: Tensor, bias: Tensor | None) -> Tensor:
    """The model's "same" convolution (zero padding ``(k-1)//2`` cells before, the rest
    after) of ``x [B, C_in, ny, nx]``: torch pads both sides alike, so an even kernel pads
    one cell more before and drops the first row and column."""
    k = weight.shape[-1]
    after = k // 2
    skip = after - (k - 1) // 2
    out = F.conv2d(x, weight, bias, padding=after)
    return out[:, :, skip : skip + x.shape[2], skip : skip + x.shape[3]]


def _pool3(x: Tensor) -> Tensor:
    """3×3 max-pooling of stride 1 of channels-last grids ``x [B, ny, nx, C]`` of values
    >= 0 (out of the grid counts as 0)."""
    rows = x.clone()
    torch.maximum(rows[:, 1:], x[:, :-1], out=rows[:, 1:])
    torch.maximum(rows[:, :-1], x[:, 1:], out=rows[:, :-1])
    out = rows.clone()
    torch.maximum(out[:, :, 1:], rows[:, :, :-1], out=out[:, :, 1:])
    torch.maximum(out[:, :, :-1], rows[:, :, 1:], out=out[:, :, :-1])
    return out
