"""The compiled simulation step: preferred velocities from direction fields, ORCA among
workers and against wall segments, a guard that never lets a body overlap a wall, integration.

Agents are rows of flat arrays (:class:`Crowd`). Each step is a sequence of phases over all
agents, as RVO2's ``computeNeighbors`` → ``computeNewVelocity`` → ``update``: hash the agents
(counting sort), preferred velocities, nearest neighbours, ORCA's new velocity (obstacle and
agent half-planes), guard and integrate. Wall segments are hashed once (:class:`WallHash`).
Obstacle half-planes are hard: a worker may approach a wall at most
``(d - r) / time_horizon_obst`` per second, and a move that would still overlap a wall (float
rounding, crowd pressure) is cut to its sliding part or cancelled.

The records are named tuples, which numba passes to compiled code as typed tuples. Each phase
takes the arrays it needs out of its records once, before its loop over agents, and hands the
arrays (not the records) to the per-agent helpers: numba counts references to an array taken
out of a tuple, and doing that per agent made the step a third slower (RVO2's Circle
benchmark).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numba
import numpy as np
from numpy.typing import NDArray

from heatfleet.lattice import blend, locate
from heatfleet.sim.orca import Body, agent_line, insert_neighbor, solve

MODE_HOLD = 0  # stay at the target point (working, waiting in a queue slot)
MODE_FIELD = 1  # follow the target's direction field, then the last metre straight

MAX_OBSTACLE_LINES = 63
"""Obstacle half-planes kept per agent (the nearest segments of its wall-hash cell)."""
MAX_SPEED_FACTOR = 1.5
"""ORCA's speed disk: a worker may walk up to 1.5 × its preferred speed to get out of the way."""
GUARD_SLACK_M = 1e-9
"""A move is allowed when the body keeps this much less than its radius from every wall."""
DETOUR_LOOKAHEAD_M = 2.0
"""A walker turns past a temporary obstacle's detour disk this far ahead of it."""


class Crowd(NamedTuple):
    """The agents: ``N`` rows of flat arrays; :func:`step` updates ``pos``, ``vel`` and
    ``arrived`` in place."""

    pos: NDArray[np.float64]
    """``[N, 2]`` positions (m)."""
    vel: NDArray[np.float64]
    """``[N, 2]`` velocities (m/s)."""
    active: NDArray[np.bool_]
    """``[N]`` whether the agent is in the world."""
    mode: NDArray[np.int64]
    """``[N]`` :data:`MODE_HOLD` or :data:`MODE_FIELD`."""
    target: NDArray[np.int64]
    """``[N]`` index of the direction field to follow."""
    goal: NDArray[np.float64]
    """``[N, 2]`` the target point (access point or queue slot)."""
    speed: NDArray[np.float64]
    """``[N]`` preferred walking speed (m/s)."""
    radius: NDArray[np.float64]
    """``[N]`` body radius (m)."""
    arrived: NDArray[np.bool_]
    """``[N]`` set True when a field-following agent comes within ``arrive_tol``."""


class DirectionFields(NamedTuple):
    """Direction fields on the navigation grid's cell corners, one per target."""

    dirs: NDArray[np.float64]
    """``[T, ny+1, nx+1, 2]`` unit descent directions, one field per target."""
    x0: float
    y0: float
    cell: float


class WallHash(NamedTuple):
    """Wall segments and their hash: CSR lists of the segments near each hash cell."""

    seg: NDArray[np.float64]
    """``[S, 4]`` segments ``(ax, ay, bx, by)``."""
    start: NDArray[np.int64]
    """``[nx*ny + 1]`` offsets into ``idx`` per cell (row-major)."""
    idx: NDArray[np.int64]
    """Segment indices, cell after cell."""
    x0: float
    y0: float
    cell: float
    nx: int
    ny: int


class _Grid(NamedTuple):
    """Where a grid's cells lie: scalars only, so the per-agent helpers take it (unlike the
    records holding arrays)."""

    x0: float
    y0: float
    cell: float
    nx: int
    ny: int


