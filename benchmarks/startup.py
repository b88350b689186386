"""Benchmark: start-up of the command line, as a user meets it (whole processes).

Medians over ``--repeats`` runs of: ``heatfleet --help``; the time from starting ``heatfleet
simulate`` of the STAR factory to the end of its first simulation step (imports, config, the
world, the first step: a probe wraps the simulation kernel's step and stamps the clock), with
the built world read from the cache (the default, filled by the warm-up run) and built afresh
(``--no-world-cache``); the whole process of a one-second run (the files written and the exit
too); and that of a ``--duration`` run, whose difference is the simulation itself. The first
run of each is a warm-up (numba's caches compiled or loaded from disk, Python's bytecode
written) and not counted. The processes run with Python's bytecode cache on, as users have it
(``PYTHONDONTWRITEBYTECODE`` removed from their environment), and their own world cache.

Writes ``reports/benchmarks/startup.json``. Run: ``python benchmarks/startup.py``.
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from _common import machine, user_env

from heatfleet.io import write_json_atomic

ROOT = Path(__file__).resolve().parents[1]
STAR_XML = ROOT / "data" / "external" / "layouts" / "seed_factory_objects.xml"
CLI = [str(Path(sys.executable).with_name("heatfleet"))]
"""The installed command (the virtual environment's, beside its Python)."""
PROBE = """
import sys, time
import heatfleet.sim.kernel as kernel
step = kernel.step
def first(*args):
    out = step(*args)
    print("FIRST_STEP_DONE", time.time(), flush=True)
    kernel.step = step
    return out
kernel.step = first
from heatfleet.cli import app
sys.argv = ["heatfleet", *sys.argv[1:]]
app()
"""
"""``python -c PROBE simulate …``: the CLI, printing the clock when its first step ends."""


def wall(cmd: list[str], repeats: int, env: dict[str, str]) -> float:
    """Median wall seconds of ``cmd`` as a process (after one uncounted warm-up run)."""
    times = []
    for k in range(repeats + 1):
        start = time.perf_counter()
        subprocess.run(cmd, check=True, capture_output=True, env=env)
        if k:
            times.append(time.perf_counter() - start)
    return statistics.median(times)


def first_step(args: list[str], repeats: int, env: dict[str, str]) -> float:
    """Median seconds from starting ``heatfleet <args>`` to the end of its first simulation
    step (after one uncounted warm-up run)."""
    times = []
    for k in range(repeats + 1):
        start = time.time()
        done = subprocess.run(
            [sys.executable, "-c", PROBE, *args], check=True, capture_output=True, env=env
        )
        stamp = next(ln for ln in done.stdout.decode().splitlines() if ln.startswith("FIRST"))
        if k:
            times.append(float(stamp.split()[1]) - start)
    return statistics.median(times)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--duration", type=int, default=7200)
    ap.add_argument("--out", type=Path, default=ROOT / "reports/benchmarks/startup.json")
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        env = user_env(f"{tmp}/cache")
        sim = ["simulate", str(STAR_XML), "--out", f"{tmp}/run", "--duration"]
        out = {
            "benchmark": "startup",
            "machine": machine(),
            "repeats": args.repeats,
            "help_s": wall([*CLI, "--help"], args.repeats, env),
            "first_step_s": first_step([*sim, "1"], args.repeats, env),
            "first_step_no_cache_s": first_step([*sim, "1", "--no-world-cache"], args.repeats, env),
            "simulate_1s_s": wall([*CLI, *sim, "1"], args.repeats, env),
            "simulated_s": args.duration,
            "simulate_long_s": wall(
                [*CLI, *sim, str(args.duration)], max(1, args.repeats // 2), env
            ),
        }
    print(json.dumps(out, indent=1))
    write_json_atomic(args.out, out)


if __name__ == "__main__":
    main()
