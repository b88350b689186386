"""One second of the live loop: frame → forecast → cost map → fields → robot commands.

Rules for cells no camera saw (``LiveFrame.unobserved``): the forecaster reads them as empty
(it was trained on fully observed heatmaps and has no "unknown" input), and wherever the
latest frame is unobserved the expected occupancy, now and at every horizon, is the
layout's **prior** (the average occupancy of its planning runs) instead of the frame's count
or the forecaster's belief. So a blind spot is priced as an average second there, never as
an empty one.

The **live cost map** is the cost-map prior plus, per cell, the worker cost
(:func:`heatfleet.planning.costmap.worker_cost`) of the largest expected occupancy over now and
the horizons ``1 … horizon_s`` (the most pessimistic). The fields to every station group are
Field D* fields on it. Each robot plans on its own cost, by the follower's rule
(:meth:`LiveLoop.robot_cost`; for (e) and the agent's plans
:func:`heatfleet.rl.baselines.by_arrival`: a cell is priced by the forecast of the second the
robot reaches it), see :mod:`heatfleet.serve.fleet`.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from heatfleet.followers import COSTMAP, REPLAN, REPLAN_LEARNED, SHORTEST, Follower, ReplanMode
from heatfleet.grid import GridSpec
from heatfleet.lattice import sample
from heatfleet.planning.costmap import group_fields, worker_cost
from heatfleet.planning.fields import distance_fields, nodes_around
from heatfleet.planning.goals import point_goal
from heatfleet.planning.paths import extract_path
from heatfleet.planning.repair import Replanner
from heatfleet.rl.baselines import arrival_seconds, by_arrival
from heatfleet.rl.scenario import Point
from heatfleet.serve.assembly import LiveFrame
from heatfleet.serve.site import Site

STATIC: dict[Follower, str] = {SHORTEST: "obstacles", COSTMAP: "costmap"}
"""The followers whose fields do not change with the workers, and the layout's field kind."""


@dataclass(frozen=True)
class Expected:
    """The expected occupancy the second's planning reads.

    Attributes:
        horizons: ``[H]`` seconds ahead of each forecast layer (1 … horizon_s; empty without a
            forecaster).
        occupancy: ``[H + 1, ny, nx]`` now, then at each horizon (unobserved cells: the prior).
        costs: ``[H + 1, ny, nx]`` their worker costs.
    """

    horizons: NDArray[np.int64]
    occupancy: NDArray[np.float64]
    costs: NDArray[np.float64]


@dataclass(frozen=True)
class Plan:
    """A path on the live cost map: waypoints ``[K, 2]``, length (m), expected exposure
    (worker-seconds in the robot's cell along it, by arrival time) and arrival (s)."""

    waypoints: NDArray[np.float64]
    length_m: float
    expected_exposure: float
    duration_s: float


