"""Benchmark: WFC speed on reference samples and on factory layouts.

- Flowers and Skyline (reference samples, their samples.xml parameters) at 48×48: median time of
  one ``OverlappingWFC.run`` over several seeds, model construction (pattern extraction) timed
  apart.
- A 100×100-cell factory layout from each shipped sample: median time per *accepted* layout,
  including WFC retries, constraint checks and rejections, and the attempts it took.
- The simple tiled model on mxgmn's Rooms at 30×30 in the same run, and factory layouts from
  each subset of the factory tileset (16×16 and 17×17 tiles of 6 m: 96 and 102 cells a side).

numba compiles once per machine (cached in ``__pycache__``); a warm-up run is made first and not
counted. Writes ``reports/benchmarks/wfc.json``. Run: ``python benchmarks/wfc.py``.
"""

from __future__ import annotations

import argparse
import json
import statistics
import tempfile
import time
from pathlib import Path

from _common import machine, median_time

from heatfleet.io import write_json_atomic
from heatfleet.layout.constraints import Constraints
from heatfleet.layout.factory_tiles import write_tileset
from heatfleet.layout.generate import GeneratorParams, LayoutGenerator, fixed_tiles, wfc_sample
from heatfleet.layout.generate_tiled import TiledLayoutGenerator, TiledParams
from heatfleet.layout.picture import read_indexed
from heatfleet.layout.samples import SAMPLES, sample
from heatfleet.layout.tiled import SimpleTiledWFC, read_tileset
from heatfleet.layout.wfc import OverlappingWFC

ROOT = Path(__file__).resolve().parents[1]
WFC_SAMPLES = ROOT / "data" / "external" / "wfc-samples"
WFC_TILESETS = ROOT / "data" / "external" / "wfc-tilesets"
REFERENCE = {
    "Flowers": {"n": 3, "symmetry": 2, "ground": True, "periodic": True},
    "Skyline": {"n": 3, "symmetry": 2, "ground": True, "periodic": True},
}


def timed_runs(model: OverlappingWFC | SimpleTiledWFC, repeats: int) -> dict:
    """Median seconds of ``model.run`` over ``repeats`` seeds after a warm-up (numba's cache
    load), and the attempts they took."""
    model.run(seed=0, max_attempts=50)
    times, attempts = [], []
    for seed in range(repeats):
        start = time.perf_counter()
        r = model.run(seed=seed * 1000, max_attempts=50)
        times.append(time.perf_counter() - start)
        attempts.append(r.attempts)
    return {"run_median_s": statistics.median(times), "attempts_mean": statistics.mean(attempts)}


def reference(repeats: int) -> dict:
    """The overlapping model on mxgmn's Flowers and Skyline at 48×48."""
    out = {}
    for name, params in REFERENCE.items():
        indices, _ = read_indexed(WFC_SAMPLES / f"{name}.png")
        build = median_time(5, lambda: OverlappingWFC(indices, **params))  # noqa: B023
        model = OverlappingWFC(indices, **params)
        out[name] = {"size": "48x48", "patterns": model.patterns.count, "build_s": build,
                     **timed_runs(model, repeats)}  # fmt: skip
        print(name, json.dumps(out[name]))
    return out


def tiled_reference(repeats: int) -> dict:
    """The simple tiled model on mxgmn's Rooms at 30×30 (its samples.xml entry)."""
    ts = read_tileset(WFC_TILESETS / "Rooms.xml")
    model = SimpleTiledWFC(ts, 30, 30)
    out = {"size": "30x30", "orientations": ts.count, **timed_runs(model, repeats)}
    print("Rooms (tiled)", json.dumps(out))
    return out


def accepted_layouts(gen: LayoutGenerator | TiledLayoutGenerator, layouts: int) -> dict:
    """Median and max seconds per accepted layout (retries and checks included)."""
    gen.generate(10**6)  # warm-up
    times, attempts, seed = [], [], 0
    for _ in range(layouts):
        start = time.perf_counter()
        g = gen.generate(seed)
        times.append(time.perf_counter() - start)
        attempts.append(g.attempts)
        seed = g.seed + 1
    return {
        "size_cells": "x".join(str(v) for v in g.picture.shape[::-1]),
        "per_layout_median_s": statistics.median(times),
        "per_layout_max_s": max(times),
        "attempts_per_layout_mean": statistics.mean(attempts),
    }


def factory(layouts: int) -> dict:
    """Factory layouts from each shipped sample (overlapping model, 100×100 cells)."""
    params, cons = GeneratorParams(), Constraints()
    out = {}
    for name in SAMPLES:
        gen = LayoutGenerator(sample(name), params, cons)
        out[name] = {**accepted_layouts(gen, layouts), "tiles": f"{gen.tw}x{gen.th}",
                     "patterns": gen.model.patterns.count}  # fmt: skip
        print(name, json.dumps(out[name]))
    return out


def tiled_factory(layouts: int) -> dict:
    """Factory layouts from each subset of the factory tileset (tiled model, the default
    16×16 tiles of 6 m, and 17×17 tiles: 102×102 cells)."""
    cons = Constraints(coffee_machines=(1, 4))
    out = {}
    with tempfile.TemporaryDirectory() as tmp:
        xml = write_tileset(tmp)
        for name in SAMPLES:
            for tiles in (16, 17):
                params = TiledParams(tiles_x=tiles, tiles_y=tiles, station_rows=name == "hall")
                gen = TiledLayoutGenerator(read_tileset(xml, name), params, cons)
                out[f"{name}_{tiles}x{tiles}_tiles"] = accepted_layouts(gen, layouts)
                print(name, tiles, json.dumps(out[f"{name}_{tiles}x{tiles}_tiles"]))
    return out


def wfc_full(repeats: int) -> dict:
    """WFC alone on a full 100×100 grid (one tile per cell), fixed wall ring, hall sample."""
    model = OverlappingWFC(
        wfc_sample(sample("hall")), n=3, width=100, height=100, periodic_input=True
    )
    fixed = fixed_tiles(100, 100, 5, 40)
    model.run(seed=0, max_attempts=50, fixed=fixed)
    times = []
    for seed in range(repeats):
        start = time.perf_counter()
        model.run(seed=seed * 1000, max_attempts=50, fixed=fixed)
        times.append(time.perf_counter() - start)
    out = {"patterns": model.patterns.count, "run_median_s": statistics.median(times)}
    print("wfc 100x100", json.dumps(out))
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=15)
    ap.add_argument("--layouts", type=int, default=10, help="accepted layouts per sample")
    ap.add_argument("--out", type=Path, default=ROOT / "reports" / "benchmarks" / "wfc.json")
    args = ap.parse_args()
    result = {
        "benchmark": "wfc",
        "machine": machine(),
        "reference": reference(args.repeats),
        "tiled_reference": {"Rooms": tiled_reference(args.repeats)},
        "factory": factory(args.layouts),
        "tiled_factory": tiled_factory(args.layouts),
        "wfc_100x100_hall": wfc_full(args.repeats),
    }
    write_json_atomic(args.out, result)


if __name__ == "__main__":
    main()
