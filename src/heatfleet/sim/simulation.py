"""The crowd simulation: workers following their business processes (STAR §3.1.2–3.2).

Workers enter at the gate (arrival process of the profiles), then repeat their profile's cycle
of station types: before each cycle a coffee with the profile file's probability; for each type
the station with the shortest walking distance, or another free one when it is taken, or a place
in the FIFO queue in front of the nearest one; a work time drawn for the type. Movement is the
compiled kernel (:mod:`heatfleet.sim.kernel`): direction fields, ORCA, wall guard. Everything
random comes from one seeded generator, so a layout, profiles and seed give the same run.
The core writes no files: it calls a recorder each second and at each visit.
"""

from __future__ import annotations

from collections import Counter
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray
from scipy.spatial import cKDTree
from tqdm import tqdm

from heatfleet.errors import ConfigError
from heatfleet.sim import kernel
from heatfleet.sim.obstacles import TemporaryObstacles
from heatfleet.sim.params import SimParams
from heatfleet.sim.profiles import WorkerProfiles
from heatfleet.sim.recorders import Recorder
from heatfleet.sim.world import World

STATES = ("outside", "walking", "queuing", "working")
OUTSIDE, WALKING, QUEUING, WORKING = range(4)


@dataclass
class _Place:
    occupant: int = -1
    queue: list[int] = field(default_factory=list)


@dataclass
class RunStats:
    """Validity and behaviour metrics of a run."""

    duration_s: int
    n_workers: int
    wall_penetrations: int = 0
    max_wall_depth_m: float = 0.0
    overlap_depths: list[float] = field(default_factory=list)
    stuck_events: int = 0
    guard_cuts: int = 0
    cycles: NDArray[np.int64] | None = None
    busy_s: Counter[str] = field(default_factory=Counter)
    queue_s: Counter[str] = field(default_factory=Counter)
    speeds: list[float] = field(default_factory=list)
    temporary_placed: int = 0
    temporary_dropped: int = 0

    def summary(self, world: World) -> dict[str, Any]:
        """JSON-friendly metrics (``overlap`` depths in metres, utilisation in [0, 1])."""
        depths = np.asarray(self.overlap_depths) if self.overlap_depths else np.zeros(1)
        speeds = np.asarray(self.speeds) if self.speeds else np.zeros(1)
        per_type: dict[str, dict[str, float]] = {}
        for k in sorted({t.station_type for t in world.targets if t.kind == "station"}):
            idx = world.of_type(k)
            names = [world.targets[i].name for i in idx]
            per_type[f"type{k}"] = {
                "utilisation": sum(self.busy_s[n] for n in names) / (len(names) * self.duration_s),
                "mean_queue": sum(self.queue_s[n] for n in names) / (len(names) * self.duration_s),
            }
        cycles = self.cycles if self.cycles is not None else np.zeros(1)
        return {
            "wall_penetrations": self.wall_penetrations,
            "max_wall_depth_m": self.max_wall_depth_m,
            "overlap_p99_m": float(np.percentile(depths, 99)),
            "overlap_max_m": float(depths.max()),
            "overlap_pairs_per_frame": len(self.overlap_depths) / max(self.duration_s, 1),
            "stuck_events": self.stuck_events,
            "guard_cuts": self.guard_cuts,
            "cycles_mean": float(np.mean(cycles)),
            "cycles_min": int(np.min(cycles)),
            "speed_p10": float(np.percentile(speeds, 10)),
            "speed_p50": float(np.percentile(speeds, 50)),
            "speed_p90": float(np.percentile(speeds, 90)),
            "temporary_obstacles": self.temporary_placed,
            "temporary_dropped": self.temporary_dropped,
            "stations": per_type,
        }