class StepParams(NamedTuple):
    """Numerical parameters of one call of :func:`step`."""

    dt: float
    n_steps: int
    neighbor_dist: float
    max_neighbors: int
    time_horizon: float
    time_horizon_obst: float
    arrive_tol: float
    direct_dist: float


class _AgentHash(NamedTuple):
    """The agents' hash over the wall hash's extent, cell = the neighbour distance."""

    start: NDArray[np.int64]
    idx: NDArray[np.int64]
    cell_of: NDArray[np.int64]
    nx: int
    ny: int
    cell: float
    x0: float
    y0: float


class _Scratch(NamedTuple):
    """Buffers of one call, reused by every agent and step."""

    lines: NDArray[np.float64]
    proj: NDArray[np.float64]
    nb_idx: NDArray[np.int64]
    nb_dist: NDArray[np.float64]
    neighbours: NDArray[np.int64]
    """``[N, max_neighbors]`` each agent's nearest neighbours, nearest first."""
    n_neighbours: NDArray[np.int64]
    """``[N]`` how many of them there are."""
    result: NDArray[np.float64]
    new_vel: NDArray[np.float64]
    pref: NDArray[np.float64]


@numba.njit(cache=True)
def _seg_dist(
    px: float, py: float, ax: float, ay: float, bx: float, by: float
) -> tuple[float, float, float]:
    """Distance from p to segment ab and the closest point."""
    abx = bx - ax
    aby = by - ay
    den = abx * abx + aby * aby
    t = 0.0 if den == 0.0 else ((px - ax) * abx + (py - ay) * aby) / den
    t = min(max(t, 0.0), 1.0)
    qx = ax + t * abx
    qy = ay + t * aby
    return math.hypot(px - qx, py - qy), qx, qy


@numba.njit(cache=True, inline="always")
def _wall_grid(walls: WallHash) -> _Grid:
    """The wall hash's cells."""
    return _Grid(walls.x0, walls.y0, walls.cell, walls.nx, walls.ny)


@numba.njit(cache=True, inline="always")
def _wall_cell(px: float, py: float, g: _Grid) -> int:
    """Row-major index of the wall-hash cell holding p, or -1 outside the hash."""
    # int() truncates: a point up to a cell below x0 or y0 counts in the first column or row
    # (floor would put it outside and change its clearance). Safe: the hash covers the whole
    # navigation grid (build_world), and such points lie off it.
    ci = int((px - g.x0) / g.cell)
    cj = int((py - g.y0) / g.cell)
    if ci < 0 or cj < 0 or ci >= g.nx or cj >= g.ny:
        return -1
    return cj * g.nx + ci


@numba.njit(cache=True, inline="always")
def _clearance(
    px: float,
    py: float,
    seg: NDArray[np.float64],
    start: NDArray[np.int64],
    idx: NDArray[np.int64],
    g: _Grid,
) -> float:
    """Smallest distance from p to the wall segments hashed in its cell (``seg``, ``start``,
    ``idx`` and ``g``: the :class:`WallHash`'s)."""
    best = 1e18
    c = _wall_cell(px, py, g)
    if c < 0:
        return best
    for k in range(start[c], start[c + 1]):
        s = idx[k]
        d, _, _ = _seg_dist(px, py, seg[s, 0], seg[s, 1], seg[s, 2], seg[s, 3])
        best = min(best, d)
    return best


@numba.njit(cache=True, inline="always")
def _direction(x: float, y: float, t: int, d: NDArray[np.float64], g: _Grid) -> tuple[float, float]:
    """Bilinear direction of field ``t`` of ``d`` (:attr:`DirectionFields.dirs`, on the corners
    of grid ``g``) at (x, y), normalised (0, 0 if undefined)."""
    i, j, u, v = locate(x, y, g.x0, g.y0, g.cell, g.nx, g.ny)
    dx = blend(d[t, j, i, 0], d[t, j, i + 1, 0], d[t, j + 1, i, 0], d[t, j + 1, i + 1, 0], u, v)
    dy = blend(d[t, j, i, 1], d[t, j, i + 1, 1], d[t, j + 1, i, 1], d[t, j + 1, i + 1, 1], u, v)
    n = math.hypot(dx, dy)
    if n < 1e-9:
        return 0.0, 0.0
    return dx / n, dy / n


