"""One heatmap frame per second from the detections of several cameras (STAR §2).

Each camera sends batches of detections with the time up to which it has reported (its
*watermark*). The frame of second ``s`` holds the people at the start of that second:

- **per camera**, its detections with ``s <= t < s + 1``: of a tracked person the earliest one,
  of untracked detections those at the camera's earliest time in the second (one video frame);
  detections below ``min_confidence`` are left out;
- **across cameras**, detections of different cameras closer than ``merge_m`` are one person
  (matched greedily by distance, at most one detection of each camera per person), placed at
  the mean of its detections;
- counted like a simulated worker: a disk of ``human_radius_m`` in every cell it overlaps;
- cells whose centre no *live* camera sees, and that hold no count, are **unobserved**.

The frame closes when every camera's watermark has passed ``s + 1``, or when the newest
watermark is ``camera_timeout_s`` past it: the cameras that have not reported by then are down
for that second (their cells unobserved unless another camera sees them). Frames close in
order and without gaps (a second without detections is an empty frame).
"""

from __future__ import annotations

import math
from collections import defaultdict
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from heatfleet.grid import GridSpec, disk_cells
from heatfleet.serve.cameras import Camera, coverage


@dataclass(frozen=True)
class AssemblyRule:
    """How detections become frames (``serve.assembly``; see the module docstring)."""

    merge_m: float = 0.5
    min_confidence: float = 0.0
    camera_timeout_s: float = 3.0
    human_radius_m: float = 0.3


@dataclass(frozen=True)
class Detections:
    """A batch of one camera's detections: arrays ``[N]`` of times (s), positions (m), track
    ids (-1: untracked) and confidences (1 when not given)."""

    t: NDArray[np.float64]
    x: NDArray[np.float64]
    y: NDArray[np.float64]
    track: NDArray[np.int64]
    confidence: NDArray[np.float64]


@dataclass(frozen=True)
class LiveFrame:
    """One assembled second.

    Attributes:
        t: the second.
        counts: ``[ny, nx]`` uint16 people per cell.
        unobserved: ``[ny, nx]`` cells no live camera saw (and holding no count).
        people: ``[M, 2]`` the merged people's positions.
        cameras_down: cameras that had not reported when the frame closed.
    """

    t: int
    counts: NDArray[np.uint16]
    unobserved: NDArray[np.bool_]
    people: NDArray[np.float64]
    cameras_down: tuple[str, ...]


class FrameAssembler:
    """Collects the cameras' detections and closes frames in order (module docstring).

    Args:
        grid: the heatmap grid.
        cameras: the cameras (names unique).
        rule: the assembly rule.
        start_s: the first second to assemble (None: the second of the first detection
            received, or of a first batch without any the second its watermark is in, ``ceil(until)
            - 1``; a restarted service passes the second after its last frame).
    """

    def __init__(
        self,
        grid: GridSpec,
        cameras: Sequence[Camera],
        rule: AssemblyRule,
        start_s: int | None = None,
    ) -> None:
        self.grid, self.rule = grid, rule
        self.names = [c.name for c in cameras]
        self._seen = coverage(grid, cameras)
        self._index = {n: k for k, n in enumerate(self.names)}
        self.open_s = start_s
        self.watermark: dict[str, float] = {}
        self._buf: dict[str, dict[int, list[Detections]]] = {
            n: defaultdict(list) for n in self.names
        }

    def add(self, camera: str, det: Detections, until: float) -> None:
        """Take a batch of ``camera``'s detections; it has reported everything before ``until``.

        Raises:
            KeyError: an unknown camera.
            ValueError: a detection in a second already closed.
        """
        if camera not in self._index:
            raise KeyError(camera)
        if self.open_s is None:  # the first second: the first detection's, or the watermark's
            self.open_s = math.floor(det.t.min()) if det.t.size else math.ceil(until) - 1
        secs = np.floor(det.t).astype(np.int64)
        if secs.size and int(secs.min()) < self.open_s:
            raise ValueError(f"second {int(secs.min())} is already closed (open: {self.open_s})")
        buf = self._buf[camera]
        for s in np.unique(secs):
            m = secs == s
            buf[int(s)].append(
                Detections(det.t[m], det.x[m], det.y[m], det.track[m], det.confidence[m])
            )
        self.watermark[camera] = max(self.watermark.get(camera, -math.inf), until)

    def close_ready(self) -> list[LiveFrame]:
        """The frames that can close now, in order (see the module docstring)."""
        out: list[LiveFrame] = []
        if self.open_s is None or not self.watermark:
            return out
        newest = max(self.watermark.values())
        while True:
            s = self.open_s
            live = [n for n in self.names if self.watermark.get(n, -math.inf) >= s + 1]
            if len(live) < len(self.names) and newest < s + 1 + self.rule.camera_timeout_s:
                return out
            if not live:
                return out
            out.append(self._frame(s, live))
            self.open_s = s + 1

    def _frame(self, s: int, live: Sequence[str]) -> LiveFrame:
        """Assemble second ``s`` from the live cameras' snapshots; drop its buffers."""
        snaps = [(self._index[n], _snapshot(self._buf[n].pop(s, []), self.rule)) for n in live]
        for n in self.names:  # a down camera's late detections of s are dropped with it
            self._buf[n].pop(s, None)
        people = _merge(snaps, self.rule.merge_m)
        counts = np.zeros(self.grid.n_cells, dtype=np.int64)
        if len(people):
            _, cells = disk_cells(self.grid, people[:, 0], people[:, 1], self.rule.human_radius_m)
            counts += np.bincount(cells, minlength=self.grid.n_cells)
        dense = np.minimum(counts, np.iinfo(np.uint16).max).astype(np.uint16)
        dense = dense.reshape(self.grid.shape)
        seen = self._seen[[self._index[n] for n in live]].any(axis=0)
        down = tuple(n for n in self.names if n not in live)
        return LiveFrame(s, dense, ~seen & (dense == 0), people, down)


