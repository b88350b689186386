"""Benchmark: the crowd simulation and its ORCA kernel.

1. The STAR factory (``star_factory`` in the JSON), 100 workers, 2 simulated hours, 1 Hz
   heatmaps at 1 m and at 0.5 m with the default temporary obstacles (pallets), and at 1 m
   without them: wall time of the run (world built beforehand and timed apart), peak memory
   (each case in its own process, ``ru_maxrss``), Parquet size. Median of ``--repeats`` runs
   (different seeds).
2. JuPedSim (``benchmarks/jupedsim_peer.py``, the same geometry, journeys and waiting) at dt
   0.05 s for the whole duration and at its default 0.01 s for ``--jupedsim-short`` seconds,
   as wall seconds per simulated hour and the ratio to heatfleet.
3. ``heatfleet simulate`` of the same 2 hours as a whole process (what a user runs: imports,
   config, world building, the run and its files), median of ``--repeats`` seeds, and the
   ratio to JuPedSim at dt 0.05 s.
4. RVO2's Circle scenario (250 agents on a 200 m circle crossing to the antipode, RVO2's
   example parameters) for ``--circle-steps`` steps: agent-steps per second of heatfleet's
   compiled kernel and of pyrvo (RVO2's C++ through Python bindings) in the same run.

Writes ``reports/benchmarks/simulate.json``. Run: ``python benchmarks/simulate.py``.
"""

from __future__ import annotations

import argparse
import json
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from _common import machine, user_env

ROOT = Path(__file__).resolve().parents[1]
STAR_XML = ROOT / "data" / "external" / "layouts" / "seed_factory_objects.xml"


def one_case(cell: float, seed: int, duration: int, pallets: bool) -> dict:
    """One run in this process (called in a child process by :func:`main`); ``pallets``: with
    the default temporary obstacles, else none."""
    import yaml

    from heatfleet.layout.objects_xml import read_objects_xml
    from heatfleet.sim.params import SimParams, TemporaryObstacleParams
    from heatfleet.sim.profiles import parse_profiles
    from heatfleet.sim.run import Recording, RunSpec, simulate_run
    from heatfleet.sim.world import build_world

    layout = read_objects_xml(STAR_XML, layout_id="star_factory")
    start = time.perf_counter()
    world = build_world(layout)
    world_s = time.perf_counter() - start
    grid = layout.heatmap_grid(cell, (-50.0, -50.0, 50.0, 50.0))
    profiles = parse_profiles(yaml.safe_load((ROOT / "conf/workers/star.yaml").read_text()))
    params = (
        SimParams()
        if pallets
        else SimParams(temporary_obstacles=TemporaryObstacleParams(rate_per_h=0.0))
    )
    with tempfile.TemporaryDirectory() as tmp:
        warm_up = RunSpec(world, profiles, 100, seed + 1000, 60, params)  # numba's compilation
        simulate_run(warm_up, Recording(Path(tmp) / "warm", grid))
        start = time.perf_counter()
        spec = RunSpec(world, profiles, 100, seed, duration, params)
        m = simulate_run(spec, Recording(Path(tmp) / "run", grid))
        run_s = time.perf_counter() - start
        size = (Path(tmp) / "run" / "heatmaps.parquet").stat().st_size
    return {
        "world_s": world_s,
        "run_s": run_s,
        "parquet_bytes": size,
        "peak_rss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024,
        "wall_penetrations": m["wall_penetrations"],
        "cycles_mean": m["cycles_mean"],
        "temporary_obstacles": m["temporary_obstacles"],
    }


