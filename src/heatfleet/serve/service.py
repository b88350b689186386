"""The live service's state: checks messages, queues detection batches, and runs the loop.

Detection batches are checked when they arrive (the camera is known, every value finite, every
position on the map, every time neither in a second already closed nor more than
``max_ahead_s`` past the open one) and queued; one worker thread takes them in order,
assembles frames (:mod:`heatfleet.serve.assembly`) and runs each closed second through the
recorder, the loop and the fleet. The queue holds at most ``limits.queue_max`` batches: a
burst beyond it drops the oldest waiting batch (counted in ``dropped_batches``), so memory stays
bounded whatever the cameras send. Everything the HTTP layer reads is taken under one lock.
"""

from __future__ import annotations

import logging
import math
import threading
import time
from collections import Counter, deque
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from heatfleet.config import HeatfleetConfig
from heatfleet.followers import AGENT
from heatfleet.serve.assembly import AssemblyRule, Detections, FrameAssembler, LiveFrame
from heatfleet.serve.fleet import LiveFleet, LiveRobot
from heatfleet.serve.loop import LiveLoop
from heatfleet.serve.record import FrameRecorder
from heatfleet.serve.site import Site, load_site
from heatfleet.workspace import Workspace

logger = logging.getLogger(__name__)

CYCLES_KEPT = 1000
"""Cycle times kept for the status's percentiles."""


class Rejected(ValueError):
    """A message the service refuses: ``status`` the HTTP code, the message the reason."""

    def __init__(self, status: int, reason: str, kind: str) -> None:
        super().__init__(reason)
        self.status, self.kind = status, kind


@dataclass(frozen=True)
class Batch:
    """One camera's checked detections and its watermark."""

    camera: str
    detections: Detections
    until: float


