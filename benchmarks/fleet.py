"""Benchmark: the fleet simulation's speed per follower, in simulated seconds per wall second.

Every follower, and the followers of ``fleet.urgency.compare`` priority-aware (rows
``<follower>_urgent``: steering, right of way, diversions).

The STAR factory with its ``fleet_runs`` recording (2 h, 100 workers), the small profile's fleet
(3 robots, 60 tasks/h), ``--seconds`` simulated seconds from the start, one process, one torch
thread; median of ``--repeats`` runs per follower after a warm-up round, the followers
interleaved run by run. The RL follower needs ``models/rl``
(``dvc repro rl``); every follower needs ``dvc repro fleet_runs costmaps``. Writes
``reports/benchmarks/fleet.json``. Run: ``python benchmarks/fleet.py``.
"""

from __future__ import annotations

import argparse
import statistics
import time
from pathlib import Path

from _common import machine

from heatfleet.config import compose, validate
from heatfleet.fleet.replay import Driver, play_fleet
from heatfleet.fleet.tasks import generate_tasks, working_stations
from heatfleet.followers import FOLLOWERS
from heatfleet.heatmap.runs import RecordedRun
from heatfleet.io import write_json_atomic
from heatfleet.rl.scenario import RunFrames, load_layout, load_run
from heatfleet.rl.train import torch_threads
from heatfleet.workspace import Workspace

ROOT = Path(__file__).resolve().parents[1]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=int, default=1800)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--out", type=Path, default=ROOT / "reports/benchmarks/fleet.json")
    args = ap.parse_args()
    cfg = validate(compose([], ROOT))
    f, ws = cfg.fleet, Workspace.of(cfg, ROOT)
    path = (
        ws.fleet_heatmaps / f"star_factory/n{f.run.workers:03d}_s{f.run.seed:02d}/heatmaps.parquet"
    )
    layout = load_layout(ws.layouts, ws.costmaps, "star_factory")
    full = load_run(RecordedRun.read(path), layout)
    # the first --seconds (plus the forecast horizons) of the recording
    frames = full.frames[: args.seconds + max(cfg.rl.env.horizons) + 1]
    run = RunFrames(full.name, full.layout_id, full.n_workers, full.seed, frames)
    tasks = generate_tasks(
        working_stations(ws.layout("star_factory")), f.tasks, args.seconds, cfg.seed
    )
    with torch_threads(1):
        drivers = [Driver(n, cfg.rl, ws) for n in FOLLOWERS]
        drivers += [Driver(n, cfg.rl, ws, urgent=True) for n in f.urgency.compare]
        walls: dict[str, list[float]] = {d.row: [] for d in drivers}
        simulated: dict[str, int] = {}
        # the followers interleaved run by run: the machine's drift reaches every one alike
        for _ in range(args.repeats + 1):  # the first round warms up (caches, numba, torch)
            for driver in drivers:
                start = time.perf_counter()
                res = play_fleet(layout, run, tasks, f, driver, cfg.seed)
                walls[driver.row].append(time.perf_counter() - start)
                simulated[driver.row] = res.end_s - res.start_s
    rows = []
    for driver in drivers:
        wall = statistics.median(walls[driver.row][1:])
        rows.append(
            {
                "follower": driver.row,
                "simulated_s": simulated[driver.row],
                "wall_s": round(wall, 3),
                "simulated_s_per_wall_s": round(simulated[driver.row] / wall, 1),
                "robots": f.robots.count,
                "tasks": len(tasks),
            }
        )
        print(rows[-1])
    write_json_atomic(
        args.out,
        {"benchmark": "fleet simulation", "repeats": args.repeats, "machine": machine(),
         "cases": rows},
    )  # fmt: skip
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
