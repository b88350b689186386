"""Planning baselines for the path follower, driven through the same environment.

Each baseline is a distance field to the goal and a greedy follower: at every second it looks
at all 36 headings with the environment's own sub-step rules
(:func:`heatfleet.rl.motion.best_heading`) and takes the one whose end point has the lowest
field value, so it moves exactly as the agent can.

(a) ``shortest``: the obstacle-only field, ignoring workers.
(b) ``costmap``: the average-heatmap cost map's field (STAR §5.2, planning-level avoidance).
(c) ``replan``: replanned every second on the cost map plus ``occupied_cost`` per worker in a
    cell (half of it in the eight cells around), from the current heatmap.
(d) ``replan_oracle``: as (c) but each cell's workers are read ``τ`` seconds ahead in the
    recording, ``τ`` the robot's straight-line arrival time there (at most ``horizon_s``).
(e) ``replan_learned``: as (d) with a learned forecaster's beliefs in place of the recording's
    future (the planning counterpart of the agent with learned layers): a cell reached in ``τ``
    seconds is priced ``occupied_cost`` × its belief at the largest forecast horizon ``<= τ``
    (spread to the eight cells around as in (c)), the current heatmap's workers before the first
    horizon.

(c)–(e) get their field every second from a :class:`~heatfleet.planning.repair.Replanner`,
recomputed or repaired (``rl.baselines.replan``; the same values either way).

Every baseline treats the cells of a temporary object as obstacles while it stands: (a) and
(b) follow their field around the objects standing (:meth:`PathFollowEnv.guidance`), (c) and
(d) replan around them.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import ClassVar

import numba
import numpy as np
from numpy.typing import NDArray

from heatfleet.config import RLBaselinesConfig
from heatfleet.followers import BASELINES, REPLAN, REPLAN_LEARNED, REPLAN_ORACLE, REPLANNERS
from heatfleet.grid import GridSpec
from heatfleet.planning.costmap import worker_cost, worker_cost_at
from heatfleet.planning.fields import nodes_around
from heatfleet.planning.repair import Replanner
from heatfleet.rl.beliefs import Beliefs
from heatfleet.rl.env import PathFollowEnv, closed_problem
from heatfleet.rl.evaluate import Policy
from heatfleet.rl.motion import Cells, best_heading, cells_of, look_ahead_reach

FieldFn = Callable[[PathFollowEnv], NDArray[np.float64]]


@dataclass(frozen=True)
class FieldFollower:
    """A greedy follower of the field ``field_of(env)`` recomputed at every call: the heading
    whose 1-s move ends lowest on it, of all 36 (stop when none improves on staying); see
    :func:`heatfleet.rl.motion.best_heading`. A :data:`~heatfleet.rl.evaluate.Policy` that
    does not read the observation."""

    field_of: FieldFn
    observes: ClassVar[bool] = False

    def __call__(self, env: PathFollowEnv, obs: dict | None) -> int | None:
        """The heading ``env``'s robot drives this second (None: stop)."""
        field = self.field_of(env)
        return best_heading(env.layout.grid, env.blocked, field, env.x, env.y, env.stride())


def arrival_layer(horizons: NDArray[np.integer], tau: NDArray[np.integer]) -> NDArray[np.int64]:
    """``[ny, nx]`` the layer a cell reached in ``tau [ny, nx]`` seconds is priced from, of the
    current second's (0) then one per forecast horizon (increasing ``horizons [H]``): that of
    the largest horizon ``<= tau`` (the current one before the first)."""
    return np.searchsorted(np.asarray(horizons), tau, side="right").astype(np.int64)


def by_arrival(
    layers: NDArray[np.float64], horizons: NDArray[np.integer], tau: NDArray[np.integer]
) -> NDArray[np.float64]:
    """``[ny, nx]`` each cell's value from the layer of its arrival time
    (:func:`arrival_layer`): ``layers [H + 1, ny, nx]`` are the current second's then one per
    forecast horizon ``horizons [H]``, ``tau [ny, nx]`` the cells' arrival seconds."""
    layer = arrival_layer(horizons, tau)
    out: NDArray[np.float64] = np.take_along_axis(layers, layer[None], axis=0)[0]
    return out