@numba.njit(cache=True)
def _scratch(n: int, max_neighbors: int) -> _Scratch:
    """Buffers for ``n`` agents (room for every obstacle line and the neighbours)."""
    rows = max_neighbors + MAX_OBSTACLE_LINES + 1
    return _Scratch(
        lines=np.empty((rows, 4)),
        proj=np.empty((rows, 4)),
        nb_idx=np.empty(max_neighbors + 1, dtype=np.int64),
        nb_dist=np.empty(max_neighbors + 1),
        neighbours=np.zeros((n, max(max_neighbors, 1)), dtype=np.int64),
        n_neighbours=np.zeros(n, dtype=np.int64),
        result=np.empty(2),
        new_vel=np.zeros((n, 2)),
        pref=np.zeros((n, 2)),
    )


@numba.njit(cache=True)
def _agent_hash(walls: WallHash, neighbor_dist: float, n: int) -> _AgentHash:
    """An empty agents' hash covering the wall hash's extent."""
    nx = int((walls.nx * walls.cell) / neighbor_dist) + 1
    ny = int((walls.ny * walls.cell) / neighbor_dist) + 1
    return _AgentHash(
        np.zeros(nx * ny + 1, dtype=np.int64),
        np.empty(n, dtype=np.int64),
        np.empty(n, dtype=np.int64),
        nx,
        ny,
        neighbor_dist,
        walls.x0,
        walls.y0,
    )


@numba.njit(cache=True)
def _hash_agents(crowd: Crowd, h: _AgentHash) -> None:
    """Counting sort of the active agents into the hash cells (CSR in ``h.start``/``h.idx``)."""
    pos, active, start, idx, cell_of = crowd.pos, crowd.active, h.start, h.idx, h.cell_of
    start[:] = 0
    for i in range(pos.shape[0]):
        if not active[i]:
            cell_of[i] = -1
            continue
        ci = min(max(int((pos[i, 0] - h.x0) / h.cell), 0), h.nx - 1)
        cj = min(max(int((pos[i, 1] - h.y0) / h.cell), 0), h.ny - 1)
        cell_of[i] = cj * h.nx + ci
        start[cell_of[i] + 1] += 1
    for c in range(h.nx * h.ny):
        start[c + 1] += start[c]
    fill = start.copy()
    for i in range(pos.shape[0]):
        if cell_of[i] >= 0:
            idx[fill[cell_of[i]]] = i
            fill[cell_of[i]] += 1


@numba.njit(cache=True, inline="always")
def _detour(
    px: float, py: float, ux: float, uy: float, detours: NDArray[np.float64]
) -> tuple[float, float]:
    """The heading ``(ux, uy)`` turned past the first detour disk it runs into within
    :data:`DETOUR_LOOKAHEAD_M`: along the tangent on the side the walker already is (right
    when head-on), or along the disk's edge from inside it. Detour disks ``[K, 3]`` are
    ``(cx, cy, R)``: a temporary obstacle's circumscribed circle grown by a body and a margin
    (its box stays a wall for ORCA and the guard; the direction fields do not know it)."""
    for k in range(detours.shape[0]):
        ox = detours[k, 0] - px
        oy = detours[k, 1] - py
        big_r = detours[k, 2]
        dist = math.hypot(ox, oy)
        side = ux * oy - uy * ox  # > 0: the disk lies to the left of the heading
        if ox * ux + oy * uy <= 0.0 or dist > big_r + DETOUR_LOOKAHEAD_M or abs(side) >= big_r:
            continue
        turn = math.asin(big_r / dist) if dist > big_r else 0.5 * math.pi
        if side >= 0.0:
            turn = -turn
        th = math.atan2(oy, ox) + turn
        return math.cos(th), math.sin(th)
    return ux, uy


