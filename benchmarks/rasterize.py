"""Benchmark: exact disk rasterisation (heatmap counting) against shapely, in the same run.

For D random 0.3 m disks on the STAR factory's grids (100×100 at 1 m, 200×200 at 0.5 m) it times
``heatfleet.grid.disk_cells`` and the peer: shapely 2 vectorised — an STRtree of the cell squares
queried with the disks' polygons (``predicate="intersects"``) and then filtered to pairs whose
intersection has positive area, the same definition heatfleet uses. It checks both give the same
(disk, cell) pairs (up to the peer's 64-gon disk approximation, reported as a count) and writes
medians to ``reports/benchmarks/rasterize.json``. Run: ``python benchmarks/rasterize.py``.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np
import shapely
from _common import machine, median_time

from heatfleet.grid import GridSpec, disk_cells
from heatfleet.io import write_json_atomic

ROOT = Path(__file__).resolve().parents[1]


def shapely_disk_cells(
    grid: GridSpec, x: np.ndarray, y: np.ndarray, r: float
) -> set[tuple[int, int]]:
    """The peer: (disk, cell) pairs with positive-area intersection, by shapely."""
    i, j = np.meshgrid(np.arange(grid.nx), np.arange(grid.ny))
    x0 = grid.x0 + i.ravel() * grid.cell
    y0 = grid.y0 + j.ravel() * grid.cell
    cells = shapely.box(x0, y0, x0 + grid.cell, y0 + grid.cell)
    disks = shapely.buffer(shapely.points(x, y), r, quad_segs=16)
    tree = shapely.STRtree(cells)
    d_idx, c_idx = tree.query(disks, predicate="intersects")
    areas = shapely.area(shapely.intersection(disks[d_idx], cells[c_idx]))
    keep = areas > 0
    return set(zip(d_idx[keep].tolist(), c_idx[keep].tolist(), strict=True))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--disks", type=int, nargs="+", default=[100, 1000, 10000])
    ap.add_argument("--repeats", type=int, default=7)
    ap.add_argument("--out", type=Path, default=ROOT / "reports" / "benchmarks" / "rasterize.json")
    args = ap.parse_args()
    rng = np.random.default_rng(0)
    rows = []
    for cell in (1.0, 0.5):
        n = round(100 / cell)
        grid = GridSpec(-50.0, -50.0, cell, n, n)
        for d in args.disks:
            x = rng.uniform(-50, 50, d)
            y = rng.uniform(-50, 50, d)
            ours = median_time(args.repeats, disk_cells, grid, x, y, 0.3)
            peer = median_time(max(1, args.repeats // 2), shapely_disk_cells, grid, x, y, 0.3)
            di, ci = disk_cells(grid, x, y, 0.3)
            a = set(zip(di.tolist(), ci.tolist(), strict=True))
            b = shapely_disk_cells(grid, x, y, 0.3)
            rows.append(
                {
                    "grid": f"{n}x{n} @ {cell:g} m",
                    "disks": d,
                    "pairs": len(a),
                    "heatfleet_s": ours,
                    "shapely_s": peer,
                    "speedup": peer / ours,
                    "pairs_differing": len(a ^ b),
                }
            )
            print(json.dumps(rows[-1]))
    result = {
        "benchmark": "rasterize",
        "machine": {**machine(), "shapely": shapely.__version__},
        "repeats": args.repeats,
        "rows": rows,
    }
    write_json_atomic(args.out, result)


if __name__ == "__main__":
    main()
