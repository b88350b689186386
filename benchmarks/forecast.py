"""Benchmark: forecaster inference latency on the STAR factory grid and training cost on the
small profile's data.

Inference: one 40-step forecast from a 5-s history on the STAR factory at 1 m (100×100 =
10 000 cells), batch 1, CPU, for STAR's CNN and the STGNN at 32 hidden units (the small
profile) and at STAR's 256, with the graph of the cells the small profile's training runs
occupied (all walkable cells when no data is there). The histories are 5-s windows of the
recorded STAR-factory runs with 100 workers (random 5 % occupancy when no run is there; the
JSON says which). Each model runs as its plain forward and through its engine
(:mod:`heatfleet.forecast.inference`); an STGNN also through its engine on a dense random
history, where every node is dynamic (what the exact algebra gains before the skipping of
static nodes). Median of the calls over ``--repeats`` passes over the windows after a
warm-up, with torch's default threads and with one thread, the variants interleaved call by
call (the machine is shared: the load average is recorded). Then a profile of the STAR-width
STGNN: the time per operator, plain and engine.

Training: one epoch of each configured model of the small profile on ``data/`` (run ``dvc repro
simulate`` first), each in a fresh process so its peak memory (ru_maxrss) is its own;
``--skip-training`` keeps the training rows of the JSON already there.
Writes ``reports/benchmarks/forecast.json``. Run: ``python benchmarks/forecast.py``.
"""

from __future__ import annotations

import argparse
import json
import multiprocessing as mp
import os
import resource
import statistics
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import torch
from _common import machine

from heatfleet.io import write_json_atomic

ROOT = Path(__file__).resolve().parents[1]
STAR_XML = ROOT / "data" / "external" / "layouts" / "seed_factory_objects.xml"
SIM = ROOT / "data" / "heatmaps" / "sim"
Q, P, WORKERS, WINDOWS = 5, 40, 100, 24


def seed_nodes() -> tuple[Any, np.ndarray]:
    """The STAR factory's 1 m grid and the node cells (occupied in training, or walkable)."""
    from heatfleet.config import compose, validate
    from heatfleet.forecast.data import SplitRule, build_layout_sets
    from heatfleet.heatmap.runs import find_runs
    from heatfleet.layout.objects_xml import read_objects_xml
    from heatfleet.layout.raster import walkable_mask

    layout = read_objects_xml(STAR_XML)
    grid = layout.heatmap_grid(1.0, (-50.0, -50.0, 50.0, 50.0))
    runs = [r for r in find_runs(SIM) if r.layout_id == "star_factory"] if SIM.is_dir() else []
    if runs:
        rule = SplitRule(validate(compose([], ROOT)).split.rule())
        sets = build_layout_sets(runs, rule, ROOT / "data" / "layouts", [], Q, P, {"train": 600})
        if sets and sets[0].seen and sets[0].grid == grid:
            return grid, sets[0].graph.node_mask().reshape(grid.shape)
    return grid, walkable_mask(layout, grid)


