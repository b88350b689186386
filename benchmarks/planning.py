"""Benchmark: distance fields on the STAR factory at 1 m (100×100) and 0.5 m (200×200).

Times, as medians, one field to a station group and the fields to all station groups of the
layout (9 groups), for Field D*, 8-connected Dijkstra and scikit-fmm (``travel_time``, the peer)
in the same run. numba code is single-threaded, so each figure is one core. Accuracy, in the
same run: the relative error against exact distances on an empty grid (a point goal off the
lattice, nodes or cell centres at least 5 cells away) of Field D*, Dijkstra-8 and scikit-fmm
(second order). Writes ``reports/benchmarks/planning.json``. Run:
``python benchmarks/planning.py``.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np
import skfmm
from _common import machine, median_time

from heatfleet.grid import GridSpec
from heatfleet.io import write_json_atomic
from heatfleet.layout.access import access_points
from heatfleet.layout.objects_xml import read_objects_xml
from heatfleet.layout.raster import walkable_mask
from heatfleet.planning.costmap import cost_map, group_goal, station_groups
from heatfleet.planning.fields import distance_field
from heatfleet.planning.goals import point_goal

ROOT = Path(__file__).resolve().parents[1]
STAR_XML = ROOT / "data" / "external" / "layouts" / "seed_factory_objects.xml"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=7)
    ap.add_argument("--out", type=Path, default=ROOT / "reports" / "benchmarks" / "planning.json")
    args = ap.parse_args()
    layout = read_objects_xml(STAR_XML)
    rows = []
    for cell in (1.0, 0.5):
        grid = layout.heatmap_grid(cell, (-50.0, -50.0, 50.0, 50.0))
        cost = cost_map(
            grid, np.zeros(grid.shape), ~walkable_mask(layout, grid), [1.0], [1.0, 1.0], 0.35
        )
        access = access_points(layout, grid, 0.3)
        stations = [
            {"kind": o.kind, "station_type": o.station_type, "access": access[o.label]}
            for o in layout.objects
            if o.label in access
        ]
        groups = station_groups(stations)
        goals = [group_goal(grid, cost, pts) for pts in groups.values()]
        distance_field(cost, goals[0], cell)  # warm-up (numba cache)
        distance_field(cost, goals[0], cell, "dijkstra8")
        xs, ys = grid.cell_centers()
        phis = []
        for pts in groups.values():  # the peer's goal: disks of half a cell around the points
            d = np.min([np.hypot(xs - x, ys - y) for x, y in pts], axis=0)
            phis.append(np.ma.MaskedArray(d - cell / 2, mask=~np.isfinite(cost)))
        speed = np.where(np.isfinite(cost), 1 / np.where(np.isfinite(cost), cost, 1), 1.0)

        def all_groups(method: str, cost=cost, goals=goals, cell=cell) -> None:  # type: ignore[no-untyped-def]
            for goal in goals:
                distance_field(cost, goal, cell, method)  # type: ignore[arg-type]

        def fmm_all(phis=phis, speed=speed, cell=cell) -> None:  # type: ignore[no-untyped-def]
            for phi in phis:
                skfmm.travel_time(phi, speed, dx=cell)

        row = {
            "grid": f"{grid.nx}x{grid.ny} @ {cell:g} m",
            "groups": len(groups),
            "field_dstar_one_s": median_time(args.repeats, distance_field, cost, goals[0], cell),
            "dijkstra8_one_s": median_time(
                args.repeats, distance_field, cost, goals[0], cell, "dijkstra8"
            ),
            "skfmm_one_s": median_time(args.repeats, skfmm.travel_time, phis[0], speed, cell),
            "field_dstar_all_s": median_time(args.repeats, all_groups, "field_dstar"),
            "dijkstra8_all_s": median_time(args.repeats, all_groups, "dijkstra8"),
            "skfmm_all_s": median_time(args.repeats, fmm_all),
        }
        rows.append(row)
        print(json.dumps(row))
    accuracy = [_accuracy(n) for n in (100, 200)]
    print(json.dumps(accuracy))
    write_json_atomic(
        args.out,
        {
            "benchmark": "planning",
            "machine": machine(),
            "repeats": args.repeats,
            "rows": rows,
            "accuracy": accuracy,
        },
    )


def _accuracy(n: int) -> dict[str, object]:
    """Mean and largest relative errors against the exact distance to a point goal on an
    empty ``n × n`` grid of 1-m cells, at least 5 m from the goal."""
    grid = GridSpec(0.0, 0.0, 1.0, n, n)
    cost = np.ones(grid.shape)
    gx, gy = n / 2 + 0.3, n / 2 + 0.6
    jj, ii = np.mgrid[0 : n + 1, 0 : n + 1]
    exact = np.hypot(ii - gx, jj - gy)
    far = exact >= 5
    out: dict[str, object] = {"grid": f"{n}x{n} @ 1 m"}
    for method in ("field_dstar", "dijkstra8"):
        field = distance_field(cost, point_goal(grid, cost, gx, gy), 1.0, method)  # type: ignore[arg-type]
        rel = np.abs(field[far] - exact[far]) / exact[far]
        out[f"{method}_mean"], out[f"{method}_max"] = float(rel.mean()), float(rel.max())
    xs, ys = grid.cell_centers()
    d = np.hypot(xs - gx, ys - gy)
    fmm = skfmm.travel_time(d - 0.5, np.ones(grid.shape), dx=1.0, order=2) + 0.5
    rel = np.abs(fmm[d >= 5] - d[d >= 5]) / d[d >= 5]
    out["skfmm_mean"], out["skfmm_max"] = float(rel.mean()), float(rel.max())
    return out


if __name__ == "__main__":
    main()
