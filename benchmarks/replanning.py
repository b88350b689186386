"""Benchmark: replanning every second as workers move, recomputed against repaired.

On the STAR factory at 1 m (100×100) and 0.5 m (200×200), a robot drives at 1 m/s along its
shortest path between two far-apart access points while ``k`` workers walk at random (1.2 m/s,
turning now and then); every second the field to the robot's goal is asked again on the
cost map plus the workers' cost (:func:`heatfleet.planning.costmap.worker_cost`, 20 per worker
in a cell, half of it next to one), read around the robot (one second's move), as the
replanning followers do. Per second, in the same run: the whole field recomputed
(:func:`~heatfleet.planning.fields.distance_field`), the field recomputed and settled only
around the robot (A* order, :func:`~heatfleet.planning.fields.distance_fields`), and the
field repaired from the second before (:class:`~heatfleet.planning.repair.FieldRepair`),
with the repair's largest difference from the full recomputation on the nodes it settles.
Writes ``reports/benchmarks/replanning.json``. Run: ``python benchmarks/replanning.py``.
"""

from __future__ import annotations

import argparse
import json
import math
import time
from pathlib import Path
from typing import Any

import numpy as np
from _common import machine
from numpy.typing import NDArray

from heatfleet.grid import GridSpec
from heatfleet.io import write_json_atomic
from heatfleet.layout.access import access_points
from heatfleet.layout.objects_xml import read_objects_xml
from heatfleet.layout.raster import walkable_mask
from heatfleet.planning.costmap import cost_map, worker_cost
from heatfleet.planning.fields import distance_field, distance_fields, nodes_around
from heatfleet.planning.goals import point_goal
from heatfleet.planning.paths import extract_path
from heatfleet.planning.repair import FieldRepair
from heatfleet.rl.motion import look_ahead_reach

ROOT = Path(__file__).resolve().parents[1]
STAR_XML = ROOT / "data" / "external" / "layouts" / "seed_factory_objects.xml"
OCCUPIED_COST = 20.0
WORKER_SPEED = 1.2


def _walkers(
    rng: np.random.Generator, free: NDArray[np.int64], k: int, grid: GridSpec
) -> NDArray[np.float64]:
    """``[k, 3]`` random workers: x, y and heading, on free cells."""
    cells = free[rng.integers(len(free), size=k)]
    xs = grid.x0 + (cells[:, 1] + 0.5) * grid.cell
    ys = grid.y0 + (cells[:, 0] + 0.5) * grid.cell
    return np.stack([xs, ys, rng.uniform(0, 2 * math.pi, k)], axis=1)


def _walk(
    rng: np.random.Generator, w: NDArray[np.float64], open_: NDArray[np.bool_], grid: GridSpec
) -> None:
    """One second of the random walk (in place): turn now and then, never onto an obstacle."""
    w[:, 2] += rng.normal(0, 0.6, len(w))
    nx_ = w[:, 0] + WORKER_SPEED * np.cos(w[:, 2])
    ny_ = w[:, 1] + WORKER_SPEED * np.sin(w[:, 2])
    i, j = grid.cell_of(nx_, ny_)
    ok = (i >= 0) & (j >= 0) & (i < grid.nx) & (j < grid.ny)
    ok[ok] = open_[j[ok], i[ok]]
    w[ok, 0], w[ok, 1] = nx_[ok], ny_[ok]
    w[~ok, 2] += math.pi


def _counts(w: NDArray[np.float64], grid: GridSpec) -> NDArray[np.float64]:
    counts = np.zeros(grid.shape)
    i, j = grid.cell_of(w[:, 0], w[:, 1])
    np.add.at(counts, (j, i), 1.0)
    return counts


