"""Replaying people to a live service as the detections of simulated cameras.

The people come from a recorded run's ``trajectories.parquet`` (the workers' positions each
second) or from a detections file (ETH/UCY tracks, resampled to whole seconds by
:func:`heatfleet.heatmap.detections.resample_to_seconds`). Each second, every camera the
service declares (``GET /v1/site``) reports the people inside its field of view, each position
moved by Gaussian noise of ``noise_m`` (seeded: two cameras seeing one person report two nearby
points the service must merge), with the person's track id, as one batch whose watermark is the
next second. Seconds are sent at ``speed`` × real time (0: as fast as the service answers).

With ``drive``, the replay also plays ideal robots: after each second it moves every robot to
the waypoint of its command and reports that pose. Tasks of a task list are posted at their
release second.
"""

from __future__ import annotations

import http.client
import json
import time
from collections.abc import Iterator, Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any
from urllib.parse import urlsplit

import numpy as np
import pyarrow.parquet as pq
from numpy.typing import NDArray

from heatfleet.errors import InputError
from heatfleet.fleet.tasks import Task
from heatfleet.grid import GridSpec
from heatfleet.heatmap.detections import Detections, resample_to_seconds
from heatfleet.serve.cameras import Camera

Second = tuple[int, NDArray[np.int64], NDArray[np.float64], NDArray[np.float64]]
"""One second's people: ``(t, ids [N], x [N], y [N])``."""


def run_people(run_dir: str | Path) -> Iterator[Second]:
    """The workers of a recorded run, second by second (seconds without any included).

    Raises:
        InputError: naming the run when it recorded no trajectories.
    """
    path = Path(run_dir) / "trajectories.parquet"
    if not path.is_file():
        raise InputError(path, "missing: the run recorded no trajectories (sim.trajectories)")
    table = pq.read_table(path, columns=["t", "worker", "x", "y"])
    t = table.column("t").to_numpy().astype(np.int64)
    ids = table.column("worker").to_numpy().astype(np.int64)
    x = table.column("x").to_numpy().astype(np.float64)
    y = table.column("y").to_numpy().astype(np.float64)
    yield from _by_second(t, ids, x, y)


def track_people(det: Detections, max_gap_s: float = 2.0) -> Iterator[Second]:
    """The people of detection tracks at whole seconds (numbered within their second: the
    resampling keeps no track ids)."""
    t0, s, x, y = resample_to_seconds(det, max_gap_s)
    ids = np.arange(s.size, dtype=np.int64) - np.searchsorted(s, s)
    yield from _by_second(s + t0, ids, x, y)


def _by_second(
    t: NDArray[np.int64], ids: NDArray[np.int64], x: NDArray[np.float64], y: NDArray[np.float64]
) -> Iterator[Second]:
    order = np.argsort(t, kind="stable")
    t, ids, x, y = t[order], ids[order], x[order], y[order]
    if not t.size:
        return
    bounds = np.searchsorted(t, np.arange(t[0], t[-1] + 2))
    for k, s in enumerate(range(int(t[0]), int(t[-1]) + 1)):
        a, b = bounds[k], bounds[k + 1]
        yield s, ids[a:b], x[a:b], y[a:b]


class Client:
    """A keep-alive JSON client of one service (``base`` like ``http://127.0.0.1:8765``)."""

    def __init__(self, base: str, token: str | None, timeout_s: float = 30.0) -> None:
        u = urlsplit(base)
        if u.scheme != "http" or not u.hostname:
            raise InputError("--url", f"expected http://host:port, got {base!r}")
        self._conn = http.client.HTTPConnection(u.hostname, u.port or 80, timeout=timeout_s)
        self._auth = {"Authorization": f"Bearer {token}"} if token else {}

    def call(self, method: str, path: str, body: Any = None) -> tuple[int, Any]:
        """``(status, parsed JSON)`` of one request."""
        data = None if body is None else json.dumps(body).encode()
        headers = {"Content-Type": "application/json", **self._auth}
        for attempt in (0, 1):  # a keep-alive connection the server closed is reopened once
            try:
                self._conn.request(method, path, data, headers)
                r = self._conn.getresponse()
                raw = r.read()
                return r.status, json.loads(raw) if raw else None
            except (http.client.HTTPException, ConnectionError):
                self._conn.close()
                if attempt:
                    raise
        raise AssertionError("unreachable")


