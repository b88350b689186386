"""Benchmark: what the full profile costs on this machine, stage by stage.

The full profile (``conf/profile/full.yaml``) is STAR's scale: 200 generated layouts of
200 × 200 cells at 0.5 m plus the STAR factory at 0.5 m, 2-hour runs with 25, 50 and 100
workers, 3 seeds each, STAR's forecaster sizes, 2 M RL steps, a fleet of 6 on 6 layouts.
It does not fit a 2-core laptop, so this script measures what can be measured and scales it:

* ``measured``: the full profile's own stages at reduced counts (``layout.count=2``, one 2-h
  run with 100 workers per layout), run through the same task functions into a temporary
  folder; the estimate multiplies by the full count (layouts, or runs: 201 × 3 × 3 = 1 809;
  every run priced as a 100-worker run, an upper bound).
* ``estimated``: ``forecaster``, ``rl`` and ``fleet`` from the per-unit throughputs of
  ``reports/benchmarks/forecast.json``, ``rl.json`` and ``fleet.json`` (the small profile's,
  measured here), scaled by the full profile's sizes (nodes, hidden units, windows, steps,
  robots, cells); the arithmetic is in the JSON.

Writes ``reports/benchmarks/full_profile.json``. Run: ``python benchmarks/full_profile.py``
(needs the other benchmarks' JSON first; about 10 minutes).
"""

from __future__ import annotations

import json
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np
from _common import machine

from heatfleet.config import compose, compose_under, validate
from heatfleet.io import write_json_atomic
from heatfleet.tasks import STAGES
from heatfleet.tasks.runner import execute

ROOT = Path(__file__).resolve().parents[1]
REDUCED = [
    "profile=full",
    "layout.count=2",
    "sim.worker_counts=[100]",
    "sim.seeds=[0]",
    "sim.render_seconds=10",
]
MEASURED = STAGES[: STAGES.index("forecaster")]
"""The stages that run here at reduced counts (the data stages, in DAG order)."""


def _bench(name: str) -> dict[str, Any]:
    path = ROOT / "reports" / "benchmarks" / f"{name}.json"
    if not path.is_file():
        raise SystemExit(f"error: {path} is missing: run benchmarks/{name}.py first")
    return json.loads(path.read_text())


def main() -> None:
    full = validate(compose(["profile=full"], ROOT))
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
                    "measured_s": round(wall, 1),
                    "scale": round(k, 2),
                    "estimate_h": round(wall * k / 3600, 2),
                }
            )
            print(rows[-1])
        walkable = np.load(Path(tmp) / "data/layouts/star_factory/walkable.npy")
        nodes_full = int(walkable.sum())
    # forecaster: an epoch of the STGNN (STAR's hidden 256) over every training window
    fc = {r["model"]: r for r in _bench("forecast")["training"]}["stgnn"]
    small = validate(compose([], ROOT))
    small_nodes = {r["model"]: r for r in _bench("forecast")["inference"]}["stgnn_h32"]["nodes"]
    per_window = fc["epoch_s"] / fc["train_windows"]
    h_small, h_full = small.forecast.models["stgnn"].hidden, full.forecast.models["stgnn"].hidden
    q, p = full.forecast.models["stgnn"].q, full.forecast.p
    train_runs = n_layouts - len(full.split.test_layouts)
    train_runs *= len(full.sim.worker_counts) * len(
        [s for s in full.sim.seeds if s in full.split.train_seeds]
    )
    windows = train_runs * (full.sim.duration_s - q - p) // (full.forecast.stride.train)
    per_window_full = per_window * (nodes_full / small_nodes) * (h_full / h_small) ** 2
    epochs = full.forecast.models["stgnn"].epochs
    rows.append(
        {
            "stage": "forecaster (stgnn only)",
            "kind": "estimated",
            "estimate_h": round(windows * per_window_full * epochs / 3600, 1),
            "arithmetic": {
                "train_windows": windows,
                "s_per_window_small": per_window,
                "nodes": [small_nodes, nodes_full],
                "hidden": [h_small, h_full],
                "cost_scales_with": "nodes x hidden^2",
                "epochs": epochs,
            },
        }
    )
    # rl: 2 M steps at the measured training throughput, a lower bound (larger maps)
    rl = _bench("rl")
    steps_s = rl["training"]["train_steps_per_s"]
    rows.append(
        {
            "stage": "rl (training only)",
            "kind": "estimated",
            "estimate_h": round(full.rl.train.timesteps / steps_s / 3600, 1),
            "arithmetic": {"timesteps": full.rl.train.timesteps, "env_steps_per_s_small": steps_s},
        }
    )
    # fleet: per follower, simulated seconds per wall second with 3 robots on 100 x 100 cells;
    # robots scale the work linearly, and the replanners' fields with the cells (4 x)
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
    rows.append(
        {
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
    )
    out = ROOT / "reports" / "benchmarks" / "full_profile.json"
    write_json_atomic(
        out,
        {
            "benchmark": "full profile, per stage",
            "machine": machine(),
            "reduced_overrides": REDUCED,
            "layouts": n_layouts,
            "runs": n_runs,
            "stages": rows,
            "total_h": round(sum(r["estimate_h"] for r in rows), 1),
            "note": "estimates are for this 2-core CPU machine; "
            "docs/full-profile.md says how to spread the work",
        },
    )
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
