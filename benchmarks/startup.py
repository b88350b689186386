"""Benchmark: start-up of the command line, as a user meets it (whole processes).

Medians over ``--repeats`` runs of: ``heatfleet --help``; ``heatfleet simulate`` of the STAR
factory for one simulated second (imports, config, world building, the first step, the files
written and the exit: an upper bound on the time to the first step); and the same for the
simulated ``--duration`` of a longer run, whose difference is the simulation itself. The first
run of each is a warm-up (numba's caches compiled or loaded from disk) and not counted.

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

from _common import machine

from heatfleet.io import write_json_atomic

ROOT = Path(__file__).resolve().parents[1]
STAR_XML = ROOT / "data" / "external" / "layouts" / "seed_factory_objects.xml"
CLI = [str(Path(sys.executable).with_name("heatfleet"))]
"""The installed command (the virtual environment's, beside its Python)."""


def wall(cmd: list[str], repeats: int) -> float:
    """Median wall seconds of ``cmd`` as a process (after one uncounted warm-up run)."""
    times = []
    for k in range(repeats + 1):
        start = time.perf_counter()
        subprocess.run(cmd, check=True, capture_output=True)
        if k:
            times.append(time.perf_counter() - start)
    return statistics.median(times)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--duration", type=int, default=7200)
    ap.add_argument("--out", type=Path, default=ROOT / "reports/benchmarks/startup.json")
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        sim = [*CLI, "simulate", str(STAR_XML), "--out", f"{tmp}/run", "--duration"]
        out = {
            "benchmark": "startup",
            "machine": machine(),
            "repeats": args.repeats,
            "help_s": wall([*CLI, "--help"], args.repeats),
            "simulate_1s_s": wall([*sim, "1"], args.repeats),
            "simulated_s": args.duration,
            "simulate_long_s": wall([*sim, str(args.duration)], max(1, args.repeats // 2)),
        }
    print(json.dumps(out, indent=1))
    write_json_atomic(args.out, out)


if __name__ == "__main__":
    main()
