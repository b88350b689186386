"""The compiled simulation step: preferred velocities from direction fields, ORCA among
workers and against wall segments, a guard that never lets a body overlap a wall, integration.

Agents are rows of flat arrays. Neighbour search uses a uniform hash grid rebuilt every step
(counting sort); wall segments are hashed once. Obstacle half-planes are hard: a worker may
approach a wall at most ``(d - r) / time_horizon_obst`` per second, and a move that would still
overlap a wall (float rounding, crowd pressure) is cut to its sliding part or cancelled.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from heatfleet.sim.orca import agent_line, insert_neighbor, solve

MODE_HOLD = 0  # stay at the target point (working, waiting in a queue slot)
MODE_FIELD = 1  # follow the target's direction field, then the last metre straight


@numba.njit(cache=True)
def _seg_dist(px, py, ax, ay, bx, by):  # type: ignore[no-untyped-def]
    """Distance from p to segment ab and the closest point."""
    abx = bx - ax
    aby = by - ay
    den = abx * abx + aby * aby
    t = 0.0 if den == 0.0 else ((px - ax) * abx + (py - ay) * aby) / den
    t = min(max(t, 0.0), 1.0)
    qx = ax + t * abx
    qy = ay + t * aby
    return math.hypot(px - qx, py - qy), qx, qy


@numba.njit(cache=True)
def _clearance(px, py, cell, seg, seg_start, seg_idx, hx0, hy0, hcell, hnx, hny):  # type: ignore[no-untyped-def]
    """Smallest distance from p to the wall segments hashed in its cell."""
    ci = int((px - hx0) / hcell)
    cj = int((py - hy0) / hcell)
    best = 1e18
    if ci < 0 or cj < 0 or ci >= hnx or cj >= hny:
        return best
    c = cj * hnx + ci
    for k in range(seg_start[c], seg_start[c + 1]):
        s = seg_idx[k]
        d, _, _ = _seg_dist(px, py, seg[s, 0], seg[s, 1], seg[s, 2], seg[s, 3])
        best = min(best, d)
    return best


@numba.njit(cache=True)
def _direction(x, y, target, dirs, gx0, gy0, gcell):  # type: ignore[no-untyped-def]
    """Bilinear direction of the target's field at (x, y), normalised (0, 0 if undefined)."""
    nny = dirs.shape[1]
    nnx = dirs.shape[2]
    fx = (x - gx0) / gcell
    fy = (y - gy0) / gcell
    i = min(max(math.floor(fx), 0), nnx - 2)
    j = min(max(math.floor(fy), 0), nny - 2)
    u = min(max(fx - i, 0.0), 1.0)
    v = min(max(fy - j, 0.0), 1.0)
    dx = (
        (1 - u) * (1 - v) * dirs[target, j, i, 0]
        + u * (1 - v) * dirs[target, j, i + 1, 0]
        + (1 - u) * v * dirs[target, j + 1, i, 0]
        + u * v * dirs[target, j + 1, i + 1, 0]
    )
    dy = (
        (1 - u) * (1 - v) * dirs[target, j, i, 1]
        + u * (1 - v) * dirs[target, j, i + 1, 1]
        + (1 - u) * v * dirs[target, j + 1, i, 1]
        + u * v * dirs[target, j + 1, i + 1, 1]
    )
    n = math.hypot(dx, dy)
    if n < 1e-9:
        return 0.0, 0.0
    return dx / n, dy / n


