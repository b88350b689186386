"""Benchmark: where the crowd simulation's time goes, phase by phase.

The STAR factory, 100 workers, ``--duration`` simulated seconds at 1 m heatmaps with the
default pallets, ``--repeats`` runs (seeds 0, 1, …): the wall seconds of every phase of a
simulated second, as medians over the runs, and their shares of the run.

- Outside the kernel (the Python loop of ``Simulation.run``): arrivals (``_spawn``), temporary
  obstacles (``update``), recording (the recorders' ``frame`` each second; their ``close``, the
  Parquet footer and files, apart), validity checks (``_check``: wall clearance, overlaps,
  speeds), decisions (``_events``: progress watch, queues, work).
- Inside the compiled kernel (``kernel.step``, ten 0.1-s steps a second), driven phase by phase
  from Python with the kernel's own compiled functions in its order: the agent hash, preferred
  velocities (direction fields, detours round pallets), the neighbour search, the new
  velocities (ORCA lines of agents and walls, and the linear programs) and the wall guard with
  the move. Each call returns to Python, so the phased run is slower than the real one by the
  calls' overhead: both totals are given, and the phased run's final positions are checked
  equal to the real run's, bit for bit.

Writes ``reports/benchmarks/sim_profile.json``. Run: ``python benchmarks/sim_profile.py``.
"""

from __future__ import annotations

import argparse
import json
import statistics
import tempfile
import time
from collections import defaultdict
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import yaml
from _common import machine

from heatfleet.heatmap.frame import HeatmapMeta
from heatfleet.io import write_json_atomic
from heatfleet.layout.objects_xml import read_objects_xml
from heatfleet.sim import kernel
from heatfleet.sim.profiles import parse_profiles
from heatfleet.sim.recorders import HeatmapRecorder, Recorders, UsageRecorder
from heatfleet.sim.simulation import Simulation
from heatfleet.sim.world import World, build_world

ROOT = Path(__file__).resolve().parents[1]
STAR_XML = ROOT / "data" / "external" / "layouts" / "seed_factory_objects.xml"
KERNEL_PHASES = ("agent hash", "preferred velocities", "neighbour search",
                 "ORCA lines + LP", "wall guard + move")  # fmt: skip


def timed(fn: Callable[..., Any], key: str, clock: dict[str, float]) -> Callable[..., Any]:
    """``fn`` adding its wall seconds to ``clock[key]``."""

    def wrapper(*args: Any, **kwargs: Any) -> Any:
        start = time.perf_counter()
        out = fn(*args, **kwargs)
        clock[key] += time.perf_counter() - start
        return out

    return wrapper


def phased_step(clock: dict[str, float]) -> Callable[..., int]:
    """``kernel.step`` driven from Python one compiled phase at a time, each timed."""
    calls = (kernel._hash_agents, kernel._preferred_velocities, kernel._find_neighbours,
             kernel._new_velocities, kernel._guard_and_move)  # fmt: skip

    def step(crowd: Any, fields: Any, walls: Any, guard: Any, params: Any, detours: Any) -> int:
        n = crowd.pos.shape[0]
        scratch = kernel._scratch(n, params.max_neighbors)
        h = kernel._agent_hash(walls, params.neighbor_dist, n)
        reach = kernel._obstacle_reach(crowd, params.time_horizon_obst)
        argv = ((crowd, h), (crowd, fields, params, scratch.pref, detours),
                (crowd, h, params, scratch), (crowd, walls, params, scratch, reach),
                (crowd, guard, scratch.new_vel, params.dt))  # fmt: skip
        cut = 0
        for _ in range(params.n_steps):
            for key, fn, a in zip(KERNEL_PHASES, calls, argv, strict=True):
                start = time.perf_counter()
                out = fn(*a)
                clock[key] += time.perf_counter() - start
            cut += out
        return cut

    return step


def one_run(world: World, seed: int, duration: int, phased: bool, tmp: Path) -> dict[str, Any]:
    """One run; with ``phased`` every phase timed (else the run's total only)."""
    profiles = parse_profiles(yaml.safe_load((ROOT / "conf/workers/star.yaml").read_text()))
    sim = Simulation(world, profiles, 100, seed, None)
    grid = world.layout.heatmap_grid(1.0, (-50.0, -50.0, 50.0, 50.0))
    meta = HeatmapMeta(grid, "profile", world.layout.layout_id, duration_s=duration,
                       n_workers=100, seed=seed, human_radius_m=profiles.radius_m,
                       source={}, temporary_objects=True)  # fmt: skip
    rec = Recorders(
        HeatmapRecorder(tmp / f"h{seed}{phased}.parquet", meta, profiles.radius_m),
        UsageRecorder(tmp / f"u{seed}{phased}.parquet"),
    )
    clock: dict[str, float] = defaultdict(float)
    real_step = kernel.step
    if phased:
        for name, key in (("_spawn", "arrivals"), ("_check", "validity checks"),
                          ("_events", "decisions")):  # fmt: skip
            setattr(sim, name, timed(getattr(sim, name), key, clock))
        sim.obstacles.update = timed(sim.obstacles.update, "temporary obstacles", clock)  # type: ignore[method-assign]
        rec.frame = timed(rec.frame, "recording", clock)  # type: ignore[method-assign]
        kernel.step = phased_step(clock)
    start = time.perf_counter()
    try:
        sim.run(duration, rec)
    finally:
        kernel.step = real_step
    close = time.perf_counter()
    rec.close()
    clock["recording close"] = time.perf_counter() - close
    clock["total"] = time.perf_counter() - start
    if phased:
        clock["rest of the loop"] = clock["total"] - sum(
            v for k, v in clock.items() if k != "total"
        )
    return {"clock": dict(clock), "pos": sim.pos.copy()}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=int, default=1800)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--out", type=Path, default=ROOT / "reports/benchmarks/sim_profile.json")
    args = ap.parse_args()
    world = build_world(read_objects_xml(STAR_XML, layout_id="star_factory"))
    runs: list[dict[str, float]] = []
    real: list[float] = []
    with tempfile.TemporaryDirectory() as tmp:
        one_run(world, 1000, 60, True, Path(tmp))  # numba's compilation and caches
        for seed in range(args.repeats):
            plain = one_run(world, seed, args.duration, False, Path(tmp))
            phased = one_run(world, seed, args.duration, True, Path(tmp))
            if not np.array_equal(plain["pos"], phased["pos"]):
                raise SystemExit(f"seed {seed}: the phased run moved the workers otherwise")
            runs.append(phased["clock"])
            real.append(plain["clock"]["total"])
    keys = [k for k in runs[0] if k != "total"]
    medians = {k: statistics.median(r[k] for r in runs) for k in keys}
    phased_total = statistics.median(r["total"] for r in runs)
    out = {
        "benchmark": "sim_profile",
        "machine": machine(),
        "workers": 100,
        "simulated_s": args.duration,
        "repeats": args.repeats,
        "run_s_median": statistics.median(real),
        "phased_run_s_median": phased_total,
        "phases_s": medians,
        "phases_share_of_phased_run": {k: v / phased_total for k, v in medians.items()},
        "kernel_phases": list(KERNEL_PHASES),
    }
    print(json.dumps(out, indent=1))
    write_json_atomic(args.out, out)


if __name__ == "__main__":
    main()