class LiveLoop:
    """The per-second computation of one site (see the module docstring).

    Args:
        site: the factory.
        occupied_cost: cost per expected worker in a cell.
        horizon_s: the furthest forecast horizon planning reads.
        speed_mps: the robots' speed (arrival times).
        follower: how robots plan (:data:`heatfleet.followers.LIVE`; see :meth:`robot_cost`;
            the agent decides second by second, a plan for it is baseline (e)'s).
        threads: the threads a second's distance fields are solved on.
        replan: how a replanning robot's field is found every second
            (:class:`~heatfleet.planning.repair.Replanner`).
    """

    def __init__(
        self,
        site: Site,
        occupied_cost: float,
        horizon_s: int,
        speed_mps: float,
        follower: Follower = REPLAN_LEARNED,
        threads: int = 1,
        replan: ReplanMode = "recompute",
    ):
        self.site, self.follower = site, follower
        self.replanner = Replanner(replan, site.layout.grid.cell)
        self.occupied_cost, self.speed, self.threads = occupied_cost, speed_mps, threads
        f = site.forecaster
        h = min(horizon_s, f.p) if f is not None else 0
        self.horizons = np.arange(1, h + 1, dtype=np.int64)
        self.history: deque[NDArray[np.uint16]] = deque(maxlen=f.q if f is not None else 1)
        self.t: int | None = None
        self.frame: LiveFrame | None = None
        self.beliefs: NDArray[np.float32] | None = None
        """``[P, ny, nx]`` the latest forecast (unobserved rule applied); None before one."""
        self.expected: Expected | None = None
        self.cost: NDArray[np.float64] = site.layout.cost
        self.fields: NDArray[np.float64] | None = None
        self._stations = set(site.layout.access.values())
        self._static: dict[tuple[str, Point], NDArray[np.float64]] = {}
        """Fields of the static followers to station access points (a bounded set)."""

    def step(self, frame: LiveFrame) -> Expected:
        """Take the next second's frame: forecast, live cost map, station-group fields."""
        self.history.append(frame.counts)
        self.t, self.frame = frame.t, frame
        self.beliefs = self._forecast(frame)
        self.expected = self._expected(frame)
        worst = self.expected.costs.max(axis=0)
        self.cost = self.site.layout.cost + worst
        self.fields = group_fields(self.site.layout.grid, self.cost, self.site.groups, self.threads)
        return self.expected

    def _forecast(self, frame: LiveFrame) -> NDArray[np.float32] | None:
        f = self.site.forecaster
        if f is None or len(self.history) < f.q:
            return None
        beliefs = f.predict(np.stack(self.history))
        beliefs[:, frame.unobserved] = self.site.prior[frame.unobserved]
        return beliefs

    def _expected(self, frame: LiveFrame) -> Expected:
        now = np.where(frame.unobserved, self.site.prior, frame.counts.astype(np.float64))
        layers = [now]
        if self.beliefs is not None:
            layers += [self.beliefs[h - 1].astype(np.float64) for h in self.horizons]
        horizons = self.horizons[: len(layers) - 1]
        occ = np.stack(layers)
        costs = np.stack([worker_cost(o, self.occupied_cost) for o in occ])
        return Expected(horizons, occ, costs)

    def robot_cost(self, x: float, y: float) -> NDArray[np.float64]:
        """``[ny, nx]`` the cost map a robot at ``(x, y)`` plans on, by :attr:`follower`: (a)
        1 per free cell; (b) the prior; (c) the prior plus the current second's worker cost;
        (e) and the agent: the prior plus each cell's worker cost at the robot's arrival there
        (the current second's before the first forecast horizon)."""
        lay = self.site.layout
        if self.follower in STATIC:
            return lay.static_cost(STATIC[self.follower])
        base = lay.cost
        if self.expected is None:
            return base
        e = self.expected
        ahead = self.follower != REPLAN and e.horizons.size > 0
        horizon = int(e.horizons[-1]) if ahead else 0  # 0: every cell the current second's
        tau = arrival_seconds(self.site.layout.grid, x, y, self.speed, horizon)
        return base + by_arrival(e.costs, e.horizons, tau)

    def robot_fields(
        self,
        legs: Sequence[tuple[Point, Point]],
        reach_m: float | None = None,
        robots: Sequence[str] | None = None,
    ) -> list[tuple[NDArray[np.float64], NDArray[np.float64]]]:
        """For each ``(start, goal)``: the cost ``[ny, nx]`` of a robot at ``start``
        (:meth:`robot_cost`) and the Field D* field ``[ny+1, nx+1]`` to ``goal`` on it, all
        solved on the loop's threads; with ``reach_m``, settled only within that many metres
        of the start (exactly the full field's values there, ``inf`` beyond). ``robots`` names
        each leg's robot: a repairing replanner goes on from its field of the second before
        (without: each leg its own)."""
        lay = self.site.layout
        if self.follower in STATIC:
            cost = lay.static_cost(STATIC[self.follower])
            return [(cost, self._static_field(cost, goal)) for _, goal in legs]
        g = lay.grid
        costs = [self.robot_cost(*start) for start, _ in legs]
        goals = [point_goal(g, c, *goal) for c, (_, goal) in zip(costs, legs, strict=True)]
        near = [None if reach_m is None else nodes_around(g, *s, reach_m) for s, _ in legs]
        names = list(robots) if robots is not None else [("leg", k) for k in range(len(legs))]
        keys = [(name, goal) for name, (_, goal) in zip(names, legs, strict=True)]
        problems = list(zip(keys, costs, goals, near, strict=True))
        fields = self.replanner.fields(problems, threads=self.threads)
        return list(zip(costs, fields, strict=True))

    def _static_field(self, cost: NDArray[np.float64], goal: Point) -> NDArray[np.float64]:
        """A static follower's field to ``goal``: kept for station access points, solved
        afresh for any other goal (a plan's), so the kept set stays bounded."""
        key = (str(self.follower), goal)
        if key in self._static:
            return self._static[key]
        field = field_to(self.site.layout.grid, cost, goal)
        if goal in self._stations:
            self._static[key] = field
        return field

    def plan(self, start: Point, goal: Point) -> Plan:
        """The path a robot at ``start`` would drive to ``goal`` on its live cost.

        Raises:
            ValueError: a start or goal off the map, on an obstacle or not connected.
        """
        g = self.site.layout.grid
        for name, (px, py) in (("start", start), ("goal", goal)):
            i, j = g.cell_at(px, py)
            if not g.contains(i, j) or self.site.layout.blocked[j, i]:
                raise ValueError(f"{name} ({px}, {py}) is off the map or on an obstacle")
        cost, field = self.robot_fields([(start, goal)])[0]
        if not np.isfinite(sample(field, g, np.array(start[0]), np.array(start[1]))):
            raise ValueError(f"goal {goal} cannot be reached from {start}")
        path = extract_path(field, cost, g, start, goals=[goal])
        return Plan(path.points, *self._exposure(path.points))

    def _exposure(self, points: NDArray[np.float64]) -> tuple[float, float, float]:
        """Length, expected exposure and duration along a polyline ``[K, 2]``."""
        seg = np.hypot(*np.diff(points, axis=0).T)
        length = float(seg.sum())
        if self.expected is None or length == 0:
            return length, 0.0, length / self.speed
        e = self.expected
        s = np.arange(0.0, length, self.speed)  # one sample per second of driving
        cum = np.r_[0.0, np.cumsum(seg)]
        px = np.interp(s, cum, points[:, 0])
        py = np.interp(s, cum, points[:, 1])
        i, j = self.site.layout.grid.cell_of(px, py)
        secs = np.arange(s.size)
        layer = np.searchsorted(e.horizons, secs, side="right")
        exposure = float(e.occupancy[layer, j, i].sum())
        return length, exposure, length / self.speed


def field_to(grid: GridSpec, cost: NDArray[np.float64], goal: Point) -> NDArray[np.float64]:
    """``[ny+1, nx+1]`` the Field D* field to the point ``goal`` on ``cost`` ``[ny, nx]``
    (cost·metres).

    Raises:
        ValueError: a goal off the map or on an obstacle.
    """
    return distance_fields([(cost, point_goal(grid, cost, *goal))], grid.cell)[0]
