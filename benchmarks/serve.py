"""Benchmark: the live loop's cycle, its replay rate over HTTP, and its memory over 2 hours.

The STAR factory at 1 m with the small profile's cost map and forecaster
(``serve.forecaster``), 4 cameras (2 × 2 overlapping tiles), 5 robots working a task stream
(``fleet.tasks``) and driven ideally along their commands, fed the workers of a 2-hour run with
100 workers (a test seed of the split, simulated with trajectories on first use into
``data/bench/``):

- **cycle**, in process: per second, the 4 cameras' batches checked and queued, the frame
  assembled, the forecast, the live cost map, the fields to every station group and the 5
  robots' commands; percentiles over ``--seconds`` seconds after ``--warmup``, with the fields
  solved on 1 and on 2 threads (``serve.threads``; the forecaster on 1), and with the RL agent
  as the follower when ``models/rl/policy.pt`` is there (``dvc repro rl``);
- **replay**, over HTTP: a `heatfleet serve` process on loopback and the replay client at
  ``--speed`` 0 (as fast as answered) and 10 × real time, with the frames closed and the
  batches dropped (``dropped_batches``);
- **memory**: the in-process loop's RSS after its first second, then every 10 minutes to the
  end of ``--memory-seconds`` seconds (run first, in the fresh process).

Needs ``dvc repro costmaps forecaster``. Writes ``reports/benchmarks/serve.json``. Run:
``python benchmarks/serve.py``.
"""

from __future__ import annotations

import argparse
import os
import resource
import signal
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
from _common import machine

from heatfleet.config import HeatfleetConfig, compose, validate
from heatfleet.fleet.tasks import generate_tasks, working_stations
from heatfleet.io import write_json_atomic
from heatfleet.rl.train import torch_threads
from heatfleet.serve.replay import Client, Second, camera_batches, replay, run_people
from heatfleet.serve.service import LiveService
from heatfleet.tasks.simulate import run_jobs, sim_job
from heatfleet.workspace import Workspace

ROOT = Path(__file__).resolve().parents[1]
OVERRIDES = ["serve.robots=5", "serve.cameras.cols=2", "serve.cameras.rows=2"]
TOKEN = "benchmark"
RSS_EVERY_S = 600
"""Seconds between the RSS samples of an in-process run."""


def people_run(cfg: HeatfleetConfig, seed: int) -> Path:
    """A 2-hour, 100-worker run of the STAR factory with trajectories (simulated once)."""
    ws = Workspace.of(cfg, ROOT)
    base = ROOT / "data/bench/serve"
    job = sim_job(ws, "star_factory", 100, seed, 7200, base, cfg.sim.params())
    out = Path(job.out)
    if not (out / "trajectories.parquet").is_file():
        run_jobs([job._replace(trajectories=True)], cfg.sim, "serve benchmark run")
    return out