@numba.njit(cache=True)
def _preferred_velocities(
    crowd: Crowd,
    fields: DirectionFields,
    params: StepParams,
    pref: NDArray[np.float64],
    detours: NDArray[np.float64],
) -> None:
    """Along the target's field (turned past temporary obstacles, :func:`_detour`), or
    straight at the goal when holding or within ``direct_dist`` (slowing down so as not to
    overshoot); marks arrivals."""
    pos, goal, speed, active, mode = crowd.pos, crowd.goal, crowd.speed, crowd.active, crowd.mode
    target, arrived, dirs = crowd.target, crowd.arrived, fields.dirs
    nav = _Grid(fields.x0, fields.y0, fields.cell, dirs.shape[2] - 1, dirs.shape[1] - 1)
    for i in range(pos.shape[0]):
        pref[i, 0] = 0.0
        pref[i, 1] = 0.0
        if not active[i]:
            continue
        ddx = goal[i, 0] - pos[i, 0]
        ddy = goal[i, 1] - pos[i, 1]
        dist = math.hypot(ddx, ddy)
        if mode[i] == MODE_FIELD and dist < params.arrive_tol:
            arrived[i] = True
        if mode[i] == MODE_HOLD or dist < params.direct_dist:
            s = min(speed[i], dist)  # arrive gently instead of overshooting
            if dist > 1e-9:
                pref[i, 0] = ddx / dist * s
                pref[i, 1] = ddy / dist * s
        else:
            ux, uy = _direction(pos[i, 0], pos[i, 1], target[i], dirs, nav)
            if detours.shape[0] and (ux != 0.0 or uy != 0.0):
                ux, uy = _detour(pos[i, 0], pos[i, 1], ux, uy, detours)
            pref[i, 0] = ux * speed[i]
            pref[i, 1] = uy * speed[i]


@numba.njit(cache=True, inline="always")
def obstacle_reach(time_horizon_obst: float, speed: float, radius: float) -> float:
    """Farthest wall (m) that can constrain an agent of preferred ``speed`` and ``radius``: its
    fastest velocity (:data:`MAX_SPEED_FACTOR` × ``speed``) over the obstacle horizon, plus
    its body. A wall hash must hold every segment this close to each of its cells."""
    return time_horizon_obst * speed * MAX_SPEED_FACTOR + radius


@numba.njit(cache=True)
def _obstacle_reach(crowd: Crowd, time_horizon_obst: float) -> float:
    """Farthest wall distance that can constrain any agent within the obstacle horizon."""
    speed, radius = crowd.speed, crowd.radius
    reach = 0.0
    for i in range(speed.shape[0]):
        reach = max(reach, obstacle_reach(time_horizon_obst, speed[i], radius[i]))
    return reach


@numba.njit(cache=True, inline="always")
def _obstacle_lines(
    me: Body,
    seg: NDArray[np.float64],
    start: NDArray[np.int64],
    idx: NDArray[np.int64],
    g: _Grid,
    reach: float,
    params: StepParams,
    lines: NDArray[np.float64],
) -> int:
    """Write the hard half-planes of agent ``me`` against the nearby walls (``seg``, ``start``,
    ``idx`` and ``g``: the :class:`WallHash`'s); returns their count."""
    px, py, _, _, r = me
    c = _wall_cell(px, py, g)
    if c < 0:
        return 0
    n_lines = 0
    for k in range(start[c], start[c + 1]):
        if n_lines >= MAX_OBSTACLE_LINES:
            break
        s = idx[k]
        d, qx, qy = _seg_dist(px, py, seg[s, 0], seg[s, 1], seg[s, 2], seg[s, 3])
        if d > reach or d < 1e-12:
            continue
        nx_ = (px - qx) / d
        ny_ = (py - qy) / d
        off = -(d - r) / params.time_horizon_obst if d > r else (r - d) / params.dt
        lines[n_lines, 0] = nx_ * off
        lines[n_lines, 1] = ny_ * off
        lines[n_lines, 2] = ny_
        lines[n_lines, 3] = -nx_
        n_lines += 1
    return n_lines