def _snapshot(batches: Sequence[Detections], rule: AssemblyRule) -> NDArray[np.float64]:
    """``[K, 2]`` one camera's people at the start of a second (see the module docstring)."""
    if not batches:
        return np.zeros((0, 2))
    t = np.concatenate([b.t for b in batches])
    x = np.concatenate([b.x for b in batches])
    y = np.concatenate([b.y for b in batches])
    track = np.concatenate([b.track for b in batches])
    ok = np.concatenate([b.confidence for b in batches]) >= rule.min_confidence
    t, x, y, track = t[ok], x[ok], y[ok], track[ok]
    keep = np.zeros(t.size, dtype=bool)
    tracked = np.flatnonzero(track >= 0)
    if tracked.size:
        order = tracked[np.lexsort((t[tracked], track[tracked]))]
        first = np.r_[True, track[order][1:] != track[order][:-1]]
        keep[order[first]] = True
    untracked = track < 0
    if untracked.any():
        keep |= untracked & (t <= t[untracked].min() + 1e-6)
    return np.column_stack((x[keep], y[keep]))


def _merge(snaps: Sequence[tuple[int, NDArray[np.float64]]], merge_m: float) -> NDArray[np.float64]:
    """``[M, 2]`` people from per-camera points: a camera's point joins the nearest person
    within ``merge_m`` that no point of the same camera joined yet (greedy by distance), or
    starts a new one; each person at the mean of its points."""
    sums: list[NDArray[np.float64]] = []
    members: list[set[int]] = []
    for cam, pts in snaps:
        if not len(pts):
            continue
        if not sums:
            sums = [p.copy() for p in pts]
            members = [{cam} for _ in pts]
            continue
        centres = np.array([s / len(m) for s, m in zip(sums, members, strict=True)])
        d = np.hypot(pts[:, None, 0] - centres[None, :, 0], pts[:, None, 1] - centres[None, :, 1])
        d[:, [cam in m for m in members]] = np.inf
        taken_p: set[int] = set()
        taken_q: set[int] = set()
        for flat in np.argsort(d, axis=None, kind="stable"):
            p, q = divmod(int(flat), d.shape[1])
            if d[p, q] > merge_m:
                break
            if p in taken_p or q in taken_q:
                continue
            taken_p.add(p)
            taken_q.add(q)
            sums[q] = sums[q] + pts[p]
            members[q].add(cam)
        for p in range(len(pts)):
            if p not in taken_p:
                sums.append(pts[p].copy())
                members.append({cam})
    if not sums:
        return np.zeros((0, 2))
    return np.array([s / len(m) for s, m in zip(sums, members, strict=True)])