class LiveService:
    """One factory's live loop (see the module docstring).

    Args:
        cfg: the configuration (``serve``, ``fleet``, ``rl.env`` for the robots' motion).
        root: the folder ``paths`` are relative to.
        site: the site, when already loaded (default: :func:`load_site`).
    """

    def __init__(self, cfg: HeatfleetConfig, root: Path, site: Site | None = None) -> None:
        s = cfg.serve
        self.cfg, self.site = cfg, site or load_site(cfg, root)
        grid = self.site.layout.grid
        a = s.assembly
        rule = AssemblyRule(a.merge_m, a.min_confidence, a.camera_timeout_s, a.human_radius_m)
        self.recorder = (
            FrameRecorder(
                root / s.record_dir, grid, self.site.layout.key, s.segment_s, a.human_radius_m
            )
            if s.record_dir
            else None
        )
        start = (
            self.recorder.last_t + 1 if self.recorder and self.recorder.last_t is not None else None
        )
        self.assembler = FrameAssembler(grid, self.site.cameras, rule, start)
        env = cfg.rl.env
        self.loop = LiveLoop(
            self.site, s.occupied_cost, s.horizon_s, env.speed_mps, s.follower, s.threads, s.replan
        )
        robots = {
            f"amr{k + 1}": LiveRobot(f"amr{k + 1}", x, y, cfg.fleet.robots.battery_s)
            for k, (x, y) in enumerate(self.site.bays)
        }
        agent = None
        if s.follower == AGENT:
            from heatfleet.serve.agent import LiveAgent  # torch and SB3 only when it drives

            f = self.site.forecaster
            policy = Workspace.of(cfg, root).rl_policy
            agent = LiveAgent(self.site.layout, policy, f.p if f is not None else None, env)
        self.fleet = LiveFleet(
            self.loop, robots, env.speed_mps, env.substep_m, env.goal_radius_m, agent
        )
        self.counts: Counter[str] = Counter()
        self.cycle_ms: deque[float] = deque(maxlen=CYCLES_KEPT)
        self.lock = threading.Lock()
        self._queue: deque[Batch] = deque()
        self._wake = threading.Condition()
        self._stop = False
        self._busy = False
        self._worker = threading.Thread(target=self._run, name="heatfleet-loop", daemon=True)

    # -- lifecycle --------------------------------------------------------------------------
    def start(self) -> None:
        """Start the worker thread."""
        self._worker.start()

    def stop(self) -> None:
        """Finish the queued batches, stop the worker, write the frames buffered."""
        with self._wake:
            self._stop = True
            self._wake.notify()
        if self._worker.is_alive():
            self._worker.join()
        with self.lock:
            if self.recorder is not None:
                self.recorder.flush()

    # -- ingest -----------------------------------------------------------------------------
    def check(
        self, camera: str, rows: list[tuple[float, float, float, int, float]], until: float | None
    ) -> Batch:
        """A batch from rows ``(t, x, y, track_id (-1: none), confidence)``, checked.

        Raises:
            Rejected: 404 an unknown camera; 413 over ``limits.batch_max``; 422 a non-finite
                value or a position off the map; 409 a second already closed; 422 a time
                too far ahead.
        """
        lim, asm = self.cfg.serve.limits, self.cfg.serve.assembly
        if camera not in self.assembler.names:
            raise Rejected(
                404,
                f"unknown camera {camera!r} (cameras: {', '.join(self.assembler.names)})",
                "camera",
            )
        if len(rows) > lim.batch_max:
            raise Rejected(413, f"{len(rows)} detections, at most {lim.batch_max} a batch", "size")
        arr = np.array(rows, dtype=np.float64).reshape(-1, 5)
        if not np.isfinite(arr).all() or (until is not None and not math.isfinite(until)):
            raise Rejected(422, "a value is NaN or infinite", "value")
        t, x, y = arr[:, 0], arr[:, 1], arr[:, 2]
        g = self.site.layout.grid
        off = (x < g.x0) | (x >= g.x1) | (y < g.y0) | (y >= g.y1)
        if off.any():
            k = int(np.argmax(off))
            raise Rejected(
                422, f"detection {k} at ({x[k]}, {y[k]}) is off the map {g.extent}", "position"
            )
        end = float(until) if until is not None else (float(t.max()) if t.size else math.nan)
        if math.isnan(end):
            raise Rejected(422, "an empty batch needs 'until' (the time it reports up to)", "value")
        if t.size and end < float(t.max()):
            raise Rejected(422, f"until {end} is before its detection at t={t.max()}", "value")
        with self.lock:
            open_s = self.assembler.open_s
        lo = float(t.min()) if t.size else end
        if open_s is not None and lo < open_s:
            raise Rejected(409, f"t={lo} is in a second already closed (open: {open_s})", "late")
        if open_s is not None and end > open_s + asm.max_ahead_s:
            raise Rejected(
                422,
                f"t={end} is more than {asm.max_ahead_s} s past the open second {open_s}",
                "ahead",
            )
        det = Detections(t, x, y, arr[:, 3].astype(np.int64), arr[:, 4])
        return Batch(camera, det, end)

    def submit(self, batch: Batch) -> int:
        """Queue a checked batch (dropping the oldest waiting one when full); the queue's length."""
        with self._wake:
            if len(self._queue) >= self.cfg.serve.limits.queue_max:
                self._queue.popleft()
                self.counts["dropped_batches"] += 1
            self._queue.append(batch)
            self.counts["batches"] += 1
            self.counts["detections"] += int(batch.detections.t.size)
            self._wake.notify()
            return len(self._queue)

    def idle(self) -> bool:
        """Whether every queued batch has been processed."""
        with self._wake:
            return not self._queue and not self._busy

    # -- the loop ---------------------------------------------------------------------------
    def _run(self) -> None:
        while True:
            with self._wake:
                while not self._queue and not self._stop:
                    self._wake.wait()
                if not self._queue:
                    return
                batch = self._queue.popleft()
                self._busy = True
            try:
                self._take(batch)
            except Exception:  # the loop must survive one bad second; it is logged and counted
                logger.exception("live loop: batch from %s failed", batch.camera)
                self.counts["loop_errors"] += 1
            finally:
                with self._wake:
                    self._busy = False

    def _take(self, batch: Batch) -> None:
        with self.lock:
            try:
                self.assembler.add(batch.camera, batch.detections, batch.until)
            except ValueError:  # a second closed while the batch waited
                self.counts["rejected_late"] += 1
                return
            for frame in self.assembler.close_ready():
                self._cycle(frame)

    def _cycle(self, frame: LiveFrame) -> None:
        t0 = time.perf_counter()
        if self.recorder is not None:
            self.recorder.add(frame)
        self.loop.step(frame)
        self.fleet.step(frame.t)
        self.counts["frames"] += 1
        self.cycle_ms.append(1000 * (time.perf_counter() - t0))

    def status(self) -> dict[str, Any]:
        """Counters, clock, queue (the batches waiting and the one being taken) and cycle
        times (ms)."""
        with self.lock:
            ms = np.array(self.cycle_ms) if self.cycle_ms else np.zeros(1)
            return {
                "open_second": self.assembler.open_s,
                "last_frame": self.loop.t,
                "queue": len(self._queue) + int(self._busy),  # the batch being taken counts
                "counts": dict(self.counts),
                "cameras_down": list(self.loop.frame.cameras_down) if self.loop.frame else [],
                "cycle_ms": {
                    "p50": float(np.percentile(ms, 50)),
                    "p99": float(np.percentile(ms, 99)),
                },
                "recorded_segments": self.recorder.written if self.recorder else 0,
                "last_recorded": self.recorder.last_t if self.recorder else None,
            }