def circle(n: int = 250, steps: int = 300) -> dict:
    """RVO2's Circle example with both implementations."""
    import pyrvo

    from heatfleet.sim import kernel

    ang = 2 * np.pi * np.arange(n) / n
    start = 200.0 * np.c_[np.cos(ang), np.sin(ang)]
    goal = -start
    dt, nd, mn, th, tho, r, ms = 0.25, 15.0, 10, 10.0, 10.0, 1.5, 2.0
    sim = pyrvo.RVOSimulator(dt, nd, mn, th, tho, r, ms)
    for p in start:
        sim.add_agent(p.tolist())
    t_pyrvo = 0.0
    t_pyrvo_step = 0.0
    t0 = time.perf_counter()
    for _ in range(steps):
        for i in range(n):
            p = np.array(sim.get_agent_position(i).to_tuple())
            d = goal[i] - p
            norm = float(np.hypot(*d))
            sim.set_agent_pref_velocity(
                i, (d / norm * min(norm, ms) if norm > 1e-9 else d).tolist()
            )
        s0 = time.perf_counter()
        sim.do_step()
        t_pyrvo_step += time.perf_counter() - s0
    t_pyrvo = time.perf_counter() - t0
    pos = start.copy()
    vel = np.zeros((n, 2))
    # no walls: an empty wall hash over the circle; speed / 1.5 makes ORCA's disk RVO2's max
    walls = kernel.WallHash(
        np.zeros((0, 4)), np.zeros(26 * 26 + 1, dtype=np.int64), np.zeros(0, dtype=np.int64),
        -260.0, -260.0, 20.0, 26, 26,
    )  # fmt: skip
    fields = kernel.DirectionFields(np.zeros((1, 2, 2, 2)), 0.0, 0.0, 1.0)
    no_detours = np.zeros((0, 3))

    def run(p: np.ndarray, v: np.ndarray, k: int) -> None:
        crowd = kernel.Crowd(
            p, v, np.ones(n, dtype=np.bool_), np.zeros(n, dtype=np.int64),
            np.zeros(n, dtype=np.int64), goal, np.full(n, ms) / 1.5, np.full(n, r),
            np.zeros(n, dtype=np.bool_),
        )  # fmt: skip
        params = kernel.StepParams(dt, k, nd, mn, th, tho, 0.1, 1e9)
        kernel.step(crowd, fields, walls, walls, params, no_detours)

    run(pos.copy(), vel.copy(), 2)  # compile / load
    t0 = time.perf_counter()
    run(pos, vel, steps)
    t_ours = time.perf_counter() - t0
    return {
        "agents": n,
        "steps": steps,
        "heatfleet_agent_steps_per_s": n * steps / t_ours,
        "pyrvo_agent_steps_per_s": n * steps / t_pyrvo,
        "pyrvo_do_step_only_agent_steps_per_s": n * steps / t_pyrvo_step,
        "heatfleet_min_gap_m": float(_min_gap(pos, r)),
    }


def _min_gap(pos: np.ndarray, r: float) -> float:
    from scipy.spatial import cKDTree

    d, _ = cKDTree(pos).query(pos, k=2)
    return float(d[:, 1].min() - 2 * r)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--duration", type=int, default=7200)
    ap.add_argument("--circle-steps", type=int, default=300)
    ap.add_argument(
        "--jupedsim-short",
        type=int,
        default=1200,
        help="simulated seconds of the JuPedSim run at its default dt 0.01 (extrapolated per hour)",
    )
    ap.add_argument(
        "--one", nargs=4, metavar=("CELL", "SEED", "DURATION", "PALLETS"), help=argparse.SUPPRESS
    )
    ap.add_argument("--out", type=Path, default=ROOT / "reports" / "benchmarks" / "simulate.json")
    args = ap.parse_args()
    if args.one:
        cell, seed, duration, pallets = args.one
        print(json.dumps(one_case(float(cell), int(seed), int(duration), pallets == "1")))
        return
    result: dict = {"benchmark": "simulate", "machine": machine()}
    result["star_factory"] = star_cases(args)
    result["jupedsim"] = peer_runs(args, result["star_factory"]["1 m"]["run_s_median"])
    result["cli"] = cli_runs(args, result["jupedsim"]["dt 0.05"]["wall_s"])
    print("cli", json.dumps(result["cli"]))
    result["circle"] = circle(steps=args.circle_steps)
    print(json.dumps(result["circle"]))
    from heatfleet.io import write_json_atomic

    write_json_atomic(args.out, result)


