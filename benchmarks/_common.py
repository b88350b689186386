"""Helpers shared by the benchmark scripts: timing medians and a machine description."""

from __future__ import annotations

import os
import platform
import statistics
import time
from collections.abc import Callable
from typing import Any


def median_time(repeats: int, fn: Callable[..., object], *args: object) -> float:
    """Median wall time in seconds of ``fn(*args)`` over ``repeats`` calls."""
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        fn(*args)
        times.append(time.perf_counter() - start)
    return statistics.median(times)


def machine() -> dict[str, Any]:
    """Cores, Python and platform of the machine that ran the benchmark."""
    return {
        "cpu_count": os.cpu_count(),
        "python": platform.python_version(),
        "platform": platform.platform(),
    }


def user_env(cache: str) -> dict[str, str]:
    """The environment of a command run as a user runs it: Python's bytecode cache on (this
    machine sets ``PYTHONDONTWRITEBYTECODE``) and heatfleet's cache in ``cache``."""
    env = {k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"}
    env["HEATFLEET_CACHE"] = cache
    return env
