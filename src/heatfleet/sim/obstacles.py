"""Temporary obstacles in the simulation: carts or pallets left in aisles for a while.

Arrivals are a Poisson process of ``rate_per_h`` drawn from a generator of their own (seeded
from the run's seed), so the workers' draws do not depend on them. An arriving obstacle takes a
spot drawn from the layout's *candidate spots*: navigation-grid cell centres inside the outer
walls whose distance to the nearest wall or station is at least the obstacle's half diagonal
plus ``passage_m`` (free floor all around it: it never closes a way) and at most ``aisle_band_m``
more (an aisle, not the middle of an open hall), ``keep_clear_m`` away from access points and
the gate, leaving a worker room at every queue slot (a pallet beside a queue squeezed its
workers together). A drawn spot
is refused while a worker or another obstacle stands too close; after :data:`PLACE_TRIES`
refusals the arrival is dropped (counted).

While it stands an obstacle is a box of wall segments for ORCA and the wall guard (merged into
the world's wall hash, its segments first in every cell) and a detour disk for the walkers'
preferred headings (:func:`heatfleet.sim.kernel.step`): the direction fields stay those of the
empty layout.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from heatfleet.grid import box_corners
from heatfleet.lattice import sample
from heatfleet.sim import kernel
from heatfleet.sim.params import TemporaryObstacleParams
from heatfleet.sim.world import (
    GUARD_REACH_M,
    ORCA_SLACK_M,
    World,
    box_segments,
    hash_grid,
    hash_segments,
    orca_hash,
    wall_hash,
)

PLACE_TRIES = 30
"""Spots drawn for one arrival before it is dropped."""
DETOUR_MARGIN_M = 0.1
"""A detour disk is the obstacle's circumscribed circle grown by a body radius and this."""
SEED_SALT = 0x7E3B
"""Mixed into the run's seed for the obstacles' own generator."""


@dataclass(frozen=True)
class PlacedObstacle:
    """One obstacle as it stood: a box ``length × width`` at ``(x, y)`` turned by ``yaw_deg``,
    from second ``t_from`` up to (not including) ``t_to``."""

    name: str
    kind: str
    x: float
    y: float
    length: float
    width: float
    yaw_deg: float
    t_from: int
    t_to: int

    def corners(self) -> NDArray[np.float64]:
        """The footprint's corners ``[4, 2]``, counter-clockwise."""
        return box_corners(self.x, self.y, self.length, self.width, self.yaw_deg)


def candidate_spots(world: World, p: TemporaryObstacleParams) -> NDArray[np.float64]:
    """Where an obstacle of ``p`` may stand on ``world``: ``[M, 2]`` points (see the module
    docstring), in navigation-grid order."""
    half = 0.5 * math.hypot(*p.size_m)
    xs, ys = world.nav.cell_centers()
    pts = np.stack([xs.ravel(), ys.ravel()], axis=1)
    walls = [o.corners() for o in world.layout.objects if o.kind == "wall"]
    if walls:
        lo = np.min([c.min(axis=0) for c in walls], axis=0) + half
        hi = np.max([c.max(axis=0) for c in walls], axis=0) - half
        pts = pts[np.all((pts >= lo) & (pts <= hi), axis=1)]
    need = half + p.passage_m
    w = world.walls  # hashed again, exact up to the band's far edge whatever ORCA's reach
    hashed = wall_hash(w.seg, hash_grid(w), need + p.aisle_band_m)
    clear = kernel.clearances(np.ascontiguousarray(pts), hashed)
    pts = pts[(clear >= need) & (clear <= need + p.aisle_band_m)]
    body = half + world.radius + DETOUR_MARGIN_M
    for points, room in (
        ([t.access for t in world.targets], half + p.keep_clear_m),
        ([q for t in world.targets for q in t.slots], body),
    ):
        if points and len(pts):
            q = np.asarray(points)
            d = np.hypot(pts[:, None, 0] - q[None, :, 0], pts[:, None, 1] - q[None, :, 1])
            pts = pts[d.min(axis=1) >= room]
    gate = world.gate
    gate_r = 0.5 * math.hypot(gate.scale[0], gate.scale[1])
    gate_d = np.hypot(pts[:, 0] - gate.pos[0], pts[:, 1] - gate.pos[1])
    pts = pts[gate_d >= gate_r + half + p.keep_clear_m]
    # reachable floor only: a target's field is finite there (all four corners of a spot this
    # far from every wall are free, so the bilinear value is finite exactly when reachable)
    return pts[np.isfinite(sample(world.fields[0], world.nav, pts[:, 0], pts[:, 1]))]


