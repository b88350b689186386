"""Benchmark: what the full profile costs on this machine, stage by stage.

The full profile (``conf/profile/full.yaml``) is STAR's scale at STAR's 1 m cells: 200
generated layouts (96 × 96 cells) plus the STAR factory (100 × 100), 2-hour runs with 25, 50
and 100 workers, 3 seeds each, forecasters of STAR's sizes, 2 M RL steps, a fleet of 6 on 6
layouts. It does not fit a 2-core laptop, so this script measures what can be measured and
scales it:

* ``measured``: the full profile's own stages at reduced counts (``layout.count=2``, one 2-h
  run with 100 workers per layout), run through the same task functions into a temporary
  folder; the estimate multiplies by the full count (layouts, or runs: 201 × 3 × 3 = 1 809;
  every run priced as a 100-worker run, an upper bound).
* ``forecaster``: estimated from throughputs measured here, briefly, through the code paths of
  :mod:`heatfleet.forecast` (see :func:`measure_forecaster`): a few training steps of every
  configured model at its full size on the STAR factory's 1 m graph, its evaluation forward
  pass, the batch loader, the frame cache and the evaluation's metrics, on the small profile's
  recorded STAR-factory runs (the same factory and grid). :func:`forecaster_row` counts the
  windows every model sees in the full profile (from the composed config) and prices them on
  this CPU and, with the stated assumptions of :data:`GPU`, on one GPU. No GPU was available:
  the GPU figure is an estimate, not a measurement.
* ``rl``, ``fleet``: from the per-unit throughputs of ``reports/benchmarks/rl.json`` and
  ``fleet.json`` (the small profile's, measured here), scaled by the full profile's sizes.

Writes ``reports/benchmarks/full_profile.json``. Run: ``python benchmarks/full_profile.py``
(needs the other benchmarks' JSON and the small profile's ``data/`` first; about 10 minutes).
``--only forecaster`` (or ``rl``, ``fleet``) recomputes only those estimated rows and keeps
every other row of the JSON already there (about a minute for the forecaster);
``--reuse-measured`` recomputes the forecaster's arithmetic from the throughputs that JSON
already holds (after a change of sizes in the config; nothing is measured).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import statistics
import tempfile
import time
from collections.abc import Callable
from functools import partial
from pathlib import Path
from typing import Any

import numpy as np
from _common import machine

from heatfleet.config import (
    ForecastConfig,
    ForecastModelConfig,
    HeatfleetConfig,
    compose,
    compose_under,
    validate,
)
from heatfleet.io import write_json_atomic
from heatfleet.tasks import STAGES
from heatfleet.tasks.runner import execute

ROOT = Path(__file__).resolve().parents[1]
OUT = ROOT / "reports" / "benchmarks" / "full_profile.json"
REDUCED = [
    "profile=full",
    "layout.count=2",
    "sim.worker_counts=[100]",
    "sim.seeds=[0]",
    "sim.render_seconds=10",
]
MEASURED = STAGES[: STAGES.index("forecaster")]
"""The stages that run here at reduced counts (the data stages, in DAG order)."""
ESTIMATED = ("forecaster", "rl", "fleet")
"""The estimated rows, by the first word of their ``stage``."""

GPU: dict[str, Any] = {
    "card": "one NVIDIA H100 PCIe: 51 TFLOPS fp32 peak on its CUDA cores (PyTorch computes fp32 "
    "matmuls without TF32 tensor cores by default)",
    "sustained_tflops": 10.0,
    "sustained_why": "a fifth of the fp32 peak for the counted FLOPs (matmuls, convolutions): "
    "the uncounted element-wise work (GRU gates, pooling, ReLU, the sparse propagation) and "
    "small kernels run far below peak; no tensor cores, no mixed precision",
    "host_to_device_gb_per_s": 10.0,
    "step_overhead_ms": 10.0,
    "step_overhead_why": "Lightning's per-step hooks and logging, AdamW, kernel launches and the "
    "loss's finiteness check, which synchronises every step (so nothing overlaps the loader)",
    "host_cpu": "as fast as this machine (the measured rates): the stage builds its batches "
    "in its own process (no loader workers), and calibrates and evaluates on the CPU (the "
    "fitted models are moved back to it), so those parts are priced as measured here",
}
"""What the GPU estimate assumes; none of it is measured (no GPU was available)."""
SEED_GRAPH_NODES = 3846
"""STAR §4.3.1: the STAR factory at 1 m keeps 3 846 of its 10 000 cells (those its simulation
occupied); the planning size of the per-edge STGNNs' graph."""
FLOP_SIDES = (12, 24)
"""Square all-walkable grids on which FLOPs per window are counted, to fit ``a n + b n²``."""
MEASURE_BATCH = {"cnn": 4, "stgnn": 1}
"""Windows per measured training step (at most ``forecast.batch_size``): the 2-core CPU
cannot run STAR-size batches of 32 in the time a benchmark has; every cost is per window and
window × node (or cell), so a small batch prices a window at least as high as a batch of 32
(whose per-step costs are shared)."""
TIMED = 2
"""Timed training steps (after one warm-up) of each model; its forward pass: one, timed after a
warm-up (P network passes for a rolled-out CNN)."""
THREADS = 1
"""Torch threads of the measurements: this 2-core machine is shared, and with 2 threads every
parallel region waits for a descheduled thread (small operations ran up to 50 times slower
while another process ran); one thread measures what one core does, so the rates here are per
core (a lower bound for the whole machine)."""
TEST_WINDOWS_PER_RUN = 16
"""Windows per recorded test run in the measurement of the evaluation's metrics."""
FAKE_MODELS = 10
"""Model predictors beside the 3 baselines in that measurement (5 models and their calibrated
twins, as the full profile evaluates)."""


