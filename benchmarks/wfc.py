"""Benchmark: WFC speed on reference samples and on factory layouts.

- Flowers and Skyline (reference samples, their samples.xml parameters) at 48×48: median time of
  one ``OverlappingWFC.run`` over several seeds, model construction (pattern extraction) timed
  apart.
- A 100×100-cell factory layout from each shipped sample: median time per *accepted* layout,
  including WFC retries, constraint checks and rejections, and the attempts it took.

numba compiles once per machine (cached in ``__pycache__``); a warm-up run is made first and not
counted. Writes ``reports/benchmarks/wfc.json``. Run: ``python benchmarks/wfc.py``.
"""

from __future__ import annotations

import argparse
import json
import statistics
import time
from pathlib import Path

from _common import machine, median_time

from heatfleet.io import write_json_atomic
from heatfleet.layout.constraints import Constraints
from heatfleet.layout.generate import GeneratorParams, LayoutGenerator
from heatfleet.layout.picture import read_indexed
from heatfleet.layout.samples import SAMPLES, sample
from heatfleet.layout.wfc import OverlappingWFC

ROOT = Path(__file__).resolve().parents[1]
WFC_SAMPLES = ROOT / "data" / "external" / "wfc-samples"
REFERENCE = {
    "Flowers": {"n": 3, "symmetry": 2, "ground": True, "periodic": True},
    "Skyline": {"n": 3, "symmetry": 2, "ground": True, "periodic": True},
}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=15)
    ap.add_argument("--layouts", type=int, default=10, help="accepted layouts per sample")
    ap.add_argument("--out", type=Path, default=ROOT / "reports" / "benchmarks" / "wfc.json")
    args = ap.parse_args()
    result: dict = {"benchmark": "wfc", "machine": machine(), "reference": {}, "factory": {}}
    for name, params in REFERENCE.items():
        indices, _ = read_indexed(WFC_SAMPLES / f"{name}.png")
        build = median_time(5, lambda: OverlappingWFC(indices, **params))  # noqa: B023
        model = OverlappingWFC(indices, **params)
        model.run(seed=0, max_attempts=50)  # warm-up (numba cache load)
        times, attempts = [], []
        for seed in range(args.repeats):
            start = time.perf_counter()
            r = model.run(seed=seed * 1000, max_attempts=50)
            times.append(time.perf_counter() - start)
            attempts.append(r.attempts)
        result["reference"][name] = {
            "size": "48x48",
            "patterns": model.patterns.count,
            "build_s": build,
            "run_median_s": statistics.median(times),
            "attempts_mean": statistics.mean(attempts),
        }
        print(name, json.dumps(result["reference"][name]))
    params, cons = GeneratorParams(), Constraints()
    for name in SAMPLES:
        gen = LayoutGenerator(sample(name), params, cons)
        gen.generate(10**6)  # warm-up
        times, attempts, seed = [], [], 0
        for _ in range(args.layouts):
            start = time.perf_counter()
            g = gen.generate(seed)
            times.append(time.perf_counter() - start)
            attempts.append(g.attempts)
            seed = g.seed + 1
        result["factory"][name] = {
            "size_cells": "100x100",
            "tiles": f"{gen.tw}x{gen.th}",
            "patterns": gen.model.patterns.count,
            "per_layout_median_s": statistics.median(times),
            "per_layout_max_s": max(times),
            "attempts_per_layout_mean": statistics.mean(attempts),
        }
        print(name, json.dumps(result["factory"][name]))
    # WFC alone on a full 100x100 grid (one tile per cell), fixed wall ring, hall sample
    from heatfleet.layout.generate import fixed_tiles, wfc_sample

    model = OverlappingWFC(
        wfc_sample(sample("hall")), n=3, width=100, height=100, periodic_input=True
    )
    fixed = fixed_tiles(100, 100, 5, 40)
    model.run(seed=0, max_attempts=50, fixed=fixed)
    times = []
    for seed in range(args.repeats):
        start = time.perf_counter()
        model.run(seed=seed * 1000, max_attempts=50, fixed=fixed)
        times.append(time.perf_counter() - start)
    result["wfc_100x100_hall"] = {
        "patterns": model.patterns.count,
        "run_median_s": statistics.median(times),
    }
    print("wfc 100x100", json.dumps(result["wfc_100x100_hall"]))
    write_json_atomic(args.out, result)


if __name__ == "__main__":
    main()
