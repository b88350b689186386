"""Benchmark: heatfleet's ``StaticGCNConv`` against PyTorch Geometric's ``GCNConv`` on the same
batch, forward and backward, as the STGNN uses them (two layers on every frame of a batch).

The graph: the 8-neighbour grid graph with self-loops of a 100 × 100 factory hall (10 000
nodes), random non-negative edge weights. The signal: a batch of 32 windows of 5 frames (M =
160 graph signals) of 3 input features (occupancy and two contextual features) → 32 hidden →
32, the small profile's STGNN. PyG is run the way its documentation shows for a static graph
with a leading batch dimension (``x [M, N, F]``, ``node_dim=-2``), normalising in each layer
(``cached=False``, what training with learnable edge weights needs) and with the normalisation
cached (``cached=True``, only valid while the weights do not change). Median of ``--repeats``
after a warm-up, with torch's default threads. Checks that the outputs agree.
Writes ``reports/benchmarks/gcn.json``. Run: ``python benchmarks/gcn.py``.
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

import numpy as np
import torch
from _common import machine, median_time
from torch_geometric.nn import GCNConv

from heatfleet.forecast.graph import grid_graph
from heatfleet.forecast.models import LayoutTensors, StaticGCNConv, normalized_adjacency
from heatfleet.io import write_json_atomic

ROOT = Path(__file__).resolve().parents[1]
SIZE, BATCH, FRAMES, F_IN, HIDDEN = 100, 32, 5, 3, 32


def _static(layers: list[StaticGCNConv], lt: LayoutTensors, w: torch.Tensor, x: torch.Tensor):  # type: ignore[no-untyped-def]
    """heatfleet: one normalisation, node-major ``[N, M, F]`` through both layers."""
    adjacency = normalized_adjacency(lt, torch.relu(w))
    h = x.permute(1, 0, 2)
    for layer in layers:
        h = torch.relu(layer(h, adjacency))
    return h.permute(1, 0, 2)


def _pyg(layers: list[GCNConv], lt: LayoutTensors, w: torch.Tensor, x: torch.Tensor):  # type: ignore[no-untyped-def]
    """PyG: ``x [M, N, F]`` through both layers, each normalising (or its cache)."""
    h = x
    for layer in layers:
        h = torch.relu(layer(h, lt.edge_index, torch.relu(w)))
    return h


def _step(fn: Any, layers: Any, lt: LayoutTensors, w: torch.Tensor, x: torch.Tensor) -> None:
    out = fn(layers, lt, w, x)
    out.square().mean().backward()


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--repeats", type=int, default=3)
    args = ap.parse_args()
    torch.manual_seed(0)
    graph = grid_graph(np.ones((SIZE, SIZE), dtype=bool))
    lt = LayoutTensors.build("hall", graph, np.zeros((graph.n_nodes, 0), dtype=np.float32))
    w = torch.rand(graph.n_edges, requires_grad=True)
    x = torch.rand(BATCH * FRAMES, graph.n_nodes, F_IN)
    mine = [StaticGCNConv(F_IN, HIDDEN), StaticGCNConv(HIDDEN, HIDDEN)]
    rows = []
    for cached in (False, True):
        pyg = [GCNConv(F_IN, HIDDEN, add_self_loops=False, cached=cached),
               GCNConv(HIDDEN, HIDDEN, add_self_loops=False, cached=cached)]  # fmt: skip
        for a, b in zip(mine, pyg, strict=True):
            b.lin.weight.data.copy_(a.lin.weight.data)
            b.bias.data.copy_(a.bias.data)
        wc = w.detach() if cached else w  # a cached normalisation cannot follow learnt weights
        with torch.no_grad():
            diff = float((_static(mine, lt, w, x) - _pyg(pyg, lt, wc, x)).abs().max())
        _step(_pyg, pyg, lt, wc, x)  # warm-up (and the cache)
        t_pyg = median_time(args.repeats, _step, _pyg, pyg, lt, wc, x)
        rows.append({"case": f"PyG GCNConv (cached={cached})", "s": t_pyg, "max_abs_diff": diff})
        print(rows[-1], flush=True)
    _step(_static, mine, lt, w, x)
    t_mine = median_time(args.repeats, _step, _static, mine, lt, w, x)
    rows.append({"case": "heatfleet StaticGCNConv", "s": t_mine, "max_abs_diff": 0.0})
    print(rows[-1], flush=True)
    for r in rows:
        r["speedup_of_static"] = round(r["s"] / t_mine, 2)
    write_json_atomic(
        ROOT / "reports" / "benchmarks" / "gcn.json",
        {
            "graph": {"nodes": graph.n_nodes, "edges": graph.n_edges},
            "signals": BATCH * FRAMES,
            "features": [F_IN, HIDDEN, HIDDEN],
            "threads": torch.get_num_threads(),
            "repeats": args.repeats,
            "forward_backward": rows,
            "machine": machine(),
            "torch": torch.__version__,
        },
    )


if __name__ == "__main__":
    main()
