"""Distance fields over a cost grid: Field D* (interpolated, any-angle) and 8-connected Dijkstra.

Both work on the lattice of cell *corners* (``[ny+1, nx+1]`` nodes; node ``(i, j)`` at
``(x0 + i·cell, y0 + j·cell)``) with per-cell traversal costs ``[ny, nx]`` (``inf``: obstacle).
A field value is the least cost·metres to reach the goal set; with unit costs it is a distance in
metres.

**Field D*** (Ferguson & Stentz 2006) lets a path leave a node through *any point* of the edges
around it, the cost at that point interpolated linearly between the edge's two end nodes, which
removes the 45° bias of grid graphs. Each node's value is the minimum over its 8 triangles
``(s, straight neighbour, diagonal neighbour)`` of the closed-form optimum of that interpolation;
nodes are settled in Dijkstra order with a binary heap (static fields need no replanning).

**Dijkstra-8** is the baseline: straight edges cost the cheaper of their two cells, diagonals
``√2`` times their cell's cost.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Sequence
from concurrent.futures import ThreadPoolExecutor
from typing import Literal

import numba
import numpy as np
from numpy.typing import NDArray

from heatfleet.grid import GridSpec

Method = Literal["field_dstar", "dijkstra8"]
SQRT2 = math.sqrt(2.0)
# The 8 neighbours of a node in counter-clockwise order, starting east.
NBR_DI = np.array([1, 1, 0, -1, -1, -1, 0, 1], dtype=np.int64)
NBR_DJ = np.array([0, 1, 1, 1, 0, -1, -1, -1], dtype=np.int64)


class PlanningError(ValueError):
    """Bad planning input: costs, goals or queries (the message says which and where)."""


@numba.njit(cache=True, inline="always")
def _cell_cost(cost: NDArray[np.float64], i: int, j: int) -> float:
    ny, nx = cost.shape
    if i < 0 or j < 0 or i >= nx or j >= ny:
        return np.inf
    return float(cost[j, i])


@numba.njit(cache=True)
def _interp_cost(g1: float, g2: float, c: float, b: float) -> float:
    """Ferguson & Stentz's ComputeCost for one triangle, in cell units.

    ``g1``: value at the straight neighbour s1, ``g2``: at the diagonal neighbour s2, ``c``: cost
    of the cell holding s, s1, s2, ``b``: cost of the other cell along edge s–s1.
    """
    m = min(c, b)
    if m == np.inf:
        return np.inf
    if g1 <= g2:
        return m + g1
    f = g1 - g2
    if f <= b:
        if c <= f:
            return c * SQRT2 + g2
        y = min(f / math.sqrt(c * c - f * f), 1.0)
        return c * math.sqrt(1.0 + y * y) + f * (1.0 - y) + g2
    if c <= b:
        return c * SQRT2 + g2
    x = 1.0 - min(b / math.sqrt(c * c - b * b), 1.0)
    return c * math.sqrt(1.0 + (1.0 - x) * (1.0 - x)) + b * x + g2


@numba.njit(cache=True)
def _node_value(g: NDArray[np.float64], cost: NDArray[np.float64], i: int, j: int) -> float:
    """Best Field D* value of node (i, j) from its neighbours' current values."""
    nny, nnx = g.shape
    best = np.inf
    for k in range(8):
        # the triangle between neighbour k and neighbour k+1: one is straight, one diagonal
        ka = k
        kb = (k + 1) % 8
        if ka % 2 == 0:
            ks, kd = ka, kb
        else:
            ks, kd = kb, ka
        i1 = i + NBR_DI[ks]
        j1 = j + NBR_DJ[ks]
        i2 = i + NBR_DI[kd]
        j2 = j + NBR_DJ[kd]
        if i1 < 0 or j1 < 0 or i1 >= nnx or j1 >= nny:
            continue
        g1 = g[j1, i1]
        g2 = np.inf
        if 0 <= i2 < nnx and 0 <= j2 < nny:
            g2 = g[j2, i2]
        if g1 == np.inf and g2 == np.inf:
            continue
        # cell of the triangle: lower-left corner at min of the three nodes' indices
        ci = min(i, i1, i2)
        cj = min(j, j1, j2)
        c = _cell_cost(cost, ci, cj)
        # the other cell along the straight edge s-s1: mirrored across that edge
        if NBR_DI[ks] == 0:  # vertical edge: cells left and right of it
            bi = ci - 1 if ci == i else ci + 1
            b = _cell_cost(cost, bi, cj)
        else:  # horizontal edge: cells below and above it
            bj = cj - 1 if cj == j else cj + 1
            b = _cell_cost(cost, ci, bj)
        if g2 == np.inf:  # only the straight edge is usable
            v = min(c, b) + g1
        else:
            v = _interp_cost(g1, g2, c, b)
        if v < best:
            best = v
    return best