def _scene(
    cell: float, seed: int
) -> tuple[GridSpec, NDArray[np.float64], tuple[float, float], NDArray[np.float64]]:
    """The grid, cost map, goal and the robot's positions second by second (its shortest
    path, 1 m a second)."""
    layout = read_objects_xml(STAR_XML)
    grid = layout.heatmap_grid(cell, (-50.0, -50.0, 50.0, 50.0))
    cost = cost_map(
        grid, np.zeros(grid.shape), ~walkable_mask(layout, grid), [1.0], [1.0, 1.0], 0.35
    )
    points = list(access_points(layout, grid, 0.3).values())
    rng = np.random.default_rng(seed)
    start, goal = max(
        ((points[a], points[b]) for a, b in rng.integers(len(points), size=(40, 2))),
        key=lambda ab: math.dist(*ab),
    )
    field = distance_field(cost, point_goal(grid, cost, *goal), cell)
    path = extract_path(field, cost, grid, start, goals=[goal])
    steps = np.cumsum(np.r_[0, np.hypot(*np.diff(path.points, axis=0).T)])
    at = np.arange(0, steps[-1], 1.0)
    robot = np.stack([np.interp(at, steps, path.points[:, k]) for k in (0, 1)], axis=1)
    return grid, cost, goal, robot


def run(cell: float, workers: int, seed: int) -> dict[str, Any]:
    """Per-second times (ms) of the three ways, over one drive."""
    grid, base, goal, robot = _scene(cell, seed)
    rng = np.random.default_rng(seed + 1)
    open_ = np.isfinite(base)
    walkers = _walkers(rng, np.argwhere(open_), workers, grid)
    reach = look_ahead_reach(1.0)  # what a 1-m/s robot's look-ahead reads, as the replanners
    rep: FieldRepair | None = None
    times: dict[str, list[float]] = {"full": [], "settled": [], "repair": []}
    expanded, worst = [], 0.0
    for x, y in robot:
        cost = base + worker_cost(_counts(walkers, grid), OCCUPIED_COST)
        g0 = point_goal(grid, cost, *goal)
        near = nodes_around(grid, x, y, reach)
        t0 = time.perf_counter()
        full = distance_field(cost, g0, cell)
        t1 = time.perf_counter()
        distance_fields([(cost, g0)], cell, settle=[near])
        t2 = time.perf_counter()
        if rep is None:
            rep = FieldRepair(cost, g0, cell)
            got = rep.update(settle=near)
        else:
            got = rep.update(cost, g0, near)
        t3 = time.perf_counter()
        for name, dt in zip(times, (t1 - t0, t2 - t1, t3 - t2), strict=True):
            times[name].append(dt * 1e3)
        expanded.append(rep.expanded)
        fin = np.isfinite(got)
        if fin.any():
            worst = max(worst, float(np.abs(got[fin] - full[fin]).max()))
        _walk(rng, walkers, open_, grid)
    row: dict[str, Any] = {"grid": f"{grid.nx}x{grid.ny} @ {cell:g} m", "workers": workers}
    row["seconds"] = len(robot)
    for name, ts in times.items():
        row[f"{name}_ms_median"] = round(float(np.median(ts[1:])), 3)  # the first: a fresh solve
        row[f"{name}_ms_mean"] = round(float(np.mean(ts[1:])), 3)
    row["repair_nodes_median"] = int(np.median(expanded[1:]))
    row["repair_max_abs_error"] = worst
    return row


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--workers", type=int, nargs="+", default=[0, 5, 20, 100])
    ap.add_argument("--seed", type=int, default=3)
    ap.add_argument("--out", type=Path, default=ROOT / "reports" / "benchmarks" / "replanning.json")
    args = ap.parse_args()
    run(1.0, 5, args.seed)  # warm-up (numba caches)
    rows = []
    for cell in (1.0, 0.5):
        for k in args.workers:
            rows.append(run(cell, k, args.seed))
            print(json.dumps(rows[-1]), flush=True)
    write_json_atomic(args.out, {"benchmark": "replanning", "machine": machine(), "rows": rows})


if __name__ == "__main__":
    main()