def rss_mb() -> float:
    """This process's resident memory now (MiB), from /proc."""
    for line in Path("/proc/self/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1]) / 1024
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024


def drive(svc: LiveService, t: int) -> None:
    """Ideal robots: each moves to its command's waypoint."""
    for rid, c in svc.fleet.commands.items():
        if c.heading_deg is not None:
            svc.fleet.pose(rid, t + 1.0, *c.waypoint, None)


def one_second(svc: LiveService, second: Second, rng: np.random.Generator) -> float:
    """Ingest a second of the cameras' detections through the frame to the commands (ms)."""
    start = time.perf_counter()
    for b in camera_batches(svc.site.cameras, second, 0.05, rng):
        rows = [(d["t"], d["x"], d["y"], d["track_id"], 1.0) for d in b["detections"]]
        svc._take(svc.check(b["camera"], rows, b["until"]))
    return 1000 * (time.perf_counter() - start)


def in_process(
    cfg: HeatfleetConfig, people: Iterator[Second], seconds: int, warmup: int
) -> dict[str, Any]:
    svc = LiveService(cfg, ROOT)
    tasks = generate_tasks(
        working_stations(ROOT / "data/layouts/star_factory"), cfg.fleet.tasks, 7200, cfg.seed
    )
    svc.fleet.add_tasks(tasks)
    rng = np.random.default_rng(0)
    rss, times = {}, []
    for k, second in enumerate(people):
        ms = one_second(svc, second, rng)
        if k >= warmup:
            times.append(ms)
        if k % RSS_EVERY_S == 0 or len(times) >= seconds:
            rss[k + 1] = round(rss_mb(), 1)
        drive(svc, second[0])
        if len(times) >= seconds:
            break
    t = np.array(times)
    return {
        "seconds": len(times),
        "cycle_ms": {
            q: round(float(np.percentile(t, p)), 2)
            for q, p in (("p50", 50), ("p90", 90), ("p99", 99))
        },
        "max_ms": round(float(t.max()), 2),
        "rss_mb": {"after_1s": rss[1], "end": rss[max(rss)], "by_second": rss},
        "tasks_done": len(svc.fleet.done),
        "grid": list(svc.site.layout.grid.shape),
        "groups": len(svc.site.groups),
    }


def over_http(people: list[Second], speed: float) -> dict[str, Any]:
    port = 18765
    env = {**os.environ, "HEATFLEET_TOKEN": TOKEN}
    cmd = [
        sys.executable,
        "-c",
        "from heatfleet.cli import main; main()",
        "serve",
        "--port",
        str(port),
        *OVERRIDES,
    ]
    proc = subprocess.Popen(cmd, cwd=ROOT, env=env, stdout=subprocess.DEVNULL)
    url = f"http://127.0.0.1:{port}"
    try:
        deadline = time.monotonic() + 120
        while True:
            try:
                if Client(url, None, 2).call("GET", "/v1/health")[0] == 200:
                    break
            except OSError:
                pass
            if time.monotonic() > deadline or proc.poll() is not None:
                raise RuntimeError("heatfleet serve did not start")
            time.sleep(0.2)
        client = Client(url, TOKEN)
        stats = replay(iter(people), client, speed, drive=True)
        while (status := client.call("GET", "/v1/status")[1])["queue"]:
            time.sleep(0.05)
        return {
            "speed": speed,
            "seconds": stats.seconds,
            "wall_s": round(stats.wall_s, 2),
            "x_real_time": round(stats.seconds / stats.wall_s, 1),
            "frames": status["counts"].get("frames", 0),
            "dropped_batches": status["counts"].get("dropped_batches", 0),
            "refused": stats.refused,
            "server_cycle_ms": status["cycle_ms"],
        }
    finally:
        proc.send_signal(signal.SIGTERM)
        proc.wait(60)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=int, default=600)
    ap.add_argument("--warmup", type=int, default=30)
    ap.add_argument("--http-seconds", type=int, default=300)
    ap.add_argument("--memory-seconds", type=int, default=7200)
    ap.add_argument("--seed", type=int, default=3)
    ap.add_argument("--out", type=Path, default=ROOT / "reports/benchmarks/serve.json")
    args = ap.parse_args()
    cfg = validate(compose(OVERRIDES, ROOT))
    run = people_run(cfg, args.seed)
    with torch_threads(1):
        memory = in_process(cfg, run_people(run), args.memory_seconds, 0)  # first: a fresh process
        print("memory", {k: v for k, v in memory.items() if k != "rss_mb"}, memory["rss_mb"])
        cycle = {}
        variants = {"threads_1": ["serve.threads=1"], "threads_2": ["serve.threads=2"]}
        if Workspace.of(cfg, ROOT).rl_policy.is_file():
            variants["agent"] = ["serve.follower=agent"]
        for name, extra in variants.items():
            on = validate(compose([*OVERRIDES, *extra], ROOT))
            cycle[name] = in_process(on, run_people(run), args.seconds, args.warmup)
            print("cycle", name, cycle[name], flush=True)
    start = 600  # workers spread over the factory by then
    people = list(run_people(run))[start : start + args.http_seconds]
    http = [over_http(people, s) for s in (0.0, 10.0)]
    print("http", http)
    write_json_atomic(
        args.out,
        {"benchmark": "live loop", "machine": machine(), "run": str(run.relative_to(ROOT)),
         "robots": 5, "cameras": 4, "forecaster": cfg.serve.forecaster,
         "cycle": cycle, "memory": memory, "http": http},
    )  # fmt: skip
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