def recorded_histories(grid: Any) -> tuple[list[torch.Tensor], str]:
    """``WINDOWS`` occupancy histories ``[1, Q, C]`` from the recorded STAR-factory runs with
    ``WORKERS`` workers, spread evenly over their second halves (the hall full), or random
    5 % occupancy when there is no such run; and which it was."""
    from heatfleet.forecast.windows import dense_frames
    from heatfleet.heatmap.runs import find_runs

    runs = [r for r in find_runs(SIM) if r.layout_id == "star_factory"] if SIM.is_dir() else []
    runs = [r for r in runs if r.n_workers == WORKERS]
    frames = [f for g, f in (dense_frames(r.path) for r in runs) if g == grid]
    if not frames:
        gen = torch.Generator().manual_seed(0)
        hist = [(torch.rand(1, Q, grid.n_cells, generator=gen) < 0.05).float() for _ in range(4)]
        return hist, "random: 5 % of the cells occupied in each frame"
    per_run = -(-WINDOWS // len(frames))
    out = []
    for f in frames:
        for t in np.linspace(f.shape[0] // 2, f.shape[0], per_run, dtype=int):
            out.append(torch.from_numpy((np.asarray(f[t - Q : t]) > 0).astype(np.float32))[None])
    return out, f"recorded: {len(frames)} STAR-factory runs with {WORKERS} workers"


def dynamic_share(graph: Any, history: list[torch.Tensor]) -> dict[str, float]:
    """Mean share of the nodes with an occupied cell within two graph hops in some frame
    (those the STGNN engine runs), of the GRU steps it runs (from each such node's first
    such frame on), and of the cells occupied."""
    import scipy.sparse as sp

    n = graph.n_nodes
    src, dst = graph.edge_index
    hop = sp.csr_matrix((np.ones(src.size), (dst, src)), shape=(n, n))
    two = ((hop @ hop) > 0).astype(np.float32)
    nodes, steps, occupied = [], [], []
    for h in history:
        occ = h[0].numpy() > 0
        dyn = (two @ occ[:, graph.cells].T.astype(np.float32)) > 0  # [N, Q]
        first = np.where(dyn.any(axis=1), dyn.argmax(axis=1), Q)
        nodes.append(dyn.any(axis=1).mean())
        steps.append((Q - first).sum() / (Q * n))
        occupied.append(occ.mean())
    return {
        "dynamic_nodes": round(float(np.mean(nodes)), 3),
        "dynamic_gru_steps": round(float(np.mean(steps)), 3),
        "occupied_cells": round(float(np.mean(occupied)), 4),
    }


Timed = dict[str, tuple[Callable[[torch.Tensor], object], list[torch.Tensor]]]
"""Per variant: the call and the histories it is timed on (one call per history)."""


def interleaved(repeats: int, calls: Timed) -> dict[str, float]:
    """Median seconds of a call of each variant over ``repeats`` rounds, each of which runs
    every variant on each history in turn."""
    times: dict[str, list[float]] = {k: [] for k in calls}
    n = min(len(h) for _, h in calls.values())
    for _ in range(repeats):
        for i in range(n):
            for name, (fn, history) in calls.items():
                start = time.perf_counter()
                fn(history[i])
                times[name].append(time.perf_counter() - start)
    return {k: statistics.median(v) for k, v in times.items()}


def models(g: Any) -> dict[str, torch.nn.Module]:
    """The benchmarked models, randomly initialised (latency does not depend on the weights)."""
    from heatfleet.forecast.models import CNNForecaster, STGNNForecaster

    torch.manual_seed(0)
    return {
        "cnn": CNNForecaster(3, P, 3),
        "stgnn_h32": STGNNForecaster(Q, P, 3, 32, "learnable", g.n_nodes, g.n_edges),
        "stgnn_h256": STGNNForecaster(Q, P, 3, 256, "learnable", g.n_nodes, g.n_edges),
        "stgnn_transfer_h32": STGNNForecaster(Q, P, 3, 32, "transferable"),
    }


def variants(model: Any, lt: Any, history: list[torch.Tensor]) -> Timed:
    """The variants timed for a model: its plain forward and its engine on the ``history``
    windows; an STGNN's engine also on dense random histories (every node dynamic)."""
    from heatfleet.forecast.inference import build_engine
    from heatfleet.forecast.models import scores

    engine = build_engine(model, lt)

    def plain(h: torch.Tensor) -> None:
        with torch.inference_mode():
            scores(model(h, lt))

    calls: Timed = {"plain": (plain, history)}
    if hasattr(model, "edges"):
        gen = torch.Generator().manual_seed(1)
        dense = [torch.rand(1, Q, lt.context.shape[0], generator=gen) for _ in history]
        calls["engine, every node dynamic"] = (engine, dense)
    calls["engine"] = (engine, history)
    return calls


def max_difference(model: Any, lt: Any, history: list[torch.Tensor]) -> float:
    """The largest |engine - plain| belief over the windows, a dense and an empty history."""
    from heatfleet.forecast.inference import build_engine
    from heatfleet.forecast.models import scores

    engine = build_engine(model, lt)
    c = lt.context.shape[0]
    worst = 0.0
    with torch.inference_mode():
        for h in [*history, torch.rand(1, Q, c), torch.zeros(1, Q, c)]:
            worst = max(worst, float((engine(h) - scores(model(h, lt))).abs().max()))
    return worst


def inference(repeats: int) -> dict[str, Any]:
    """Latency of one 40-step forecast per model, variant and thread count."""
    from heatfleet.forecast.graph import grid_graph
    from heatfleet.forecast.models import LayoutTensors

    grid, nodes = seed_nodes()
    g = grid_graph(nodes)
    lt = LayoutTensors.build("star_factory", g, np.zeros((grid.n_cells, 3), dtype=np.float32))
    history, source = recorded_histories(grid)
    rows, worst = [], {}
    zoo = models(g)
    for model in zoo.values():
        model.eval()
        if hasattr(model, "edges"):
            model.edges.bind(lt)
    default_threads = torch.get_num_threads()
    for threads in sorted({default_threads, 1}, reverse=True):
        torch.set_num_threads(threads)
        for name, model in zoo.items():
            calls = variants(model, lt, history)
            for fn, hist in calls.values():
                fn(hist[0])  # warm-up
            load = round(os.getloadavg()[0], 2)
            for variant, t in interleaved(repeats, calls).items():
                row = {"model": name, "variant": variant, "threads": threads}
                row |= {"nodes": g.n_nodes, "edges": g.n_edges, "latency_ms": round(1000 * t, 2)}
                rows.append(row | {"load_average": load})
                print(rows[-1], flush=True)
            worst[name] = max(worst.get(name, 0.0), max_difference(model, lt, history))
    torch.set_num_threads(default_threads)
    hist = {"source": source, "windows": len(history), **dynamic_share(g, history)}
    profile = operator_profile(zoo["stgnn_h256"], lt, history)
    return {"history": hist, "rows": rows, "max_abs_difference": worst, "profile": profile}


def operator_profile(model: Any, lt: Any, history: list[torch.Tensor]) -> dict[str, Any]:
    """Milliseconds per forecast in each operator (self time, the top ten) of the plain
    forward and of the engine over the windows, torch's default threads."""
    from torch.profiler import profile

    out = {}
    for variant, (fn, hist) in variants(model, lt, history).items():
        if hist is not history:
            continue
        fn(hist[0])
        with profile() as prof:
            for h in hist:
                fn(h)
        ops = sorted(prof.key_averages(), key=lambda e: -e.self_cpu_time_total)
        per_call = [(e.key, e.self_cpu_time_total / 1000 / len(hist)) for e in ops]
        top = {key: round(ms, 2) for key, ms in per_call[:10]}
        out[variant] = {"total_ms": round(sum(ms for _, ms in per_call), 2), "top_ms": top}
    return out


def _train_one(name: str, queue: mp.Queue) -> None:
    from heatfleet.config import compose, validate
    from heatfleet.forecast.data import build_layout_sets
    from heatfleet.forecast.train import fit
    from heatfleet.heatmap.runs import find_runs
    from heatfleet.tasks.forecaster import split_rule

    cfg = validate(compose([f"forecast.models.{name}.epochs=1"], ROOT))
    f = cfg.forecast
    runs = find_runs(ROOT / cfg.paths.data / "heatmaps" / "sim")
    sets = build_layout_sets(
        runs, split_rule(cfg), ROOT / cfg.paths.data / "layouts", f.features, f.q, f.p,
        f.stride.model_dump(),
    )  # fmt: skip
    sets = [ls for ls in sets if "train" in ls.windows]
    start = time.perf_counter()
    fm = fit(name, f, sets, cfg.seed)
    queue.put(
        {
            "model": name,
            "epoch_s": round(fm.epoch_s[0], 2),
            "fit_s": round(time.perf_counter() - start, 2),
            "train_windows": fm.train_windows,
            "layouts": len(fm.layouts),
            "peak_rss_mb": round(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024, 1),
        }
    )


def training() -> list[dict[str, Any]]:
    """One epoch of each model of ``forecast.train`` (small profile), one process each."""
    from heatfleet.config import compose, validate

    names = validate(compose([], ROOT)).forecast.train
    ctx = mp.get_context("spawn")
    rows = []
    for name in names:
        queue = ctx.Queue()
        proc = ctx.Process(target=_train_one, args=(name, queue))
        proc.start()
        rows.append(queue.get())
        proc.join()
        print(rows[-1], flush=True)
    return rows


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--skip-training", action="store_true")
    ap.add_argument("--out", type=Path, default=ROOT / "reports" / "benchmarks" / "forecast.json")
    args = ap.parse_args()
    kept = json.loads(args.out.read_text()).get("training", []) if args.out.is_file() else []
    inf = inference(args.repeats)
    result = {
        "machine": machine(),
        "torch": torch.__version__,
        "target_latency_ms": 20,
        "inference_history": inf["history"],
        "inference": inf["rows"],
        "max_abs_difference": inf["max_abs_difference"],
        "profile_stgnn_h256": inf["profile"],
        "training": kept if args.skip_training else training(),
    }
    write_json_atomic(args.out, result)
    print(json.dumps(result, indent=1))


if __name__ == "__main__":
    main()