@dataclass
class ReplayStats:
    """What a replay sent and how it was answered."""

    seconds: int = 0
    batches: int = 0
    detections: int = 0
    refused: dict[int, int] = field(default_factory=dict)
    wall_s: float = 0.0


def camera_batches(
    cameras: Sequence[Camera],
    second: Second,
    noise_m: float,
    rng: np.random.Generator,
    extent: tuple[float, float, float, float] | None = None,
) -> list[dict[str, Any]]:
    """One batch per camera for a second: the people it sees, noisy (kept inside the box of
    its field of view and the map's ``extent`` ``(x0, x1, y0, y1)``, their upper edges
    excluded as the map's are), watermark ``t + 1``."""
    t, ids, x, y = second
    out = []
    for cam in cameras:
        seen = cam.sees(x, y) if ids.size else np.zeros(0, bool)
        n = int(seen.sum())
        dx, dy = rng.normal(0.0, noise_m, (2, n)) if noise_m > 0 else np.zeros((2, n))
        lo, hi = np.min(cam.fov, axis=0), np.max(cam.fov, axis=0)
        if extent is not None:
            lo = np.maximum(lo, [extent[0], extent[2]])
            hi = np.minimum(hi, [extent[1], extent[3]])
        hi = np.nextafter(hi, lo)
        px = np.clip(x[seen] + dx, lo[0], hi[0])
        py = np.clip(y[seen] + dy, lo[1], hi[1])
        dets = [
            {"t": float(t), "x": float(a), "y": float(b), "track_id": int(i)}
            for i, a, b in zip(ids[seen], px, py, strict=True)
        ]
        out.append({"camera": cam.name, "until": float(t + 1), "detections": dets})
    return out


def replay(
    people: Iterator[Second],
    client: Client,
    speed: float,
    noise_m: float = 0.05,
    seed: int = 0,
    drive: bool = False,
    tasks: Sequence[Task] = (),
) -> ReplayStats:
    """Send ``people`` to the service behind ``client`` (see the module docstring)."""
    status, site = client.call("GET", "/v1/site")
    if status != 200:
        raise InputError("--url", f"GET /v1/site answered {status}: is it a heatfleet service?")
    cameras = [Camera(c["name"], tuple(map(tuple, c["fov"]))) for c in site["cameras"]]
    extent = GridSpec.from_dict(site["grid"]).extent
    rng = np.random.default_rng(seed)
    stats = ReplayStats()
    todo = sorted(tasks, key=lambda t: t.release_s)
    start = time.perf_counter()
    first: int | None = None
    for second in people:
        t = second[0]
        first = t if first is None else first
        if speed > 0:
            time.sleep(max(0.0, start + (t - first) / speed - time.perf_counter()))
        while todo and todo[0].release_s <= t:
            _send(client, stats, "/v1/tasks", [asdict(todo.pop(0))])
        for batch in camera_batches(cameras, second, noise_m, rng, extent):
            _send(client, stats, "/v1/detections", batch)
            stats.batches += 1
            stats.detections += len(batch["detections"])
        if drive:
            _drive(client, stats, t)
        stats.seconds += 1
    stats.wall_s = time.perf_counter() - start
    return stats


def _send(client: Client, stats: ReplayStats, path: str, body: Any) -> None:
    status, _ = client.call("POST", path, body)
    if status >= 400:
        stats.refused[status] = stats.refused.get(status, 0) + 1


def _drive(client: Client, stats: ReplayStats, t: int) -> None:
    """Move every robot to its command's waypoint (an ideal robot) and report the pose."""
    status, robots = client.call("GET", "/v1/robots")
    if status != 200:
        return
    for r in robots["robots"]:
        c = r["command"]
        if c is None:
            continue
        x, y = c["waypoint"]
        _send(
            client, stats, f"/v1/robots/{r['robot_id']}/pose", {"t": float(t + 1), "x": x, "y": y}
        )
