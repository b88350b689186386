"""Benchmark: how the cost grows with the crowd and the grid.

1. The crowd simulation on the STAR factory (default pallets, 1 Hz heatmaps) for
   ``--duration`` simulated seconds: at 100, 200, 400 and 800 workers with 1-m heatmaps, and at
   100 workers with 0.5-m ones. Wall seconds per simulated hour (the world built once,
   beforehand; median of ``--repeats`` seeds, the cases interleaved) and the exponent ``k``
   of ``time ∝ workers^k`` fitted by least squares on the logarithms.
2. One distance field to a station group of the STAR factory at cells of 2, 1, 0.5 and 0.25 m
   (50² … 400² cells): Field D* and scikit-fmm's ``travel_time`` (the peer) in the same run,
   medians of ``--repeats``, and each one's exponent of ``time ∝ cells^k``.

Writes ``reports/benchmarks/scaling.json``. Run: ``python benchmarks/scaling.py``.
"""

from __future__ import annotations

import argparse
import json
import statistics
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np
import skfmm
import yaml
from _common import machine, median_time

from heatfleet.io import write_json_atomic
from heatfleet.layout.access import access_points
from heatfleet.layout.objects_xml import FactoryLayout, read_objects_xml
from heatfleet.layout.raster import walkable_mask
from heatfleet.planning.costmap import cost_map, group_goal, station_groups
from heatfleet.planning.fields import distance_field
from heatfleet.sim.profiles import parse_profiles
from heatfleet.sim.run import Recording, RunSpec, simulate_run
from heatfleet.sim.world import World, build_world

ROOT = Path(__file__).resolve().parents[1]
STAR_XML = ROOT / "data" / "external" / "layouts" / "seed_factory_objects.xml"
WORKERS = (100, 200, 400, 800)
FIELD_CELLS = (2.0, 1.0, 0.5, 0.25)


def exponent(xs: list[float], ys: list[float]) -> float:
    """The slope ``k`` of ``log y = k log x + c`` by least squares."""
    return float(np.polyfit(np.log(xs), np.log(ys), 1)[0])


def sim_cases(
    world: World, cases: list[tuple[int, float]], args: argparse.Namespace
) -> list[dict[str, Any]]:
    """Wall seconds per simulated hour of each ``(workers, cell)`` case (median of seeds), the
    cases interleaved seed by seed so that the machine's drift reaches all of them alike."""
    profiles = parse_profiles(yaml.safe_load((ROOT / "conf/workers/star.yaml").read_text()))
    times: dict[int, list[float]] = {k: [] for k in range(len(cases))}
    runs: dict[int, list[dict[str, Any]]] = {k: [] for k in range(len(cases))}
    with tempfile.TemporaryDirectory() as tmp:
        for seed in range(args.repeats):
            for k, (workers, cell) in enumerate(cases):
                grid = world.layout.heatmap_grid(cell, (-50.0, -50.0, 50.0, 50.0))
                spec = RunSpec(world, profiles, workers, seed, args.duration)
                start = time.perf_counter()
                runs[k].append(simulate_run(spec, Recording(Path(tmp) / f"r{k}_{seed}", grid)))
                times[k].append(time.perf_counter() - start)
    rows = []
    for k, (workers, cell) in enumerate(cases):
        run_s = statistics.median(times[k])
        row = {"workers": workers, "cell_m": cell, "simulated_s": args.duration,
               "run_s_median": run_s, "wall_s_per_simulated_hour": run_s * 3600 / args.duration,
               # how crowded the factory got: walking speed, stuck walkers, wall contacts
               "speed_p50_median": statistics.median(m["speed_p50"] for m in runs[k]),
               "stuck_events_median": statistics.median(m["stuck_events"] for m in runs[k]),
               "wall_penetrations_max": max(m["wall_penetrations"] for m in runs[k])}  # fmt: skip
        print(json.dumps(row))
        rows.append(row)
    return rows


def field_case(layout: FactoryLayout, cell: float, repeats: int) -> dict[str, Any]:
    """One Field D* field and scikit-fmm's to the first station group at ``cell``."""
    grid = layout.heatmap_grid(cell, (-50.0, -50.0, 50.0, 50.0))
    blocked = ~walkable_mask(layout, grid)
    cost = cost_map(grid, np.zeros(grid.shape), blocked, [1.0], [1.0, 1.0], 0.35)
    access = access_points(layout, grid, 0.3)
    stations = [
        {"kind": o.kind, "station_type": o.station_type, "access": access[o.label]}
        for o in layout.objects
        if o.label in access
    ]
    pts = next(iter(station_groups(stations).values()))
    goal = group_goal(grid, cost, pts)
    distance_field(cost, goal, cell)  # numba's compilation and caches
    xs, ys = grid.cell_centers()
    d = np.min([np.hypot(xs - x, ys - y) for x, y in pts], axis=0)
    phi = np.ma.MaskedArray(d - cell / 2, mask=~np.isfinite(cost))
    speed = np.where(np.isfinite(cost), 1 / np.where(np.isfinite(cost), cost, 1), 1.0)
    row = {
        "grid": f"{grid.nx}x{grid.ny} @ {cell:g} m",
        "cells": grid.nx * grid.ny,
        "field_dstar_s": median_time(repeats, distance_field, cost, goal, cell),
        "skfmm_s": median_time(repeats, skfmm.travel_time, phi, speed, cell),
    }
    print(json.dumps(row))
    return row


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=int, default=900)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--out", type=Path, default=ROOT / "reports/benchmarks/scaling.json")
    args = ap.parse_args()
    layout = read_objects_xml(STAR_XML, layout_id="star_factory")
    world = build_world(layout)
    warm = argparse.Namespace(duration=30, repeats=1)
    sim_cases(world, [(100, 1.0)], warm)  # numba's compilation and caches
    sims = sim_cases(world, [(w, 1.0) for w in WORKERS] + [(100, 0.5)], args)
    fields = [field_case(layout, c, args.repeats) for c in FIELD_CELLS]
    by_workers = sims[: len(WORKERS)]
    cells = [float(f["cells"]) for f in fields]
    out = {
        "benchmark": "scaling",
        "machine": machine(),
        "repeats": args.repeats,
        "simulation": sims,
        "simulation_exponent_workers": exponent(
            [float(s["workers"]) for s in by_workers],
            [s["run_s_median"] for s in by_workers],
        ),
        "fields": fields,
        "field_dstar_exponent_cells": exponent(cells, [f["field_dstar_s"] for f in fields]),
        "skfmm_exponent_cells": exponent(cells, [f["skfmm_s"] for f in fields]),
    }
    print(json.dumps({k: v for k, v in out.items() if "exponent" in k}))
    write_json_atomic(args.out, out)


if __name__ == "__main__":
    main()