@numba.njit(cache=True)
def _find_neighbours(crowd: Crowd, h: _AgentHash, params: StepParams, scratch: _Scratch) -> None:
    """Every active agent's ``max_neighbors`` nearest agents within ``neighbor_dist``, from the
    3×3 hash cells around it, sorted, into ``scratch.neighbours`` (RVO2's
    ``computeNeighbors``)."""
    pos, active, start, idx, cell_of = crowd.pos, crowd.active, h.start, h.idx, h.cell_of
    nb_idx, nb_dist, max_nb = scratch.nb_idx, scratch.nb_dist, params.max_neighbors
    neighbours, counts = scratch.neighbours, scratch.n_neighbours
    for i in range(pos.shape[0]):
        cnt = 0
        if active[i] and max_nb > 0:
            px, py = pos[i, 0], pos[i, 1]
            range_sq = params.neighbor_dist * params.neighbor_dist
            ai, aj = cell_of[i] % h.nx, cell_of[i] // h.nx
            for jj in range(max(aj - 1, 0), min(aj + 2, h.ny)):
                for ii in range(max(ai - 1, 0), min(ai + 2, h.nx)):
                    c = jj * h.nx + ii
                    for k in range(start[c], start[c + 1]):
                        j = idx[k]
                        dx = px - pos[j, 0]
                        dy = py - pos[j, 1]
                        dsq = dx * dx + dy * dy
                        if j != i and dsq < range_sq:
                            cnt, shrunk = insert_neighbor(j, dsq, cnt, max_nb, nb_idx, nb_dist)
                            range_sq = min(range_sq, shrunk)
        counts[i] = cnt
        for m in range(cnt):
            neighbours[i, m] = nb_idx[m]


@numba.njit(cache=True)
def _new_velocities(
    crowd: Crowd, walls: WallHash, params: StepParams, scratch: _Scratch, reach: float
) -> None:
    """ORCA's velocity of every active agent into ``scratch.new_vel`` (RVO2's
    ``computeNewVelocity``): obstacle lines first (hard, from the walls within ``reach``), then
    one line per neighbour, solved nearest the preferred velocity."""
    pos, vel, radius, speed, active = crowd.pos, crowd.vel, crowd.radius, crowd.speed, crowd.active
    lines, proj, pref, result, new_vel = (
        scratch.lines,
        scratch.proj,
        scratch.pref,
        scratch.result,
        scratch.new_vel,
    )
    neighbours, counts = scratch.neighbours, scratch.n_neighbours
    seg, start, idx, g = walls.seg, walls.start, walls.idx, _wall_grid(walls)
    inv_h, inv_dt = 1.0 / params.time_horizon, 1.0 / params.dt
    for i in range(pos.shape[0]):
        if not active[i]:
            continue
        me = (pos[i, 0], pos[i, 1], vel[i, 0], vel[i, 1], radius[i])
        n_obst = _obstacle_lines(me, seg, start, idx, g, reach, params, lines)
        cnt = counts[i]
        for m in range(cnt):
            j = neighbours[i, m]
            other = (pos[j, 0], pos[j, 1], vel[j, 0], vel[j, 1], radius[j])
            agent_line(me, other, inv_h, inv_dt, lines, n_obst + m)
        max_speed = speed[i] * MAX_SPEED_FACTOR
        solve(lines, n_obst + cnt, n_obst, max_speed, pref[i, 0], pref[i, 1], result, proj)
        new_vel[i, 0] = result[0]
        new_vel[i, 1] = result[1]