@numba.njit(cache=True)
def _dijkstra8_value(g: NDArray[np.float64], cost: NDArray[np.float64], i: int, j: int) -> float:
    nny, nnx = g.shape
    best = np.inf
    for k in range(8):
        i1 = i + NBR_DI[k]
        j1 = j + NBR_DJ[k]
        if i1 < 0 or j1 < 0 or i1 >= nnx or j1 >= nny or g[j1, i1] == np.inf:
            continue
        if k % 2 == 0:  # straight: the two cells beside the edge
            if NBR_DI[k] == 0:
                cj = min(j, j1)
                c = min(_cell_cost(cost, i - 1, cj), _cell_cost(cost, i, cj))
            else:
                ci = min(i, i1)
                c = min(_cell_cost(cost, ci, j - 1), _cell_cost(cost, ci, j))
            v = g[j1, i1] + c
        else:
            v = g[j1, i1] + SQRT2 * _cell_cost(cost, min(i, i1), min(j, j1))
        if v < best:
            best = v
    return best


@numba.njit(cache=True)
def _heap_push(
    keys: NDArray[np.float64], vals: NDArray[np.int64], size: int, key: float, val: int
) -> int:
    k = size
    keys[k] = key
    vals[k] = val
    while k > 0:
        parent = (k - 1) >> 1
        if keys[parent] <= keys[k]:
            break
        keys[parent], keys[k] = keys[k], keys[parent]
        vals[parent], vals[k] = vals[k], vals[parent]
        k = parent
    return size + 1


@numba.njit(cache=True)
def _heap_pop(
    keys: NDArray[np.float64], vals: NDArray[np.int64], size: int
) -> tuple[float, int, int]:
    key = keys[0]
    val = vals[0]
    size -= 1
    keys[0] = keys[size]
    vals[0] = vals[size]
    k = 0
    while True:
        left = 2 * k + 1
        if left >= size:
            break
        child = left
        if left + 1 < size and keys[left + 1] < keys[left]:
            child = left + 1
        if keys[k] <= keys[child]:
            break
        keys[child], keys[k] = keys[k], keys[child]
        vals[child], vals[k] = vals[k], vals[child]
        k = child
    return key, val, size


@numba.njit(cache=True, nogil=True)
def _solve(
    cost: NDArray[np.float64], g: NDArray[np.float64], interpolated: bool, watch: NDArray[np.bool_]
) -> None:
    """Settle the nodes from the finite seeds of ``g`` (in place), Dijkstra order: all of them,
    or, when ``watch`` ``[ny+1, nx+1]`` marks some, until those are settled (the rest then
    ``inf``)."""
    nny, nnx = g.shape
    waiting = 0
    for j in range(nny):
        for i in range(nnx):
            if watch[j, i]:
                waiting += 1
    early = waiting > 0
    cap = nny * nnx * 9 + 16
    keys = np.empty(cap, dtype=np.float64)
    vals = np.empty(cap, dtype=np.int64)
    size = 0
    for j in range(nny):
        for i in range(nnx):
            if g[j, i] < np.inf:
                size = _heap_push(keys, vals, size, g[j, i], j * nnx + i)
    done = np.zeros((nny, nnx), dtype=np.bool_)
    while size > 0:
        d, node, size = _heap_pop(keys, vals, size)
        j = node // nnx
        i = node % nnx
        if done[j, i] or d > g[j, i]:
            continue
        done[j, i] = True
        if watch[j, i]:
            waiting -= 1
            if waiting == 0:
                break
        for k in range(8):
            i2 = i + NBR_DI[k]
            j2 = j + NBR_DJ[k]
            if i2 < 0 or j2 < 0 or i2 >= nnx or j2 >= nny or done[j2, i2]:
                continue
            v = _node_value(g, cost, i2, j2) if interpolated else _dijkstra8_value(g, cost, i2, j2)
            if v < g[j2, i2]:
                g[j2, i2] = v
                if size >= cap:  # cannot happen: each node is pushed at most 9 times
                    return
                size = _heap_push(keys, vals, size, v, j2 * nnx + i2)
    if early:  # the tentative values of the nodes not settled are only upper bounds
        for j in range(nny):
            for i in range(nnx):
                if not done[j, i]:
                    g[j, i] = np.inf


def check_cost(cost: NDArray[np.floating], name: str = "cost") -> NDArray[np.float64]:
    """A cost grid ``[ny, nx]`` as float64; NaN, negative or zero costs are errors."""
    c = np.asarray(cost, dtype=np.float64)
    if c.ndim != 2 or c.size == 0:
        raise PlanningError(f"{name} must be a non-empty [ny, nx] array, got shape {c.shape}")
    if np.isnan(c).any():
        j, i = np.argwhere(np.isnan(c))[0]
        raise PlanningError(f"{name} has NaN at cell (i={i}, j={j})")
    if (c <= 0).any():
        j, i = np.argwhere(c <= 0)[0]
        raise PlanningError(
            f"{name} must be > 0 (inf for obstacles), got {c[j, i]} at cell (i={i}, j={j})"
        )
    return c