def _field(env: PathFollowEnv, cost: NDArray[np.float64], plans: Replanner) -> NDArray[np.float64]:
    """The field to the goal on ``cost`` around this second's temporary objects (the goal's
    cell open), settled only as far as the greedy step reads it (the nodes around the robot
    within one move: their values are the full field's), by ``plans``."""
    near = nodes_around(env.layout.grid, env.x, env.y, look_ahead_reach(env.cfg.speed_mps))
    closed, goal = closed_problem(env.layout, cost, env.goal, env.closure)
    key = (id(env), env.goal)  # a repair goes on from the field of this episode's last second
    return plans.fields([(key, closed, goal, near)])[0]


def arrival_seconds(
    grid: GridSpec, x: float, y: float, speed_mps: float, horizon_s: int
) -> NDArray[np.int64]:
    """``[ny, nx]`` a robot's straight-line arrival time from ``(x, y)`` at every cell centre
    (whole seconds at ``speed_mps``, rounded half to even), at most ``horizon_s``."""
    return _arrival_seconds(cells_of(grid), x, y, speed_mps, horizon_s)


@numba.njit(cache=True)
def _arrival_seconds(
    cells: Cells, x: float, y: float, speed: float, horizon: int
) -> NDArray[np.int64]:
    """:func:`arrival_seconds` on the grid ``cells``, computed only over the cells the horizon
    can reach (the others are at the horizon)."""
    x0, y0, cell, nx, ny = cells
    out = np.full((ny, nx), horizon, dtype=np.int64)
    far = (horizon + 1) * speed  # a cell this far along either axis is reached at the horizon
    j0, j1 = max(math.floor((y - far - y0) / cell), 0), min(math.ceil((y + far - y0) / cell), ny)
    i0, i1 = max(math.floor((x - far - x0) / cell), 0), min(math.ceil((x + far - x0) / cell), nx)
    for j in range(j0, j1):
        yc = y0 + (j + 0.5) * cell
        for i in range(i0, i1):
            tau = np.rint(math.hypot(x0 + (i + 0.5) * cell - x, yc - y) / speed)
            out[j, i] = int(min(tau, horizon))
    return out


def _arrival(env: PathFollowEnv, horizon_s: int) -> NDArray[np.int64]:
    return arrival_seconds(env.layout.grid, env.x, env.y, env.cfg.speed_mps, horizon_s)


def baselines(cfg: RLBaselinesConfig, learned: Beliefs | None = None) -> dict[str, Policy]:
    """The baselines by name (:data:`heatfleet.followers.BASELINES`), in the order (a)–(e);
    (e) only with ``learned``, the forecast layers over the runs the environment replays."""
    # the worker costs of the frame being replayed: every robot of a fleet reads it
    cache: dict[int, NDArray[np.float64]] = {}
    owner: list[NDArray[np.uint8] | None] = [None]

    def current_cost(frames: NDArray[np.uint8], row: int) -> NDArray[np.float64]:
        if owner[0] is not frames or row not in cache:
            cache.clear()
            owner[0] = frames
            cache[row] = worker_cost(frames[row], cfg.occupied_cost)
        return cache[row]

    plans = {name: Replanner(cfg.replan) for name in REPLANNERS}  # one each: their own repairs

    def replan(env: PathFollowEnv) -> NDArray[np.float64]:
        extra = current_cost(env.run.frames, env.t)
        return _field(env, env.layout.cost + extra, plans[REPLAN])

    def replan_oracle(env: PathFollowEnv) -> NDArray[np.float64]:
        frames = env.run.frames  # each cell priced in the frame of its arrival
        rows = np.minimum(env.t + _arrival(env, cfg.horizon_s), frames.shape[0] - 1)
        extra = worker_cost_at(frames, rows, cfg.occupied_cost)
        return _field(env, env.layout.cost + extra, plans[REPLAN_ORACLE])

    def replan_learned(env: PathFollowEnv) -> NDArray[np.float64]:
        assert learned is not None
        g = env.layout.grid
        beliefs = learned.at(env.run_index, env.t).reshape(-1, *g.shape)
        layers = np.concatenate([env.run.frames[env.t][None], beliefs])
        pick = arrival_layer(np.asarray(learned.horizons), _arrival(env, cfg.horizon_s))
        extra = worker_cost_at(layers, pick, cfg.occupied_cost)
        return _field(env, env.layout.cost + extra, plans[REPLAN_LEARNED])

    fields: tuple[FieldFn, ...] = (
        lambda env: env.guidance("obstacles"),  # (a)
        lambda env: env.guidance("costmap"),  # (b)
        replan,  # (c)
        replan_oracle,  # (d)
        replan_learned,  # (e)
    )
    named = zip(BASELINES, fields, strict=True)
    return {n: FieldFollower(fn) for n, fn in named if learned is not None or n != REPLAN_LEARNED}