@numba.njit(cache=True)
def step(
    pos,
    vel,
    active,
    mode,
    target,
    goal,
    speed,
    radius,
    arrived,
    dirs,
    gx0,
    gy0,
    gcell,
    seg,
    seg_start,
    seg_idx,
    hx0,
    hy0,
    hcell,
    hnx,
    hny,
    dt,
    n_steps,
    neighbor_dist,
    max_neighbors,
    horizon,
    horizon_obst,
    arrive_tol,
    direct_dist,
):  # type: ignore[no-untyped-def]
    """Advance the crowd ``n_steps`` steps of ``dt`` seconds (in place).

    Args:
        pos, vel: ``[N, 2]`` positions and velocities.
        active: ``[N]`` whether the agent is in the world.
        mode: ``[N]`` :data:`MODE_HOLD` or :data:`MODE_FIELD`.
        target: ``[N]`` index of the direction field to follow.
        goal: ``[N, 2]`` the target point (access point or queue slot).
        speed, radius: ``[N]`` preferred walking speed and body radius.
        arrived: ``[N]`` set True when a field-following agent comes within ``arrive_tol``.
        dirs: ``[T, ny+1, nx+1, 2]`` direction fields on the navigation lattice.
        seg: ``[S, 4]`` wall segments; ``seg_start``/``seg_idx`` their hash (CSR by cell).

    Returns:
        The number of moves the wall guard cut (0 in a healthy run).
    """
    n = pos.shape[0]
    lines = np.empty((max_neighbors + 64, 4))
    proj = np.empty((max_neighbors + 64, 4))
    nb_idx = np.empty(max_neighbors + 1, dtype=np.int64)
    nb_dist = np.empty(max_neighbors + 1)
    result = np.empty(2)
    new_vel = np.zeros((n, 2))
    pref = np.zeros((n, 2))
    # agent hash over the wall hash's extent, cell = neighbour distance
    acell = neighbor_dist
    anx = int((hnx * hcell) / acell) + 1
    any_ = int((hny * hcell) / acell) + 1
    a_start = np.zeros(anx * any_ + 1, dtype=np.int64)
    a_idx = np.empty(n, dtype=np.int64)
    a_cell = np.empty(n, dtype=np.int64)
    cut = 0
    r_obst_max = 0.0
    for i in range(n):
        r_obst_max = max(r_obst_max, horizon_obst * speed[i] * 1.5 + radius[i])
    for _ in range(n_steps):
        a_start[:] = 0
        for i in range(n):
            if not active[i]:
                a_cell[i] = -1
                continue
            ci = min(max(int((pos[i, 0] - hx0) / acell), 0), anx - 1)
            cj = min(max(int((pos[i, 1] - hy0) / acell), 0), any_ - 1)
            a_cell[i] = cj * anx + ci
            a_start[a_cell[i] + 1] += 1
        for c in range(anx * any_):
            a_start[c + 1] += a_start[c]
        fill = a_start.copy()
        for i in range(n):
            if a_cell[i] >= 0:
                a_idx[fill[a_cell[i]]] = i
                fill[a_cell[i]] += 1
        # preferred velocities
        for i in range(n):
            pref[i, 0] = 0.0
            pref[i, 1] = 0.0
            if not active[i]:
                continue
            ddx = goal[i, 0] - pos[i, 0]
            ddy = goal[i, 1] - pos[i, 1]
            dist = math.hypot(ddx, ddy)
            if mode[i] == MODE_FIELD and dist < arrive_tol:
                arrived[i] = True
            if mode[i] == MODE_HOLD or dist < direct_dist:
                s = min(speed[i], dist)  # arrive gently instead of overshooting
                if dist > 1e-9:
                    pref[i, 0] = ddx / dist * s
                    pref[i, 1] = ddy / dist * s
            else:
                ux, uy = _direction(pos[i, 0], pos[i, 1], target[i], dirs, gx0, gy0, gcell)
                pref[i, 0] = ux * speed[i]
                pref[i, 1] = uy * speed[i]
        # ORCA
        for i in range(n):
            if not active[i]:
                continue
            px, py = pos[i, 0], pos[i, 1]
            r = radius[i]
            # obstacle lines first (hard)
            n_lines = 0
            ci = int((px - hx0) / hcell)
            cj = int((py - hy0) / hcell)
            if 0 <= ci < hnx and 0 <= cj < hny:
                c = cj * hnx + ci
                for k in range(seg_start[c], seg_start[c + 1]):
                    if n_lines >= 63:
                        break
                    s = seg_idx[k]
                    d, qx, qy = _seg_dist(px, py, seg[s, 0], seg[s, 1], seg[s, 2], seg[s, 3])
                    if d > r_obst_max or d < 1e-12:
                        continue
                    nx_ = (px - qx) / d
                    ny_ = (py - qy) / d
                    if d > r:
                        off = -(d - r) / horizon_obst
                    else:
                        off = (r - d) / dt
                    lines[n_lines, 0] = nx_ * off
                    lines[n_lines, 1] = ny_ * off
                    lines[n_lines, 2] = ny_
                    lines[n_lines, 3] = -nx_
                    n_lines += 1
            n_obst = n_lines
            # k nearest agents from the 3x3 hash cells
            cnt = 0
            range_sq = neighbor_dist * neighbor_dist
            if max_neighbors > 0:
                ai = a_cell[i] % anx
                aj = a_cell[i] // anx
                for dj in range(-1, 2):
                    for di in range(-1, 2):
                        ii = ai + di
                        jj = aj + dj
                        if ii < 0 or jj < 0 or ii >= anx or jj >= any_:
                            continue
                        c = jj * anx + ii
                        for k in range(a_start[c], a_start[c + 1]):
                            j = a_idx[k]
                            if j == i:
                                continue
                            dx = px - pos[j, 0]
                            dy = py - pos[j, 1]
                            dsq = dx * dx + dy * dy
                            if dsq < range_sq:
                                cnt, shrunk = insert_neighbor(
                                    j, dsq, cnt, max_neighbors, nb_idx, nb_dist
                                )
                                range_sq = min(range_sq, shrunk)
            for m in range(cnt):
                j = nb_idx[m]
                agent_line(
                    px,
                    py,
                    vel[i, 0],
                    vel[i, 1],
                    r,
                    pos[j, 0],
                    pos[j, 1],
                    vel[j, 0],
                    vel[j, 1],
                    radius[j],
                    1.0 / horizon,
                    1.0 / dt,
                    lines,
                    n_lines,
                )
                n_lines += 1
            solve(lines, n_lines, n_obst, speed[i] * 1.5, pref[i, 0], pref[i, 1], result, proj)
            new_vel[i, 0] = result[0]
            new_vel[i, 1] = result[1]
        # guard and integrate
        for i in range(n):
            if not active[i]:
                continue
            vx, vy = new_vel[i, 0], new_vel[i, 1]
            r = radius[i] - 1e-9
            ok = False
            for attempt in range(3):
                if attempt == 1:
                    vy = 0.0  # slide along x
                    vx = new_vel[i, 0]
                elif attempt == 2:
                    vx = 0.0  # slide along y
                    vy = new_vel[i, 1]
                nxp = pos[i, 0] + vx * dt
                nyp = pos[i, 1] + vy * dt
                if (
                    _clearance(nxp, nyp, 0.0, seg, seg_start, seg_idx, hx0, hy0, hcell, hnx, hny)
                    >= r
                ):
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
def clearances(pts, seg, seg_start, seg_idx, hx0, hy0, hcell, hnx, hny):  # type: ignore[no-untyped-def]
    """Distance from every point ``[M, 2]`` to the nearest hashed wall segment ``[M]``."""
    out = np.empty(pts.shape[0])
    for k in range(pts.shape[0]):
        out[k] = _clearance(
            pts[k, 0], pts[k, 1], 0.0, seg, seg_start, seg_idx, hx0, hy0, hcell, hnx, hny
        )
    return out


@numba.njit(cache=True)
def field_values(fields, target, pos, which, gx0, gy0, gcell):  # type: ignore[no-untyped-def]
    """Bilinear value of each agent's target field at its position (inf near walls where a
    corner is unreachable), for the agents listed in ``which``."""
    nny = fields.shape[1]
    nnx = fields.shape[2]
    out = np.empty(which.shape[0])
    for m in range(which.shape[0]):
        i_ag = which[m]
        fx = (pos[i_ag, 0] - gx0) / gcell
        fy = (pos[i_ag, 1] - gy0) / gcell
        i = min(max(math.floor(fx), 0), nnx - 2)
        j = min(max(math.floor(fy), 0), nny - 2)
        u = min(max(fx - i, 0.0), 1.0)
        v = min(max(fy - j, 0.0), 1.0)
        f = fields[target[i_ag]]
        out[m] = (
            (1 - u) * (1 - v) * f[j, i]
            + u * (1 - v) * f[j, i + 1]
            + (1 - u) * v * f[j + 1, i]
            + u * v * f[j + 1, i + 1]
        )
    return out