def _check(world: World, profiles: WorkerProfiles, n_workers: int, params: SimParams) -> None:
    """Refuse a run that cannot work.

    Raises:
        ConfigError: for no workers, a station type or coffee machine the profiles need and the
            layout lacks, or an obstacle horizon and top speed whose walls lie beyond the
            world's wall hash.
    """
    if n_workers <= 0:
        raise ConfigError(f"n_workers must be > 0, got {n_workers}")
    missing = sorted(t for t in profiles.station_types() if not world.of_type(t))
    if missing:
        raise ConfigError(
            f"layout {world.layout.layout_id} has no working station of type(s) {missing}, "
            "which the worker profiles need"
        )
    if profiles.coffee_probability > 0 and not world.coffees:
        raise ConfigError(
            f"layout {world.layout.layout_id} has no coffee machine, but "
            f"coffee_probability is {profiles.coffee_probability}"
        )
    tho, top = params.time_horizon_obst, profiles.speed.max
    reach = kernel.obstacle_reach.py_func(tho, top, profiles.radius_m)
    if reach > world.wall_reach:
        raise ConfigError(
            f"sim.time_horizon_obst {tho:g} s at the top speed {top:g} m/s heeds walls up to "
            f"{reach:.2f} m away, but the world's wall hash holds those within "
            f"{world.wall_reach:.2f} m: lower time_horizon_obst or speed.max"
        )