def _bench(name: str) -> dict[str, Any]:
    path = ROOT / "reports" / "benchmarks" / f"{name}.json"
    if not path.is_file():
        raise SystemExit(f"error: {path} is missing: run benchmarks/{name}.py first")
    return json.loads(path.read_text())


def measure_stages(full: HeatfleetConfig) -> list[dict[str, Any]]:
    """The data stages at reduced counts, each scaled to the full count."""
    n_layouts = full.layout.count + 1  # and the STAR factory
    n_runs = n_layouts * len(full.sim.worker_counts) * len(full.sim.seeds)
    rows: list[dict[str, Any]] = []
    with tempfile.TemporaryDirectory(prefix="heatfleet-full-") as tmp:
        params = compose_under(REDUCED, ROOT, Path(tmp))
        reduced_layouts = params["layout"]["count"] + 1
        scale = {
            "layouts": full.layout.count / params["layout"]["count"],
            "sim_configs": n_layouts / reduced_layouts,
            "simulate": n_runs / reduced_layouts,
            "average": n_runs / reduced_layouts,
            "costmaps": n_layouts / reduced_layouts,
        }
        for stage in MEASURED:
            start = time.perf_counter()
            execute(stage, params, ROOT)
            wall = time.perf_counter() - start
            k = scale.get(stage, 1.0)
            rows.append(
                {
                    "stage": stage,
                    "kind": "measured",
                    "cell_m": full.layout.generator.cell_m,
                    "measured_s": round(wall, 1),
                    "scale": round(k, 2),
                    "estimate_h": round(wall * k / 3600, 2),
                }
            )
            print(rows[-1])
    return rows


# --- the forecaster: throughput measured here, windows counted, GPU assumptions stated ---


def _timed(repeats: int, fn: Callable[[], object]) -> float:
    """Median seconds of ``fn()`` over ``repeats`` calls after one untimed warm-up call."""
    fn()
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        fn()
        times.append(time.perf_counter() - start)
    return statistics.median(times)


def _step(module: Any, opt: Any, batch: dict[str, Any]) -> None:
    """One training step: ``ForecastModule.loss``, backward, the optimiser's step."""
    opt.zero_grad()
    module.loss(batch).backward()
    opt.step()


def _fit(points: dict[int, float]) -> list[float]:
    """``[a, b]`` of ``a n + b n²`` through two ``{n: flops}`` points."""
    (n1, f1), (n2, f2) = sorted(points.items())
    b = (f2 / n2 - f1 / n1) / (n2 - n1)
    return [f1 / n1 - b * n1, b]


def _at(fit: list[float], n: float) -> float:
    return fit[0] * n + fit[1] * n * n