class TemporaryObstacles:
    """The obstacles of one run: arrivals, spots, removals, and the wall hash and detour disks
    the kernel steps with (:meth:`update` once a second)."""

    def __init__(
        self, world: World, params: TemporaryObstacleParams, seed: int, reach: float
    ) -> None:
        """``reach``: the farthest wall the run's agents heed (ORCA's hash, :func:`orca_hash`)."""
        self.world, self.p = world, params
        self.reach = reach + ORCA_SLACK_M
        self.base = orca_hash(world, self.reach)
        self.rng = np.random.default_rng([SEED_SALT, seed])
        self.spots = candidate_spots(world, params) if params.rate_per_h > 0 else np.zeros((0, 2))
        self.half = 0.5 * math.hypot(*params.size_m)
        self.standing: list[PlacedObstacle] = []
        self.done: list[PlacedObstacle] = []
        self.dropped = 0
        self.walls, self.guard = self.base, world.guard
        self.detours = np.zeros((0, 3))
        self._next_t = self._gap()

    def _gap(self) -> float:
        """Seconds to the next arrival (inf when none come)."""
        if self.p.rate_per_h <= 0 or not len(self.spots):
            return math.inf
        return float(self.rng.exponential(3600.0 / self.p.rate_per_h))

    def update(self, t: int, pos: NDArray[np.float64], active: NDArray[np.bool_]) -> bool:
        """Second ``t``: remove the obstacles whose time is up, place the arrivals due (away
        from the workers at ``pos[active]``); returns whether anything changed."""
        gone = [o for o in self.standing if o.t_to <= t]
        self.standing = [o for o in self.standing if o.t_to > t]
        self.done.extend(gone)
        changed = bool(gone)
        while self._next_t <= t:
            self._next_t += self._gap()
            changed |= self._arrive(t, pos[active])
        if changed:
            self._rebuild()
        return changed

    def _arrive(self, t: int, workers: NDArray[np.float64]) -> bool:
        p = self.p
        if len(self.standing) >= p.max_standing:
            self.dropped += 1
            return False
        lo, hi = p.dwell_s
        dwell = int(self.rng.integers(lo, hi + 1))
        yaw = 90.0 * int(self.rng.integers(2))
        for _ in range(PLACE_TRIES):
            x, y = self.spots[int(self.rng.integers(len(self.spots)))]
            if self._free(float(x), float(y), workers):
                k = len(self.done) + len(self.standing)
                name = f"{p.kind}{k}"
                length, width = p.size_m
                o = PlacedObstacle(
                    name, p.kind, float(x), float(y), length, width, yaw, t, t + dwell
                )
                self.standing.append(o)
                return True
        self.dropped += 1
        return False

    def _free(self, x: float, y: float, workers: NDArray[np.float64]) -> bool:
        """No worker within the footprint's reach and the passage kept to the other obstacles."""
        near_worker = self.half + self.world.radius + DETOUR_MARGIN_M
        if len(workers) and np.min(np.hypot(workers[:, 0] - x, workers[:, 1] - y)) < near_worker:
            return False
        apart = 2 * self.half + self.p.passage_m
        return all(math.hypot(o.x - x, o.y - y) >= apart for o in self.standing)

    def _rebuild(self) -> None:
        """The wall hashes (ORCA's and the guard's) with the standing obstacles' segments
        (first in every cell) and their detour disks."""
        w = self.world
        r = self.half + w.radius + DETOUR_MARGIN_M
        self.detours = np.array([(o.x, o.y, r) for o in self.standing], dtype=np.float64).reshape(
            -1, 3
        )
        if not self.standing:
            self.walls, self.guard = self.base, w.guard
            return
        extra = np.asarray(
            [s for o in self.standing for s in box_segments(o.corners())], dtype=np.float64
        )
        self.walls = merged_hash(self.base, extra, self.reach)
        self.guard = merged_hash(w.guard, extra, GUARD_REACH_M)

    def placed(self, duration_s: int) -> list[PlacedObstacle]:
        """Every obstacle of a run of ``duration_s`` seconds, in order of arrival; the ones
        still standing end with the run."""
        ended = [o if o.t_to <= duration_s else _until(o, duration_s) for o in self.standing]
        return sorted([*self.done, *ended], key=lambda o: (o.t_from, o.name))


def merged_hash(base: kernel.WallHash, extra: NDArray[np.float64], reach: float) -> kernel.WallHash:
    """``base`` with the segments ``extra`` ``[E, 4]`` hashed on its cells within ``reach``,
    first in every cell (the static ones after, in their order)."""
    start, idx = hash_segments(extra, hash_grid(base), reach)
    extra_cells = np.repeat(np.arange(start.size - 1), np.diff(start))
    static_cells = np.repeat(np.arange(start.size - 1), np.diff(base.start))
    cells = np.concatenate([extra_cells, static_cells])
    segs = np.concatenate([idx + len(base.seg), base.idx])
    order = np.argsort(cells, kind="stable")
    offsets = np.zeros(start.size, dtype=np.int64)
    offsets[1:] = np.cumsum(np.bincount(cells, minlength=start.size - 1))
    return base._replace(seg=np.concatenate([base.seg, extra]), start=offsets, idx=segs[order])


def _until(o: PlacedObstacle, t_to: int) -> PlacedObstacle:
    return PlacedObstacle(o.name, o.kind, o.x, o.y, o.length, o.width, o.yaw_deg, o.t_from, t_to)
