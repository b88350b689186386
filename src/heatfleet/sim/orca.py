"""ORCA: optimal reciprocal collision avoidance (van den Berg, Guy, Lin, Manocha 2011), in numba.

Each agent turns every neighbour within ``neighbor_dist`` (the ``max_neighbors`` closest, by
distance) into a half-plane of velocities that avoid it for ``time_horizon`` seconds, taking half
the responsibility; static obstacles add half-planes that are kept hard. The new velocity is the
one closest to the preferred velocity inside all half-planes and the ``max_speed`` disk, found by
the incremental 2-D linear program of the paper (``lp1`` on a line, ``lp2`` over lines, ``lp3``
minimising the largest violation when the program is infeasible). Lines are stored as rows
``[px, py, dx, dy]``: a point on the line and its unit direction; allowed velocities lie to the
left of the direction. The agent–agent part follows the algorithm as RVO2 states it, so the same
inputs give RVO2's velocities (tested against pyrvo, the RVO2 bindings).

The per-agent helpers (``agent_line``, ``lp1``, ``lp2``, ``solve``) are inlined into the
simulation kernel's loop (numba ``inline="always"``): the step ran a fifth faster on RVO2's
Circle with the same bits. ``lp3``, long and needed only by infeasible programs, is not:
inlined, it made the step slower.
"""

from __future__ import annotations

import math

import numba
import numpy as np
from numpy.typing import NDArray

EPSILON = 1e-5
"""Parallel-line tolerance (RVO2's RVO_EPSILON)."""


@numba.njit(cache=True, inline="always")
def _det(ax: float, ay: float, bx: float, by: float) -> float:
    return ax * by - ay * bx


@numba.njit(cache=True, inline="always")
def lp1(
    lines: NDArray[np.float64],
    line_no: int,
    radius: float,
    opt_x: float,
    opt_y: float,
    direction_opt: bool,
    result: NDArray[np.float64],
) -> bool:
    """Best point on line ``line_no`` within the disk and the earlier lines; False if none."""
    px, py, dx, dy = lines[line_no, 0], lines[line_no, 1], lines[line_no, 2], lines[line_no, 3]
    dot = px * dx + py * dy
    disc = dot * dot + radius * radius - (px * px + py * py)
    if disc < 0.0:
        return False
    sq = math.sqrt(disc)
    t_left = -dot - sq
    t_right = -dot + sq
    for i in range(line_no):
        denom = _det(dx, dy, lines[i, 2], lines[i, 3])
        numer = _det(lines[i, 2], lines[i, 3], px - lines[i, 0], py - lines[i, 1])
        if abs(denom) <= EPSILON:
            if numer < 0.0:
                return False
            continue
        t = numer / denom
        if denom >= 0.0:
            t_right = min(t_right, t)
        else:
            t_left = max(t_left, t)
        if t_left > t_right:
            return False
    if direction_opt:
        t = t_right if opt_x * dx + opt_y * dy > 0.0 else t_left
    else:
        t = dx * (opt_x - px) + dy * (opt_y - py)
        t = min(max(t, t_left), t_right)
    result[0] = px + t * dx
    result[1] = py + t * dy
    return True


@numba.njit(cache=True, inline="always")
def lp2(
    lines: NDArray[np.float64],
    n_lines: int,
    radius: float,
    opt_x: float,
    opt_y: float,
    direction_opt: bool,
    result: NDArray[np.float64],
) -> int:
    """Velocity nearest the optimum satisfying lines 0..n_lines-1; returns the first line that
    could not be satisfied (``n_lines`` on success)."""
    if direction_opt:
        result[0] = opt_x * radius
        result[1] = opt_y * radius
    elif opt_x * opt_x + opt_y * opt_y > radius * radius:
        n = math.sqrt(opt_x * opt_x + opt_y * opt_y)
        result[0] = opt_x / n * radius
        result[1] = opt_y / n * radius
    else:
        result[0] = opt_x
        result[1] = opt_y
    for i in range(n_lines):
        if _det(lines[i, 2], lines[i, 3], lines[i, 0] - result[0], lines[i, 1] - result[1]) > 0.0:
            keep_x, keep_y = result[0], result[1]
            if not lp1(lines, i, radius, opt_x, opt_y, direction_opt, result):
                result[0], result[1] = keep_x, keep_y
                return i
    return n_lines