class Simulation:
    """One run: a world, profiles, a number of workers and a seed."""

    def __init__(
        self,
        world: World,
        profiles: WorkerProfiles,
        n_workers: int,
        seed: int,
        params: SimParams | None = None,
    ) -> None:
        self.params = params or SimParams()
        _check(world, profiles, n_workers, self.params)
        self.world = world
        self.profiles = profiles
        self.n = n_workers
        self.rng = np.random.default_rng(seed)
        rng = self.rng
        self.kind = profiles.assign(n_workers, rng)
        sp = profiles.speed
        self.speed = np.clip(rng.normal(sp.mean, sp.sd, n_workers), sp.min, sp.max)
        self.radius = np.full(n_workers, profiles.radius_m)
        window = profiles.arrival.window_s
        if profiles.arrival.process == "uniform":
            self.arrival = np.arange(n_workers) * (window / n_workers)
        else:
            self.arrival = np.sort(rng.uniform(0, window, n_workers))
        self.pos = np.full((n_workers, 2), 1e6)
        self.vel = np.zeros((n_workers, 2))
        self.active = np.zeros(n_workers, dtype=np.bool_)
        self.mode = np.full(n_workers, kernel.MODE_HOLD, dtype=np.int64)
        self.target = np.zeros(n_workers, dtype=np.int64)
        self.goal = np.zeros((n_workers, 2))
        self.arrived = np.zeros(n_workers, dtype=np.bool_)
        self.state = np.zeros(n_workers, dtype=np.int8)
        self.cycle_pos = np.zeros(n_workers, dtype=np.int64)
        self.cycles = np.zeros(n_workers, dtype=np.int64)
        self.coffee_trip = np.zeros(n_workers, dtype=np.bool_)
        self.stepping = np.zeros(n_workers, dtype=np.bool_)  # a queue's head walking up
        self.work_end = np.zeros(n_workers)
        self.arrive_t = np.zeros(n_workers)
        self.start_t = np.zeros(n_workers)
        self.best_dist = np.full(n_workers, np.inf)
        self.best_t = np.zeros(n_workers)
        self.places = [_Place() for _ in world.targets]
        self.spawned = 0
        tho = self.params.time_horizon_obst  # the kernel's reach (its _obstacle_reach)
        reach = max(kernel.obstacle_reach.py_func(tho, float(v), float(r))
                    for v, r in zip(self.speed, self.radius, strict=True))  # fmt: skip
        self.obstacles = TemporaryObstacles(world, self.params.temporary_obstacles, seed, reach)

    # --- decisions -------------------------------------------------------------------------
    def _choose(self, w: int, candidates: list[int]) -> int:
        x, y = self.pos[w]
        dist = {k: self.world.path_distance(k, x, y) for k in candidates}
        order = sorted(candidates, key=lambda k: (dist[k], k))
        order = [k for k in order if np.isfinite(dist[k])]
        if not order:
            raise RuntimeError(f"worker {w} at ({x:.1f}, {y:.1f}) cannot reach any of {candidates}")
        free = [k for k in order if self.places[k].occupant < 0 and not self.places[k].queue]
        return free[0] if free else order[0]

    def _walk_to(self, w: int, k: int) -> None:
        self.target[w] = k
        self.goal[w] = self.world.targets[k].access
        self.mode[w] = kernel.MODE_FIELD
        self.state[w] = WALKING
        self.arrived[w] = False
        self.best_dist[w] = np.inf

    def _next(self, w: int, t: float) -> None:
        """Send a worker to what comes next in its process."""
        cycle = self.profiles.profiles[self.kind[w]].cycle
        if (
            self.cycle_pos[w] == 0
            and not self.coffee_trip[w]
            and self.world.coffees
            and self.rng.random() < self.profiles.coffee_probability
        ):
            self.coffee_trip[w] = True
            self._walk_to(w, self._choose(w, self.world.coffees))
            return
        self.coffee_trip[w] = False
        self._walk_to(w, self._choose(w, self.world.of_type(cycle[self.cycle_pos[w]])))

    def _start_work(self, w: int, t: float) -> None:
        k = int(self.target[w])
        tgt = self.world.targets[k]
        dur = (
            self.profiles.coffee_time
            if tgt.kind == "coffee"
            else self.profiles.work(tgt.station_type)
        ).draw(self.rng)
        self.places[k].occupant = w
        self.stepping[w] = False
        self.state[w] = WORKING
        self.mode[w] = kernel.MODE_HOLD
        self.goal[w] = tgt.access
        self.start_t[w] = t
        self.work_end[w] = t + dur

    def _join_queue(self, w: int, t: float) -> None:
        k = int(self.target[w])
        place = self.places[k]
        place.queue.append(w)
        self.state[w] = QUEUING
        self.mode[w] = kernel.MODE_HOLD
        self.arrive_t[w] = t
        self._place_queue(k)

    def _place_queue(self, k: int) -> None:
        slots = self.world.targets[k].slots or (self.world.targets[k].access,)
        for q, w in enumerate(self.places[k].queue):
            self.goal[w] = slots[min(q, len(slots) - 1)]

    def _finish(self, w: int, t: float, recorder: Recorder) -> None:
        k = int(self.target[w])
        tgt = self.world.targets[k]
        recorder.visit(w, tgt.name, float(self.arrive_t[w]), float(self.start_t[w]), t)
        place = self.places[k]
        place.occupant = -1
        if place.queue:  # the head of the queue takes the place
            head = place.queue.pop(0)
            place.occupant = head
            self.state[head] = WALKING
            self.mode[head] = kernel.MODE_HOLD
            self.goal[head] = tgt.access
            self.stepping[head] = True
            self.best_t[head] = t
            self._place_queue(k)
        if tgt.kind == "station":
            cycle = self.profiles.profiles[self.kind[w]].cycle
            self.cycle_pos[w] += 1
            if self.cycle_pos[w] == len(cycle):
                self.cycle_pos[w] = 0
                self.cycles[w] += 1
        self._next(w, t)

    # --- the run ---------------------------------------------------------------------------
    def _spawn(self, t: float) -> None:
        g = self.world.gate
        r = self.profiles.radius_m
        while self.spawned < self.n and self.arrival[self.spawned] <= t:
            w = self.spawned
            placed = False
            for _ in range(20):
                lx = self.rng.uniform(-g.scale[0] / 2 + r, g.scale[0] / 2 - r)
                ly = (
                    self.rng.uniform(-g.scale[1] / 2 + r, g.scale[1] / 2 - r)
                    if g.scale[1] > 2 * r
                    else 0.0
                )
                a = np.radians(g.yaw)
                x = g.pos[0] + lx * np.cos(a) - ly * np.sin(a)
                y = g.pos[1] + lx * np.sin(a) + ly * np.cos(a)
                others = self.pos[self.active]
                if (
                    others.size
                    and np.min(np.hypot(others[:, 0] - x, others[:, 1] - y)) < 2 * r + 0.05
                ):
                    continue
                if self._clearance(np.array([[x, y]]))[0] < r:
                    continue
                placed = True
                break
            if not placed:
                return  # the gate is crowded: try again next second
            self.pos[w] = (x, y)
            self.active[w] = True
            self.spawned += 1
            self._next(w, t)

    def _clearance(self, pts: NDArray[np.float64]) -> NDArray[np.float64]:
        """Clearances ``[P]`` of points ``[P, 2]``, exact below a body's radius (the guard's
        hash, with the temporary obstacles' edges)."""
        walls = self.obstacles.guard
        return kernel.clearances(np.ascontiguousarray(pts, dtype=np.float64), walls)

    def run(self, duration_s: int, recorder: Recorder, progress: bool = False) -> RunStats:
        """Simulate ``duration_s`` seconds, calling ``recorder`` each second (frame at the
        start of the second, after the arrivals and the temporary obstacles' changes) and at
        every visit; the obstacles that stood are :meth:`TemporaryObstacles.placed` after."""
        p = self.params
        wd, obst = self.world, self.obstacles
        stats = RunStats(duration_s, self.n)
        crowd = kernel.Crowd(
            self.pos,
            self.vel,
            self.active,
            self.mode,
            self.target,
            self.goal,
            self.speed,
            self.radius,
            self.arrived,
        )
        params = kernel.StepParams(
            float(p.dt),
            round(1 / p.dt),
            float(p.neighbor_dist),
            int(p.max_neighbors),
            float(p.time_horizon),
            float(p.time_horizon_obst),
            float(p.arrive_tol),
            float(p.direct_dist),
        )
        for t in tqdm(
            range(duration_s), desc="simulate", unit="s", disable=not progress, leave=False
        ):
            self._spawn(t)
            obst.update(t, self.pos, self.active)
            recorder.frame(t, self.pos, self.active, self.state)
            self._check(t, stats)
            stats.guard_cuts += kernel.step(
                crowd, wd.directions, obst.walls, obst.guard, params, obst.detours
            )
            self._events(t + 1.0, recorder, stats)
        stats.cycles = self.cycles.copy()
        stats.temporary_placed = len(obst.placed(duration_s))
        stats.temporary_dropped = obst.dropped
        return stats

    def _events(self, t: float, recorder: Recorder, stats: RunStats) -> None:
        p = self.params
        dist = np.hypot(*(self.goal - self.pos).T)
        walking = self.active & (self.state == WALKING)
        # progress watch of the walkers, vectorised (inf right next to walls: no verdict)
        idx = np.flatnonzero(walking & ~self.stepping)
        nav = self.world.nav
        d = kernel.field_values(
            self.world.fields, self.target, self.pos, idx, nav.x0, nav.y0, nav.cell
        )
        ok = np.isfinite(d)
        better = ok & (d < self.best_dist[idx] - 0.5)
        self.best_dist[idx[better]] = d[better]
        self.best_t[idx[better]] = t
        late = ok & ~better & (t - self.best_t[idx] > p.stuck_after_s)
        stats.stuck_events += int(late.sum())
        self.best_t[idx[late]] = t
        # decisions, only for the workers something can happen to
        near = walking & (
            self.arrived | self.stepping | (dist < max(p.queue_join_dist, p.step_up_dist))
        )
        due = self.active & (self.state == WORKING) & (self.work_end <= t)
        for w in np.flatnonzero(near | due).tolist():
            k = int(self.target[w])
            place = self.places[k]
            if self.state[w] == WORKING:
                self._finish(w, t, recorder)
            elif place.occupant == w:  # the queue's head stepping up (crowds may block the spot)
                if dist[w] < p.step_up_dist or t - self.best_t[w] > 15:
                    self._start_work(w, t)
            else:
                busy = place.occupant >= 0 or bool(place.queue)
                if busy and (dist[w] < p.queue_join_dist or self.arrived[w]):
                    self._join_queue(w, t)
                elif self.arrived[w]:
                    self.arrive_t[w] = t
                    self._start_work(w, t)
        for k, place in enumerate(self.places):
            name = self.world.targets[k].name
            if place.occupant >= 0 and self.state[place.occupant] == WORKING:
                stats.busy_s[name] += 1
            stats.queue_s[name] += len(place.queue)

    def _check(self, t: int, stats: RunStats) -> None:
        idx = np.flatnonzero(self.active)
        if idx.size == 0:
            return
        pts = self.pos[idx]
        clear = self._clearance(pts)
        depth = self.radius[idx] - clear
        bad = depth > 1e-6
        stats.wall_penetrations += int(bad.sum())
        if bad.any():
            stats.max_wall_depth_m = max(stats.max_wall_depth_m, float(depth.max()))
        if idx.size > 1:
            pairs = cKDTree(pts).query_pairs(2 * self.profiles.radius_m, output_type="ndarray")
            if len(pairs):
                d = np.hypot(*(pts[pairs[:, 0]] - pts[pairs[:, 1]]).T)
                stats.overlap_depths.extend((2 * self.profiles.radius_m - d).tolist())
        walking = idx[self.state[idx] == WALKING]
        stats.speeds.extend(np.hypot(*self.vel[walking].T).tolist())