def count_flops(mcfg: ForecastModelConfig, f: ForecastConfig) -> dict[str, list[float]]:
    """FLOPs of one window as ``[a, b]`` of ``a n + b n²`` (n: nodes of an STGNN's graph, cells
    of a CNN's grid) for model ``mcfg`` (its spec as :func:`heatfleet.forecast.train.model_spec`
    makes it), counted on square all-walkable grids (:data:`FLOP_SIDES`) by torch's
    FlopCounterMode without products that have a sparse operand (:func:`_dense_flops`):
    ``train`` (loss and backward), ``val`` (the loss alone: a rolled-out CNN's one step) and
    ``eval`` (the forecast the evaluation computes: P steps of a rolled-out CNN). An STGNN with
    trained edge weights (``learnable``, ``transferable``) has a quadratic term: the backward of
    its sparse propagation forms the gradient of the adjacency as a dense ``n × n`` product."""
    import torch

    from heatfleet.forecast.data import LayoutSet
    from heatfleet.forecast.graph import grid_graph
    from heatfleet.forecast.module import ForecastModule
    from heatfleet.forecast.train import model_spec
    from heatfleet.grid import GridSpec

    points: dict[str, dict[int, float]] = {"train": {}, "val": {}, "eval": {}}
    for side in FLOP_SIDES:
        graph = grid_graph(np.ones((side, side), dtype=bool))
        n = side * side
        context = np.zeros((n, len(f.features)), np.float32)
        ls = LayoutSet("flops", GridSpec(0.0, 0.0, 1.0, side, side), True, context, graph)
        lt = ls.tensors()
        module = ForecastModule(model_spec(mcfg, f, ls), [lt], mcfg.lr, mcfg.weight_decay)
        if mcfg.edge_mode == "learnable":
            module.model.edges.bind(lt)  # type: ignore[union-attr]
        batch = {"layout": 0, "history": torch.rand(1, f.q, n), "target": torch.rand(1, f.p, n)}
        points["train"][n] = _dense_flops(lambda: module.loss(batch).backward())  # noqa: B023
        module.eval()
        with torch.no_grad():
            points["val"][n] = _dense_flops(lambda: module.loss(batch))  # noqa: B023
        with torch.inference_mode():
            points["eval"][n] = _dense_flops(
                lambda: module.model.forward_nodes(batch["history"], lt)  # noqa: B023
            )
    return {k: _fit(v) for k, v in points.items()}


def _dense_flops(fn: Callable[[], object]) -> float:
    """FLOPs of ``fn()`` by torch's FlopCounterMode, leaving out products with a sparse operand:
    the counter prices them by their shape, as dense ``n × n`` products, while a sparse product
    costs its nonzeros (the GCN's propagation: about 9 edges a node, under 0.2 % of the rest)."""
    import torch
    from torch.utils.flop_counter import FlopCounterMode

    class DenseOnly(FlopCounterMode):
        def _count_flops(self, func_packet: Any, out: Any, args: Any, kwargs: Any) -> Any:
            if any(isinstance(a, torch.Tensor) and a.layout != torch.strided for a in args):
                return out
            return super()._count_flops(func_packet, out, args, kwargs)

    with DenseOnly(display=False) as counter:
        fn()
    return float(counter.get_total_flops())


def measure_forecaster(full: HeatfleetConfig) -> dict[str, Any]:
    """What the estimate rests on, measured on this CPU at :data:`THREADS` torch thread: the
    recorded STAR-factory runs of ``data/`` (the small profile's, on the full profile's grid)
    in the full profile's split, through :func:`~heatfleet.forecast.data.build_layout_sets`
    (the frame cache, per frame); the batch loader (``WindowDataset.collate``, per window);
    every model of ``forecast.train`` at its full-profile size on that layout's graph (the
    cells its training runs occupied): a few training steps (``ForecastModule.loss``, backward,
    AdamW) on recorded windows and its evaluation forward (``model_predictor``); the metrics of
    the evaluation (``evaluate_predictors`` with the stage's groups and cell subgroups, 13
    predictors, the models' beliefs precomputed), per window, predictor and node; and the
    sizes of the layouts and real scenes the arithmetic needs."""
    import torch

    threads = torch.get_num_threads()
    torch.set_num_threads(THREADS)
    try:
        return _measure_forecaster(full)
    finally:
        torch.set_num_threads(threads)