@numba.njit(cache=True)
def _guard_and_move(crowd: Crowd, guard: WallHash, new_vel: NDArray[np.float64], dt: float) -> int:
    """Integrate the new velocities, cutting a move that would overlap a wall to its sliding
    part along x, then along y, else cancelling it; returns the number of cut moves. ``guard``:
    a wall hash whose clearances are exact below every body's radius (the world's guard)."""
    pos, vel, active, radius = crowd.pos, crowd.vel, crowd.active, crowd.radius
    seg, start, idx, g = guard.seg, guard.start, guard.idx, _wall_grid(guard)
    cut = 0
    for i in range(pos.shape[0]):
        if not active[i]:
            continue
        vx, vy = new_vel[i, 0], new_vel[i, 1]
        r = radius[i] - GUARD_SLACK_M
        ok = False
        for attempt in range(3):
            if attempt == 1:
                vy = 0.0  # slide along x
                vx = new_vel[i, 0]
            elif attempt == 2:
                vx = 0.0  # slide along y
                vy = new_vel[i, 1]
            if _clearance(pos[i, 0] + vx * dt, pos[i, 1] + vy * dt, seg, start, idx, g) >= r:
                ok = True
                break
        if not ok:
            vx = 0.0
            vy = 0.0
        if attempt > 0 or not ok:
            cut += 1
        vel[i, 0] = vx
        vel[i, 1] = vy
        pos[i, 0] += vx * dt
        pos[i, 1] += vy * dt
    return cut


@numba.njit(cache=True)
def step(
    crowd: Crowd,
    fields: DirectionFields,
    walls: WallHash,
    guard: WallHash,
    params: StepParams,
    detours: NDArray[np.float64],
) -> int:
    """Advance the crowd ``params.n_steps`` steps of ``params.dt`` seconds (in place):
    ORCA's obstacle lines from ``walls``, the wall guard's clearances from ``guard`` (the
    same segments hashed tighter); ``detours`` ``[K, 3]``: the temporary obstacles' detour
    disks (:func:`_detour`; ``K = 0`` when none stands).

    Returns:
        The number of moves the wall guard cut (0 in a healthy run).
    """
    n = crowd.pos.shape[0]
    scratch = _scratch(n, params.max_neighbors)
    h = _agent_hash(walls, params.neighbor_dist, n)
    reach = _obstacle_reach(crowd, params.time_horizon_obst)
    cut = 0
    for _ in range(params.n_steps):
        _hash_agents(crowd, h)
        _preferred_velocities(crowd, fields, params, scratch.pref, detours)
        _find_neighbours(crowd, h, params, scratch)
        _new_velocities(crowd, walls, params, scratch, reach)
        cut += _guard_and_move(crowd, guard, scratch.new_vel, params.dt)
    return cut


@numba.njit(cache=True)
def clearances(pts: NDArray[np.float64], walls: WallHash) -> NDArray[np.float64]:
    """Distance from every point ``[M, 2]`` to the nearest hashed wall segment ``[M]``."""
    seg, start, idx, g = walls.seg, walls.start, walls.idx, _wall_grid(walls)
    out = np.empty(pts.shape[0])
    for k in range(pts.shape[0]):
        out[k] = _clearance(pts[k, 0], pts[k, 1], seg, start, idx, g)
    return out


@numba.njit(cache=True)
def field_values(
    fields: NDArray[np.float64],
    target: NDArray[np.int64],
    pos: NDArray[np.float64],
    which: NDArray[np.int64],
    x0: float,
    y0: float,
    cell: float,
) -> NDArray[np.float64]:
    """Bilinear value of each listed agent's target field ``[T, ny+1, nx+1]`` at its position
    (inf near walls where a corner is unreachable), for the agents in ``which`` ``[M]``."""
    nx, ny = fields.shape[2] - 1, fields.shape[1] - 1
    out = np.empty(which.shape[0])
    for m in range(which.shape[0]):
        a = which[m]
        i, j, u, v = locate(pos[a, 0], pos[a, 1], x0, y0, cell, nx, ny)
        f = fields[target[a]]
        out[m] = blend(f[j, i], f[j, i + 1], f[j + 1, i], f[j + 1, i + 1], u, v)
    return out