def star_cases(args: argparse.Namespace) -> dict:
    """Phase 1: the STAR factory cases, each seed in its own process."""
    cases = {}
    for cell, pallets in ((1.0, True), (0.5, True), (1.0, False)):
        runs = []
        for seed in range(args.repeats):
            one = [str(cell), str(seed), str(args.duration), str(int(pallets))]
            out = subprocess.run(
                [sys.executable, __file__, "--one", *one],
                capture_output=True,
                text=True,
                check=True,
                cwd=ROOT,
            )
            runs.append(json.loads(out.stdout.strip().splitlines()[-1]))
        case = f"{cell:g} m" + ("" if pallets else ", no pallets")
        cases[case] = {
            "workers": 100,
            "simulated_s": args.duration,
            "run_s_median": statistics.median(r["run_s"] for r in runs),
            "world_s_median": statistics.median(r["world_s"] for r in runs),
            "parquet_mb_median": statistics.median(r["parquet_bytes"] for r in runs) / 1e6,
            "peak_rss_mb_max": max(r["peak_rss_mb"] for r in runs),
            "wall_penetrations": sum(r["wall_penetrations"] for r in runs),
            "cycles_mean": statistics.mean(r["cycles_mean"] for r in runs),
            "temporary_obstacles_mean": statistics.mean(r["temporary_obstacles"] for r in runs),
        }
        print(case, json.dumps(cases[case]))
    return cases


def peer_runs(args: argparse.Namespace, ours_run_s: float) -> dict:
    """Phase 2: JuPedSim at dt 0.05 s and 0.01 s, with the ratio to heatfleet's in-process
    run of ``ours_run_s`` seconds for ``args.duration``."""
    peer = {}
    for dt, duration in ((0.05, args.duration), (0.01, args.jupedsim_short)):
        out = subprocess.run(
            [sys.executable, str(ROOT / "benchmarks" / "jupedsim_peer.py"), str(dt), str(duration)],
            capture_output=True,
            text=True,
            check=True,
            cwd=ROOT,
        )
        peer[f"dt {dt:g}"] = json.loads(out.stdout.strip().splitlines()[-1])
        print("jupedsim", json.dumps(peer[f"dt {dt:g}"]))
    ours_per_hour = ours_run_s / args.duration * 3600
    for v in peer.values():
        v["ratio_to_heatfleet"] = v["wall_s_per_simulated_hour"] / ours_per_hour
    return peer


def cli_runs(args: argparse.Namespace, peer_wall_s: float) -> dict:
    """Phase 3: ``heatfleet simulate`` of the same scenario as a whole process (imports,
    config, world, run, files) as a user runs it (:func:`_common.user_env`: its world and
    config cached by an uncounted first run), median of the seeds, against JuPedSim's
    ``peer_wall_s`` (dt 0.05 s, the same duration)."""
    command = str(Path(sys.executable).with_name("heatfleet"))
    times = []
    with tempfile.TemporaryDirectory() as tmp:
        env = user_env(f"{tmp}/cache")
        for seed in range(-1, args.repeats):  # -1: the warm-up
            start = time.perf_counter()
            subprocess.run(
                [command, "simulate", str(STAR_XML), "--out", f"{tmp}/run",
                 "--seed", str(max(seed, 0)), "--duration", str(args.duration)],
                capture_output=True, check=True, cwd=ROOT, env=env,
            )  # fmt: skip
            if seed >= 0:
                times.append(time.perf_counter() - start)
    wall = statistics.median(times)
    return {"simulated_s": args.duration, "wall_s_median": wall,
            "jupedsim_dt_0.05_ratio": peer_wall_s / wall}  # fmt: skip


if __name__ == "__main__":
    main()