def _measure_forecaster(full: HeatfleetConfig) -> dict[str, Any]:
    """:func:`measure_forecaster` at the threads it set."""
    import torch

    from heatfleet.forecast.data import WindowDataset, build_layout_sets
    from heatfleet.forecast.evaluate import (
        baseline_predictors,
        evaluate_predictors,
        model_predictor,
    )
    from heatfleet.forecast.features import reachable_cells
    from heatfleet.forecast.groups import cell_groups, grouping
    from heatfleet.forecast.module import ForecastModule
    from heatfleet.forecast.train import model_spec
    from heatfleet.grid import GridSpec
    from heatfleet.heatmap.parquet import HeatmapFile
    from heatfleet.heatmap.runs import find_runs
    from heatfleet.tasks.forecaster import split_rule

    f = full.forecast
    layouts_dir = ROOT / "data" / "layouts"
    recorded = ROOT / "data" / "heatmaps" / "sim" / f.graph_layout
    runs = find_runs(recorded) if recorded.is_dir() else []
    if not runs:
        raise SystemExit(f"error: no recorded runs under {recorded}: run `dvc repro simulate`")
    frames = HeatmapFile(runs[0].path).meta.n_frames
    stride = max(1, (frames - f.q - f.p) // (TEST_WINDOWS_PER_RUN - 1))
    rng = np.random.default_rng(0)
    out: dict[str, Any] = {
        "threads": torch.get_num_threads(),
        "load_average": [round(x, 2) for x in os.getloadavg()],
    }
    with tempfile.TemporaryDirectory(prefix="heatfleet-fc-") as cache:
        start = time.perf_counter()
        strides = {"train": 1, "val": stride, "test": stride}
        sets = build_layout_sets(
            runs, split_rule(full), layouts_dir, f.features, f.q, f.p, strides, cache
        )
        load_s = time.perf_counter() - start
        (ls,) = sets
        if not {"train", "test"} <= set(ls.windows):
            raise SystemExit(f"error: {recorded} has no training or test runs in the split")
        n_frames = sum(int(np.asarray(r).shape[0]) for w in ls.windows.values() for r in w.runs)
        cells, nodes = ls.grid.n_cells, ls.graph.n_nodes
        train, test = WindowDataset([ls], "train"), WindowDataset([ls], "test")

        def batch(ds: WindowDataset, n: int) -> dict[str, Any]:
            return ds.collate([ds[int(k)] for k in rng.choice(len(ds), n, replace=False)])

        bs = f.batch_size
        loader_s = _timed(TIMED + 2, lambda: batch(train, bs)) / bs
        tensors = ls.tensors()
        models: dict[str, Any] = {}
        for name in f.train:
            mcfg = f.models[name]
            spec = model_spec(mcfg, f, ls)
            b = min(bs, MEASURE_BATCH[mcfg.kind])
            module = ForecastModule(spec, [tensors], mcfg.lr, mcfg.weight_decay, mcfg.crop, 0)
            if spec.get("edge_mode") == "learnable":
                module.model.edges.bind(tensors)  # type: ignore[union-attr]
            opt = torch.optim.AdamW(
                module.model.parameters(), lr=mcfg.lr, weight_decay=mcfg.weight_decay
            )
            module.train()
            train_s = _timed(TIMED, partial(_step, module, opt, batch(train, b))) / b
            module.eval()
            predict = model_predictor(module.model, [tensors])
            forward_s = _timed(1, partial(predict, batch(test, 1)["history"], 0))
            unit = nodes if mcfg.kind == "stgnn" else cells
            if mcfg.kind == "cnn" and mcfg.crop is not None:  # trained on crops of the grid
                trained = min(mcfg.crop, ls.grid.ny) * min(mcfg.crop, ls.grid.nx)
            else:
                trained = unit
            models[name] = {
                "measured_batch": b,
                "train_windows_per_s": round(1 / train_s, 3),
                "train_s_per_window": train_s,
                "train_units": trained,
                "forward_s_per_window": forward_s,
                "forward_units": unit,
            }
            print(name, models[name])
        preds = baseline_predictors([ls], f.p)
        beliefs = rng.random((bs, f.p, nodes), dtype=np.float32)
        for k in range(FAKE_MODELS):
            preds[f"model_{k}"] = lambda h, i: beliefs[: h.shape[0]]
        start = time.perf_counter()
        evaluate_predictors(
            preds,
            [ls],
            grouping(f.graph_layout),
            batch_size=bs,
            mean_s=f.summary_s,
            cells_of=cell_groups(layouts_dir, f.graph_layout),
        )
        eval_s = time.perf_counter() - start
    metric_s = max(eval_s - len(test) * loader_s, 0.0) / (len(test) * len(preds) * nodes)
    generated = sorted(
        d for d in layouts_dir.iterdir() if d.name != f.graph_layout and (d / "grid.json").is_file()
    )
    if not generated:
        raise SystemExit(f"error: no generated layout under {layouts_dir}: run `dvc repro`")
    gen_grid = GridSpec.from_dict(json.loads((generated[0] / "grid.json").read_text()))
    if abs(gen_grid.cell - full.layout.generator.cell_m) > 1e-9:
        raise SystemExit(f"error: {generated[0]} is at {gen_grid.cell} m, the full profile's not")
    real = {}
    for scene in f.real_scenes:
        path = ROOT / "data" / "heatmaps" / "real" / scene / "heatmaps.parquet"
        if path.is_file():
            meta = HeatmapFile(path).meta
            k = round(ls.grid.cell / meta.grid.cell)
            coarse = (meta.grid.ny // k) * (meta.grid.nx // k)
            real[scene] = {"frames": meta.n_frames, "cells": coarse}
    out.update(
        graph_layout=ls.key,
        recorded_runs=[r.path.parent.name for r in runs],
        star_cells=cells,
        star_nodes_recorded=nodes,
        star_reachable=int(reachable_cells(np.load(layouts_dir / ls.key / "walkable.npy")).sum()),
        generated_cells=gen_grid.n_cells,
        generated_reachable=int(reachable_cells(np.load(generated[0] / "walkable.npy")).sum()),
        real_scenes=real,
        frame_cache_s_per_frame=load_s / n_frames,
        loader_s_per_window=loader_s,
        metric_s_per_window_predictor_node=metric_s,
        metric_measured_windows=len(test),
        models=models,
    )
    return out


def _allowed(name: str, mcfg: ForecastModelConfig, f: ForecastConfig) -> set[str]:
    """The test sets model ``name`` is evaluated on (as ``tasks.forecaster.fitted_predictor``:
    a per-edge STGNN never on real scenes)."""
    sets = {"graph", "held_out"} if mcfg.edge_mode == "learnable" else {"graph", "held_out", "real"}
    if mcfg.evaluate is not None:
        sets &= set(mcfg.evaluate)
    return sets & set(f.evaluate)


def forecaster_row(full: HeatfleetConfig, m: dict[str, Any]) -> dict[str, Any]:
    """The forecaster's estimate from the measurements ``m`` (:func:`measure_forecaster`) and
    the composed full profile: windows per epoch, hours on this CPU and on one GPU."""
    models_m = {k: {a: b for a, b in v.items() if a != "flops"} for k, v in m["models"].items()}
    m = {**m, "models": models_m}  # (an older measurement's FLOPs: counted here now)
    f, sim, split = full.forecast, full.sim, full.split
    frames = round(sim.duration_s * full.heatmap.frame_rate_hz)
    workers = [w for w in sim.worker_counts if f.workers is None or w in f.workers]
    seeds = {
        role: [s for s in sim.seeds if s in getattr(split, f"{role}_seeds")]
        for role in ("train", "val", "test")
    }
    runs = {role: len(workers) * len(s) for role, s in seeds.items()}

    def windows(stride: int) -> int:  # per run (heatfleet.forecast.windows.Windows)
        return (frames - f.q - f.p) // stride + 1

    held = len(split.test_layouts)
    seen_generated = full.layout.count - held
    star = {"nodes": SEED_GRAPH_NODES, "cells": m["star_cells"]}
    generated = {"nodes": m["generated_reachable"], "cells": m["generated_cells"]}
    tflops = GPU["sustained_tflops"] * 1e12
    h2d = GPU["host_to_device_gb_per_s"] * 1e9
    overhead = GPU["step_overhead_ms"] / 1000 / f.batch_size
    metric = m["metric_s_per_window_predictor_node"]

    def load(cells: int) -> float:  # a window's batch share on the host, and its copy
        return m["loader_s_per_window"] * cells / m["star_cells"]

    def copy(cells: int) -> float:
        return (f.q + f.p) * cells * 4 / h2d

    models: dict[str, Any] = {}
    flops: dict[str, dict[str, list[float]]] = {}
    cpu_fwd: dict[str, Callable[[int], float]] = {}
    train_s = {"cpu": 0.0, "gpu": 0.0, "gpu_half_rate": 0.0}
    for name in f.train:
        mc, mm = f.models[name], m["models"][name]
        fl = flops[name] = count_flops(mc, f)
        cpu_train_rate = _at(fl["train"], mm["train_units"]) / mm["train_s_per_window"]
        cpu_fwd_rate = _at(fl["eval"], mm["forward_units"]) / mm["forward_s_per_window"]
        cpu_fwd[name] = lambda n, fl=fl, r=cpu_fwd_rate: _at(fl["eval"], n) / r
        kinds = [(star, 1)] if mc.layouts == "graph" else [(star, 1), (generated, seen_generated)]
        per_layout = math.ceil(runs["train"] * windows(f.stride.train) / mc.every)
        val_per_layout = runs["val"] * windows(f.stride.val)
        epoch = {"cpu": 0.0, "gpu": 0.0, "gpu_half_rate": 0.0}
        gflop = 0.0
        for lay, count in kinds:
            n = lay["nodes"] if mc.kind == "stgnn" else lay["cells"]
            n_train = n if mc.kind == "stgnn" or mc.crop is None else min(mc.crop**2, n)
            c = lay["cells"]
            tr, va = _at(fl["train"], n_train), _at(fl["val"], n)
            gflop += count * per_layout * tr / 1e9
            epoch["cpu"] += count * per_layout * (load(c) + tr / cpu_train_rate)
            epoch["cpu"] += count * val_per_layout * (load(c) + va / cpu_fwd_rate)
            for key, rate in (("gpu", tflops), ("gpu_half_rate", tflops / 2)):
                epoch[key] += count * per_layout * (load(c) + copy(c) + tr / rate + overhead)
                epoch[key] += count * val_per_layout * (load(c) + copy(c) + va / rate + overhead)
        n_layouts = sum(k for _, k in kinds)
        models[name] = {
            "layouts": n_layouts,
            "epochs": mc.epochs,
            "every": mc.every,
            "hidden": mc.hidden if mc.kind == "stgnn" else None,
            "crop": mc.crop if mc.kind == "cnn" else None,
            "train_windows_per_epoch": n_layouts * per_layout,
            "val_windows_per_epoch": n_layouts * val_per_layout,
            "train_gflop_per_epoch": round(gflop),
            "cpu_train_gflops_measured": round(cpu_train_rate / 1e9, 1),
            "cpu_forward_gflops_measured": round(cpu_fwd_rate / 1e9, 1),
            "cpu_h": round(mc.epochs * epoch["cpu"] / 3600, 2),
            "gpu_h": round(mc.epochs * epoch["gpu"] / 3600, 3),
        }
        models[name]["cpu_over_gpu"] = round(epoch["cpu"] / epoch["gpu"], 1)
        for k in train_s:
            train_s[k] += mc.epochs * epoch[k]
    # after training, on the host CPU: calibration on the graph layout's validation windows,
    # then the evaluation (every model's forecast and 13 predictors' metrics per window)
    calibrated = runs["val"] > 0
    star_val = runs["val"] * windows(f.stride.val)
    calibration_s = star_val * (
        load(star["cells"])
        + sum(
            cpu_fwd[n](star["nodes"] if f.models[n].kind == "stgnn" else star["cells"])
            + metric * star["nodes"]  # the reliability statistics: less than the metrics
            for n in f.train  # every fitted model (tasks.forecaster.calibrate)
        )
    )
    test_sets: dict[str, list[tuple[int, int, int]]] = {}  # set: [(windows, nodes, cells)]
    if "graph" in f.evaluate:
        test_sets["graph"] = [(runs["test"] * windows(f.stride.test), star["nodes"], star["cells"])]
    if "held_out" in f.evaluate:
        gen = (generated["nodes"], generated["cells"])
        test_sets["held_out"] = [(held * runs["test"] * windows(f.stride.test), *gen)]
    if "real" in f.evaluate and m["real_scenes"]:
        largest = max(m["real_scenes"].values(), key=lambda s: s["frames"] * s["cells"])
        test_sets["real"] = []
        for scene in f.real_scenes:
            s = m["real_scenes"].get(scene, largest)  # a scene not here: as the largest one
            n = (s["frames"] - f.q - f.p) // f.real_stride + 1
            test_sets["real"].append((n, s["cells"], s["cells"]))
    evaluation: dict[str, Any] = {}
    evaluation_s = 0.0
    for name, parts in test_sets.items():
        chosen = [n for n in f.train if name in _allowed(n, f.models[n], f)]
        predictors = 3 + len(chosen) * (2 if calibrated else 1)
        seconds = 0.0
        for n_win, nodes, cells in parts:
            per = load(cells) + metric * predictors * nodes
            per += sum(cpu_fwd[c](nodes if f.models[c].kind == "stgnn" else cells) for c in chosen)
            seconds += n_win * per
        evaluation[name] = {
            "windows": sum(p[0] for p in parts),
            "models": chosen,
            "predictors": predictors,
            "h": round(seconds / 3600, 3),
        }
        evaluation_s += seconds
    # before training: every loaded run's dense frames, cached on disk (load_data)
    per_seen = runs["train"] + runs["val"] + runs["test"]
    cached = [(star["cells"], per_seen), (generated["cells"], seen_generated * per_seen)]
    cached.append((generated["cells"], held * runs["test"]))
    per_cell = m["frame_cache_s_per_frame"] / m["star_cells"]
    cache_s = sum(n * frames * c * per_cell for c, n in cached)
    cache_gb = sum(n * frames * c for c, n in cached) / 1e9
    host_s = cache_s + calibration_s + evaluation_s
    return {
        "stage": "forecaster",
        "kind": "estimated",
        "estimate_h": round((host_s + train_s["cpu"]) / 3600, 1),
        "gpu_estimate_h": round((host_s + train_s["gpu"]) / 3600, 2),
        "gpu_estimate_h_at_half_rate": round((host_s + train_s["gpu_half_rate"]) / 3600, 2),
        "gpu_measured": False,
        "arithmetic": {
            "per_window": "host: batch (loader) + on the CPU the model's FLOPs at the rate "
            "measured here; GPU: batch + host-to-device copy + FLOPs / sustained rate + step "
            "overhead / batch; validation after every epoch as training (the loss alone); "
            "calibration and evaluation on the host CPU; the frame cache before training",
            "frames_per_run": frames,
            "worker_counts": workers,
            "runs_per_layout": runs,
            "seen_layouts": 1 + seen_generated,
            "held_out_layouts": held,
            "strides": f.stride.model_dump(),
            "batch_size": f.batch_size,
            "graph_nodes_planned": SEED_GRAPH_NODES,
            "graph_nodes_why": "STAR's count on this factory at 1 m (§4.3.1); the small profile's "
            "recorded training runs occupy fewer (measured.star_nodes_recorded)",
            "generated_nodes_planned": generated["nodes"],
            "generated_nodes_why": "every reachable cell (an upper bound): a seen layout's graph "
            "is the cells its training runs occupied, a held-out layout's every reachable cell",
        },
        "assumptions": GPU,
        "measured": m,
        "flops_per_window": flops,
        "models": models,
        "frame_cache": {"h": round(cache_s / 3600, 2), "disk_gb": round(cache_gb, 1)},
        "calibration_h": round(calibration_s / 3600, 3),
        "evaluation": evaluation,
        "training_h": {k: round(v / 3600, 2) for k, v in train_s.items()},
    }


def rl_row(full: HeatfleetConfig) -> dict[str, Any]:
    """RL: 2 M steps at the measured training throughput, a lower bound (larger maps)."""
    rl = _bench("rl")
    steps_s = rl["training"]["train_steps_per_s"]
    return {
        "stage": "rl (training only)",
        "kind": "estimated",
        "estimate_h": round(full.rl.train.timesteps / steps_s / 3600, 1),
        "arithmetic": {"timesteps": full.rl.train.timesteps, "env_steps_per_s_small": steps_s},
    }


def fleet_row(full: HeatfleetConfig) -> dict[str, Any]:
    """Fleet: per follower, simulated seconds per wall second with 3 robots on the small
    profile's layouts; robots scale the work linearly, and the replanners' fields with the
    cells."""
    small = validate(compose([], ROOT))
    fl = {r["follower"]: r for r in _bench("fleet")["cases"]}
    robots = full.fleet.robots.count / small.fleet.robots.count
    cells = (full.layout.generator.width_cells * full.layout.generator.height_cells) / (
        small.layout.generator.width_cells * small.layout.generator.height_cells
    )
    total = 0.0
    for name in full.fleet.compare:
        k = robots * (cells if name.startswith("replan") else 1.0)
        total += (
            len(full.fleet.layouts)
            * full.fleet.run.duration_s
            * k
            / fl[name]["simulated_s_per_wall_s"]
        )
    return {
        "stage": "fleet",
        "kind": "estimated",
        "estimate_h": round(total / full.fleet.n_jobs / 3600, 2),
        "arithmetic": {
            "layouts": len(full.fleet.layouts),
            "followers": full.fleet.compare,
            "robot_factor": robots,
            "cell_factor_replan": cells,
            "n_jobs": full.fleet.n_jobs,
        },
    }


def _key(row: dict[str, Any]) -> str:
    return str(row["stage"]).split()[0]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument(
        "--only",
        nargs="+",
        choices=ESTIMATED,
        help="recompute only these estimated rows; keep every other row of the JSON there",
    )
    ap.add_argument(
        "--reuse-measured",
        action="store_true",
        help="forecaster: reuse the throughputs measured in the JSON there (arithmetic only)",
    )
    args = ap.parse_args()
    full = validate(compose(["profile=full"], ROOT))
    old = json.loads(OUT.read_text()) if OUT.is_file() else None
    if (args.only or args.reuse_measured) and old is None:
        raise SystemExit(f"error: {OUT} is missing: run the whole benchmark first")

    def forecaster() -> dict[str, Any]:
        if args.reuse_measured:
            assert old is not None
            rows = [r for r in old["stages"] if _key(r) == "forecaster" and "measured" in r]
            if not rows:
                raise SystemExit(f"error: {OUT} has no measured forecaster row to reuse")
            return forecaster_row(full, rows[0]["measured"])
        return forecaster_row(full, measure_forecaster(full))

    make = {"forecaster": forecaster, "rl": lambda: rl_row(full), "fleet": lambda: fleet_row(full)}
    if args.only:
        assert old is not None
        fresh = {k: make[k]() for k in args.only}
        rows = [fresh.pop(_key(r)) if _key(r) in fresh else r for r in old["stages"]]
        rows += list(fresh.values())
        header = {k: v for k, v in old.items() if k not in ("stages", "total_h")}
    else:
        rows = measure_stages(full) + [make[k]() for k in ESTIMATED]
        header = {
            "benchmark": "full profile, per stage",
            "machine": machine(),
            "reduced_overrides": REDUCED,
            "layouts": full.layout.count + 1,
            "runs": (full.layout.count + 1) * len(full.sim.worker_counts) * len(full.sim.seeds),
        }
    fc = next((r for r in rows if _key(r) == "forecaster" and "gpu_estimate_h" in r), None)
    header["note"] = (
        "estimate_h is for this 2-core CPU machine; the forecaster's gpu_estimate_h is an "
        "estimate for one GPU (assumptions in its row), not a measurement; rows without "
        "cell_m were measured before the full profile moved to 1 m cells (at 0.5 m); "
        "docs/full-profile.md says how to spread the work"
    )
    total = sum(r["estimate_h"] for r in rows)
    out = {**header, "stages": rows, "total_h": round(total, 1)}
    if fc is not None:
        out["total_h_forecaster_on_gpu"] = round(total - fc["estimate_h"] + fc["gpu_estimate_h"], 1)
    write_json_atomic(OUT, out)
    if fc is not None:
        print({k: v["gpu_h"] for k, v in fc["models"].items()}, fc["gpu_estimate_h"], "h on GPU")
    print(f"wrote {OUT}")


if __name__ == "__main__":
    main()
