"""Distance fields over a cost grid: Field D* (interpolated, any-angle) and 8-connected Dijkstra.

Both work on the lattice of cell *corners* (``[ny+1, nx+1]`` nodes; node ``(i, j)`` at
``(x0 + i·cell, y0 + j·cell)``) with per-cell traversal costs ``[ny, nx]`` (``inf``: obstacle).
A field value is the least cost·metres to reach the goal set; with unit costs it is a distance in
metres.

**Field D*** (Ferguson & Stentz 2006) lets a path leave a node through *any point* of the edges
around it, the cost at that point interpolated linearly between the edge's two end nodes, which
removes the 45° bias of grid graphs. Each node's value is the minimum over its 8 triangles
``(s, straight neighbour, diagonal neighbour)`` of the least cost through the triangle: along
the straight edge, along the diagonal, to the optimal point of the far edge, or along the
straight edge and then across (the paths of Ferguson & Stentz's closed-form ComputeCost, all of
them compared rather than one picked by its case split). Taken together, a node's value never
rises when a neighbour's falls, and depends only on neighbours with lower values (each path's
cost exceeds the values it reads): the field is the unique solution of its update, whatever the
order nodes are settled or repaired in (:mod:`heatfleet.planning.repair` relies on it). Nodes
are settled in Dijkstra order with a binary heap; a settled node re-evaluates only the two
triangles of each neighbour that hold it.

**Dijkstra-8** is the baseline: straight edges cost the cheaper of their two cells, diagonals
``√2`` times their cell's cost.
"""

from __future__ import annotations

import functools
from collections.abc import Sequence
from concurrent.futures import ThreadPoolExecutor
from typing import Literal

import numba
import numpy as np
from numpy.typing import NDArray

from heatfleet.grid import GridSpec
from heatfleet.planning import kernel as K

Method = Literal["field_dstar", "dijkstra8"]


class PlanningError(ValueError):
    """Bad planning input: costs, goals or queries (the message says which and where)."""


@numba.njit(cache=True, nogil=True)
def _solve(
    cost: NDArray[np.float64],
    g: NDArray[np.float64],
    done: NDArray[np.bool_],
    watch: NDArray[np.bool_],
    interpolated: bool,
    w: int,
) -> None:
    """Settle the nodes from the finite seeds of ``g`` (padded and flat, see
    :mod:`heatfleet.planning.kernel`; in place): all of them in Dijkstra order, or, when
    ``watch`` marks some, in A* order towards them (:func:`heatfleet.planning.kernel.focus_on`)
    until those are settled (the rest then ``inf``). ``done`` marks the border nodes on entry,
    every settled node on return."""
    off = K.offsets(w)
    waiting = 0
    for p in range(g.size):
        if watch[p] and K.touches_free(cost, p, off):
            waiting += 1
        else:  # a node between obstacles only is never settled: not waited for
            watch[p] = False
    early = waiting > 0
    focus = K.focus_on(cost, watch, w)
    cap = g.size * 9 + 16  # each node is pushed at most 9 times: once as a seed, once a neighbour
    keys = np.empty(cap, dtype=np.float64)
    vals = np.empty(cap, dtype=np.int64)
    size = 0
    for p in range(g.size):
        if g[p] < np.inf and not done[p]:
            size = K.heap_push(keys, vals, size, g[p] + K.heuristic(p, focus, w), p)
    while size > 0:
        _, p, size = K.heap_pop(keys, vals, size)
        if done[p]:  # an entry pushed before the node's value fell: its latest popped first
            continue
        done[p] = True
        if watch[p]:
            waiting -= 1
            if waiting == 0:
                break
        for k in range(8):
            s = p + off[k]
            if done[s]:
                continue
            back = (k + 4) % 8  # the settled node, seen from s
            if interpolated:
                v, _ = K.best_through(g, cost, s, back, off)
            else:
                v = K.edge_value(g, cost, s, back, off)
            if v < g[s]:
                g[s] = v
                size = K.heap_push(keys, vals, size, v + K.heuristic(s, focus, w), s)
    if early:  # the tentative values of the nodes not settled are only upper bounds
        for p in range(g.size):
            if not done[p]:
                g[p] = np.inf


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
            :func:`nodes_around` a robot; None: all): the solve goes in A* order towards them
            and stops once every one of them that touches a free cell is settled. Settled
            nodes hold exactly the full solve's values (a node is settled only after every
            node it depends on, see :data:`heatfleet.planning.kernel.FOCUS_SLOPE`); the others
            ``inf``.

    Returns:
        One ``[ny+1, nx+1]`` field per problem, in their order.
    """
    masks = list(settle) if settle is not None else [None] * len(problems)
    if len(masks) != len(problems):
        raise PlanningError(f"{len(masks)} settle masks for {len(problems)} problems")
    work = [
        (*checked_problem(c, g, cell, method), m) for (c, g), m in zip(problems, masks, strict=True)
    ]
    interpolated = method == "field_dstar"

    def solve(p: _Work) -> NDArray[np.float64]:
        cost, values, mask = p
        nny, nnx = values.shape
        g = K.pad_nodes(values)
        watch = _watch((nny, nnx), mask)
        _solve(K.pad_cost(cost), g, K.border(nny, nnx), watch, interpolated, nnx + 2)
        return K.unpad_nodes(g, nny, nnx) * cell

    if threads <= 1 or len(work) <= 1:
        return [solve(p) for p in work]
    return list(pool(threads).map(solve, work))


def _watch(nodes: tuple[int, int], mask: NDArray[np.bool_] | None) -> NDArray[np.bool_]:
    """The padded flat mask of the nodes a solve waits for (:func:`distance_fields`); none
    (settle all) without a mask."""
    if mask is None:
        return np.zeros((nodes[0] + 2) * (nodes[1] + 2), dtype=np.bool_)
    if mask.shape != nodes:
        raise PlanningError(f"a settle mask must have the node shape {nodes}, got {mask.shape}")
    return K.pad_mask(mask)


def nodes_around(grid: GridSpec, x: float, y: float, radius: float) -> NDArray[np.bool_]:
    """``[ny+1, nx+1]`` the corner nodes of every cell within ``radius`` (m, a box) of ``(x,
    y)``: what sampling a field anywhere in that box reads."""
    i0, j0 = grid.cell_at(x - radius, y - radius)
    i1, j1 = grid.cell_at(x + radius, y + radius)
    mask = np.zeros((grid.ny + 1, grid.nx + 1), dtype=np.bool_)
    mask[max(j0, 0) : max(j1 + 2, 0), max(i0, 0) : max(i1 + 2, 0)] = True
    return mask


@functools.cache
def pool(threads: int) -> ThreadPoolExecutor:
    """The process's pool of ``threads`` solver threads (kept: starting threads every second
    costs as much as a field)."""
    return ThreadPoolExecutor(threads, thread_name_prefix="field")


def checked_problem(
    cost: NDArray[np.floating], goal: NDArray[np.floating], cell: float, method: str
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """The checked cost ``[ny, nx]`` and the goal's node values ``[ny+1, nx+1]`` in cell units
    (a solver's start); a :class:`PlanningError` names what is wrong."""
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