@numba.njit(cache=True)
def lp3(
    lines: NDArray[np.float64],
    n_lines: int,
    n_obst: int,
    begin: int,
    radius: float,
    result: NDArray[np.float64],
    proj: NDArray[np.float64],
) -> None:
    """Minimise the largest violation of the agent lines from ``begin`` on, obstacles hard."""
    distance = 0.0
    for i in range(begin, n_lines):
        if (
            _det(lines[i, 2], lines[i, 3], lines[i, 0] - result[0], lines[i, 1] - result[1])
            > distance
        ):
            n_proj = 0
            for j in range(n_obst):
                proj[n_proj, :] = lines[j, :]
                n_proj += 1
            for j in range(n_obst, i):
                det_ij = _det(lines[i, 2], lines[i, 3], lines[j, 2], lines[j, 3])
                if abs(det_ij) <= EPSILON:
                    if lines[i, 2] * lines[j, 2] + lines[i, 3] * lines[j, 3] > 0.0:
                        continue  # same direction
                    px = 0.5 * (lines[i, 0] + lines[j, 0])
                    py = 0.5 * (lines[i, 1] + lines[j, 1])
                else:
                    s = (
                        _det(
                            lines[j, 2],
                            lines[j, 3],
                            lines[i, 0] - lines[j, 0],
                            lines[i, 1] - lines[j, 1],
                        )
                        / det_ij
                    )
                    px = lines[i, 0] + s * lines[i, 2]
                    py = lines[i, 1] + s * lines[i, 3]
                ddx = lines[j, 2] - lines[i, 2]
                ddy = lines[j, 3] - lines[i, 3]
                n = math.sqrt(ddx * ddx + ddy * ddy)
                proj[n_proj, 0] = px
                proj[n_proj, 1] = py
                proj[n_proj, 2] = ddx / n
                proj[n_proj, 3] = ddy / n
                n_proj += 1
            keep_x, keep_y = result[0], result[1]
            if lp2(proj, n_proj, radius, -lines[i, 3], lines[i, 2], True, result) < n_proj:
                result[0], result[1] = keep_x, keep_y  # cannot happen in theory; float safety
            distance = _det(
                lines[i, 2], lines[i, 3], lines[i, 0] - result[0], lines[i, 1] - result[1]
            )


Body = tuple[float, float, float, float, float]
"""An agent as ORCA sees it: ``(x, y, vx, vy, radius)``."""


@numba.njit(cache=True, inline="always")
def agent_line(
    me: Body, other: Body, inv_horizon: float, inv_dt: float, out: NDArray[np.float64], k: int
) -> None:
    """Write the ORCA line of agent ``me`` against neighbour ``other`` into ``out[k]``."""
    px, py, vx, vy, r = me
    qx, qy, ux, uy, rq = other
    rel_px = qx - px
    rel_py = qy - py
    rel_vx = vx - ux
    rel_vy = vy - uy
    dist_sq = rel_px * rel_px + rel_py * rel_py
    comb = r + rq
    comb_sq = comb * comb
    if dist_sq > comb_sq:
        wx = rel_vx - inv_horizon * rel_px
        wy = rel_vy - inv_horizon * rel_py
        w_len_sq = wx * wx + wy * wy
        dot1 = wx * rel_px + wy * rel_py
        if dot1 < 0.0 and dot1 * dot1 > comb_sq * w_len_sq:
            w_len = math.sqrt(w_len_sq)  # project on the cut-off circle
            uwx = wx / w_len
            uwy = wy / w_len
            dx, dy = uwy, -uwx
            s = comb * inv_horizon - w_len
            uux, uuy = s * uwx, s * uwy
        else:
            leg = math.sqrt(dist_sq - comb_sq)  # project on a leg of the cone
            if _det(rel_px, rel_py, wx, wy) > 0.0:
                dx = (rel_px * leg - rel_py * comb) / dist_sq
                dy = (rel_px * comb + rel_py * leg) / dist_sq
            else:
                dx = -(rel_px * leg + rel_py * comb) / dist_sq
                dy = -(-rel_px * comb + rel_py * leg) / dist_sq
            dot2 = rel_vx * dx + rel_vy * dy
            uux = dot2 * dx - rel_vx
            uuy = dot2 * dy - rel_vy
    else:  # already overlapping: resolve within one time step
        wx = rel_vx - inv_dt * rel_px
        wy = rel_vy - inv_dt * rel_py
        w_len = math.sqrt(wx * wx + wy * wy)
        uwx = wx / w_len
        uwy = wy / w_len
        dx, dy = uwy, -uwx
        s = comb * inv_dt - w_len
        uux, uuy = s * uwx, s * uwy
    out[k, 0] = vx + 0.5 * uux
    out[k, 1] = vy + 0.5 * uuy
    out[k, 2] = dx
    out[k, 3] = dy


