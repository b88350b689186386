"""Benchmark: forecaster inference latency on the STAR factory grid and training cost on the
small profile's data.

Inference: one 40-step forecast from a 5-s history on the STAR factory at 1 m (100×100 =
10 000 cells), batch 1, CPU, for STAR's CNN and the STGNN at 32 hidden units (the small
profile) and at STAR's 256, with the graph of the cells the small profile's training runs
occupied (all walkable cells when no data is there). Median of ``--repeats`` calls after a warm-up,
with torch's default threads and with one thread.

Training: one epoch of each configured model of the small profile on ``data/`` (run ``dvc repro
simulate`` first), each in a fresh process so its peak memory (ru_maxrss) is its own.
Writes ``reports/benchmarks/forecast.json``. Run: ``python benchmarks/forecast.py``.
"""

from __future__ import annotations

import argparse
import json
import multiprocessing as mp
import resource
import time
from pathlib import Path
from typing import Any

import numpy as np
import torch
from _common import machine, median_time

from heatfleet.io import write_json_atomic

ROOT = Path(__file__).resolve().parents[1]
STAR_XML = ROOT / "data" / "external" / "layouts" / "seed_factory_objects.xml"


def seed_nodes() -> tuple[Any, np.ndarray]:
    """The STAR factory's 1 m grid and the node cells (occupied in training, or walkable)."""
    from heatfleet.config import compose, validate
    from heatfleet.forecast.data import SplitRule, build_layout_sets
    from heatfleet.heatmap.runs import find_runs
    from heatfleet.layout.objects_xml import read_objects_xml
    from heatfleet.layout.raster import walkable_mask

    layout = read_objects_xml(STAR_XML)
    grid = layout.heatmap_grid(1.0, (-50.0, -50.0, 50.0, 50.0))
    sim = ROOT / "data" / "heatmaps" / "sim"
    runs = [r for r in find_runs(sim) if r.layout_id == "star_factory"] if sim.is_dir() else []
    if runs:
        rule = SplitRule(validate(compose([], ROOT)).split.rule())
        sets = build_layout_sets(runs, rule, ROOT / "data" / "layouts", [], 5, 40, {"train": 600})
        if sets and sets[0].seen and sets[0].grid == grid:
            return grid, sets[0].graph.node_mask().reshape(grid.shape)
    return grid, walkable_mask(layout, grid)


def inference(repeats: int) -> list[dict[str, Any]]:
    """Latency of one 40-step forecast per model and thread count."""
    from heatfleet.forecast.graph import grid_graph
    from heatfleet.forecast.models import CNNForecaster, LayoutTensors, STGNNForecaster, scores

    grid, nodes = seed_nodes()
    g = grid_graph(nodes)
    lt = LayoutTensors.build("star_factory", g, np.zeros((grid.n_cells, 3), dtype=np.float32))
    history = (torch.rand(1, 5, grid.n_cells) < 0.05).float()
    models = {
        "cnn": CNNForecaster(3, 40, 3),
        "stgnn_h32": STGNNForecaster(5, 40, 3, 32, "learnable", g.n_nodes, g.n_edges),
        "stgnn_h256": STGNNForecaster(5, 40, 3, 256, "learnable", g.n_nodes, g.n_edges),
        "stgnn_transfer_h32": STGNNForecaster(5, 40, 3, 32, "transferable"),
    }
    rows = []
    default_threads = torch.get_num_threads()
    for threads in sorted({default_threads, 1}, reverse=True):
        torch.set_num_threads(threads)
        for name, model in models.items():
            model.eval()
            if hasattr(model, "edges"):
                model.edges.bind(lt)

            def once(m: torch.nn.Module = model) -> None:
                with torch.inference_mode():
                    scores(m(history, lt))

            once()
            rows.append(
                {
                    "model": name,
                    "threads": threads,
                    "nodes": g.n_nodes,
                    "edges": g.n_edges,
                    "latency_ms": round(1000 * median_time(repeats, once), 2),
                }
            )
            print(rows[-1], flush=True)
    torch.set_num_threads(default_threads)
    return rows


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
    ap.add_argument("--repeats", type=int, default=20)
    ap.add_argument("--skip-training", action="store_true")
    ap.add_argument("--out", type=Path, default=ROOT / "reports" / "benchmarks" / "forecast.json")
    args = ap.parse_args()
    result = {
        "machine": machine(),
        "torch": torch.__version__,
        "target_latency_ms": 20,
        "inference": inference(args.repeats),
        "training": [] if args.skip_training else training(),
    }
    write_json_atomic(args.out, result)
    print(json.dumps(result, indent=1))


if __name__ == "__main__":
    main()