def distance_field(
    cost: NDArray[np.floating],
    goal: NDArray[np.floating],
    cell: float = 1.0,
    method: Method = "field_dstar",
) -> NDArray[np.float64]:
    """The distance field to a goal.

    Args:
        cost: traversal cost per cell ``[ny, nx]`` (> 0; ``inf`` for obstacles).
        goal: initial node values ``[ny+1, nx+1]`` in metres: 0 (or the exact cost to the goal)
            at goal nodes, ``inf`` elsewhere; see :mod:`heatfleet.planning.goals`.
        cell: cell size in metres.
        method: ``field_dstar`` (default) or ``dijkstra8``.

    Returns:
        Node values ``[ny+1, nx+1]`` in cost·metres; ``inf`` where the goal cannot be reached.
    """
    return distance_fields([(cost, goal)], cell, method)[0]


_Work = tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.bool_] | None]
"""A checked problem: cost, the goal's node values in cell units, the nodes to settle."""


def distance_fields(
    problems: Sequence[tuple[NDArray[np.floating], NDArray[np.floating]]],
    cell: float = 1.0,
    method: Method = "field_dstar",
    threads: int = 1,
    settle: Sequence[NDArray[np.bool_] | None] | None = None,
) -> list[NDArray[np.float64]]:
    """Several distance fields (:func:`distance_field` of each ``(cost, goal)``), solved on up
    to ``threads`` threads at once (the solver releases the GIL); the same values as one by one.

    Args:
        settle: per problem, the nodes ``[ny+1, nx+1]`` whose values are needed (e.g.
            :func:`nodes_around` a robot; None: all): the solve stops once every one of them
            that touches a free cell is settled. Settled nodes hold exactly the full solve's
            values (Dijkstra order: a settled node never changes); the others ``inf``.

    Returns:
        One ``[ny+1, nx+1]`` field per problem, in their order.
    """
    masks = list(settle) if settle is not None else [None] * len(problems)
    if len(masks) != len(problems):
        raise PlanningError(f"{len(masks)} settle masks for {len(problems)} problems")
    work = [(*_problem(c, g, cell, method), m) for (c, g), m in zip(problems, masks, strict=True)]
    interpolated = method == "field_dstar"

    def solve(p: _Work) -> NDArray[np.float64]:
        cost, values, mask = p
        _solve(cost, values, interpolated, _watched(cost, mask))
        return values * cell

    if threads <= 1 or len(work) <= 1:
        return [solve(p) for p in work]
    return list(_pool(threads).map(solve, work))


def _watched(cost: NDArray[np.float64], mask: NDArray[np.bool_] | None) -> NDArray[np.bool_]:
    """The nodes ``[ny+1, nx+1]`` the solve waits for: those of ``mask`` that touch a free cell
    (a node between obstacles only is never settled); none (settle all) without a mask."""
    nodes = (cost.shape[0] + 1, cost.shape[1] + 1)
    if mask is None:
        return np.zeros(nodes, dtype=np.bool_)
    if mask.shape != nodes:
        raise PlanningError(f"a settle mask must have the node shape {nodes}, got {mask.shape}")
    free = np.pad(np.isfinite(cost), 1)
    touches = free[:-1, :-1] | free[1:, :-1] | free[:-1, 1:] | free[1:, 1:]
    watched: NDArray[np.bool_] = np.asarray(mask, dtype=np.bool_) & touches
    return watched


def nodes_around(grid: GridSpec, x: float, y: float, radius: float) -> NDArray[np.bool_]:
    """``[ny+1, nx+1]`` the corner nodes of every cell within ``radius`` (m, a box) of ``(x,
    y)``: what sampling a field anywhere in that box reads."""
    i0, j0 = grid.cell_at(x - radius, y - radius)
    i1, j1 = grid.cell_at(x + radius, y + radius)
    mask = np.zeros((grid.ny + 1, grid.nx + 1), dtype=np.bool_)
    mask[max(j0, 0) : max(j1 + 2, 0), max(i0, 0) : max(i1 + 2, 0)] = True
    return mask


@functools.cache
def _pool(threads: int) -> ThreadPoolExecutor:
    """The process's pool of ``threads`` solver threads (kept: starting threads every second
    costs as much as a field)."""
    return ThreadPoolExecutor(threads, thread_name_prefix="field")


def _problem(
    cost: NDArray[np.floating], goal: NDArray[np.floating], cell: float, method: str
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """The checked cost and the goal's node values in cell units (the solver's start)."""
    cost = check_cost(cost)
    g0 = np.asarray(goal, dtype=np.float64)
    if g0.shape != (cost.shape[0] + 1, cost.shape[1] + 1):
        nodes = (cost.shape[0] + 1, cost.shape[1] + 1)
        raise PlanningError(f"goal must have the node shape {nodes}, got {g0.shape}")
    if not np.isfinite(g0).any():
        raise PlanningError("the goal has no node: every initial value is inf")
    if method not in ("field_dstar", "dijkstra8"):
        raise PlanningError(f"method must be field_dstar or dijkstra8, got {method!r}")
    return cost, g0 / cell