@numba.njit(cache=True, inline="always")
def solve(
    lines: NDArray[np.float64],
    n_lines: int,
    n_obst: int,
    max_speed: float,
    pref_x: float,
    pref_y: float,
    result: NDArray[np.float64],
    proj: NDArray[np.float64],
) -> None:
    """New velocity from the lines (obstacle lines first): writes ``result``."""
    fail = lp2(lines, n_lines, max_speed, pref_x, pref_y, False, result)
    if fail < n_lines:
        lp3(lines, n_lines, n_obst, fail, max_speed, result, proj)


@numba.njit(cache=True, inline="always")
def insert_neighbor(
    j: int,
    dsq: float,
    cnt: int,
    max_neighbors: int,
    idx: NDArray[np.int64],
    dist: NDArray[np.float64],
) -> tuple[int, float]:
    """Insert neighbour ``j`` at squared distance ``dsq`` into the sorted k-nearest list (as
    RVO2's ``insertAgentNeighbor``); returns the new count and the new squared range."""
    if cnt < max_neighbors:
        cnt += 1
    k = cnt - 1
    while k > 0 and dsq < dist[k - 1]:
        dist[k] = dist[k - 1]
        idx[k] = idx[k - 1]
        k -= 1
    dist[k] = dsq
    idx[k] = j
    return cnt, (dist[cnt - 1] if cnt == max_neighbors else np.inf)


@numba.njit(cache=True)
def _nearest_neighbors(
    i: int,
    pos: NDArray[np.float64],
    neighbor_dist: float,
    max_neighbors: int,
    idx: NDArray[np.int64],
    dist: NDArray[np.float64],
) -> int:
    """Brute-force k nearest (strictly within range), sorted by distance; returns the count."""
    n = 0
    range_sq = neighbor_dist * neighbor_dist
    for j in range(pos.shape[0]):
        if j == i:
            continue
        dx = pos[i, 0] - pos[j, 0]
        dy = pos[i, 1] - pos[j, 1]
        d = dx * dx + dy * dy
        if d < range_sq:
            n, shrunk = insert_neighbor(j, d, n, max_neighbors, idx, dist)
            range_sq = min(range_sq, shrunk)
    return n


@numba.njit(cache=True)
def _velocities(
    pos: NDArray[np.float64],
    vel: NDArray[np.float64],
    pref: NDArray[np.float64],
    radius: NDArray[np.float64],
    max_speed: NDArray[np.float64],
    neighbor_dist: float,
    max_neighbors: int,
    horizon: float,
    dt: float,
) -> NDArray[np.float64]:  # orca_velocities' arguments, RVO2's parameters one by one
    """Compiled body of :func:`orca_velocities` (the same arguments)."""
    n = pos.shape[0]
    out = np.empty((n, 2))
    lines = np.empty((max_neighbors + 1, 4))
    proj = np.empty((max_neighbors + 1, 4))
    idx = np.empty(max_neighbors + 1, dtype=np.int64)
    dist = np.empty(max_neighbors + 1)
    result = np.empty(2)
    for i in range(n):
        k = _nearest_neighbors(i, pos, neighbor_dist, max_neighbors, idx, dist)
        for m in range(k):
            j = idx[m]
            me = (pos[i, 0], pos[i, 1], vel[i, 0], vel[i, 1], radius[i])
            other = (pos[j, 0], pos[j, 1], vel[j, 0], vel[j, 1], radius[j])
            agent_line(me, other, 1.0 / horizon, 1.0 / dt, lines, m)
        solve(lines, k, 0, max_speed[i], pref[i, 0], pref[i, 1], result, proj)
        out[i, 0] = result[0]
        out[i, 1] = result[1]
    return out


def orca_velocities(
    pos: NDArray[np.floating],
    vel: NDArray[np.floating],
    pref: NDArray[np.floating],
    radius: NDArray[np.floating],
    max_speed: NDArray[np.floating],
    neighbor_dist: float,
    max_neighbors: int,
    time_horizon: float,
    dt: float,
) -> NDArray[np.float64]:  # RVO2's parameters one by one, as its simulator takes them
    """ORCA's new velocities for agents without obstacles (the agent–agent part).

    Args:
        pos, vel, pref: positions, current and preferred velocities ``[N, 2]``.
        radius, max_speed: per agent ``[N]``.
        neighbor_dist, max_neighbors, time_horizon: ORCA parameters.
        dt: the simulation step (used when agents already overlap).

    Returns:
        New velocities ``[N, 2]``.
    """
    f = np.ascontiguousarray
    return _velocities(
        f(pos, dtype=np.float64),
        f(vel, dtype=np.float64),
        f(pref, dtype=np.float64),
        f(radius, dtype=np.float64),
        f(max_speed, dtype=np.float64),
        float(neighbor_dist),
        int(max_neighbors),
        float(time_horizon),
        float(dt),
    )
